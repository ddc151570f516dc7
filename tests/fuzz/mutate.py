"""Seeded mutators of URDF and TOML documents for the fuzz corpus.

Every mutator is a function ``(text, rng) -> bytes | str`` that breaks one thing in a valid
document: it truncates it, deletes a tag or an attribute, writes NaN, inf, a huge number or
a word where a number belongs, adds unknown keys, makes a cycle, points at a missing parent,
duplicates a name, empties a string, or splices in binary garbage. :func:`urdf_corpus` and
:func:`toml_corpus` apply each kind to each seed document a fixed number of times with a
``numpy`` generator seeded per case, so the corpus is the same on every machine.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]

BAD_NUMBERS = ("nan", "inf", "-inf", "NaN", "1e308", "-1e308", "1e999", "1e300")
WRONG_TYPES = ("abc", "", "1 2", "1 2 3 4", "true", "0x10", "[1, 2, 3]", "1,2,3", "  ")
NUMERIC_ATTRS = ("xyz", "rpy", "lower", "upper", "effort", "velocity", "value", "radius")


@dataclass(frozen=True)
class Case:
    """One fuzz input.

    Attributes:
        kind: Mutation kind (a key of :data:`URDF_MUTATIONS` or :data:`TOML_MUTATIONS`).
        source: Name of the seed document.
        index: Case number within ``(kind, source)``.
        payload: The mutated document.
        frame: End-effector frame of the seed (URDF cases only).
    """

    kind: str
    source: str
    index: int
    payload: bytes
    frame: str = ""

    @property
    def name(self) -> str:
        return f"{self.source}:{self.kind}:{self.index}"


# --------------------------------------------------------------------------- XML helpers
def _tree(text: str) -> ET.Element:
    return ET.fromstring(text)


def _dump(root: ET.Element) -> str:
    return ET.tostring(root, encoding="unicode")


def _pick(rng: np.random.Generator, items: Sequence[ET.Element]) -> ET.Element:
    return items[int(rng.integers(len(items)))]


def _parent_map(root: ET.Element) -> dict[ET.Element, ET.Element]:
    return {child: parent for parent in root.iter() for child in parent}


def _numeric_sites(root: ET.Element) -> list[tuple[ET.Element, str]]:
    return [(el, a) for el in root.iter() for a in el.attrib if a in NUMERIC_ATTRS]


def _joints(root: ET.Element) -> list[ET.Element]:
    return root.findall("joint")


def _moving(root: ET.Element) -> list[ET.Element]:
    return [j for j in _joints(root) if j.get("type") != "fixed"] or _joints(root)


# --------------------------------------------------------------------------- URDF kinds
def truncate(text: str, rng: np.random.Generator) -> str:
    """Cut the document at a random character."""
    return text[: int(rng.integers(0, len(text)))]


def delete_tag(text: str, rng: np.random.Generator) -> str:
    """Delete one element, biased towards the kinematic ones."""
    root = _tree(text)
    parents = _parent_map(root)
    kinematic = [e for e in root.iter() if e.tag in ("joint", "link", "parent", "child", "origin")]
    pool = kinematic if kinematic and rng.random() < 0.7 else list(parents)
    victim = _pick(rng, pool)
    parents[victim].remove(victim)
    return _dump(root)


def delete_attribute(text: str, rng: np.random.Generator) -> str:
    """Delete one attribute (name, type, link, xyz, ...)."""
    root = _tree(text)
    sites = [(el, a) for el in root.iter() for a in el.attrib]
    key_sites = [(el, a) for el, a in sites if a in ("name", "type", "link", "xyz")]
    pool = key_sites if key_sites and rng.random() < 0.6 else sites
    el, attr = pool[int(rng.integers(len(pool)))]
    del el.attrib[attr]
    return _dump(root)


def _set_number(text: str, rng: np.random.Generator, values: Sequence[str]) -> str:
    root = _tree(text)
    sites = _numeric_sites(root)
    el, attr = sites[int(rng.integers(len(sites)))]
    parts = el.get(attr, "").split() or ["0"]
    parts[int(rng.integers(len(parts)))] = str(rng.choice(list(values)))
    el.set(attr, " ".join(parts))
    return _dump(root)


def nan_inf(text: str, rng: np.random.Generator) -> str:
    """Write nan, inf or -inf into one entry of a numeric attribute."""
    return _set_number(text, rng, BAD_NUMBERS[:4])


def huge_number(text: str, rng: np.random.Generator) -> str:
    """Write a huge (or overflowing) number into one numeric entry."""
    return _set_number(text, rng, BAD_NUMBERS[4:])


def wrong_type(text: str, rng: np.random.Generator) -> str:
    """Replace a numeric attribute with a word, an empty string or the wrong count."""
    root = _tree(text)
    sites = _numeric_sites(root)
    el, attr = sites[int(rng.integers(len(sites)))]
    el.set(attr, str(rng.choice(list(WRONG_TYPES))))
    return _dump(root)


def unknown_key(text: str, rng: np.random.Generator) -> str:
    """Add an unknown element or attribute, or give a joint an unknown or unsupported type."""
    root = _tree(text)
    choice = int(rng.integers(4))
    if choice == 0:
        _pick(rng, list(root.iter())).set("bogus_attr", "1")
    elif choice == 1:
        ET.SubElement(_pick(rng, list(root.iter())), "bogus_tag", {"x": "1"})
    else:
        kinds = ("floating", "planar", "spherical", "ball", "", "REVOLUTE", "universal")
        _pick(rng, _moving(root)).set("type", str(rng.choice(kinds)))
    return _dump(root)


def _link_of(joint: ET.Element, tag: str) -> str:
    end = joint.find(tag)
    return "" if end is None else end.get("link", "")


def cycle(text: str, rng: np.random.Generator) -> str:
    """Make a joint's child an ancestor of its parent (or of itself)."""
    root = _tree(text)
    joints = _joints(root)
    links = [_link_of(j, "parent") for j in joints]
    victim = _pick(rng, joints)
    child = victim.find("child")
    if child is not None and rng.random() < 0.5:
        ancestors = links[: joints.index(victim) + 1]
        child.set("link", ancestors[int(rng.integers(len(ancestors)))])
    else:  # an extra joint from the last link back to an earlier one
        extra = copy.deepcopy(victim)
        extra.set("name", "cycle_joint")
        for tag, link in (("parent", _link_of(joints[-1], "child")), ("child", links[0])):
            end = extra.find(tag)
            if end is not None:
                end.set("link", link if tag == "parent" else links[int(rng.integers(len(links)))])
        root.append(extra)
    return _dump(root)


def missing_parent(text: str, rng: np.random.Generator) -> str:
    """Point a joint's parent or child at a link that does not exist, or delete that link."""
    root = _tree(text)
    victim = _pick(rng, _joints(root))
    end = victim.find(str(rng.choice(["parent", "child"])))
    if end is not None and rng.random() < 0.6:
        end.set("link", "no_such_link")
    else:
        links = root.findall("link")
        root.remove(_pick(rng, links))
    return _dump(root)


def duplicate_name(text: str, rng: np.random.Generator) -> str:
    """Give two links or two joints the same name, or duplicate an element."""
    root = _tree(text)
    tag = str(rng.choice(["link", "joint"]))
    items = root.findall(tag)
    if len(items) >= 2 and rng.random() < 0.7:
        a, b = rng.choice(len(items), 2, replace=False)
        items[int(b)].set("name", items[int(a)].get("name", ""))
    else:
        root.append(copy.deepcopy(_pick(rng, items)))
    return _dump(root)


def empty_string(text: str, rng: np.random.Generator) -> str:
    """Set a name, link reference, type or axis to the empty string."""
    root = _tree(text)
    sites = [
        (el, a) for el in root.iter() for a in el.attrib if a in ("name", "link", "type", "xyz")
    ]
    el, attr = sites[int(rng.integers(len(sites)))]
    el.set(attr, "")
    return _dump(root)


def binary_garbage(text: str, rng: np.random.Generator) -> bytes:
    """Splice random bytes into the document, or replace it by them."""
    raw = text.encode()
    top = 128 if rng.random() < 0.4 else 256  # ASCII control characters and NUL, or any byte
    junk = rng.integers(0, top, int(rng.integers(1, 64)), dtype=np.uint8).tobytes()
    mode = int(rng.integers(3))
    if mode == 0:
        return junk
    at = int(rng.integers(len(raw)))
    return raw[:at] + junk + (raw[at:] if mode == 1 else raw[at + len(junk) :])


def zero_axis(text: str, rng: np.random.Generator) -> str:
    """Give a moving joint a zero, tiny or non-unit axis."""
    root = _tree(text)
    joint = _pick(rng, _moving(root))
    axis = joint.find("axis")
    if axis is None:
        axis = ET.SubElement(joint, "axis")
    axis.set("xyz", str(rng.choice(["0 0 0", "1e-30 0 0", "0 0 5", "1 1 1", "0 0"])))
    return _dump(root)


def branch(text: str, rng: np.random.Generator) -> str:
    """Add a second child link to a link (a branch off the chain: valid, if unusual)."""
    root = _tree(text)
    links = root.findall("link")
    parent = _pick(rng, links).get("name", "")
    ET.SubElement(root, "link", {"name": "branch_link"})
    joint = ET.SubElement(root, "joint", {"name": "branch_joint", "type": "revolute"})
    ET.SubElement(joint, "parent", {"link": parent})
    ET.SubElement(joint, "child", {"link": "branch_link"})
    ET.SubElement(joint, "origin", {"xyz": "0.1 0 0", "rpy": "0 0 0"})
    ET.SubElement(joint, "axis", {"xyz": "0 0 1"})
    ET.SubElement(joint, "limit", {"lower": "-1", "upper": "1", "effort": "1", "velocity": "1"})
    return _dump(root)


Mutator = Callable[[str, np.random.Generator], "bytes | str"]

URDF_MUTATIONS: dict[str, Mutator] = {
    "truncate": truncate,
    "delete_tag": delete_tag,
    "delete_attribute": delete_attribute,
    "nan_inf": nan_inf,
    "huge_number": huge_number,
    "wrong_type": wrong_type,
    "unknown_key": unknown_key,
    "cycle": cycle,
    "missing_parent": missing_parent,
    "duplicate_name": duplicate_name,
    "empty_string": empty_string,
    "binary_garbage": binary_garbage,
    "zero_axis": zero_axis,
    "branch": branch,
}


def _ur5_path() -> Path:
    import example_robot_data as erd

    sub = "ur_description/urdf/ur5_robot.urdf"
    return (Path(erd.getModelPath(sub)) / sub).resolve()


def urdf_seeds() -> dict[str, tuple[str, str]]:
    """Seed documents: name -> (URDF text, end-effector frame)."""
    seeds = {
        p.stem: (p.read_text(encoding="utf-8"), "ee")
        for p in sorted((REPO / "urdf").glob("*.urdf"))
    }
    seeds["ur5"] = (_ur5_path().read_text(encoding="utf-8"), "tool0")
    return seeds


def urdf_corpus(per_kind: int = 10, seed: int = 8) -> Iterator[Case]:
    """Yield ``per_kind`` mutants of each kind of each seed URDF (seeded per case)."""
    for s_index, (source, (text, frame)) in enumerate(urdf_seeds().items()):
        for k_index, (kind, mutate) in enumerate(URDF_MUTATIONS.items()):
            for i in range(per_kind):
                rng = np.random.default_rng([seed, s_index, k_index, i])
                out = mutate(text, rng)
                payload = out if isinstance(out, bytes) else out.encode("utf-8")
                yield Case(kind, source, i, payload, frame)

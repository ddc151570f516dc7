"""Structural checks of a URDF document, in Python, before Pinocchio reads it.

Pinocchio's URDF parser (urdfdom) trusts the kinematic tree: a joint whose child is an
ancestor of its parent (a cycle) makes it recurse until the process dies with a
segmentation fault (measured on Pinocchio 4.1.0, see ``docs/RELIABILITY.md``), and it
accepts NaN in origins and axes, which later turns every pose into NaN. :func:`check_tree`
refuses such documents with :class:`~aik_pin.errors.InvalidURDF` first:

- every link and joint has a unique, non-empty name;
- every joint has a known type and exactly one parent and one child, both existing links;
- no link is the child of two joints, there is exactly one root link, and every link is
  reachable from it (so the joints form a tree: no cycle, no detached part);
- origins, axes, limits, masses and inertias are finite numbers of the right count,
  origin translations are at most :data:`MAX_TRANSLATION` in size and axes are non-zero.

Every check is linear in the size of the document. Pinocchio's own parser is not: it looks
frames up by name, so its time grows with the square of the number of links (measured on
Pinocchio 4.1.0: 0.8 s for 10,000 frames, 15 s for 40,000). :func:`check_size` refuses
documents of more than :data:`MAX_ELEMENTS` links and joints before it is called.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import Counter

from ..errors import InvalidURDF, names_list

#: Joint types of the URDF specification.
URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Largest accepted origin translation component [m].
MAX_TRANSLATION = 1e6
#: Most links plus joints accepted in one document (Pinocchio takes about 5 s for that).
MAX_ELEMENTS = 20_000

# element tag -> {attribute: number of entries}; absent attributes are left to Pinocchio.
_NUMBERS: dict[str, dict[str, int]] = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "limit": {"lower": 1, "upper": 1, "effort": 1, "velocity": 1},
    "mass": {"value": 1},
    "inertia": {k: 1 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "dynamics": {"damping": 1, "friction": 1},
    "mimic": {"multiplier": 1, "offset": 1},
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {"scale": 3},
}


def _numbers(element: ET.Element, attr: str, count: int, where: str) -> list[float] | None:
    """Parse ``count`` finite floats from an attribute, or raise; ``None`` if absent."""
    raw = element.get(attr)
    if raw is None:
        return None
    try:
        values = [float(part) for part in raw.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise InvalidURDF(
            f"{where}: expected <{element.tag} {attr}> as {count} finite number(s), got {raw!r}"
        )
    return values


def _check_numbers(root: ET.Element) -> None:
    for owner in list(root.iter("link")) + list(root.iter("joint")):
        where = f"{owner.tag} {owner.get('name', '?')!r}"
        for element in owner.iter():
            for attr, count in _NUMBERS.get(element.tag, {}).items():
                values = _numbers(element, attr, count, where)
                if values is None:
                    continue
                if element.tag == "origin" and attr == "xyz":
                    if max(abs(v) for v in values) > MAX_TRANSLATION:
                        raise InvalidURDF(
                            f"{where}: expected origin xyz within +-{MAX_TRANSLATION:g} m, "
                            f"got {element.get(attr)!r}"
                        )
                if element.tag == "axis" and math.fsum(v * v for v in values) < 1e-24:
                    raise InvalidURDF(
                        f"{where}: expected a non-zero axis, got {element.get(attr)!r}"
                    )


def _names(elements: list[ET.Element], tag: str) -> list[str]:
    names = [e.get("name", "") for e in elements]
    if any(not n.strip() for n in names):
        raise InvalidURDF(f"expected every <{tag}> to have a non-empty name, got {names!r}")
    duplicates = sorted(n for n, count in Counter(names).items() if count > 1)  # linear
    if duplicates:
        raise InvalidURDF(f"expected unique {tag} names, got duplicates: {names_list(duplicates)}")
    return names


def _end(joint: ET.Element, tag: str, links: set[str]) -> str:
    ends = joint.findall(tag)
    name = joint.get("name")
    if len(ends) != 1:
        raise InvalidURDF(f"joint {name!r}: expected one <{tag}>, got {len(ends)}")
    link = ends[0].get("link", "")
    if link not in links:
        raise InvalidURDF(
            f"joint {name!r}: {tag} link {link!r} is not a link; links: {names_list(sorted(links))}"
        )
    return link


def check_size(root: ET.Element) -> None:
    """Raise :class:`InvalidURDF` when ``root`` has more than :data:`MAX_ELEMENTS` links and
    joints (Pinocchio's parse time grows with their square)."""
    count = len(root.findall("link")) + len(root.findall("joint"))
    if count > MAX_ELEMENTS:
        raise InvalidURDF(
            f"expected at most {MAX_ELEMENTS} links and joints, got {count} (Pinocchio's "
            "URDF parser takes time quadratic in their number; merge the fixed links first)"
        )


def check_tree(root: ET.Element) -> None:
    """Raise :class:`InvalidURDF` unless ``root`` (a ``<robot>``) describes a sound tree.

    Args:
        root: The parsed ``<robot>`` element.

    Raises:
        InvalidURDF: See the module docstring for the list of checks.
    """
    links = set(_names(root.findall("link"), "link"))
    if not links:
        raise InvalidURDF("expected at least one <link>, got none")
    joints = root.findall("joint")
    _names(joints, "joint")
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint in joints:
        kind = joint.get("type")
        if kind not in URDF_JOINT_TYPES:
            raise InvalidURDF(
                f"joint {joint.get('name')!r}: expected type in {', '.join(URDF_JOINT_TYPES)}, "
                f"got {kind!r}"
            )
        parent, child = _end(joint, "parent", links), _end(joint, "child", links)
        if child in parent_of:
            raise InvalidURDF(f"link {child!r} is the child of two joints; a URDF must be a tree")
        parent_of[child] = parent
        children.setdefault(parent, []).append(child)
    roots = sorted(links - set(parent_of))
    if len(roots) != 1:
        detail = names_list(roots) if roots else "none (the joints form a cycle)"
        raise InvalidURDF(f"expected exactly one root link, got {detail}")
    reached, todo = {roots[0]}, [roots[0]]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    if reached != links:
        cut = names_list(sorted(links - reached))
        raise InvalidURDF(f"links {cut} are not connected to the root {roots[0]!r} (a cycle)")
    _check_numbers(root)

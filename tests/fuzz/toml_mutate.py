"""Seeded mutators of experiment (TOML) files, and a small TOML writer for them.

Structural mutators parse the seed with :mod:`tomllib`, change one value, key or table, and
write the document back with :func:`dumps`; textual ones (truncation, garbage, a deleted or
duplicated line) work on the text.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from .mutate import REPO, Case, binary_garbage, truncate

BAD_VALUES: tuple[Any, ...] = (math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -1.0, 2**70)
WRONG_TYPES: tuple[Any, ...] = ("abc", "", True, [1.0, 2.0], {"x": 1}, [], [[1.0]], 3, "1e-3")


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_scalar(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_scalar(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def dumps(data: dict[str, Any]) -> str:
    """Write a parsed experiment back as TOML (top-level tables and arrays of tables)."""
    lines = [
        f"{json.dumps(k)} = {_scalar(v)}"
        for k, v in data.items()
        if not isinstance(v, dict) and not _is_table_array(v)
    ]
    for key, value in data.items():
        if isinstance(value, dict):
            lines += ["", f"[{json.dumps(key)}]"]
            lines += [f"{json.dumps(k)} = {_scalar(v)}" for k, v in value.items()]
        elif _is_table_array(value):
            for table in value:
                lines += ["", f"[[{json.dumps(key)}]]"]
                lines += [f"{json.dumps(k)} = {_scalar(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _tables(data: dict[str, Any]) -> list[dict[str, Any]]:
    out = [v for v in data.values() if isinstance(v, dict)]
    out += [t for v in data.values() if _is_table_array(v) for t in v]
    return out + [data]


def _site(data: dict[str, Any], rng: np.random.Generator) -> tuple[dict[str, Any], str]:
    tables = [t for t in _tables(data) if t]
    table = tables[int(rng.integers(len(tables)))]
    keys = sorted(table)
    return table, keys[int(rng.integers(len(keys)))]


def _numeric_site(data: dict[str, Any], rng: np.random.Generator) -> tuple[Any, Any]:
    """A (container, key-or-index) holding a number, in a table or inside a list."""
    sites: list[tuple[Any, Any]] = []
    for table in _tables(data):
        for key, value in table.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                sites.append((table, key))
            elif isinstance(value, list):
                sites += [(value, i) for i, v in enumerate(value) if isinstance(v, (int, float))]
    return sites[int(rng.integers(len(sites)))]


def _structural(change: Callable[[dict[str, Any], np.random.Generator], None]) -> Callable:
    def mutate(text: str, rng: np.random.Generator) -> str:
        data = copy.deepcopy(tomllib.loads(text))
        change(data, rng)
        return dumps(data)

    mutate.__doc__ = change.__doc__
    return mutate


def _delete_table(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Delete a table or an array of tables (or one entry of it)."""
    keys = sorted(k for k, v in data.items() if isinstance(v, dict) or _is_table_array(v))
    key = keys[int(rng.integers(len(keys)))]
    if _is_table_array(data[key]) and rng.random() < 0.5:
        data[key].pop(int(rng.integers(len(data[key]))))
    else:
        del data[key]


def _delete_key(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Delete one key of one table."""
    table, key = _site(data, rng)
    del table[key]


def _bad_number(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Write nan, inf, a huge number, zero or a negative number where a number was."""
    container, where = _numeric_site(data, rng)
    container[where] = BAD_VALUES[int(rng.integers(len(BAD_VALUES)))]


def _wrong_type(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Replace one value with a value of another type."""
    table, key = _site(data, rng)
    table[key] = WRONG_TYPES[int(rng.integers(len(WRONG_TYPES)))]


def _unknown_key(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Add an unknown key to a table, or an unknown table."""
    if rng.random() < 0.2:
        data["bogus_table"] = {"x": 1}
    else:
        table, key = _site(data, rng)
        table[str(rng.choice(["bogus", "kp", "Kp_", "durations", key.upper() + "x"]))] = 1.0


def _unknown_name(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Set a name-valued key (law, builtin, example, task, kind, type, frame) to nonsense."""
    sites = [
        (t, k)
        for t in _tables(data)
        for k in t
        if k in ("law", "builtin", "example", "task", "kind", "type", "frame", "target", "urdf")
    ]
    table, key = sites[int(rng.integers(len(sites)))]
    table[key] = str(rng.choice(["nope", "", "TIK", "ur99", "tool9", "../x.urdf"]))


def _wrong_length(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Shorten, lengthen or nest a list (q0, gains, lengths, normals)."""
    sites = [
        (t, k)
        for t in _tables(data)
        for k, v in t.items()
        if isinstance(v, list) and not _is_table_array(v)
    ]
    if not sites:  # give a gain the wrong shape instead
        table = data["controller"][0] if data.get("controller") else data
        table["Kp"] = [1.0] * int(rng.integers(1, 9))
        return
    table, key = sites[int(rng.integers(len(sites)))]
    value = table[key]
    table[key] = [value[:-1], value + [0.0], [value], value * 3][int(rng.integers(4))]


def _line_edit(text: str, rng: np.random.Generator) -> str:
    """Delete or duplicate one line (duplicate keys and tables, broken strings)."""
    lines = text.splitlines()
    i = int(rng.integers(len(lines)))
    if rng.random() < 0.5:
        del lines[i]
    else:
        lines.insert(i, lines[i])
    return "\n".join(lines) + "\n"


TOML_MUTATIONS: dict[str, Callable[[str, np.random.Generator], bytes | str]] = {
    "truncate": truncate,
    "binary_garbage": binary_garbage,
    "line_edit": _line_edit,
    "delete_table": _structural(_delete_table),
    "delete_key": _structural(_delete_key),
    "bad_number": _structural(_bad_number),
    "wrong_type": _structural(_wrong_type),
    "unknown_key": _structural(_unknown_key),
    "unknown_name": _structural(_unknown_name),
    "wrong_length": _structural(_wrong_length),
}


def toml_seeds() -> dict[str, str]:
    """Seed documents: the experiment files in ``examples/``, by stem."""
    return {
        p.stem: p.read_text(encoding="utf-8") for p in sorted((REPO / "examples").glob("*.toml"))
    }


def toml_corpus(per_kind: int = 4, seed: int = 8) -> Iterator[Case]:
    """Yield ``per_kind`` mutants of each kind of each seed experiment (seeded per case)."""
    for s_index, (source, text) in enumerate(toml_seeds().items()):
        for k_index, (kind, mutate) in enumerate(TOML_MUTATIONS.items()):
            for i in range(per_kind):
                rng = np.random.default_rng([seed, 100 + s_index, k_index, i])
                out = mutate(text, rng)
                payload = out if isinstance(out, bytes) else out.encode("utf-8")
                yield Case(kind, source, i, payload)

"""The ``[sweep]`` table of an experiment file and the distributions it draws from.

A file with ``[sweep]`` (``runs = N``, ``seed = S``) may give any numeric key of
``[[uncertainty]]``, ``[simulation]`` or a ``[[controller]]`` gain (``bandwidth`` and
``posture_gain`` included; or one element of such a list) as a distribution, written as a
one-key inline table::

    factor = { uniform = [0.8, 1.2] }   # a <= b
    dt = { choice = [1e-3, 5e-4] }      # one of the values, equally likely
    Kp = { normal = [450.0, 20.0] }     # mean, std >= 0
    at = { grid = [1.0, 2.0, 3.0] }     # every value: full factorial over the grid keys

This module only checks the table and the distributions and replaces each by its nominal
value (the midpoint, the mean, the first value), so :func:`~aik_pin.experiment.load_experiment`
returns the nominal case. Drawing the runs is :mod:`aik_pin.sweep.sampling`.
"""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..controllers.registry import find_law, unknown_law
from ..errors import InvalidExperiment
from ..uncertainty.parse import KINDS
from .schema import check_keys, law_gains

DISTRIBUTIONS = ("uniform", "normal", "choice", "grid")
SWEEP_KEYS = ("runs", "seed")

#: Numeric keys of ``[simulation]``: scalars, and lists whose elements may vary.
SIMULATION_SCALARS = ("duration", "dt", "max_error", "max_joint_speed")
SIMULATION_LISTS = ("q0", "qdot0", "q_rest")

Path = tuple[str | int, ...]


@dataclass(frozen=True)
class Distribution:
    """One distribution of a sweep, at a TOML path.

    Attributes:
        path: Where it sits, e.g. ``("uncertainty", 0, "factor")`` (indices from 0).
        kind: ``uniform``, ``normal``, ``choice`` or ``grid``.
        values: ``(a, b)``, ``(mean, std)``, or the values to choose from.
    """

    path: Path
    kind: str
    values: tuple[float, ...]

    @property
    def column(self) -> str:
        """The column name of the sampled value, e.g. ``uncertainty.0.factor``."""
        return ".".join(str(p) for p in self.path)

    def nominal(self) -> float:
        """The value used outside a sweep: the midpoint, the mean, or the first value."""
        if self.kind == "uniform":
            return 0.5 * (self.values[0] + self.values[1])
        return self.values[0]


@dataclass(frozen=True)
class SweepSpec:
    """The checked ``[sweep]`` table.

    Attributes:
        runs: Runs per grid point (all runs when there is no grid).
        seed: The sweep's seed ``S``.
        distributions: Every distribution, in file order.
        random_seeds: Indices of the ``[[uncertainty]]`` tables of kind ``random``, whose
            seed each run derives from ``(S, run index)``.
    """

    runs: int
    seed: int
    distributions: tuple[Distribution, ...]
    random_seeds: tuple[int, ...] = ()

    @property
    def grid(self) -> tuple[Distribution, ...]:
        """The grid distributions, in file order."""
        return tuple(d for d in self.distributions if d.kind == "grid")

    @property
    def total(self) -> int:
        """Runs in the sweep: ``runs`` times the size of the full-factorial grid."""
        return self.runs * math.prod(len(d.values) for d in self.grid)

    @property
    def columns(self) -> tuple[str, ...]:
        """The sampled columns: each distribution, then each derived random seed."""
        seeds = tuple(f"uncertainty.{i}.seed" for i in self.random_seeds)
        return tuple(d.column for d in self.distributions) + seeds


def is_distribution(value: Any) -> bool:
    """Whether a TOML value is written as a distribution: a table whose keys are all kinds.

    A table with other keys too (a trajectory's ``normal``, say) is not one.
    """
    return isinstance(value, Mapping) and bool(value) and all(k in DISTRIBUTIONS for k in value)


def split_sweep(data: Mapping[str, Any], where: str) -> tuple[dict[str, Any], SweepSpec | None]:
    """Check ``[sweep]`` and every distribution; return the nominal data and the spec.

    Args:
        data: A parsed TOML document (not changed).
        where: The file, for messages.

    Returns:
        A deep copy of ``data`` without ``[sweep]`` and with every distribution replaced by
        its nominal value, and the spec (``None`` for a file without ``[sweep]``).

    Raises:
        InvalidExperiment: A bad ``[sweep]`` table, bad distribution parameters, a
            distribution on a key that is not numeric, or a distribution without ``[sweep]``.
    """
    nominal = copy.deepcopy(dict(data))
    table = nominal.pop("sweep", None)
    _check_laws(nominal, where)
    found: list[Distribution] = []
    _walk(nominal, (), found, where)
    if table is None:
        if found:
            raise InvalidExperiment(
                f"{where}: {found[0].column} is a distribution, which needs a [sweep] table "
                "with runs = N"
            )
        return nominal, None
    runs, seed = _check_sweep_table(table, where)
    for dist in found:
        _set(nominal, dist.path, dist.nominal())
    tables = nominal.get("uncertainty", [])
    random_seeds = tuple(
        i
        for i, t in enumerate(tables if isinstance(tables, list) else [])
        if isinstance(t, Mapping) and t.get("kind") == "random"
    )
    return nominal, SweepSpec(runs, seed, tuple(found), random_seeds)


def set_value(data: dict[str, Any], path: Path, value: Any) -> None:
    """Set the value at a TOML path in a (mutable, parsed) document."""
    _set(data, path, value)


# ----------------------------------------------------------------------- checks
def _check_sweep_table(table: Any, where: str) -> tuple[int, int]:
    if not isinstance(table, Mapping):
        raise InvalidExperiment(f"{where}: expected [sweep] to be a table")
    check_keys(table, SWEEP_KEYS, f"{where}: [sweep]")
    if "runs" not in table:
        raise InvalidExperiment(f"{where}: [sweep]: missing key 'runs' (runs = N, N >= 1)")
    out = []
    for key, least in (("runs", 1), ("seed", 0)):
        value = table.get(key, 0)
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise InvalidExperiment(
                f"{where}: [sweep]: expected {key} to be an integer >= {least}, got {value!r}"
            )
        out.append(value)
    return out[0], out[1]


def _check_laws(data: Mapping[str, Any], where: str) -> None:
    """Refuse a ``[[controller]]`` with a distribution whose law is not registered (the
    registry, read now, says which gains it has)."""
    tables = data.get("controller")
    for i, table in enumerate(tables if isinstance(tables, list) else [], start=1):
        if not isinstance(table, Mapping) or not isinstance(table.get("law"), str):
            continue
        values = [
            v for value in table.values() for v in (value if isinstance(value, list) else [value])
        ]
        if any(is_distribution(v) for v in values) and find_law(table["law"]) is None:
            raise InvalidExperiment(f"{where}: [[controller]] #{i}: {unknown_law(table['law'])}")


def _walk(value: Any, path: Path, found: list[Distribution], where: str) -> None:
    """Collect the distributions under ``value``, checking where each sits."""
    if is_distribution(value):
        found.append(_distribution(value, path, where))
        return
    if isinstance(value, Mapping):
        if len(value) == 1 and path and not _not_numeric(path):
            _unknown_distribution(value, path, where)  # a numeric key holds no other table
        for key, item in value.items():
            _walk(item, (*path, key), found, where)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _walk(item, (*path, i), found, where)


#: Names users write for a distribution, and the kind they mean.
_ALIASES = {"gaussian": "normal", "gauss": "normal", "randn": "normal", "rand": "uniform"}


def _unknown_distribution(table: Mapping[str, Any], path: Path, where: str) -> None:
    """Raise for a one-key table at a numeric key: a distribution of an unknown kind."""
    (kind,) = table
    known = ", ".join(DISTRIBUTIONS)
    close = _ALIASES.get(str(kind).lower()) or next(
        iter(difflib.get_close_matches(str(kind).lower(), DISTRIBUTIONS, n=1, cutoff=0.5)), None
    )
    hint = f"; did you mean {close!r}?" if close else ""
    raise InvalidExperiment(
        f"{where}: {'.'.join(str(p) for p in path)}: unknown distribution {kind!r}; "
        f"distributions: {known}{hint}"
    )


def _distribution(table: Mapping[str, Any], path: Path, where: str) -> Distribution:
    column = ".".join(str(p) for p in path)
    here = f"{where}: {column}"
    if len(table) != 1:
        raise InvalidExperiment(
            f"{here}: expected a distribution of one kind ({', '.join(DISTRIBUTIONS)}), "
            f"got keys {', '.join(map(str, table))}"
        )
    kind, raw = next(iter(table.items()))
    if not isinstance(raw, list) or any(
        isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in raw
    ):
        raise InvalidExperiment(f"{here}: expected {kind} = [finite numbers], got {raw!r}")
    values = tuple(float(v) for v in raw)
    if kind in ("uniform", "normal") and len(values) != 2:
        shape = "[a, b]" if kind == "uniform" else "[mean, std]"
        raise InvalidExperiment(f"{here}: expected {kind} = {shape}, got {raw!r}")
    if kind == "uniform" and values[0] > values[1]:
        raise InvalidExperiment(f"{here}: expected uniform = [a, b] with a <= b, got {raw!r}")
    if kind == "normal" and values[1] < 0.0:
        raise InvalidExperiment(f"{here}: expected normal = [mean, std] with std >= 0, got {raw!r}")
    if kind in ("choice", "grid") and not values:
        raise InvalidExperiment(f"{here}: expected a non-empty {kind} = [values]")
    reason = _not_numeric(path)
    if reason:
        raise InvalidExperiment(f"{here}: a distribution applies to a numeric key only; {reason}")
    return Distribution(path, kind, values)


def _not_numeric(path: Path) -> str:
    """Why ``path`` cannot hold a distribution ('' when it can)."""
    section = path[0]
    if section == "simulation" and len(path) in (2, 3):
        key = path[1]
        if (len(path) == 2 and key in SIMULATION_SCALARS) or (
            len(path) == 3 and key in SIMULATION_LISTS
        ):
            return ""
        numeric = ", ".join((*SIMULATION_SCALARS, *(f"{k}[i]" for k in SIMULATION_LISTS)))
        return f"[simulation] numeric keys: {numeric}"
    if section == "uncertainty" and len(path) in (3, 4):
        return _uncertainty_reason(path)
    if section == "controller" and len(path) in (3, 4):
        key = path[2]
        scalars = {"posture_gain", "bandwidth"}
        gains = sorted({g for gs in law_gains().values() for g in gs} | scalars)  # read now
        if key in gains and (len(path) == 3 or key not in scalars):
            return ""
        return f"[[controller]] numeric keys: the gains ({', '.join(gains)})"
    return "distributions go on [[uncertainty]], [simulation] or [[controller]] gain keys"


def _uncertainty_reason(path: Path) -> str:
    key = path[2]
    if key == "seed":
        return "a random uncertainty's seed comes from the [sweep] seed and the run index"
    if key == "at" and len(path) == 3:
        return ""
    numeric = [
        k
        for _, keys in KINDS.values()
        for k, types in keys.items()
        if float in types or (list in types and k != "seed")
    ]
    for _, keys in KINDS.values():
        types = keys.get(str(key), ())
        if (len(path) == 3 and float in types) or (len(path) == 4 and list in types):
            return ""
    return f"[[uncertainty]] numeric keys: at, {', '.join(sorted(set(numeric)))}"


def _set(data: Any, path: Path, value: Any) -> None:
    target = data
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value

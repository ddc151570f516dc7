"""``DIR/summary.json``: success rate and error percentiles per controller, from ``runs.csv``.

For each controller label: ``runs``, ``success_rate``, and the median, 95th percentile
(linear interpolation) and maximum of

- ``by_unit``: for each unit of the task's axes (``m``, ``rad``), over the axes of that unit
  only: ``IAE`` and ``IAE_after`` (summed over those axes [unit s]), ``max_abs``,
  ``max_abs_after`` and ``max_abs_band`` (the largest over those axes [unit]); ``*_after``
  is from ``after_t`` [s] on, ``max_abs_band`` from the first entry into ``band`` [unit]
  (:func:`aik_pin.sim.metrics.after_transient`);
- ``axes``: the same per axis, with its ``unit``;
- ``IAE`` and ``max_abs`` over all axes, kept for older readers: on a task with m and rad
  axes that ``IAE`` adds m s to rad s, so read ``by_unit`` instead.

The top level adds ``units`` (per axis), ``after_t`` [s] and ``band``. The error
statistics are over the runs that succeeded; a failed run stopped early, so its integrals
are not comparable. With no successful run they are ``null``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..sim.metrics import AFTER_T, BAND

#: Statistics of a group of axes: summed (integrals) or the largest (errors).
GROUP_METRICS = {
    "IAE": "sum",
    "IAE_after": "sum",
    "max_abs": "max",
    "max_abs_after": "max",
    "max_abs_band": "max",
}


def _cell(row: Mapping[str, str], key: str) -> float:
    """One float cell; nan for a column an older table does not have, or an empty cell."""
    text = row.get(key)
    return float(text) if text else float("nan")


def controller_values(
    rows: Sequence[Mapping[str, str]], axes: Sequence[str]
) -> dict[str, dict[str, np.ndarray]]:
    """Per label: ``success`` (bool) and each :data:`GROUP_METRICS` over ``axes``, per run.

    Pass axes of one unit: the integrals are summed over ``axes``, the errors maximized.
    """
    out: dict[str, dict[str, list[Any]]] = {}
    for row in rows:
        entry = out.setdefault(row["label"], {"success": [], **{k: [] for k in GROUP_METRICS}})
        entry["success"].append(row["success"] == "true")
        for name, how in GROUP_METRICS.items():
            cells = [_cell(row, f"{name}_{a}") for a in axes]
            entry[name].append(sum(cells) if how == "sum" else max(cells))
    return {
        label: {k: np.array(v, dtype=bool if k == "success" else float) for k, v in e.items()}
        for label, e in out.items()
    }


def unit_groups(axes: Sequence[str], units: Sequence[str]) -> dict[str, list[str]]:
    """The axes of each unit, in axis order: ``{"m": ["x", "y"], "rad": ["phi"]}``."""
    groups: dict[str, list[str]] = {}
    for axis, unit in zip(axes, units, strict=True):
        groups.setdefault(unit, []).append(axis)
    return groups


def _stats(values: np.ndarray) -> dict[str, float | None]:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {
        "median": float(np.median(finite)),
        "p95": float(np.percentile(finite, 95.0)),
        "max": float(finite.max()),
    }


def _group_stats(v: Mapping[str, np.ndarray] | None) -> dict[str, Any]:
    ok = v["success"] if v is not None else np.zeros(0, dtype=bool)
    return {name: _stats(v[name][ok] if v is not None else np.zeros(0)) for name in GROUP_METRICS}


def summarize(
    rows: Sequence[Mapping[str, str]],
    axes: Sequence[str],
    *,
    laws: Mapping[str, str],
    units: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The summary of a finished table (see the module docstring).

    Args:
        rows: The rows of ``runs.csv`` as strings by column.
        axes: The task's axis names.
        laws: The law of each label, in file order.
        units: The unit of each axis; ``None``: all axes in one unit ``"?"``.
    """
    units = list(units) if units is not None else ["?"] * len(axes)
    everything = controller_values(rows, axes)
    groups = {u: controller_values(rows, a) for u, a in unit_groups(axes, units).items()}
    single = {a: controller_values(rows, [a]) for a in axes}
    controllers: dict[str, Any] = {}
    for label, law in laws.items():
        v = everything.get(label)
        runs = 0 if v is None else int(v["success"].size)
        ok = v["success"] if v is not None else np.zeros(0, dtype=bool)
        controllers[label] = {
            "law": law,
            "runs": runs,
            "success_rate": float(ok.mean()) if runs else None,
            "IAE": _stats(v["IAE"][ok] if v is not None else np.zeros(0)),
            "max_abs": _stats(v["max_abs"][ok] if v is not None else np.zeros(0)),
            "by_unit": {u: _group_stats(g.get(label)) for u, g in groups.items()},
            "axes": {
                a: {"unit": u, **_group_stats(single[a].get(label))}
                for a, u in zip(axes, units, strict=True)
            },
        }
    return {"units": units, "after_t": AFTER_T, "band": BAND, "controllers": controllers}

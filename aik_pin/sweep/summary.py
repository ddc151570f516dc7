"""``DIR/summary.json``: success rate and error percentiles per controller, from ``runs.csv``.

For each controller label: ``runs``, ``success_rate``, and the median, 95th percentile
(linear interpolation) and maximum of ``IAE`` (summed over the task axes, so on a planar
task it adds m s and rad s) and of ``max_abs`` (the largest over the axes). The error
statistics are over the runs that succeeded; a failed run stopped early, so its integrals
are not comparable. With no successful run they are ``null``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def controller_values(
    rows: Sequence[Mapping[str, str]], axes: Sequence[str]
) -> dict[str, dict[str, np.ndarray]]:
    """Per label: ``success`` (bool), ``IAE`` and ``max_abs`` arrays over its runs."""
    out: dict[str, dict[str, list[Any]]] = {}
    for row in rows:
        entry = out.setdefault(row["label"], {"success": [], "IAE": [], "max_abs": []})
        entry["success"].append(row["success"] == "true")
        entry["IAE"].append(sum(float(row[f"IAE_{a}"]) for a in axes))
        entry["max_abs"].append(max(float(row[f"max_abs_{a}"]) for a in axes))
    return {
        label: {k: np.array(v, dtype=bool if k == "success" else float) for k, v in e.items()}
        for label, e in out.items()
    }


def _stats(values: np.ndarray) -> dict[str, float | None]:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {
        "median": float(np.median(finite)),
        "p95": float(np.percentile(finite, 95.0)),
        "max": float(finite.max()),
    }


def summarize(
    rows: Sequence[Mapping[str, str]], axes: Sequence[str], *, laws: Mapping[str, str]
) -> dict[str, Any]:
    """The summary of a finished table (see the module docstring).

    Args:
        rows: The rows of ``runs.csv`` as strings by column.
        axes: The task's axis names.
        laws: The law of each label, in file order.
    """
    values = controller_values(rows, axes)
    controllers: dict[str, Any] = {}
    for label, law in laws.items():
        v = values.get(label)
        runs = 0 if v is None else int(v["success"].size)
        ok = v["success"] if v is not None else np.zeros(0, dtype=bool)
        controllers[label] = {
            "law": law,
            "runs": runs,
            "success_rate": float(ok.mean()) if runs else None,
            "IAE": _stats(v["IAE"][ok] if v is not None else np.zeros(0)),
            "max_abs": _stats(v["max_abs"][ok] if v is not None else np.zeros(0)),
        }
    return {"controllers": controllers}

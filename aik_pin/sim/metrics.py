"""Tracking-quality metrics of a run (paper eq. 46, a chattering index, and the fraction
of the run whose target lay beyond the arm's reach)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

#: Metrics with one value per task axis.
AXIS_METRICS = ("ISE", "IAE", "ITAE", "max_abs", "RMS")
#: Unit of each axis metric, from the unit ``{u}`` of its axis.
_AXIS_UNITS = {"ISE": "{u}^2 s", "IAE": "{u} s", "ITAE": "{u} s^2", "max_abs": "{u}", "RMS": "{u}"}
#: Unit of the chattering index (joint accelerations per second).
CHATTERING_UNIT = "rad/s^3"
#: Unit of the ``unreachable`` metric: a fraction of the recorded samples, 0 to 1.
FRACTION_UNIT = "fraction"


def metric_units(units: Sequence[str]) -> dict[str, list[str] | str]:
    """Unit of every metric: a list (one per task axis, from ``units``) or one string.

    >>> metric_units(["m", "rad"])["ISE"]
    ['m^2 s', 'rad^2 s']
    """
    out: dict[str, list[str] | str] = {
        name: [unit.format(u=u) for u in units] for name, unit in _AXIS_UNITS.items()
    }
    out["chattering"] = CHATTERING_UNIT
    out["unreachable"] = FRACTION_UNIT
    return out


def _integral(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Trapezoidal integral over time of each column of ``values`` (shape (N, m))."""
    if t.size < 2:
        return np.zeros(values.shape[1])
    dt = np.diff(t)[:, None]
    return np.sum(0.5 * (values[1:] + values[:-1]) * dt, axis=0)


def _row_norms(values: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row, scaled first so that huge entries do not overflow."""
    scale = np.max(np.abs(values), axis=1, keepdims=True) if values.size else values
    safe = np.where(scale > 0.0, scale, 1.0)
    return (safe * np.sqrt(np.sum((values / safe) ** 2, axis=1, keepdims=True)))[:, 0]


def tracking_metrics(
    t: np.ndarray, error: np.ndarray, qddot: np.ndarray, unreachable: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    r"""Metrics of one run.

    - ``ISE = \int e^2 dt``, ``IAE = \int |e| dt``, ``ITAE = \int t |e| dt`` per task axis
      (eq. 46), by the trapezoidal rule over the recorded samples [unit^2 s, unit s, unit s^2];
    - ``max_abs``: largest ``|e|`` per axis; ``RMS``: ``sqrt(ISE / T)`` per axis;
    - ``chattering``: total variation of ``qddot`` per second,
      ``sum_k ||qddot_{k+1} - qddot_k|| / T`` [rad/s^3], one value. A continuous command gives
      a value that converges as ``dt`` shrinks; a switching term that flips every step gives
      one that grows like ``1/dt``;
    - ``unreachable``: the fraction of the samples (0 to 1) whose desired position lies
      beyond the arm's reach, one value. A run with any such sample has not tracked its
      target, whatever its ``success`` (``aik-pin run`` exits 3).

    Args:
        t: Sample times [s], shape (N,).
        error: Task error ``x_d - x_e``, shape (N, m).
        qddot: Joint accelerations, shape (N, nv).
        unreachable: True where the desired position lies beyond reach, shape (N,);
            ``None``: every sample within reach.

    Returns:
        A dict of float arrays: axis metrics of shape (m,), ``chattering`` of shape ().
    """
    t = np.asarray(t, dtype=float)
    abs_e = np.abs(error)
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    ise = _integral(t, error**2)
    out = {
        "ISE": ise,
        "IAE": _integral(t, abs_e),
        "ITAE": _integral(t, (t - t[0])[:, None] * abs_e),
        "max_abs": abs_e.max(axis=0) if t.size else np.zeros(error.shape[1]),
        "RMS": np.sqrt(ise / span) if span > 0 else np.zeros(error.shape[1]),
    }
    jumps = _row_norms(np.diff(qddot, axis=0)) if t.size > 1 else np.zeros(1)
    out["chattering"] = np.array(float(jumps.sum()) / span if span > 0 else 0.0)
    beyond = np.zeros(t.size, dtype=bool) if unreachable is None else np.asarray(unreachable)
    out["unreachable"] = np.array(float(np.mean(beyond)) if beyond.size else 0.0)
    for arr in out.values():
        arr.setflags(write=False)
    return out


def unreachable_fraction(result: Any) -> float:
    """Fraction of a result's samples whose target lay beyond the arm's reach (0 to 1).

    Read from ``result.metrics["unreachable"]``, or from ``result.unreachable`` for results
    saved before the metric existed.
    """
    value = result.metrics.get("unreachable")
    if value is not None:
        return float(value)
    mask = np.asarray(result.unreachable, dtype=bool)
    return float(mask.mean()) if mask.size else 0.0

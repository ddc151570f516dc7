"""Tracking-quality metrics of a run (paper eq. 46, a chattering index, and the fraction
of the run whose target lay beyond the arm's reach).

Every metric of an axis is in that axis's unit (m or rad). Whole-run metrics include the
transient from rest, which on the paper's cases dominates ``max_abs``; the "after the
transient" metrics (``*_after``, from :data:`AFTER_T` on, and ``max_abs_band``, after the
error first enters :data:`BAND`) stand beside them. Sums over axes add only axes of one
unit (:func:`by_unit`). ``aik-pin run``, ``aik-pin sweep`` and the report all read these.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

#: Metrics with one value per task axis, over the whole run.
AXIS_METRICS = ("ISE", "IAE", "ITAE", "max_abs", "RMS")
#: Metrics with one value per task axis, after the transient.
AFTER_METRICS = ("ISE_after", "IAE_after", "max_abs_after", "band_entry", "max_abs_band")
#: Per-axis metrics in a sweep's ``runs.csv`` (columns ``<metric>_<axis>``), in order.
SWEEP_METRICS = (
    "IAE", "ISE", "ITAE", "max_abs", "IAE_after", "ISE_after", "max_abs_after", "band_entry",
    "max_abs_band",
)  # fmt: skip
#: Default start of the "after the transient" window, from the run's first sample [s].
AFTER_T = 0.5
#: Default band [axis unit: m or rad] the error of an axis must first enter for
#: ``max_abs_band``.
BAND = 1e-3
#: Unit of each axis metric, from the unit ``{u}`` of its axis.
_AXIS_UNITS = {
    "ISE": "{u}^2 s",
    "IAE": "{u} s",
    "ITAE": "{u} s^2",
    "max_abs": "{u}",
    "RMS": "{u}",
    "ISE_after": "{u}^2 s",
    "IAE_after": "{u} s",
    "max_abs_after": "{u}",
    "band_entry": "s",
    "max_abs_band": "{u}",
    "band": "{u}",
}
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
    out["after_t"] = "s"
    return out


def by_unit(values: Sequence[float], units: Sequence[str], *, how: str = "sum") -> dict[str, float]:
    """Per-axis values combined over the axes of each unit, never across units.

    Args:
        values: One value per axis.
        units: The unit of each axis.
        how: ``"sum"`` (integrals) or ``"max"`` (largest errors).

    >>> by_unit([1.0, 2.0, 0.5], ["m", "m", "rad"])
    {'m': 3.0, 'rad': 0.5}
    """
    if how not in ("sum", "max"):
        raise ValueError(f"expected how = 'sum' or 'max', got {how!r}")
    out: dict[str, float] = {}
    for value, unit in zip(values, units, strict=True):
        v = float(value)
        if unit not in out:
            out[unit] = v
        else:
            out[unit] = out[unit] + v if how == "sum" else max(out[unit], v)
    return out


def after_transient(
    t: np.ndarray, error: np.ndarray, *, after: float = AFTER_T, band: float = BAND
) -> dict[str, np.ndarray]:
    r"""The "after the transient" metrics of one run, per task axis.

    - ``ISE_after``, ``IAE_after``: ``\int e^2 dt``, ``\int |e| dt`` over the samples at
      ``t >= t[0] + after`` [unit^2 s, unit s]; ``max_abs_after``: the largest ``|e|`` there
      [unit]. A run that ends before ``after`` gives the integrals 0 and its last ``|e|``;
    - ``band_entry``: the first time [s] at which ``|e| <= band`` after ``|e|`` has once
      been outside the band (the transient from rest leaves it, then comes back): ``t[0]``
      when the error never leaves the band, the last sample's time when it never returns;
    - ``max_abs_band``: the largest ``|e|`` from ``band_entry`` on [unit] (the last ``|e|``
      when the band was never entered);
    - ``band`` (per axis) and ``after_t`` (one value): the parameters used.

    Args:
        t: Sample times [s], shape (N,).
        error: Task error, shape (N, m).
        after: Start of the window after ``t[0]`` [s], >= 0.
        band: The band [axis unit], > 0.
    """
    t = np.asarray(t, dtype=float)
    abs_e = np.abs(np.asarray(error, dtype=float))
    m = abs_e.shape[1]
    if t.size == 0:
        zero = np.zeros(m)
        out = {k: zero.copy() for k in AFTER_METRICS}
    else:
        late = t >= t[0] + after
        if not late.any():
            late = np.arange(t.size) == t.size - 1
        first = _band_entry(abs_e, band)
        max_band = np.array([abs_e[first[j] :, j].max() for j in range(m)])
        out = {
            "ISE_after": _integral(t[late], abs_e[late] ** 2),
            "IAE_after": _integral(t[late], abs_e[late]),
            "max_abs_after": abs_e[late].max(axis=0),
            "band_entry": t[first],
            "max_abs_band": max_band,
        }
    out["band"] = np.full(m, float(band))
    out["after_t"] = np.array(float(after))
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
      target, whatever its ``success`` (``aik-pin run`` exits 3);
    - the metrics after the transient of :func:`after_transient`, at its defaults
      (from :data:`AFTER_T` = 0.5 s on; band :data:`BAND` = 1e-3 m or rad).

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
    out.update(after_transient(t, error))
    for arr in out.values():
        arr.setflags(write=False)
    return out


def _band_entry(abs_e: np.ndarray, band: float) -> np.ndarray:
    """Per column, the first index inside ``band`` after one outside it (see above)."""
    n, m = abs_e.shape
    out = np.zeros(m, dtype=int)
    for j in range(m):
        outside = abs_e[:, j] > band
        if not outside.any():
            continue
        k = int(np.argmax(outside))
        back = np.flatnonzero(~outside[k:])
        out[j] = k + int(back[0]) if back.size else n - 1
    return out


def metric(result: Any, name: str) -> np.ndarray:
    """A result's metric ``name``, recomputed from its error for files saved before it existed.

    Only the metrics of :func:`after_transient` are recomputed; another missing name raises
    ``KeyError``.
    """
    value = result.metrics.get(name)
    if value is not None:
        return np.asarray(value, dtype=float)
    if name in (*AFTER_METRICS, "band", "after_t"):
        return after_transient(np.asarray(result.t), np.asarray(result.error))[name]
    raise KeyError(name)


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

"""The joint-limit report of a run, computed from its recorded samples after the run.

Every result carries one, whether the limits were enforced or not. Per joint it holds the
largest excursion beyond the position bounds [rad or m] and beyond the velocity bound
[rad/s or m/s], and the fraction of the samples at which the joint sat at a bound. The
samples are evenly spaced in time, so that fraction is the fraction of the run's time.

- Excursions are measured from the limits themselves (``lower``, ``upper``), not from the
  enforcement margin. Excursions below :data:`ROUNDING` (scaled by ``max(1, |bound|)``)
  are rounding, not motion, and count as 0.
- A joint is *at a bound* at a sample when its position is within :data:`AT_BOUND` of an
  enforced position bound (``lower + margin``, ``upper - margin``) or beyond it, or its
  speed is within :data:`AT_BOUND` (relative) of its velocity limit or beyond it.
- ``within`` is False as soon as any joint has an excursion.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model.limits import JointLimits

#: Excursions smaller than this times ``max(1, |bound|)`` are rounding and count as 0.
ROUNDING = 1e-10

#: A joint within this (times ``max(1, |bound|)``) of a bound is at the bound.
AT_BOUND = 1e-6

#: Keys of :func:`summary`: what ``aik-pin run --json`` prints for each controller.
SUMMARY_KEYS = ("within", "max_position_violation", "max_velocity_violation", "saturated_fraction")


def _excursion(over: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """Largest positive entry of ``over`` per joint (0 when none, nan kept), shape (nv,)."""
    worst = np.max(over, axis=0, initial=0.0)  # nan propagates
    scale = np.maximum(1.0, np.where(np.isfinite(bound), np.abs(bound), 1.0))
    return np.where(np.isnan(worst) | (worst > ROUNDING * scale), worst, 0.0)


def at_bound(limits: JointLimits, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Where each joint sits at (or beyond) a bound, shape (N, nv), bool.

    Args:
        limits: The joint limits.
        q: Configurations, shape (N, nq).
        qdot: Joint velocities, shape (N, nv).
    """
    p = limits.positions(q)
    lo, hi = limits.enforced_lower, limits.enforced_upper
    tol_lo = AT_BOUND * np.maximum(1.0, np.where(np.isfinite(lo), np.abs(lo), 1.0))
    tol_hi = AT_BOUND * np.maximum(1.0, np.where(np.isfinite(hi), np.abs(hi), 1.0))
    speed = limits.velocity * (1.0 - AT_BOUND)
    return (p <= lo + tol_lo) | (p >= hi - tol_hi) | (np.abs(qdot) >= speed)


def limits_report(
    limits: JointLimits, q: np.ndarray, qdot: np.ndarray, *, enforced: bool = False
) -> tuple[dict[str, Any], np.ndarray]:
    """The report of a run's samples against ``limits``, and its at-bound mask.

    Args:
        limits: The joint limits (for an unenforced run, those of the arm's model).
        q: Recorded configurations, shape (N, nq).
        qdot: Recorded joint velocities, shape (N, nv).
        enforced: Whether the run enforced ``limits`` (recorded).

    Returns:
        ``(record, mask)``: the JSON-able record (per joint ``position_violation`` [rad or
        m], ``velocity_violation`` [rad/s or m/s], ``saturated_fraction``; their maxima;
        ``within``; ``enforced``; the limits) and :func:`at_bound`, shape (N, nv).
    """
    q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
    p = limits.positions(q)
    over_hi = _excursion(p - limits.upper, limits.upper)
    over_lo = _excursion(limits.lower - p, limits.lower)
    position = np.maximum(over_hi, over_lo)
    velocity = _excursion(np.abs(qdot) - limits.velocity, limits.velocity)
    mask = at_bound(limits, q, qdot)
    fraction = mask.mean(axis=0) if mask.shape[0] else np.zeros(limits.nv)
    within = bool(np.all(position == 0.0) and np.all(velocity == 0.0))
    record = {
        "within": within,
        "enforced": bool(enforced),
        "max_position_violation": float(np.max(position)),
        "max_velocity_violation": float(np.max(velocity)),
        "position_violation": position.tolist(),
        "velocity_violation": velocity.tolist(),
        "saturated_fraction": fraction.tolist(),
        "limits": limits.record(),
    }
    return record, mask


def summary(record: Any) -> dict[str, Any] | None:
    """The :data:`SUMMARY_KEYS` of a report (``None`` for a run that was not checked)."""
    if not record:
        return None

    def number(value: Any) -> float | None:  # nan (a diverged sample) as JSON null
        return None if value is None or not math.isfinite(value) else float(value)

    return {
        "within": bool(record["within"]),
        "max_position_violation": number(record["max_position_violation"]),
        "max_velocity_violation": number(record["max_velocity_violation"]),
        "saturated_fraction": [number(v) for v in record["saturated_fraction"]],
    }


def describe(record: Any) -> str:
    """A short table cell: ``ok``, or the worst excursions, or ``-`` when not checked."""
    if not record:
        return "-"
    if record["within"]:
        return "ok"
    parts = []
    for key, name in (("max_position_violation", "pos"), ("max_velocity_violation", "vel")):
        value = record[key]
        if value is None or value != 0.0:
            parts.append(f"{name}+{value:.3g}" if value is not None else f"{name}+nan")
    return " ".join(parts)


def result_fields(
    limits: JointLimits, q: np.ndarray, qdot: np.ndarray, *, enforced: bool = False
) -> dict[str, Any]:
    """``limit_report`` and ``at_bound`` of a :class:`~aik_pin.sim.results.TrackingResult`."""
    record, mask = limits_report(limits, q, qdot, enforced=enforced)
    return {"limit_report": record, "at_bound": mask}

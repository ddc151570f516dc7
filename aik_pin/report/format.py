"""Formatting shared by the report's sections: numbers, tables, titles, paper facts."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..sim.metrics import metric
from ..sim.results import TrackingResult
from ..trajectories import preset

Runs = dict[str, list[TrackingResult]]

TITLES = {
    "three_link_eq45": "4.1a three-link, eq. (45) at 2 s",
    "three_link_length_step_plant": "4.1b three-link, links 0.75 m at 0.2 s (plant)",
    "three_link_length_step_controller": "4.1b three-link, links 0.75 m at 0.2 s (controller)",
    "anthropomorphic_eq50": "4.2 anthropomorphic, eq. (50) at 4 s",
    "two_link_sinusoid": "4.3 two-link, sinusoidal links, q0 as printed",
    "two_link_sinusoid_on_circle": "4.3 two-link, sinusoidal links, started on the circle",
}
TWO_LINK_SETTLED = 5.0  # [s]: the two-link band is measured from here on
#: The order of the laws in every table (others after them, as they come).
LAW_ORDER = ("tik", "sosmik", "csosm-aik", "clik")


def in_law_order(results: Sequence[TrackingResult]) -> list[TrackingResult]:
    """``results`` sorted by :data:`LAW_ORDER` (stable for laws outside it)."""
    rank = {law: i for i, law in enumerate(LAW_ORDER)}
    return sorted(results, key=lambda r: rank.get(r.law, len(rank)))


def implied_lengths() -> np.ndarray:
    """(a2, a3) [m] that put eq. (47) at p_d(0) of eq. (49) for q(0) = (pi/6, pi/6, pi/6)."""
    p0 = np.asarray(preset("paper-anthropomorphic").sample(np.zeros(1))[0][0])
    q = math.pi / 6.0
    # radial distance and height of the planar 2-link sub-chain at q2 = q3 = pi/6
    lhs = np.array([[math.cos(q), math.cos(2 * q)], [math.sin(q), math.sin(2 * q)]])
    return np.linalg.solve(lhs, [math.hypot(p0[0], p0[1]), p0[2]])


IMPLIED = implied_lengths()


def fmt(x: float) -> str:
    """Four significant digits; no exponent for ordinary magnitudes."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    return f"{x:.4g}"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def rel(path: Path, out: Path) -> str:
    return os.path.relpath(path, out)


def images(paths: Sequence[Path], out: Path) -> str:
    return "\n".join(f"![{p.stem}]({rel(p, out)})" for p in paths)


def scenario_results(fair: Runs, name: str) -> dict[str, TrackingResult]:
    """The matched-pole results of one comparison scenario, by law."""
    prefix = f"fair:{name}:"
    return {k[len(prefix) :]: v[0] for k, v in fair.items() if k.startswith(prefix)}


def settled_band(r: TrackingResult) -> float:
    """Largest position error after the two-link transient [m]."""
    return float(np.abs(r.error[r.t >= TWO_LINK_SETTLED]).max())


def position_rows(r: TrackingResult) -> list[int]:
    """Indices of the position axes (unit m)."""
    return [i for i, u in enumerate(r.units) if u == "m"]


def position_max(r: TrackingResult, *, after: bool = False) -> float:
    """Largest position-axis error [m]: over the whole run (the transient from rest
    included), or with ``after`` from :data:`aik_pin.sim.metrics.AFTER_T` on."""
    values = metric(r, "max_abs_after" if after else "max_abs")
    return float(np.max(values[position_rows(r)]))


def position_iae(r: TrackingResult) -> float:
    """IAE summed over the position axes [m s]."""
    return float(np.sum(np.asarray(r.metrics["IAE"])[position_rows(r)]))

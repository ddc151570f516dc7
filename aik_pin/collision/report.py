"""The distances over a run: per pair of links (or link and obstacle) the smallest
distance and when, and whether the run stayed outside the margin.

Every sample of the run is placed again on the true arm; the broad phase
(:meth:`CollisionScene.near`) leaves out the pairs whose bounding spheres are farther
apart than ``reach`` [m], so a pair that never came that near is not listed (its distance
stayed above ``reach``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from .scene import CollisionScene

#: How far below a positive margin a run is still collision-free [m].
TOLERANCE = 1e-3

#: Pairs are measured when their bounding spheres come this near [m].
REACH = 0.10


def collision_report(
    scene: CollisionScene | None,
    t: np.ndarray,
    q: np.ndarray,
    margin: float = 0.0,
    reach: float = REACH,
) -> tuple[dict[str, Any], np.ndarray]:
    """The report of a run with samples ``t`` [s], ``q`` (N, nq), and per sample the
    smallest distance of any pair [m] (``inf`` where none came within ``reach``).

    Returns:
        ``{"free", "margin", "min_distance", "pair", "time", "pairs", "checked"}``:
        ``free`` is False when a pair came within ``margin`` [m] (or penetrated);
        ``min_distance`` [m], ``pair`` (two names) and ``time`` [s] are the closest
        approach (``None`` when no pair came within ``reach``); ``pairs`` lists, closest
        first, per pair of names its ``min_distance`` and ``time``; ``checked`` is the
        number of object pairs watched. ``free`` allows :data:`TOLERANCE` below a
        positive margin (the limit holds the margin to first order), none below 0.
    """
    empty: dict[str, Any] = {
        "free": True,
        "margin": float(margin),
        "min_distance": None,
        "pair": None,
        "time": None,
        "pairs": [],
        "checked": 0,
    }
    series = np.full(len(t), np.inf)
    if scene is None or scene.pairs.shape[0] == 0 or len(t) == 0:
        return empty, series
    model = scene.model
    data = model.createData()
    best: dict[tuple[str, str], tuple[float, float]] = {}
    for k in range(len(t)):
        pin.forwardKinematics(model, data, q[k])
        scene.place(data, float(t[k]))
        for prox in scene.near(max(reach, margin)):
            series[k] = min(series[k], prox.distance)
            names = scene.pair_names(prox.pair)
            old = best.get(names)
            if old is None or prox.distance < old[0]:
                best[names] = (prox.distance, float(t[k]))
    ranked = sorted(best.items(), key=lambda item: item[1][0])
    pairs = [{"pair": list(k), "min_distance": d, "time": tk} for k, (d, tk) in ranked]
    out = dict(empty, checked=int(scene.pairs.shape[0]), pairs=pairs)
    if ranked:
        names, (closest, when) = ranked[0]
        out.update(
            min_distance=closest,
            pair=list(names),
            time=when,
            free=bool(closest >= max(margin - TOLERANCE, 0.0) and math.isfinite(closest)),
        )
    return out, series


class RunDistances:
    """A run's collision report, measured when first read: placing every sample of the run
    again and measuring its near pairs costs more than the run's IK steps, so a run that
    nobody asks about does not pay it.

    Args:
        scene: Makes the scene to measure (``None``: nothing to measure).
        t, q: The run's samples [s] and configurations (N, nq).
        margin: The collision margin [m] of :func:`collision_report`.
        relaxed_steps: Steps whose collision rows the joint limits relaxed.
    """

    def __init__(
        self,
        scene: Callable[[], CollisionScene | None],
        t: np.ndarray,
        q: np.ndarray,
        margin: float = 0.0,
        relaxed_steps: int = 0,
    ):
        self._scene, self._t, self._q, self._margin = scene, t, q, margin
        self._relaxed = int(relaxed_steps)
        self._measured: tuple[dict[str, Any], np.ndarray] | None = None

    def _measure(self) -> tuple[dict[str, Any], np.ndarray]:
        if self._measured is None:
            report, series = collision_report(self._scene(), self._t, self._q, self._margin)
            report["relaxed_steps"] = self._relaxed
            self._measured = (report, series)
        return self._measured

    def report(self) -> dict[str, Any]:
        """:func:`collision_report`'s report, with ``relaxed_steps``."""
        return self._measure()[0]

    def distance(self) -> np.ndarray:
        """Per sample the smallest distance of any pair [m] (``inf``: none near)."""
        return self._measure()[1]

"""The compiled and the readable path of one loop, run side by side, and a tick loop's rows
with the scale each column is compared on."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import aik_pin
from aik_pin.sim import compiled


def both_paths(monkeypatch: pytest.MonkeyPatch, run: Callable[[], Any]) -> tuple[Any, Any]:
    """``run()`` on the readable path (``AIK_PIN_COMPILED=0``), then on the compiled one."""
    monkeypatch.setenv(compiled.SWITCH, "0")
    reference = run()
    monkeypatch.setenv(compiled.SWITCH, "1")
    return reference, run()


def tick_rows(
    tracker: aik_pin.Tracker, q: np.ndarray, dt: float, ticks: int, jitter: bool
) -> np.ndarray:
    """``[qddot, qdot_ref, q_ref, x_d, x, error, damping, horizon]`` per tick of a loop whose
    joints follow the reference exactly; ticks ``dt`` apart, or ``dt (1 + 0.3 sin k)`` with
    ``jitter``."""
    v = np.zeros(tracker.arm.nv)
    tracker.reset(q, v)
    t, rows = 0.0, []
    for k in range(ticks):
        cmd = tracker.step(t, q, v)
        q, v = cmd.q_ref, cmd.qdot_ref
        parts = (cmd.qddot, cmd.qdot_ref, cmd.q_ref, cmd.x_d, cmd.x, cmd.error)
        rows.append(np.concatenate([*parts, [cmd.damping_factor, cmd.horizon]]))
        t += dt * (1.0 + 0.3 * math.sin(k)) if jitter else dt
    return np.array(rows)


def tick_scale(rows: np.ndarray, nv: int) -> np.ndarray:
    """Each column's size of :func:`tick_rows`' rows (at least 1). ``qddot``'s is at least
    ``|qdot_ref| / h``: a velocity-level law's ``qddot = (qdot_cmd - qdot) / h`` divides the
    command's rounding by ``h`` (5.5e-12 of ``|qddot|`` seen on an AMD EPYC with FMA)."""
    scale = np.maximum(1.0, np.max(np.abs(rows), axis=0))
    h = float(np.min(rows[:, -1], where=rows[:, -1] > 0.0, initial=np.inf))  # 0 at tick 0
    if h < np.inf:
        scale[:nv] = np.maximum(scale[:nv], float(np.max(np.abs(rows[:, nv : 2 * nv]))) / h)
    return scale

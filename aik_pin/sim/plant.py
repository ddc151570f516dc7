"""Plants: what moves the joints between two control ticks of a :class:`Tracker`.

:func:`aik_pin.track` integrates its built-in kinematic plant (a double integrator on the
joints) with its own fixed-step integrators. Any other plant, e.g.
:class:`aik_pin.plants.MuJoCoPlant`, follows the :class:`Plant` protocol and is driven by
:func:`drive`: measure ``(q, qdot)``, call :meth:`Tracker.step`, let the plant follow the
:class:`~aik_pin.sim.tracker.Command` for one control period.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from ..model.arm import Arm
from .integrators import Divergence, Recorder, stop_reason
from .tracker import Command, Tracker


@runtime_checkable
class Plant(Protocol):
    """A robot (simulated or real) that follows a :class:`Command` for one period."""

    engine: str

    def reset(self, arm: Arm, q: np.ndarray, qdot: np.ndarray) -> None:
        """Start at ``(q, qdot)``; ``arm`` is the nominal arm (the controller's model)."""
        ...

    def advance(self, command: Command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Follow ``command`` for one control period ``dt`` [s]; return the measured
        ``(q, qdot)`` at its end."""
        ...

    def record(self) -> dict[str, Any]:
        """JSON-able description stored in the result: engine, rates, controller, edits."""
        ...


class KinematicPlant:
    """The ideal joints: reach the command's reference exactly (semi-implicit Euler).

    ``qdot <- qdot_ref = qdot + h qddot`` and ``q <- q_ref = q (+) h qdot_ref`` with the
    tracker's horizon ``h``; with ``period = dt`` this is :func:`aik_pin.track`'s default
    integrator, which makes it a check of :func:`drive`.
    """

    engine = "kinematic"

    def __init__(self) -> None:
        self._model: pin.Model | None = None

    def reset(self, arm: Arm, q: np.ndarray, qdot: np.ndarray) -> None:
        self._model = arm.model

    def advance(self, command: Command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        return command.q_ref, command.qdot_ref

    def record(self) -> dict[str, Any]:
        return {"engine": self.engine, "integrator": "semi-implicit-euler"}


def drive(
    tracker: Tracker,
    plant: Plant,
    rec: Recorder,
    t: np.ndarray,
    dt: float,
    max_error: np.ndarray,
    max_speed: float,
    divergence: Divergence,
) -> tuple[bool, str, int]:
    """Run ``plant`` under ``tracker`` on the grid ``t``; returns ``(success, message,
    recorded samples)`` like the integrators. The tracker must be reset at ``rec.q[0]``.

    The plant advances between samples only (``t.size - 1`` periods): it ends at the last
    sample, whose command is checked as the kinematic plant's (``qdot_ref``)."""
    loop = tracker.loop
    assert loop is not None  # reset by the caller
    q, v = rec.q[0].copy(), rec.v[0].copy()
    plant.reset(tracker.arm, q, v)
    n, m = t.size, loop.m
    for k in range(n):
        tk = float(t[k])
        cmd = tracker.step(tk, q, v)
        rec.states[k] = tracker.z.reshape(loop.n_states, m)
        rec.x_xdot[k], rec.e[k], rec.lam[k], rec.qdd[k] = (
            loop.measured_state,
            cmd.error,
            cmd.damping_factor,
            cmd.qddot,
        )
        if k + 1 < n:
            q_next, v_next = plant.advance(cmd, dt)
            q_next, v_next = np.asarray(q_next, dtype=float), np.asarray(v_next, dtype=float)
        else:  # the last sample: the plant stays there; its command checked as euler does
            q_next, v_next = q, np.asarray(cmd.qdot_ref, dtype=float)
        rec.v[k + 1] = v_next
        finite = bool(np.all(np.isfinite(q_next)))
        reason = stop_reason(
            loop, cmd.error, v_next, max_error, max_speed, divergence, finite,
            "non-finite joint position from the plant",
        )  # fmt: skip
        if reason:
            rec.qdd[k] = np.where(np.isfinite(rec.qdd[k]), rec.qdd[k], 0.0)
            return False, f"diverged at t = {tk:.6g} s: {reason}", k + 1
        if k + 1 < n:
            rec.q[k + 1] = q = q_next
            v = v_next
    return True, "ok", n

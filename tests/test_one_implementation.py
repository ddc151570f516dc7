"""Pieces written once and shared: the peers' tick (:class:`aik_pin.peers.base.PeerLaw`)
and the semi-implicit Euler loop with and without signal errors
(:func:`aik_pin.sim.integrators.euler`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import aik_pin as ap
from aik_pin import trajectories as tr
from aik_pin.errors import SolverFailure
from aik_pin.limits import CollisionLimit, Limit, LimitRows
from aik_pin.model import robots
from aik_pin.uncertainty import Delay

Q0 = [math.pi, -math.pi / 2, -math.pi / 2]


def _run(law: ap.Controller, uncertainty: list, **kwargs: object) -> ap.TrackingResult:
    return ap.track(
        robots.three_link(), tr.preset("paper-three-link"), law, q0=Q0, duration=0.5, dt=1e-3,
        uncertainty=uncertainty, **kwargs,
    )  # fmt: skip


def test_signal_hook_stops_a_diverging_run_where_the_plain_loop_does():
    """A law that diverges stops at the same sample with the same message whether the
    neutral signal chain (no delay) sits in the loop or not."""

    def law() -> ap.Controller:
        return ap.TIK([1e3] * 3, [5e3] * 3)  # Kd dt = 5: the discrete loop is unstable

    plain, chained = _run(law(), []), _run(law(), [Delay(0, 0)])
    assert not plain.success and "diverged at t =" in plain.message
    assert (chained.success, chained.message) == (plain.success, plain.message)
    assert chained.t.size == plain.t.size < 501
    np.testing.assert_array_equal(chained.q, plain.q)
    np.testing.assert_array_equal(chained.qddot, plain.qddot)
    # the hook measures the true pose a second time in a tick; the angle's unwrapping
    # against the first measurement may round differently (1e-19 rad here)
    np.testing.assert_allclose(chained.error, plain.error, rtol=0.0, atol=1e-15)


def test_signal_hook_records_the_plain_run_of_a_velocity_law_with_states():
    """CLIK (order 1) and SOSMIK (states): the neutral chain gives the plain run's samples."""
    for law in (ap.CLIK.matched(20.0), ap.SOSMIK.matched(20.0)):
        plain = _run(law, [], max_error=10.0)
        chained = _run(law, [Delay(0, 0)], max_error=10.0)
        assert plain.success and chained.success
        np.testing.assert_array_equal(chained.q, plain.q)
        np.testing.assert_array_equal(chained.qdot, plain.qdot)
        np.testing.assert_array_equal(chained.qddot, plain.qddot)
        for name, value in plain.states.items():
            np.testing.assert_array_equal(chained.states[name], value)


@pytest.mark.parametrize("peer", ["pink", "mink"])
def test_peer_offset_configuration_adds_the_offset_to_its_own_jacobian(peer: str):
    """The one offset configuration serves both peers' ``get_frame_jacobian`` signatures
    (pink: the frame; mink: the frame's name and type)."""
    pytest.importorskip(peer)
    from aik_pin.peers import MinkLaw, PinkLaw

    arm = robots.three_link()
    law = (PinkLaw if peer == "pink" else MinkLaw).matched(20.0)
    law.attach(arm)
    task = law._task
    frame = (task.frame,) if peer == "pink" else (task.frame_name, task.frame_type)
    q = np.array(Q0) + 0.1
    offset = np.arange(6 * arm.nv, dtype=float).reshape(6, arm.nv)
    own = np.array(law._configuration(q, None).get_frame_jacobian(*frame))
    shifted = law._configuration(q, offset).get_frame_jacobian(*frame)
    assert np.any(own)
    np.testing.assert_array_equal(shifted, own + offset)


class _Floor(Limit):
    """A user's limit: joint 0's velocity at least ``lower`` [rad/s], as soft or hard rows."""

    name = "floor"

    def __init__(self, lower: float, soft: bool):
        self.lower, self.soft, self.relaxed_steps = lower, soft, 0

    def rows(self, snap: ap.Snapshot, h: float, order: int) -> LimitRows:
        g = np.zeros((1, snap.nv))
        g[0, 0] = 1.0
        return LimitRows(g, np.array([self.lower]), np.array([np.inf]), soft=self.soft)

    def relaxed(self) -> None:
        self.relaxed_steps += 1


def test_the_solve_relaxes_any_limits_soft_rows_and_holds_no_windup_by_default():
    """Soft rows are the solve's generic fallback (not a collision limit's own): a user's
    soft floor beyond the velocity box is lowered to the box and counted; as hard rows it
    stops the solve. Only the collision limit asks the stack to hold the laws' states."""
    arm = robots.example("panda", frame="panda_hand_tcp", task="position")
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    snap = ap.Snapshot(arm.model).update(q, np.zeros(arm.nv))
    task = ap.FrameTask("panda_hand_tcp", "position", position=arm.placement(q).translation)
    box = ap.limits.joint_limits(ap.JointLimits.from_model(arm.model))
    top = float(arm.model.velocityLimit[0])
    soft = _Floor(2.0 * top, soft=True)
    step = ap.solve(snap, [task], [*box, soft], h=0.01)
    assert step.limited and soft.relaxed_steps == 1
    assert step.command[0] == pytest.approx(top, rel=1e-6)
    with pytest.raises(SolverFailure):
        ap.solve(snap, [task], [*box, _Floor(2.0 * top, soft=False)], h=0.01)
    assert not any(lim.holds_windup for lim in [*box, soft])
    assert CollisionLimit.holds_windup

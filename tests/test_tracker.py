"""Tests of :class:`aik_pin.Tracker` (:mod:`aik_pin.sim.tracker`): the online API and its
errors.

Second opinion: loops written outside aik_pin, with only Pinocchio and the public
``Tracker`` API, as a user's robot loop or simulator would (a semi-implicit Euler plant
around ``Tracker.step``, an RK4 plant around ``Tracker.rates``), against ``track()`` on the
three-link eq. (45) case (the controller's Jacobian offset from t = 2 s) for every law.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, Command, Tracker, track, uncertainty
from aik_pin import trajectories as tr
from aik_pin.controllers import LawDescription, Term
from aik_pin.controllers.analysis import closed_loop_poles

Q0 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
DT, DURATION = 1e-3, 2.4  # crosses the onset of eq. (45) at 2 s

LAWS = {
    "tik": lambda: TIK(Kp=450.0, Kd=450.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=20.0),
}


def eq45() -> uncertainty.JacobianOffset:
    return uncertainty.JacobianOffset(builtin="paper-eq45", at=2.0)


@pytest.fixture(scope="module")
def arm(three_link: aik_pin.Arm) -> aik_pin.Arm:
    """The session three-link arm of conftest."""
    return three_link


@pytest.fixture(scope="module")
def circle() -> tr.Trajectory:
    return tr.preset("paper-three-link")


def euler_loop(arm, law, circle, steps: int):
    """A user's loop: a double-integrator plant, semi-implicit Euler, one tick per step."""
    tracker = Tracker(arm, circle, law, uncertainty=eq45(), period=DT)
    q, v = Q0.copy(), np.zeros(3)
    tracker.reset(q, v)
    rows = []
    for k in range(steps):
        cmd = tracker.step(k * DT, q, v)
        rows.append((q.copy(), v.copy(), cmd.qddot, cmd.error))
        if law.order == 2:
            v = v + DT * cmd.qddot
        else:
            v = cmd.qdot_ref
        q = pin.integrate(arm.model, q, DT * v)
    return rows


@pytest.mark.parametrize("name", sorted(LAWS))
def test_an_outside_euler_loop_equals_track(arm, circle, name: str) -> None:
    result = track(arm, circle, LAWS[name](), q0=Q0, duration=DURATION, dt=DT, uncertainty=eq45())
    assert result.success
    rows = euler_loop(arm, LAWS[name](), circle, result.steps)
    q, v, qdd, e = (np.array(c) for c in zip(*rows, strict=True))
    for ours, theirs in ((q, result.q), (v, result.qdot), (qdd, result.qddot), (e, result.error)):
        np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=1e-9)
    # the eq. (45) offset did act: after its onset the errors leave the nominal run's
    nominal = track(arm, circle, LAWS[name](), q0=Q0, duration=DURATION, dt=DT)
    np.testing.assert_allclose(e[:2000], nominal.error[:2000], atol=1e-9)
    assert np.max(np.abs(e[-100:] - nominal.error[-100:])) > 1e-5


def rk4_loop(arm, law, circle, steps: int):
    """A user's RK4 plant over ``Tracker.rates``; the states are the tracker's own."""
    tracker = Tracker(arm, circle, law, uncertainty=eq45(), period=DT)
    q, v = Q0.copy(), np.zeros(3)
    tracker.reset(q, v)
    z = tracker.z.copy()
    out = []
    for k in range(steps):
        t = k * DT
        out.append((q.copy(), v.copy(), z.copy()))
        if k + 1 == steps:
            break
        h = DT / 2
        if law.order == 2:
            c1, r1 = tracker.rates(t, q, v, z)
            q2, v2 = pin.integrate(arm.model, q, h * v), v + h * c1
            c2, r2 = tracker.rates(t + h, q2, v2, z + h * r1)
            q3, v3 = pin.integrate(arm.model, q, h * v2), v + h * c2
            c3, r3 = tracker.rates(t + h, q3, v3, z + h * r2)
            q4, v4 = pin.integrate(arm.model, q, DT * v3), v + DT * c3
            c4, r4 = tracker.rates(t + DT, q4, v4, z + DT * r3)
            q = pin.integrate(arm.model, q, DT / 6 * (v + 2 * v2 + 2 * v3 + v4))
            v = v + DT / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
        else:
            c1, r1 = tracker.rates(t, q, v, z)
            c2, r2 = tracker.rates(t + h, pin.integrate(arm.model, q, h * c1), c1, z + h * r1)
            c3, r3 = tracker.rates(t + h, pin.integrate(arm.model, q, h * c2), c2, z + h * r2)
            c4, r4 = tracker.rates(t + DT, pin.integrate(arm.model, q, DT * c3), c3, z + DT * r3)
            q = pin.integrate(arm.model, q, DT / 6 * (c1 + 2 * c2 + 2 * c3 + c4))
            v = c1
        z = z + DT / 6 * (r1 + 2 * r2 + 2 * r3 + r4)
    return out


@pytest.mark.parametrize("name", sorted(LAWS))
def test_an_outside_rk4_loop_equals_track_rk4(arm, circle, name: str) -> None:
    result = track(
        arm,
        circle,
        LAWS[name](),
        q0=Q0,
        duration=DURATION,
        dt=DT,
        uncertainty=eq45(),
        integrator="rk4",
    )
    assert result.success
    rows = rk4_loop(arm, LAWS[name](), circle, result.steps)
    q = np.array([r[0] for r in rows])
    np.testing.assert_allclose(q, result.q, rtol=0.0, atol=1e-9)
    if name != "clik":  # CLIK's recorded qdot is its command, not the RK4 average
        np.testing.assert_allclose(np.array([r[1] for r in rows]), result.qdot, atol=1e-9)
    for i, state in enumerate(result.states.values()):
        np.testing.assert_allclose(
            np.array([r[2][3 * i : 3 * i + 3] for r in rows]), state, atol=1e-9
        )


def test_track_with_the_kinematic_plant_object_equals_the_built_in_loop(arm, circle) -> None:
    """``drive`` (the loop for any plant) around ``KinematicPlant`` is the Euler loop."""
    kwargs = dict(q0=Q0, duration=0.5, dt=DT, uncertainty=eq45())
    built_in = track(arm, circle, LAWS["csosm-aik"](), **kwargs)
    driven = track(arm, circle, LAWS["csosm-aik"](), plant=aik_pin.KinematicPlant(), **kwargs)
    np.testing.assert_allclose(driven.q, built_in.q, atol=1e-12)
    np.testing.assert_allclose(driven.error, built_in.error, atol=1e-12)
    assert driven.plant["engine"] == "kinematic" and built_in.plant == {"engine": "kinematic"}


# ----------------------------------------------------------------------- a new law
class Damper(aik_pin.Controller):
    """A law written only as a description: TIK plus an integral of the error (PID)."""

    law, title, order = "test-pid", "PID", 2
    state_names = ("w",)
    gain_names = ("Kp", "Kd", "Ki")

    def __init__(self, Kp, Kd, Ki, **kwargs):  # noqa: N803
        super().__init__(**kwargs)
        self.set_gains(Kp=Kp, Kd=Kd, Ki=Ki)

    def describe(self, gains):
        command = (Term("e", gains["Kp"]), Term("edot", gains["Kd"]), Term("w", gains["Ki"]))
        return LawDescription(
            order=2,
            dim=gains["Kp"].size,
            command=command,
            states=("w",),
            rates=((Term("e", 1.0),),),
        )


@pytest.mark.parametrize("integrator", ["semi-implicit-euler", "rk4"])
def test_a_law_written_only_as_a_description_runs_and_is_analysed(arm, integrator: str) -> None:
    # (s + 10)^3 = s^3 + 30 s^2 + 300 s + 1000: eddot = -(Kd edot + Kp e + Ki w)
    law = Damper(Kp=300.0, Kd=30.0, Ki=1000.0)
    np.testing.assert_allclose(np.sort(closed_loop_poles(law).real), [-10.0] * 3, atol=1e-3)
    result = track(
        arm, tr.preset("paper-three-link"), law, q0=Q0, duration=1.0, dt=DT, integrator=integrator
    )
    assert result.success and np.max(np.abs(result.error[-200:])) < 1e-3
    np.testing.assert_allclose(  # the state is the integral of the error
        result.states["w"][-1], np.trapezoid(result.error, result.t, axis=0), rtol=0.02, atol=1e-7
    )


# ----------------------------------------------------------------------- the online API
def test_step_returns_a_frozen_command_with_its_reference(arm, circle) -> None:
    tracker = Tracker(arm, circle, LAWS["tik"](), period=DT)
    tracker.reset(Q0)
    cmd = tracker.step(0.0, Q0, np.zeros(3))
    assert isinstance(cmd, Command) and cmd.horizon == DT
    np.testing.assert_allclose(cmd.qdot_ref, DT * cmd.qddot)
    np.testing.assert_allclose(cmd.q_ref, pin.integrate(arm.model, Q0, DT * cmd.qdot_ref))
    np.testing.assert_allclose(cmd.x_d, circle.sample(np.zeros(1))[0][0])
    with pytest.raises(AttributeError):
        cmd.t = 1.0  # type: ignore[misc]


def test_a_variable_tick_advances_the_states_by_the_time_between_calls(arm, circle) -> None:
    tracker = Tracker(arm, circle, LAWS["csosm-aik"]())
    tracker.reset(Q0)
    q = Q0 + 0.01
    tracker.step(0.0, q, np.zeros(3))
    rate = tracker.rates(0.0, q, np.zeros(3), tracker.z)[1]
    cmd = tracker.step(0.0137, q, np.zeros(3))
    assert cmd.horizon == pytest.approx(0.0137)
    np.testing.assert_allclose(tracker.z, 0.0137 * rate, rtol=1e-12)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda t: t.step(0.0, Q0, np.zeros(3)), "reset"),
        (lambda t: (t.reset(Q0), t.step(0.0, Q0[:2], np.zeros(3))), "shape"),
        (lambda t: (t.reset(Q0), t.step(0.0, np.array([np.nan, 0, 0]), np.zeros(3))), "finite"),
        (lambda t: (t.reset(Q0), t.step(0.0, Q0, np.array([0, np.inf, 0.0]))), "finite"),
        (
            lambda t: (t.reset(Q0), t.step(1.0, Q0, np.zeros(3)), t.step(0.5, Q0, np.zeros(3))),
            "t >=",
        ),
        (lambda t: t.reset(Q0, t=float("nan")), "finite t"),
    ],
)
def test_bad_ticks_are_aik_pin_errors(arm, circle, call, message: str) -> None:
    tracker = Tracker(arm, circle, LAWS["tik"]())
    with pytest.raises(aik_pin.InvalidInput, match=message):
        call(tracker)


def test_an_unbound_law_is_bound_by_the_tracker_and_bad_gains_fail_early(arm, circle) -> None:
    with pytest.raises(aik_pin.InvalidGain, match="shape"):
        Tracker(arm, circle, TIK(Kp=[1.0, 2.0], Kd=1.0))
    with pytest.raises(aik_pin.InvalidInput, match="bind"):
        TIK(Kp=1.0, Kd=1.0).task_command(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(aik_pin.InvalidInput, match="dimension 3"):
        Tracker(arm, tr.Circle(center=(0.0, 0.0), radius=0.1, period=1.0), TIK(Kp=1.0, Kd=1.0))


@pytest.mark.parametrize("bad", ["0.1", None, float("nan"), float("inf")])
def test_a_bad_tick_time_is_refused_before_anything_moves(arm, circle, bad) -> None:
    tracker = Tracker(arm, circle, LAWS["tik"]())
    tracker.reset(Q0)
    with pytest.raises(aik_pin.InvalidInput, match="t \\[s\\]"):
        tracker.step(bad, Q0, np.zeros(3))
    assert tracker.step(0.0, Q0, np.zeros(3)).t == 0.0  # the tracker is still usable


def test_the_first_tick_cannot_precede_the_reset_time(arm, circle) -> None:
    tracker = Tracker(arm, circle, LAWS["tik"]())
    tracker.reset(Q0, t=5.0)
    with pytest.raises(aik_pin.InvalidInput, match="reset time"):
        tracker.step(4.0, Q0, np.zeros(3))


def test_arm_methods_check_their_input(arm) -> None:
    for call in (
        lambda: arm.task_pose(np.zeros(2)),
        lambda: arm.jacobian([0.0, 0.0]),
        lambda: arm.task_state(Q0, np.full(3, np.nan)),
        lambda: arm.kinematics(Q0, np.zeros(4)),
        lambda: arm.jacobian_and_drift(np.full(3, np.inf), np.zeros(3)),
    ):
        with pytest.raises(aik_pin.InvalidInput):
            call()
    np.testing.assert_allclose(
        arm.task_pose([math.pi, -math.pi / 2, -math.pi / 2])[:2], [0, 0.5], atol=1e-12
    )

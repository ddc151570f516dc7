"""Tests of ``track()`` (:mod:`aik_pin.sim.simulate`): every law on real arms, dt convergence,
the loop's mechanics, the arguments it refuses, and runs that diverge.

Second opinions: a plain loop over the public per-step API, and the semi-implicit Euler
step written out.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from conftest import PANDA_Q0, THREE_LINK_Q0, UR5_Q0

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, Arm, Controller, InvalidInput, robots, track
from aik_pin import trajectories as tr
from aik_pin.errors import InvalidGain
from aik_pin.trajectories import Circle, preset
from aik_pin.uncertainty import JacobianOffset, LinkLengths, bind_all

#: The circle of the tracking tests: radius 5 cm (10 cm across), a 4 s period, in the world
#: x-z plane from the tool's start position; for the pose task the orientation also turns
#: by ``0.2 sin(pi t / 2)`` rad about world z. The arm starts at rest, so the initial
#: velocity error (7.9 cm/s) is the only transient.
RADIUS = 0.05  # [m]
PERIOD = 4.0  # [s]
DURATION = 4.0  # [s]
DT = 1e-3  # [s]

#: TIK Kp = 400, Kd = 40 and CLIK K = 20. SOSMIK and CSOSM-AIK at Table 3's Kp = 500,
#: Kd = 400, Ki = 500 have surface poles at -0.625 +- 0.927j 1/s and leave 3.2 cm / 1.2 cm
#: errors within the run (``test_table3_gains_are_slow``), so Kp and Ki are raised to make
#: ``Kd s^2 + Kp s + Ki = 400 (s + 20)^2`` (Kp = 16000, Ki = 160000), K1 = 150, Kr = 50.
LAWS: dict[str, Callable[[], Controller]] = {
    "tik": lambda: TIK(400.0, 40.0),
    "sosmik": lambda: SOSMIK(16000.0, 400.0, 160000.0, 150.0, 50.0),
    "csosm-aik": lambda: CSOSMAIK(16000.0, 400.0, 160000.0, 150.0),
    "clik": lambda: CLIK(20.0),
}
CASES = {
    "ur5_position": UR5_Q0,
    "ur5_pose": UR5_Q0,
    "panda_position": PANDA_Q0,
}


def circle_from_start(arm: Arm, q0: np.ndarray) -> tr.Trajectory:
    start = arm.placement(q0)
    circle = tr.Circle(
        center=tuple((start.translation - RADIUS * np.array([1.0, 0.0, 0.0])).tolist()),
        radius=RADIUS,
        period=PERIOD,
        u=(1.0, 0.0, 0.0),
        v=(0.0, 0.0, 1.0),
    )
    if arm.task.name == "position":
        return circle
    return tr.PoseTrajectory(
        position=circle,
        rotation0=tuple(tuple(row) for row in start.rotation.tolist()),
        axis=(0.0, 0.0, 1.0),
        angle=tr.Sinusoid(amplitude=0.2, frequency=0.25),
    )


def _run(arm: Arm, q0: np.ndarray, law: Controller, dt: float = DT):
    return track(arm, circle_from_start(arm, q0), law, q0=q0, duration=DURATION, dt=dt)


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("case", sorted(CASES))
def test_every_law_tracks_a_circle(case: str, law: str, request: pytest.FixtureRequest):
    """Measured at dt = 1e-3 (all three arms agree to 1e-7 m, as the nominal task-space
    loop does not depend on the arm): position error peak 1.39 mm (TIK), 1.32 (SOSMIK),
    1.26 (CSOSM-AIK), 0.0035 (CLIK); after 1 s at most 3.2e-5 m. Orientation (UR5 pose):
    peak 5.6e-3 rad, after 1 s at most 1.6e-4 rad."""
    arm: Arm = request.getfixturevalue(case)
    q0 = CASES[case]
    res = _run(arm, q0, LAWS[law]())
    assert res.success, res.message
    assert np.allclose(res.error[0, :3], 0.0, atol=1e-12)  # starts on the circle
    assert res.damping_factor.max() == 0.0  # well away from singularities
    pos = np.linalg.norm(res.error[:, :3], axis=1)
    late = res.t > 1.0
    assert pos.max() < 1.5e-3
    assert pos[late].max() < 5e-5
    if arm.task.name == "pose":
        rot = np.linalg.norm(res.error[:, 3:], axis=1)
        assert rot.max() < 6e-3
        assert rot[late].max() < 2.5e-4
    # the desired path really is a 10 cm circle
    assert np.ptp(res.x_d[:, 0]) == pytest.approx(2 * RADIUS, rel=1e-3)


@pytest.mark.parametrize("law", ["sosmik", "csosm-aik"])
def test_table3_gains_are_slow(ur5_position: Arm, law: str):
    """At Kp = 500, Kd = 400, Ki = 500 the error stays bounded but large: measured peak
    3.16 cm (SOSMIK, Kr = 50) and 1.17 cm (CSOSM-AIK), 3.15 / 0.54 cm after 1 s."""
    controller = (
        SOSMIK(500.0, 400.0, 500.0, 150.0, 50.0)
        if law == "sosmik"
        else CSOSMAIK(500.0, 400.0, 500.0, 150.0)
    )
    res = _run(ur5_position, UR5_Q0, controller)
    assert res.success
    pos = np.linalg.norm(res.error, axis=1)
    bound = {"sosmik": 0.035, "csosm-aik": 0.013}[law]
    assert 0.005 < pos.max() < bound


@pytest.mark.parametrize("law", ["tik", "sosmik", "csosm-aik"])
def test_dt_convergence(ur5_pose: Arm, law: str):
    """Halving dt moves the error history by under 3 % of its peak (measured <= 2.1 %)."""
    coarse = _run(ur5_pose, UR5_Q0, LAWS[law](), dt=1e-3)
    fine = _run(ur5_pose, UR5_Q0, LAWS[law](), dt=5e-4)
    np.testing.assert_allclose(fine.t[::2], coarse.t, atol=1e-12)
    diff = np.abs(fine.error[::2] - coarse.error).max()
    assert diff < 0.03 * np.abs(coarse.error).max()


def test_clik_error_is_first_order_in_dt(ur5_pose: Arm):
    """CLIK's error is the integrator's O(dt) floor: it halves with dt (measured x2.00)."""
    coarse = _run(ur5_pose, UR5_Q0, LAWS["clik"](), dt=1e-3)
    fine = _run(ur5_pose, UR5_Q0, LAWS["clik"](), dt=5e-4)
    ratio = np.abs(coarse.error).max() / np.abs(fine.error).max()
    assert 1.8 < ratio < 2.2


# ----------------------------------------------------------------------- loop mechanics
def test_plant_integration_is_semi_implicit_euler(three_link: Arm):
    res = track(
        three_link,
        tr.preset("paper-three-link"),
        TIK(450.0, 450.0),
        q0=THREE_LINK_Q0,
        duration=0.05,
        dt=1e-3,
    )
    np.testing.assert_allclose(res.qdot[1:], res.qdot[:-1] + 1e-3 * res.qddot[:-1], atol=1e-12)
    np.testing.assert_allclose(res.q[1:], res.q[:-1] + 1e-3 * res.qdot[1:], atol=1e-12)
    for k in (0, 10, 50):
        x, xdot = three_link.task_state(res.q[k], res.qdot[k])
        np.testing.assert_allclose(res.x[k], x, atol=1e-12)
        np.testing.assert_allclose(res.xdot[k], xdot, atol=1e-12)
    np.testing.assert_allclose(res.error, res.x_d - res.x, atol=1e-12)


def test_clik_sets_the_joint_velocity(three_link: Arm):
    res = track(
        three_link,
        tr.preset("paper-three-link"),
        CLIK(20.0),
        q0=THREE_LINK_Q0,
        duration=0.05,
        dt=1e-3,
    )
    x_d, xdot_d, _ = tr.evaluate(tr.preset("paper-three-link"), 0.0)
    jac = three_link.jacobian(res.q[0])
    expected = np.linalg.solve(jac, xdot_d + 20.0 * res.error[0])
    np.testing.assert_allclose(res.qdot[1], expected, atol=1e-12)
    np.testing.assert_allclose(res.qddot[0], expected / 1e-3, atol=1e-9)


def test_track_does_not_touch_the_callers_arm(three_link: Arm):
    placements = [
        three_link.model.jointPlacements[i].copy() for i in range(three_link.model.njoints)
    ]
    q0 = THREE_LINK_Q0.copy()
    track(
        three_link, tr.preset("paper-three-link"), TIK(450.0, 450.0), q0=q0, duration=0.1, dt=1e-3
    )
    np.testing.assert_array_equal(q0, THREE_LINK_Q0)
    for i, placement in enumerate(placements):
        assert three_link.model.jointPlacements[i].isApprox(placement, 0.0)


def test_results_are_deterministic(three_link: Arm):
    runs = [
        track(
            three_link,
            tr.preset("paper-three-link"),
            SOSMIK(450.0, 250.0, 300.0, 150.0, 600.0),
            q0=THREE_LINK_Q0,
            duration=0.3,
            dt=1e-3,
        )
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].qddot, runs[1].qddot)


INTEGRATORS = ("semi-implicit-euler", "rk4")


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_velocity_law_qdot_is_the_previous_command(integrator: str):
    """What the ``qdot`` docstring says: qdot[k + 1] = qdot[k] + dt qddot[k] for CLIK."""
    dt = 1e-3
    result = track(
        aik_pin.model.robots.three_link(),
        tr.preset("paper-three-link"),
        CLIK(50),
        q0=THREE_LINK_Q0,
        duration=0.05,
        dt=dt,
        qdot0=(0.1, 0.2, 0.3),
        integrator=integrator,
    )
    np.testing.assert_array_equal(result.qdot[0], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(
        result.qdot[1:], result.qdot[:-1] + dt * result.qddot[:-1], rtol=0, atol=1e-12
    )


def test_unreachable_reference_is_flagged(two_link: Arm):
    far = tr.Circle(center=(0.0, 0.0), radius=3.0, period=4.0)  # reach is 2.5 m
    with pytest.warns(RuntimeWarning, match="beyond the arm's reach"):
        res = track(two_link, far, CLIK(5.0), q0=np.array([0.0, 0.5]), duration=0.05, dt=1e-3)
    assert res.unreachable.all()
    assert res.warnings


# ----------------------------------------------------------------------- against a plain loop
def plain_track(arm, trajectory, controller, q0, duration, dt, uncertainty=None):  # noqa: ANN001, ANN201
    """The step loop written with the public per-step API only: the reference."""
    q, v = np.array(q0, dtype=float), np.zeros(arm.nv)
    rest = q.copy()
    t = np.arange(int(round(duration / dt)) + 1) * dt
    x_d, xdot_d, xddot_d = trajectory.sample(t)
    controller.bind(arm.task.dim)
    controller.reset()
    plant, copy = arm.copy(), arm.copy()
    bound = bind_all(uncertainty, plant=plant, controller=copy)
    phi_row = arm.task.axes.index("phi") if "phi" in arm.task.axes else None
    phi = float(x_d[0, phi_row]) if phi_row is not None else None
    qs, es = [], []
    for k in range(t.size):
        for b in bound:
            b.update(float(t[k]))
        x, xdot = plant.task_state(q, v, phi)
        for b in bound:
            xdot = b.plant_velocity(q, xdot)
        if phi_row is not None:
            phi = float(x[phi_row])
        e, edot = arm.task.error(x_d[k], x), xdot_d[k] - xdot
        qs.append(q)
        es.append(e)
        jac, drift = copy.jacobian_and_drift(q, v)
        for b in bound:
            jac, drift = b.jacobian(q, v, jac, drift)
        offset = copy.difference(rest, q) if jac.shape[0] < jac.shape[1] else None
        cmd, _ = controller.command(e, edot, xdot_d[k], xddot_d[k], jac, drift, offset, v)
        v_next = v + dt * cmd if controller.order == 2 else cmd
        if k + 1 < t.size:
            controller.advance(e, edot, dt)
            v = v_next
            q = plant.integrate(q, dt * v)
    return np.array(qs), np.array(es)


def _cases():  # noqa: ANN202
    three = robots.three_link()
    q3 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
    ur5 = robots.example("ur5")
    q5 = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.3])
    x0 = ur5.task_pose(q5)
    circle = Circle(tuple(x0 - [0.1, 0, 0]), 0.1, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    yield "three-link", three, preset("paper-three-link"), q3, None
    eq45 = JacobianOffset(builtin="paper-eq45", at=0.1)
    yield "three-link-eq45", three, preset("paper-three-link"), q3, eq45
    plant_step = LinkLengths(lengths=[0.55, 0.5, 0.45], at=0.1, target="plant")
    yield "three-link-plant", three, preset("paper-three-link"), q3, plant_step
    yield "ur5", ur5, circle, q5, None


PLAIN_CASES = list(_cases())


GAINS = {
    "tik": lambda: TIK(Kp=450.0, Kd=450.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=50.0),
}


@pytest.mark.parametrize("case", PLAIN_CASES, ids=[c[0] for c in PLAIN_CASES])
@pytest.mark.parametrize("law", sorted(GAINS))
def test_track_equals_plain_loop(case: tuple, law: str) -> None:
    """Same joint path and error as the plain loop, to rounding (1e-10 relative)."""
    _, arm, trajectory, q0, uncertainty = case
    result = track(
        arm, trajectory, GAINS[law](), q0=q0, duration=0.3, dt=1e-3, uncertainty=uncertainty
    )
    qs, es = plain_track(arm, trajectory, GAINS[law](), q0, 0.3, 1e-3, uncertainty)
    assert result.success
    np.testing.assert_allclose(result.q, qs, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(result.error, es, rtol=1e-8, atol=1e-11)


# ----------------------------------------------------------------------- arguments track() refuses
@pytest.mark.parametrize(
    "kwargs",
    [
        {"dt": 0.0},
        {"dt": -1e-3},
        {"dt": math.nan},
        {"duration": 0.0},
        {"q0": np.zeros(2)},
        {"q0": np.array([math.nan, 0.0, 0.0])},
        {"qdot0": np.zeros(4)},
    ],
)
def test_bad_inputs_raise(three_link: Arm, kwargs):
    args = {"q0": THREE_LINK_Q0, "duration": 0.1, "dt": 1e-3, **kwargs}
    with pytest.raises(InvalidInput):
        track(three_link, tr.preset("paper-three-link"), TIK(1.0, 1.0), **args)


def test_trajectory_of_wrong_dimension_raises(three_link: Arm):
    with pytest.raises(InvalidInput):
        track(
            three_link,
            tr.preset("paper-two-link"),
            TIK(1.0, 1.0),
            q0=THREE_LINK_Q0,
            duration=0.1,
            dt=1e-3,
        )


@pytest.mark.parametrize("qdot0", ["ab", [0.0, "a", 0.0], object()])
def test_track_rejects_bad_qdot0(qdot0: object):
    with pytest.raises(InvalidInput, match="expected qdot0"):
        track(
            aik_pin.model.robots.three_link(),
            tr.preset("paper-three-link"),
            TIK(450, 450),
            q0=THREE_LINK_Q0,
            duration=0.01,
            dt=1e-3,
            qdot0=qdot0,  # type: ignore[arg-type]
        )


def _two_link_case() -> tuple[aik_pin.Arm, aik_pin.trajectories.Circle, np.ndarray]:
    """The two-link arm at q0 = (0.3, 1.2) rad and a 1 cm circle from its tool."""
    arm = aik_pin.model.robots.two_link()
    q0 = np.array([0.3, 1.2])
    x0 = arm.task_pose(q0)
    circle = aik_pin.trajectories.Circle(tuple(x0 - [0.01, 0.0]), 0.01, 2.0)
    return arm, circle, q0


@pytest.fixture(scope="module")
def case() -> tuple[aik_pin.Arm, aik_pin.trajectories.Circle, np.ndarray]:
    return _two_link_case()


def test_gain_of_the_wrong_shape_for_the_task(case: tuple) -> None:
    arm, circle, q0 = case
    with pytest.raises(InvalidGain, match=r"shape \(2,\)"):
        aik_pin.track(arm, circle, TIK(Kp=[1.0, 2.0, 3.0], Kd=1.0), q0=q0, duration=0.1, dt=0.01)


class _BadTrajectory:
    dim = 2

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.full((t.size, 2), np.nan)
        return x, x, x


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"q0": [0.1, 0.2, 0.3]}, r"q0 of shape \(2,\)"),
        ({"q0": [0.1, math.nan]}, "finite"),
        ({"dt": 0.0}, "dt > 0"),
        ({"dt": -1e-3}, "dt > 0"),
        ({"dt": math.nan}, "dt > 0"),
        ({"duration": 0.0}, "duration > 0"),
        ({"duration": -1.0}, "duration > 0"),
        ({"duration": 1e-5}, "shorter than one step"),
        ({"qdot0": [1.0]}, "qdot0"),
        (
            {"trajectory": aik_pin.trajectories.Circle((0, 0, 0), 0.1, 1.0, (1, 0, 0), (0, 1, 0))},
            "dimension 2",
        ),
        ({"trajectory": _BadTrajectory()}, "not finite"),
        ({"controller": "tik"}, "Controller"),
        ({"max_error": -1.0}, "max_error"),
    ],
)
def test_track_refuses_bad_arguments(case: tuple, changes: dict, match: str) -> None:
    arm, circle, q0 = case
    args = {"trajectory": circle, "controller": CLIK(10.0), "q0": q0, "duration": 0.1, "dt": 0.01}
    args.update(changes)
    with pytest.raises(InvalidInput, match=match):
        aik_pin.track(
            arm,
            args.pop("trajectory"),
            args.pop("controller"),
            **args,
        )


# ----------------------------------------------------------------------- divergence
def _no_nan(result: aik_pin.TrackingResult) -> None:
    for field in ("t", "q", "qdot", "qddot", "x", "x_d", "xdot", "error", "damping_factor"):
        assert not np.any(np.isnan(getattr(result, field))), field


@pytest.mark.parametrize("name", list(LAWS))
def test_unstable_step_stops_with_a_message_and_keeps_the_data(name: str) -> None:
    """Explicit Euler with dt beyond the stability limit of the gains blows up: it must stop."""
    arm, circle, q0 = _two_link_case()
    law = {
        "tik": TIK(Kp=1e6, Kd=1e4),
        "sosmik": SOSMIK(Kp=1e6, Kd=1e4, Ki=1e3, K1=1e3, Kr=1e3),
        "csosm-aik": CSOSMAIK(Kp=1e6, Kd=1e4, Ki=1e3, K1=1e3),
        "clik": CLIK(K=1e4),
    }[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = aik_pin.track(arm, circle, law, q0=q0, duration=1.0, dt=0.01, max_error=1.0)
    assert not result.success
    assert result.message.startswith("diverged at t = ")
    assert 1 < result.steps < 101 and result.t.size == result.q.shape[0] == result.steps
    _no_nan(result)
    assert all(np.all(np.isfinite(v)) for v in result.states.values())


@pytest.mark.parametrize(
    ("bound", "match"),
    [((1e3, 1e-3), "joint speed"), ((1e-9, 1e3), "task error")],
)
def test_bounds_stop_the_run(bound: tuple[float, float], match: str) -> None:
    arm, circle, q0 = _two_link_case()
    max_error, max_speed = bound
    result = aik_pin.track(
        arm,
        circle,
        TIK(450.0, 450.0),
        q0=q0,
        duration=0.5,
        dt=1e-3,
        max_error=max_error,
        max_joint_speed=max_speed,
    )
    assert not result.success and match in result.message
    assert result.steps < 501
    _no_nan(result)
    np.testing.assert_array_equal(result.t, np.arange(result.steps) * 1e-3)


def test_overflowing_command_gives_finite_metrics() -> None:
    arm, circle, q0 = _two_link_case()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = aik_pin.track(arm, circle, CLIK(1e300), q0=q0, duration=0.01, dt=1e-3)
    assert not result.success and "joint speed" in result.message
    _no_nan(result)
    assert np.isfinite(result.metrics["chattering"])


def _nan_offset(q: np.ndarray) -> np.ndarray:
    return np.full((3, 3), np.nan)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_non_finite_offset_stops_the_run_and_keeps_the_samples(integrator: str):
    three, dt, at = aik_pin.model.robots.three_link(), 1e-3, 0.1
    run: dict[str, Any] = dict(q0=THREE_LINK_Q0, duration=0.2, dt=dt, integrator=integrator)
    nominal = track(three, tr.preset("paper-three-link"), CSOSMAIK(450, 200, 400, 150), **run)
    result = track(
        three,
        tr.preset("paper-three-link"),
        CSOSMAIK(450, 200, 400, 150),
        uncertainty=JacobianOffset(function=_nan_offset, at=at),
        **run,
    )
    assert not result.success
    assert "non-finite controller Jacobian" in result.message
    # Euler stops at the step where the offset is on; RK4 one step before (its last stage)
    assert at - 1.5 * dt < result.t[-1] < at + 0.5 * dt
    for name in ("q", "qdot", "qddot", "x", "error", "damping_factor", "xdot"):
        assert np.all(np.isfinite(getattr(result, name))), name
    for values in result.states.values():
        assert np.all(np.isfinite(values))
    k = result.steps
    np.testing.assert_allclose(result.q, nominal.q[:k], atol=1e-12)
    np.testing.assert_allclose(result.error, nominal.error[:k], atol=1e-12)

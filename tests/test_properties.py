"""Property tests on random serial chains, and the laws near singular and unreachable targets.

Random chains come from :func:`aik_pin.model.urdfgen.random_chain_urdf` with hypothesis drawing the
seed, the number of moving joints (2 to 8) and the joint types (revolute, prismatic,
continuous, with or without fixed joints in between). On each:

- Pinocchio's forward kinematics (through :func:`aik_pin.load_arm`) equals yourdfpy's, an
  independent URDF parser, to 1e-9 per pose entry;
- the task Jacobian and ``Jdot qdot`` equal central finite differences of the pose and of
  ``J qdot`` along ``q (+) s qdot`` (step 1e-6, tolerance 1e-5 relative to the scale);
- every law tracks a 1.5 cm circle started at the arm's position, exact model.
"""

from __future__ import annotations

import io
import math
import warnings
from dataclasses import dataclass

import numpy as np
import pytest
import yourdfpy
from chain_helpers import CHAIN_SETTINGS, JOINT_TYPES, random_chain, random_configuration
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK


def laws() -> dict[str, aik_pin.Controller]:
    """One of each law, with the paper's Table 1 gains (CLIK: 50 1/s)."""
    return {
        "tik": TIK(Kp=450.0, Kd=450.0),
        "sosmik": SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
        "csosm-aik": CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
        "clik": CLIK(K=50.0),
    }


LAW_NAMES = list(laws())


@CHAIN_SETTINGS
@given(st.integers(0, 10**6), st.integers(2, 8), JOINT_TYPES, st.booleans())
def test_pinocchio_fk_agrees_with_yourdfpy(
    seed: int, n: int, types: list[str], fixed: bool
) -> None:
    xml, arm = random_chain(seed, n, types, fixed)
    robot = yourdfpy.URDF.load(io.StringIO(xml), build_scene_graph=True, load_meshes=False)
    assert arm.nv == n and arm.nq == n + sum(j.nq == 2 for j in arm.model.joints[1:])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q, cfg = random_configuration(arm, rng)
        robot.update_cfg(cfg)
        expected = robot.get_transform("ee", robot.base_link)
        np.testing.assert_allclose(arm.placement(q).homogeneous, expected, atol=1e-9)


@CHAIN_SETTINGS
@given(st.integers(0, 10**6), st.integers(2, 8), JOINT_TYPES, st.booleans())
def test_jacobian_and_drift_match_finite_differences(
    seed: int, n: int, types: list[str], fixed: bool
) -> None:
    _, arm = random_chain(seed, n, types, fixed)
    rng = np.random.default_rng(seed)
    q, _ = random_configuration(arm, rng)
    v = rng.normal(size=arm.nv)
    eps = 1e-6
    q_plus, q_minus = arm.integrate(q, eps * v), arm.integrate(q, -eps * v)
    jac, drift = arm.jacobian_and_drift(q, v)
    fd_vel = (arm.task_pose(q_plus) - arm.task_pose(q_minus)) / (2 * eps)
    fd_drift = (arm.jacobian(q_plus) @ v - arm.jacobian(q_minus) @ v) / (2 * eps)
    scale = 1.0 + np.abs(jac).max() * np.abs(v).max()
    np.testing.assert_allclose(jac @ v, fd_vel, atol=1e-5 * scale)
    np.testing.assert_allclose(drift, fd_drift, atol=1e-5 * scale**2)
    # the Jacobian itself, column by column
    for i in range(arm.nv):
        step = np.zeros(arm.nv)
        step[i] = eps
        column = arm.task_pose(arm.integrate(q, step)) - arm.task_pose(arm.integrate(q, -step))
        np.testing.assert_allclose(jac[:, i], column / (2 * eps), atol=1e-5 * scale)


RADIUS, PERIOD = 0.015, 2.0  # [m], [s]
TRACK_DURATION, TRACK_DT = 1.0, 1e-3  # [s]
MIN_SINGULAR = 0.05  # [m/rad]: smallest singular value of J at q0 accepted
#: Bound on max |e| [m]. The start has zero position error but a velocity error of
#: RADIUS * 2 pi / PERIOD = 4.7 cm/s. With an exact model the task-space error dynamics do
#: not depend on the arm: measured max |e| is 6e-5 m (TIK), 5.4-6.4e-3 m (SOSMIK),
#: 7.1e-3 m (CSOSM-AIK, whose slow pole Kp/Kd = 2.25 1/s decays over ~0.4 s), 1.5e-6 m (CLIK).
MAX_ERROR = 0.6 * RADIUS


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(3, 8), JOINT_TYPES)
def test_every_law_tracks_a_small_reachable_circle(seed: int, n: int, types: list[str]) -> None:
    _, arm = random_chain(seed, n, types, False)
    q0, _ = random_configuration(arm, np.random.default_rng(seed))
    jac = arm.jacobian(q0)
    u_svd, sigma, _ = np.linalg.svd(jac)
    assume(sigma[-1] > MIN_SINGULAR)  # start away from singular configurations
    x0 = arm.task_pose(q0)
    u, v = u_svd[:, 0], u_svd[:, 1]
    circle = aik_pin.trajectories.Circle(tuple(x0 - RADIUS * u), RADIUS, PERIOD, tuple(u), tuple(v))
    for name, law in laws().items():
        result = aik_pin.track(arm, circle, law, q0=q0, duration=TRACK_DURATION, dt=TRACK_DT)
        assert result.success, (name, result.message)
        assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.qddot))
        worst = float(np.abs(result.error).max())
        assert worst < MAX_ERROR, (name, worst)


# ----------------------------------------------------------- singular and unreachable targets
@dataclass(frozen=True)
class Line:
    """``x(t) = (c - d cos(w t), 0, 0)``: a back-and-forth along x with phi = 0 (planar task)."""

    c: float
    d: float
    period: float = 2.0

    @property
    def dim(self) -> int:
        return 3

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2 * math.pi / self.period
        t = np.asarray(t, dtype=float)
        zeros = np.zeros((t.size, 3))
        x, xd, xdd = zeros.copy(), zeros.copy(), zeros.copy()
        x[:, 0] = self.c - self.d * np.cos(w * t)
        xd[:, 0] = self.d * w * np.sin(w * t)
        xdd[:, 0] = self.d * w * w * np.cos(w * t)
        return x, xd, xdd


def _three_link_ik(x: float) -> np.ndarray:
    """Elbow-up joint angles of the 0.5 m three-link arm at ``(x, 0)`` with phi = 0 [rad]."""
    wrist = x - 0.5  # the last link lies along +x
    q2 = math.acos(np.clip((wrist**2 - 0.5) / 0.5, -1.0, 1.0))
    q1 = -q2 / 2
    return np.array([q1, q2, -q1 - q2])


THREE_LINK_REACH = 1.5  # [m]
SING_DT, SING_DURATION = 1e-3, 2.0  # [s]
#: Damping that starts when the smallest singular value of J falls below 0.1 m/rad, twice
#: the default threshold.
WIDE_DAMPING = aik_pin.DampedInverse(threshold=0.1, max_damping=0.05)
FIELDS = ("q", "qdot", "qddot", "x", "xdot", "error", "damping")


def laws_with(damping: aik_pin.DampedInverse | None) -> dict[str, aik_pin.Controller]:
    """:func:`laws` with a given damped inverse (``None``: the default)."""
    return {
        "tik": TIK(Kp=450.0, Kd=450.0, damping=damping),
        "sosmik": SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0, damping=damping),
        "csosm-aik": CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0, damping=damping),
        "clik": CLIK(K=50.0, damping=damping),
    }


@pytest.fixture(scope="module")
def three_link() -> aik_pin.Arm:
    return aik_pin.model.robots.three_link()


def _honest(result: aik_pin.TrackingResult) -> None:
    """Finite arrays, and ``success``/``message`` that agree with the data's length."""
    for field in FIELDS:
        assert np.all(np.isfinite(getattr(result, field))), field
    if result.success:
        assert result.message == "ok"
    elif result.message.startswith("unreachable: "):  # flagged beyond reach before the run
        assert result.unreachable.any()
        assert result.message.split("; ")[-1].startswith("diverged at t = ")
    else:
        assert result.message.startswith("diverged at t = ")


def _through_singularity(arm: aik_pin.Arm, law: aik_pin.Controller) -> aik_pin.TrackingResult:
    """x_d goes from 1.3 m to exactly the reach 1.5 m (q = 0, rank 2) at t = 1 s and back."""
    q0 = _three_link_ik(1.3)
    np.testing.assert_allclose(arm.task_pose(q0), [1.3, 0, 0], atol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # reachable: no reach warning
        return aik_pin.track(
            arm, Line(c=1.4, d=0.1), law, q0=q0, duration=SING_DURATION, dt=SING_DT
        )


@pytest.mark.parametrize("name", LAW_NAMES)
def test_through_the_stretched_singularity_results_are_finite(
    three_link: aik_pin.Arm, name: str
) -> None:
    result = _through_singularity(three_link, laws()[name])
    _honest(result)
    assert not result.unreachable.any()


@pytest.mark.parametrize("name", LAW_NAMES)
def test_through_the_stretched_singularity_with_damping(three_link: aik_pin.Arm, name: str) -> None:
    result = _through_singularity(three_link, laws_with(WIDE_DAMPING)[name])
    _honest(result)
    assert result.success
    assert result.damping[np.abs(result.t - 1.0) < 0.02].min() > 0.0  # engaged at q = 0
    assert result.damping[result.t < 0.5].max() == 0.0  # and not far from it
    assert np.abs(result.error).max() < 0.01  # [m, rad]; measured at most 3.6e-3 (SOSMIK)


@pytest.mark.parametrize("name", LAW_NAMES)
def test_default_damping_engages_at_the_stretched_singularity(
    three_link: aik_pin.Arm, name: str
) -> None:
    result = _through_singularity(three_link, laws()[name])
    assert result.damping.max() > 0.0 and result.success


@pytest.mark.parametrize("damped", [False, True], ids=["default-damping", "wide-damping"])
@pytest.mark.parametrize("name", LAW_NAMES)
def test_trajectory_partly_outside_the_workspace(
    three_link: aik_pin.Arm, name: str, damped: bool
) -> None:
    """x_d swings from 1.3 m to 1.7 m: beyond the 1.5 m reach for part of each period."""
    line = Line(c=1.5, d=0.2)
    law = laws_with(WIDE_DAMPING if damped else None)[name]
    with pytest.warns(RuntimeWarning, match="beyond the arm's reach"):
        result = aik_pin.track(
            three_link, line, law, q0=_three_link_ik(1.3), duration=SING_DURATION, dt=SING_DT
        )
    _honest(result)
    assert any("beyond the arm's reach" in w for w in result.warnings)
    x_d = line.sample(result.t)[0]
    beyond = np.hypot(x_d[:, 0], x_d[:, 1]) > THREE_LINK_REACH + 1e-9
    assert beyond.any() and not beyond.all()
    np.testing.assert_array_equal(result.unreachable, beyond)
    assert np.all(np.abs(result.x[:, 0]) <= THREE_LINK_REACH + 1e-9)  # the arm stays real
    gap = x_d[:, 0] - THREE_LINK_REACH
    assert np.abs(result.error[beyond, 0]).max() >= gap[beyond].max() - 1e-9
    if damped:
        assert result.success
        assert result.damping[beyond].max() > 0.0


# ----------------------------------------------------------------------------- divergence
def _two_link_case() -> tuple[aik_pin.Arm, aik_pin.trajectories.Circle, np.ndarray]:
    arm = aik_pin.model.robots.two_link()
    q0 = np.array([0.3, 1.2])
    x0 = arm.task_pose(q0)
    circle = aik_pin.trajectories.Circle(tuple(x0 - [0.01, 0.0]), 0.01, 2.0)
    return arm, circle, q0


def _no_nan(result: aik_pin.TrackingResult) -> None:
    for field in ("t", "q", "qdot", "qddot", "x", "x_d", "xdot", "error", "damping"):
        assert not np.any(np.isnan(getattr(result, field))), field


@pytest.mark.parametrize("name", LAW_NAMES)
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

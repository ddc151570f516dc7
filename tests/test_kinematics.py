"""Tests of the kinematics of :class:`aik_pin.Arm` (:mod:`aik_pin.model.arm`): Jacobians,
``Jdot qdot``, the task acceleration, copies, on the session arms and random chains.

Second opinions:

- central finite differences of the task pose (``pin.integrate`` for the perturbation); for
  the ``pose`` task the angular rows against the world angular velocity
  ``log3(R(q + h dq) R(q - h dq)^T) / (2 h)``;
- finite differences of ``J(q(t))`` along a smooth joint path, and a second central
  difference of the forward kinematics for ``xddot = J qddot + Jdot qdot``;
- the closed-form Jacobians of the paper, eqs. (42) and (48);
- Pinocchio's ``forwardKinematics`` for the pass the loops share.

Central differences with step ``H`` have truncation error ``O(H^2 |x'''|)`` and rounding
``O(eps / H)``; with ``H = 1e-6`` both are below 1e-9 for these arms, so the bounds below
(scaled by the arm's reach) leave two orders of margin.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from chain_helpers import CHAIN_SETTINGS, JOINT_TYPES, random_chain, random_configuration
from conftest import ARM_FIXTURES
from hypothesis import given
from hypothesis import strategies as st

from aik_pin import Arm, robots

N_CONFIGS = 10
H = 1e-6  # [rad] finite-difference step for first derivatives
JAC_ATOL = 1e-7  # per metre of reach [m/rad]; [rad/rad] on angular rows


def _random_q(arm: Arm, rng: np.random.Generator) -> np.ndarray:
    return arm.integrate(arm.neutral(), rng.uniform(-math.pi, math.pi, arm.nv))


def _fd_jacobian(arm: Arm, q: np.ndarray, h: float = H) -> np.ndarray:
    """Central differences of the task pose; world angular velocity for ``pose``."""
    cols = []
    for j in range(arm.nv):
        dq = np.zeros(arm.nv)
        dq[j] = h
        q_plus, q_minus = arm.integrate(q, dq), arm.integrate(q, -dq)
        p_plus, p_minus = arm.placement(q_plus), arm.placement(q_minus)
        col_full = np.concatenate(
            [
                (p_plus.translation - p_minus.translation) / (2 * h),
                pin.log3(p_plus.rotation @ p_minus.rotation.T) / (2 * h),
            ]
        )
        cols.append(col_full[list(arm.task.rows)])
    return np.array(cols).T


@pytest.mark.parametrize("arm_name", ARM_FIXTURES)
def test_jacobian_matches_finite_differences(arm_name: str, request: pytest.FixtureRequest):
    arm: Arm = request.getfixturevalue(arm_name)
    rng = np.random.default_rng(42)
    atol = JAC_ATOL * max(1.0, arm.reach())
    for _ in range(N_CONFIGS):
        q = _random_q(arm, rng)
        jac = arm.jacobian(q)
        assert jac.shape == (arm.task.dim, arm.nv)
        np.testing.assert_allclose(jac, _fd_jacobian(arm, q), atol=atol, rtol=0)


def test_planar_phi_row_is_derivative_of_task_angle(three_link: Arm):
    """The phi coordinate of the planar task (not only omega_z) differentiates to row 3."""
    rng = np.random.default_rng(3)
    for _ in range(N_CONFIGS):
        q = _random_q(three_link, rng)
        phi0 = three_link.task_pose(q)[2]
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = H
            up = three_link.task_pose(three_link.integrate(q, dq), phi0)[2]
            down = three_link.task_pose(three_link.integrate(q, -dq), phi0)[2]
            assert abs((up - down) / (2 * H) - three_link.jacobian(q)[2, j]) < 1e-8


# ----------------------------------------------------------------------- Jdot qdot
def _path(arm: Arm, q0: np.ndarray, amp: np.ndarray, w: float, t: float):
    """q(t) = q0 (+) amp sin(w t); returns q, qdot, qddot [rad, rad/s, rad/s^2]."""
    q = arm.integrate(q0, amp * math.sin(w * t))
    return q, amp * w * math.cos(w * t), -amp * w * w * math.sin(w * t)


@pytest.mark.parametrize("arm_name", ARM_FIXTURES)
def test_drift_is_time_derivative_of_jacobian_along_a_path(
    arm_name: str, request: pytest.FixtureRequest
):
    arm: Arm = request.getfixturevalue(arm_name)
    rng = np.random.default_rng(7)
    h = 1e-6  # [s]
    w = 2.0  # [rad/s]
    for _ in range(5):
        q0 = _random_q(arm, rng)
        amp = rng.uniform(-0.5, 0.5, arm.nv)
        t = rng.uniform(0, 3)
        q, v, _ = _path(arm, q0, amp, w, t)
        jac, drift = arm.jacobian_and_drift(q, v)
        np.testing.assert_allclose(jac, arm.jacobian(q), atol=1e-12)
        # d/dt [J(q(t))] at fixed qdot = v
        j_plus = arm.jacobian(_path(arm, q0, amp, w, t + h)[0])
        j_minus = arm.jacobian(_path(arm, q0, amp, w, t - h)[0])
        fd = (j_plus - j_minus) / (2 * h) @ v
        scale = max(1.0, arm.reach()) * (1 + float(np.linalg.norm(v)) ** 2)
        np.testing.assert_allclose(drift, fd, atol=1e-7 * scale, rtol=0)


@pytest.mark.parametrize("arm_name", ARM_FIXTURES)
def test_task_acceleration_matches_second_difference(arm_name: str, request: pytest.FixtureRequest):
    """``J qddot + Jdot qdot`` against FK twice differenced along q(t).

    Linear rows: ``(p(t+h) - 2 p(t) + p(t-h)) / h^2``. Angular rows: the central difference
    of the world angular velocity, itself a central log3 difference. Step ``h = 1e-4`` s:
    truncation ``~h^2 |p''''| / 12`` and rounding ``~eps |p| / h^2`` are both below 1e-7.
    """
    arm: Arm = request.getfixturevalue(arm_name)
    rng = np.random.default_rng(11)
    h, w = 1e-4, 2.0
    rows = list(arm.task.rows)
    for _ in range(5):
        q0 = _random_q(arm, rng)
        amp = rng.uniform(-0.5, 0.5, arm.nv)
        t = rng.uniform(0, 3)
        q, v, a = _path(arm, q0, amp, w, t)
        jac, drift = arm.jacobian_and_drift(q, v)
        xdd = jac @ a + drift

        def place(tt: float, q0: np.ndarray = q0, amp: np.ndarray = amp) -> pin.SE3:
            return arm.placement(_path(arm, q0, amp, w, tt)[0])

        p_lin = (
            place(t + h).translation - 2 * place(t).translation + place(t - h).translation
        ) / h**2

        def omega(tt: float, hh: float = 1e-6) -> np.ndarray:
            return pin.log3(place(tt + hh).rotation @ place(tt - hh).rotation.T) / (2 * hh)

        p_ang = (omega(t + h) - omega(t - h)) / (2 * h)
        full = np.concatenate([p_lin, p_ang])
        scale = max(1.0, arm.reach()) * (1 + float(np.linalg.norm(v)) ** 2)
        np.testing.assert_allclose(xdd, full[rows], atol=2e-6 * scale, rtol=0)


# ----------------------------------------------------------------------- closed forms
def test_three_link_jacobian_is_eq42(three_link: Arm):
    a1 = a2 = a3 = 0.5
    rng = np.random.default_rng(42)
    for _ in range(N_CONFIGS):
        q = rng.uniform(-math.pi, math.pi, 3)
        q1, q12, q123 = q[0], q[0] + q[1], q.sum()
        s1, s12, s123 = math.sin(q1), math.sin(q12), math.sin(q123)
        c1, c12, c123 = math.cos(q1), math.cos(q12), math.cos(q123)
        eq42 = np.array(
            [
                [-a1 * s1 - a2 * s12 - a3 * s123, -a2 * s12 - a3 * s123, -a3 * s123],
                [a1 * c1 + a2 * c12 + a3 * c123, a2 * c12 + a3 * c123, a3 * c123],
                [1.0, 1.0, 1.0],
            ]
        )
        np.testing.assert_allclose(three_link.jacobian(q), eq42, atol=1e-12)


def test_anthropomorphic_jacobian_is_eq48(anthropomorphic: Arm):
    a2 = a3 = 5.0
    rng = np.random.default_rng(42)
    for _ in range(N_CONFIGS):
        q = rng.uniform(-math.pi, math.pi, 3)
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        s2, c2 = math.sin(q[1]), math.cos(q[1])
        s23, c23 = math.sin(q[1] + q[2]), math.cos(q[1] + q[2])
        reach_xy = a2 * c2 + a3 * c23
        height = a2 * s2 + a3 * s23
        eq48 = np.array(
            [
                [-s1 * reach_xy, -c1 * height, -a3 * c1 * s23],
                [c1 * reach_xy, -s1 * height, -a3 * s1 * s23],
                [0.0, reach_xy, a3 * c23],
            ]
        )
        np.testing.assert_allclose(anthropomorphic.jacobian(q), eq48, atol=1e-11)


def test_paper_start_of_three_link(three_link: Arm):
    """q(0) = (pi, -pi/2, -pi/2) puts the tool at (0, 0.5) m with phi = 0 (section 4.1)."""
    from conftest import THREE_LINK_Q0

    np.testing.assert_allclose(three_link.task_pose(THREE_LINK_Q0), [0.0, 0.5, 0.0], atol=1e-12)


# ----------------------------------------------------------------------- copies
def test_copy_shares_nothing_mutable(three_link: Arm):
    original = three_link
    q = np.array([0.3, -0.4, 0.5])
    x_before = original.task_pose(q).copy()
    placement_before = original.model.jointPlacements[2].copy()
    clone = original.copy()
    assert clone.model is not original.model and clone.data is not original.data
    # mutate the clone's model: longer second link, and a shifted frame
    moved = pin.SE3(clone.model.jointPlacements[2])
    moved.translation = moved.translation + np.array([0.25, 0.0, 0.0])
    clone.model.jointPlacements[2] = moved
    clone.model.frames[clone.frame_id].placement.translation += np.array([0.1, 0.0, 0.0])
    clone.model.upperPositionLimit[:] = 0.123
    # the clone changed (so the test can see a change) ...
    assert not np.allclose(clone.task_pose(q), x_before)
    # ... the original did not
    assert original.model.jointPlacements[2].isApprox(placement_before)
    np.testing.assert_allclose(original.task_pose(q), x_before, atol=0)
    assert not np.any(original.model.upperPositionLimit == 0.123)
    # the data objects are separate: a kinematics pass on the clone leaves the original's
    clone.placement(np.zeros(3))
    assert np.allclose(
        original.data.oMf[original.frame_id].translation, x_before[:2].tolist() + [0]
    )


# ----------------------------------------------------------------------- the shared Pinocchio pass
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.mark.parametrize("arm_name", ["three-link", "ur5", "chain"])
def test_shared_pass_equals_forward_kinematics(arm_name: str) -> None:
    """``computeJointJacobiansTimeVariation`` gives the pose and twist of FK (q, v).

    Two Pinocchio algorithms, which may round differently: to 1e-13 of each signal's size.
    """
    if arm_name == "three-link":
        arm = robots.three_link()
    elif arm_name == "ur5":
        arm = robots.example("ur5")
    else:
        from aik_pin import load_arm
        from aik_pin.model.urdfgen import uniform_chain_urdf

        arm = load_arm(uniform_chain_urdf(7), task="position")
    model, fid = arm.model, arm.frame_id
    d_fk, d_jtv = model.createData(), model.createData()
    rng = np.random.default_rng(3)
    for q in robots.random_configurations(arm, 50, seed=3):
        v = rng.normal(size=model.nv)
        pin.forwardKinematics(model, d_fk, q, v)
        pin.computeJointJacobiansTimeVariation(model, d_jtv, q, v)
        m_fk = pin.updateFramePlacement(model, d_fk, fid)
        m_jtv = pin.updateFramePlacement(model, d_jtv, fid)
        pose_fk = m_fk.homogeneous
        scale = max(1.0, float(np.abs(pose_fk).max()))
        np.testing.assert_allclose(m_jtv.homogeneous, pose_fk, rtol=0, atol=1e-13 * scale)
        t_fk = pin.getFrameVelocity(model, d_fk, fid, LWA).vector
        t_jtv = pin.getFrameVelocity(model, d_jtv, fid, LWA).vector
        scale = max(1.0, float(np.abs(t_fk).max()))
        np.testing.assert_allclose(t_jtv, t_fk, rtol=0, atol=1e-13 * scale)


# ----------------------------------------------------------------------- random chains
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

"""Tests of :class:`aik_pin.DampedInverse` (:mod:`aik_pin.controllers.linalg`): singular and
least-squares solves, the fast solve, and the decision "no damping needed" on both paths.

``DampedInverse.solve_fast`` and the compiled ``_solve`` skip the singular values when the
trace of the computed ``(J J^T)^-1`` proves ``sigma_min >= threshold``. On a numerically
rank-deficient ``J`` that computed inverse is rounding noise, and its trace can be negative
or small: the decision must then fall to the singular values
(:func:`aik_pin.controllers.linalg.rules_out_damping`).

Second opinions: numpy's least squares, SciPy's null space and an SVD-damped solution from
numpy, for Jacobians of every rank; the planar task for the pose task on the planar arm.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import THREE_LINK_Q0
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import null_space

import aik_pin
from aik_pin import TIK, Arm, DampedInverse, track
from aik_pin import trajectories as tr
from aik_pin.model.tasks import get_task
from aik_pin.model.urdfgen import JointSpec, serial_chain_urdf
from aik_pin.sim import compiled
from aik_pin.trajectories import Circle

INVERSE = DampedInverse()  # threshold 0.05, max_damping 0.05
#: Singular values drawn for the random Jacobians: well-conditioned, damped (below the
#: threshold 0.05) and rank-deficient to rounding. None lies near the threshold, where
#: ``lambda(sigma_min)`` has an infinite slope.
SINGULAR_VALUES = [10.0, 1.0, 0.3, 0.1, 0.03, 1e-2, 1e-4, 1e-8, 1e-12, 1e-16, 0.0]
SETTINGS = settings(max_examples=300, deadline=None, derandomize=True, database=None)


def parallel_axis_arm() -> aik_pin.Arm:
    """Six revolute joints with parallel axes, tilted so that rounding reaches every row of
    ``J``: a position task whose ``J`` has rank 2 everywhere (rank 1 straight, at q = 0)."""
    joints = [
        JointSpec(
            "revolute", (0, 0, 1), (0.2 * (i > 0), 0, 0), (0.3, 0.5, 0.7) if i == 0 else (0, 0, 0)
        )
        for i in range(6)
    ]
    return aik_pin.load_arm(serial_chain_urdf("parallel6", joints, (0.2, 0, 0)), "ee", "position")


@pytest.mark.parametrize("path", ["0", "1"])
def test_tracker_damps_a_parallel_axis_arm_straight(
    monkeypatch: pytest.MonkeyPatch, path: str
) -> None:
    """From 1e-15 rad of the straight pose (rank 1) every tick damps fully, on both paths,
    with a finite command, though rounding there can fool the trace bound."""
    monkeypatch.setenv(compiled.SWITCH, path)
    arm = parallel_axis_arm()
    x0 = arm.task_pose(np.zeros(6))
    circle = Circle(tuple(x0 - [0.1, 0, 0]), 0.1, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    rng = np.random.default_rng(0)
    for _ in range(100):
        tracker = aik_pin.Tracker(arm, circle, TIK.matched(20.0), period=1e-3)
        q = 1e-15 * rng.normal(size=6)
        tracker.reset(q)
        assert tracker.loop is not None and (tracker.loop.compiled is not None) == (path == "1")
        cmd = tracker.step(0.0, q, np.zeros(6))
        assert cmd.damping_factor == pytest.approx(INVERSE.max_damping, rel=1e-9)
        assert np.all(np.isfinite(cmd.qddot)) and float(np.max(np.abs(cmd.qddot))) < 1e3


def _jacobian(seed: int, m: int, n: int, values: list[float]) -> np.ndarray:
    """``U diag(s) V^T`` with random orthogonal ``U``, ``V`` and the drawn ``s``."""
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.normal(size=(m, m)))
    v, _ = np.linalg.qr(rng.normal(size=(n, n)))
    k = min(m, n)
    s = np.zeros((m, n))
    s[range(k), range(k)] = sorted(values[:k], reverse=True)
    return u @ s @ v.T  # type: ignore[no-any-return]


def reference(
    jac: np.ndarray, rhs: np.ndarray, posture: np.ndarray | None
) -> tuple[np.ndarray, float, float]:
    """The damped solution from numpy's SVD, its ``lambda`` and the bound on ``|y|``.

    ``y = V diag(s / (s^2 + lambda^2)) U^T rhs + V diag(lambda^2 / (s^2 + lambda^2)) V^T p``
    (the null-space term only for ``n > m``), so
    ``|y| <= |rhs| max s / (s^2 + lambda^2) + |p|``.
    """
    m, n = jac.shape
    u, s, vt = np.linalg.svd(jac)
    k = s.size
    sigma_min = 0.0 if m > n else float(s[-1])
    t, lam_max = INVERSE.threshold, INVERSE.max_damping
    lam = lam_max * math.sqrt(1.0 - (sigma_min / t) ** 2) if sigma_min < t else 0.0
    gain = s / (s**2 + lam**2) if lam > 0 else 1.0 / s
    y = vt[:k].T @ (gain * (u[:, :k].T @ rhs))
    bound = float(np.linalg.norm(rhs) * gain.max())
    if posture is not None and n > m:
        keep = np.ones(n)
        keep[:k] = lam**2 / (s**2 + lam**2)
        y = y + vt.T @ (keep * (vt @ posture))
        bound += float(np.linalg.norm(posture))
    return y, lam, bound


def kernel_solve(
    jac: np.ndarray, rhs: np.ndarray, posture: np.ndarray | None
) -> tuple[np.ndarray, float]:
    """The compiled :func:`damped_solve_into` on ``J`` of shape (m, n), then Python's
    :meth:`solve` when it hands the system back (as :meth:`CompiledStep.finish_in_python`
    does)."""
    k = compiled.kernels()
    m, n = jac.shape
    redundant = m < n and posture is not None
    work, out = np.hstack([np.zeros((m, 1)), np.eye(m)]), np.zeros(n)
    post = posture if redundant else np.zeros(n)
    lam = k.damped_solve_into(
        jac, rhs, post, redundant, INVERSE.threshold, INVERSE.max_damping, work, out
    )
    if lam < 0.0:
        return INVERSE.solve(jac, rhs, posture if redundant else None)
    return out, float(lam)


SOLVERS = {
    "solve_fast": lambda jac, rhs, posture: INVERSE.solve_fast(jac, rhs, posture),
    "kernel": kernel_solve,
}


@pytest.mark.parametrize("solver", list(SOLVERS))
@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    m=st.integers(1, 6),
    n=st.integers(1, 8),
    values=st.lists(st.sampled_from(SINGULAR_VALUES), min_size=8, max_size=8),
)
def test_solve_equals_the_svd_damped_solution(
    solver: str, seed: int, m: int, n: int, values: list[float]
) -> None:
    jac = _jacobian(seed, m, n, values)
    rng = np.random.default_rng(seed + 1)
    rhs = rng.normal(size=m)
    posture = rng.normal(size=n) if n > m else None
    y, lam = SOLVERS[solver](jac, rhs, posture)
    y_ref, lam_ref, bound = reference(jac, rhs, posture)
    sigma_min = 0.0 if m > n else float(np.linalg.svd(jac, compute_uv=False)[-1])
    if sigma_min < 1e-6:  # singular, to the SVD's eyes: always damped
        assert lam > 0.0
    assert lam == pytest.approx(lam_ref, abs=1e-9)
    scale = bound + 1.0
    assert float(np.linalg.norm(y)) <= bound * (1.0 + 1e-9) + 1e-9 * scale
    np.testing.assert_allclose(y, y_ref, rtol=0.0, atol=1e-8 * scale)


def test_tilted_rank_deficient_jacobians_are_damped() -> None:
    """Two thousand rank-2 3x6 Jacobians of a tilted planar motion,
    whose computed ``(J J^T)^-1`` has a trace of either sign. Both paths damp every one."""
    arm = parallel_axis_arm()
    rng = np.random.default_rng(1)
    for _ in range(2000):
        jac = arm.jacobian(1e-15 * rng.normal(size=6))
        rhs, posture = rng.normal(size=3), rng.normal(size=6)
        for solve in SOLVERS.values():
            y, lam = solve(jac, rhs, posture)
            assert lam > 0.0
            assert float(np.linalg.norm(y)) <= np.linalg.norm(rhs) / (2 * lam) + np.linalg.norm(
                posture
            ) * (1 + 1e-9)


EDGES = [math.nan, math.inf, -math.inf, -1e300, -7.3e16, -1.0, 0.0, 1e-300, 1.0, 399.0]
EDGES += [400.0, 400.0000001, 1e16, 1e300]


def test_the_kernel_compiles_the_python_rule() -> None:
    """The kernel runs :func:`rules_out_damping` compiled (one implementation), with the
    same answers on every edge, and an edit of the rule renews the kernels' cache."""
    from aik_pin.controllers.linalg import rules_out_damping

    k = compiled.kernels()
    for trace in EDGES:
        for norm2 in [0.0, *EDGES]:
            for threshold in (0.0, 0.05, 1.0):
                assert k.rules_out_damping(trace, norm2, threshold) == rules_out_damping(
                    trace, norm2, threshold
                ), (trace, norm2, threshold)
    assert not rules_out_damping(-7.3e16, 0.0, 0.05)
    assert not rules_out_damping(math.nan, 0.0, 0.05)
    assert not rules_out_damping(10.0, 1e34, 0.05)  # huge entries cancelling in the trace
    assert rules_out_damping(10.0, 50.0, 0.05)
    assert k.rules_out_damping.py_func.__code__ is rules_out_damping.__code__
    assert rules_out_damping in k.SHARED


# ----------------------------------------------------------------------- the fast solve
@pytest.mark.parametrize(("m", "n"), [(3, 3), (3, 6), (2, 7), (6, 3)])
@pytest.mark.parametrize("scale", [1.0, 1e-3])
def test_solve_fast_equals_solve(m: int, n: int, scale: float) -> None:
    """Undamped (scale 1) and damped (scale 1e-3: below the threshold) cases."""
    rng = np.random.default_rng(m * 10 + n)
    inverse = DampedInverse(threshold=0.02, max_damping=0.05)
    for _ in range(20):
        jac, rhs = scale * rng.normal(size=(m, n)), rng.normal(size=m)
        posture = rng.normal(size=n) if n > m else None
        y_fast, lam_fast = inverse.solve_fast(jac, rhs, posture)
        y, lam = inverse.solve(jac, rhs, posture)
        assert lam_fast == pytest.approx(lam, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(y_fast, y, rtol=1e-9, atol=1e-9 * np.abs(y).max())


# ------------------------------------------------------- singular and least-squares solves
INTEGRATORS = ("semi-implicit-euler", "rk4")
UNDAMPED = DampedInverse(0.05, 0.0)


def test_undamped_singular_square_solve_is_least_squares():
    jac = np.array([[0.0, 0.0], [2.5, 1.3]])  # two-link arm stretched out: rank 1
    rhs = np.array([0.3, -0.7])
    expected = np.linalg.lstsq(jac, rhs, rcond=None)[0]
    for solve in (UNDAMPED.solve, UNDAMPED.solve_fast, DampedInverse(0.0, 0.05).solve):
        y, lam = solve(jac, rhs)
        np.testing.assert_allclose(y, expected, rtol=1e-12, atol=1e-14)
        assert lam == 0.0


@pytest.mark.parametrize("inverse", [UNDAMPED, DampedInverse(0.0, 0.0)])
def test_more_rows_than_joints_without_damping_is_least_squares(inverse: DampedInverse):
    rng = np.random.default_rng(7)
    jac, rhs = rng.normal(size=(6, 3)), rng.normal(size=6)
    expected = np.linalg.lstsq(jac, rhs, rcond=None)[0]
    for solve in (inverse.solve, inverse.solve_fast):
        y, lam = solve(jac, rhs, rng.normal(size=3))  # full column rank: no null space
        np.testing.assert_allclose(y, expected, rtol=1e-10, atol=1e-12)
        assert lam == 0.0


def test_singular_wide_solve_keeps_the_null_space_term():
    rng = np.random.default_rng(11)
    row = rng.normal(size=3)
    jac = np.vstack([row, 2.0 * row])  # 2 x 3 of rank 1: J J^T is singular
    rhs, posture = rng.normal(size=2), rng.normal(size=3)
    y, _ = UNDAMPED.solve(jac, rhs, posture)
    # J y is the projection of rhs on the range of J (least squares) ...
    np.testing.assert_allclose(jac @ y, jac @ np.linalg.lstsq(jac, rhs, rcond=None)[0], atol=1e-12)
    # ... and y differs from the posture only in the row space of J
    np.testing.assert_allclose(null_space(jac).T @ (y - posture), 0.0, atol=1e-12)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_undamped_two_link_at_its_singularity_does_not_raise(integrator: str):
    arm = aik_pin.model.robots.two_link()
    result = track(
        arm,
        tr.Circle(center=(2.4, 0.1), radius=0.05, period=2.0),
        TIK(100, 20, inverse=UNDAMPED),
        q0=(0.0, 0.0),
        duration=0.5,
        dt=1e-3,
        integrator=integrator,
    )
    for name in ("q", "qdot", "qddot", "x", "error", "damping_factor"):
        assert np.all(np.isfinite(getattr(result, name))), name


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_undamped_pose_task_on_the_planar_arm_equals_the_planar_task(integrator: str):
    """The pose task's out-of-plane rows of J are zero; least squares drops them exactly."""
    three = aik_pin.model.robots.three_link()
    pose = Arm(three.model, three.frame, get_task("pose"))
    circle: dict[str, Any] = dict(radius=0.05, period=2.0)
    spatial = tr.Circle(center=(0.05, 0.5, 0.0), u=(-1, 0, 0), v=(0, 1, 0), **circle)
    planar = tr.Stacked(
        (tr.Circle(center=(0.05, 0.5), u=(-1, 0), v=(0, 1), **circle), tr.Sinusoid())
    )
    run: dict[str, Any] = dict(q0=THREE_LINK_Q0, duration=0.5, dt=1e-3, integrator=integrator)
    r_pose = track(pose, tr.PoseTrajectory(spatial), TIK(100, 20, inverse=UNDAMPED), **run)
    r_planar = track(three, planar, TIK(100, 20, inverse=UNDAMPED), **run)
    assert r_pose.success and r_planar.success
    np.testing.assert_allclose(r_pose.q, r_planar.q, atol=1e-12)
    np.testing.assert_allclose(r_pose.error[:, [0, 1, 5]], r_planar.error, atol=1e-12)

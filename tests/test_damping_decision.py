"""The damped inverse's decision "no damping needed", on both paths.

``DampedInverse.solve_fast`` and the compiled ``_solve`` skip the singular values when the
trace of the computed ``(J J^T)^-1`` proves ``sigma_min >= threshold``. On a numerically
rank-deficient ``J`` that computed inverse is rounding noise, and its trace can be negative
or small: the decision must then fall to the singular values
(:func:`aik_pin.controllers.linalg.rules_out_damping`). Checked against an independent
damped solution from numpy's SVD, for Jacobians of every rank.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import aik_pin
from aik_pin import TIK, DampedInverse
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
    """On main about a third of these ticks came back undamped (damping = 0)."""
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
        assert cmd.damping == pytest.approx(INVERSE.max_damping, rel=1e-9)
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
    """The compiled ``_solve`` on ``J`` of shape (m, n), then Python's :meth:`solve` when it
    hands the system back (as :meth:`CompiledStep.finish_in_python` does)."""
    k = compiled.kernels()
    m, n = jac.shape
    redundant = m < n
    oy, oc, opo, olam, ow = 0, m, m + n, m + 2 * n, m + 2 * n + 1
    buf = np.zeros(ow + m * (2 * m + 1))
    buf[oy : oy + m] = rhs
    if posture is not None:
        buf[opo : opo + n] = posture
    par = np.zeros((4, max(k.N_INTS + 2 * m, 7)))
    par[0, k.I_OLAM] = olam
    par[0, k.I_ROWS + m : k.I_ROWS + 2 * m] = range(m)
    par[1, k.F_THRESHOLD], par[1, k.F_MAX_DAMPING] = INVERSE.threshold, INVERSE.max_damping
    code = k._solve(par, buf, jac, 0, m, n, oy, oc, opo, ow, k.I_ROWS + m, redundant)
    if code == k.SOLVE_IN_PYTHON:
        return INVERSE.solve(jac, rhs, posture if redundant else None)
    assert code == k.OK
    return buf[oc : oc + n].copy(), float(buf[olam])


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
    """The issue's case by the thousand: rank-2 3x6 Jacobians of a tilted planar motion,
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
    assert k.rules_out_damping.py_func is rules_out_damping
    assert rules_out_damping in k.SHARED

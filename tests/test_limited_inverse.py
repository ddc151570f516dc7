"""Tests of :class:`LimitedInverse` (:mod:`aik_pin.controllers.limited`), the limited solve.

Second opinions: closed forms, an independent bounded least-squares solver, the KKT
conditions, and a braking simulation for the viability bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

from aik_pin import DampedInverse, InvalidInput, JointLimits
from aik_pin.controllers import LimitedInverse
from aik_pin.controllers.antiwindup import freeze_windup
from aik_pin.controllers.limited import CONFIGURATION_GAIN

H = 1e-3  # control period [s]
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _limits(n: int, lower: float = -1.0, upper: float = 1.0, vel: float = 2.0, acc: float = 10.0):
    return JointLimits(np.full(n, lower), np.full(n, upper), np.full(n, vel), np.full(n, acc))


def _mu2(inv: LimitedInverse, jac: np.ndarray) -> float:
    return inv.regularization * (float(np.vdot(jac, jac)) / jac.shape[1] + 1e-12)


# ----------------------------------------------------------------------- closed forms
def test_one_joint_at_its_upper_limit_is_held() -> None:
    """q = upper, qdot = 0: the only admissible acceleration toward the bound is 0."""
    inv = LimitedInverse(_limits(1), order=2)
    y, lam, active = inv.solve(np.array([[0.5]]), np.array([2.0]), None, [1.0], [0.0], H)
    assert y[0] == 0.0 and lam == 0.0 and active.tolist() == [True]
    # away from the bound the command is the plain inverse, 2 / 0.5
    y, _, active = inv.solve(np.array([[0.5]]), np.array([2.0]), None, [0.0], [0.0], H)
    assert y[0] == pytest.approx(4.0, abs=1e-12) and not active.any()
    # pulled away from the bound: free
    y, _, active = inv.solve(np.array([[0.5]]), np.array([-2.0]), None, [1.0], [0.0], H)
    assert y[0] == pytest.approx(-4.0, abs=1e-12) and not active.any()


def test_decoupled_square_task_projects_each_joint() -> None:
    """Diagonal J: the QP separates, each joint's command is its own projection."""
    inv = LimitedInverse(_limits(3, acc=5.0), order=2)
    jac = np.diag([1.0, 2.0, 0.5])
    rhs = np.array([20.0, -3.0, -10.0])  # y* = (20, -1.5, -20)
    y, _, active = inv.solve(jac, rhs, None, np.zeros(3), np.zeros(3), H)
    np.testing.assert_allclose(y, [5.0, -1.5, -5.0], atol=1e-12)
    assert active.tolist() == [True, False, True]


def test_redundant_arm_keeps_the_task_while_a_joint_saturates() -> None:
    """J = [1 1]: joint 1 capped at b, joint 2 takes the rest of the task.

    Closed form of min (y1 + y2 - r)^2 + mu^2 |y - y*|^2 with y1 = b:
    y2 = (r - b + mu^2 y2*) / (1 + mu^2).
    """
    limits = JointLimits([-1.0, -1.0], [1.0, 1.0], [2.0, 2.0], [1.0, 50.0])
    inv = LimitedInverse(limits, order=2)
    jac, r = np.array([[1.0, 1.0]]), 6.0
    y, _, active = inv.solve(jac, np.array([r]), None, np.zeros(2), np.zeros(2), H)
    mu2 = _mu2(inv, jac)
    assert y[0] == 1.0 and active.tolist() == [True, False]
    assert y[1] == pytest.approx((r - 1.0 + mu2 * 3.0) / (1 + mu2), rel=1e-12)
    assert abs(y.sum() - r) < 1e-5  # the task is exact up to the small posture weight


def test_damped_cost_is_the_damped_least_squares_one() -> None:
    """With damping on, the QP's cost is |J y - rhs|^2 + lambda^2 |y - p|^2 exactly."""
    damping = DampedInverse(threshold=10.0, max_damping=0.3)  # always damps here
    limits = JointLimits(-np.ones(3), np.ones(3), np.full(3, 5.0), np.array([0.5, 50.0, 50.0]))
    inv = LimitedInverse(limits, order=2, inverse=damping)
    rng = np.random.default_rng(3)
    jac, rhs, p = rng.normal(size=(2, 3)), np.array([3.0, -2.0]), rng.normal(size=3)
    y, lam, _ = inv.solve(jac, rhs, p, np.zeros(3), np.zeros(3), H)
    assert lam > 0.0
    a = np.vstack([jac, lam * np.eye(3)])
    b = np.concatenate([rhs, lam * p])
    lo, hi = inv.bounds(np.zeros(3), np.zeros(3), H)
    ref = lsq_linear(a, b, bounds=(lo, hi), method="bvls", tol=1e-14)
    np.testing.assert_allclose(y, ref.x, atol=1e-9)


# ----------------------------------------------------------------------- no bound active
@SETTINGS
@given(st.integers(0, 10_000), st.integers(1, 4), st.integers(0, 3))
def test_no_active_bound_equals_the_damped_inverse(seed: int, m: int, extra: int) -> None:
    rng = np.random.default_rng(seed)
    n = m + extra
    jac, rhs = rng.normal(size=(m, n)), rng.normal(size=m)
    posture = rng.normal(size=n) if extra else None
    inv = LimitedInverse(_limits(n, -10.0, 10.0, 1e6, 1e9), order=2)
    y, lam, active = inv.solve(jac, rhs, posture, np.zeros(n), np.zeros(n), H)
    ref, ref_lam = DampedInverse().solve(jac, rhs, posture)
    np.testing.assert_allclose(y, ref, atol=1e-9, rtol=1e-9)
    assert lam == pytest.approx(ref_lam, abs=1e-12) and not active.any()


# ----------------------------------------------------------------------- KKT, second opinion
@SETTINGS
@given(st.integers(0, 10_000), st.integers(1, 3), st.integers(0, 4), st.sampled_from([1, 2]))
def test_kkt_and_bounded_least_squares(seed: int, m: int, extra: int, order: int) -> None:
    """Random tasks with tight bounds: the solution is feasible, satisfies the KKT
    conditions of the documented cost, and agrees with SciPy's BVLS."""
    rng = np.random.default_rng(seed)
    n = m + extra
    jac = rng.normal(size=(m, n))
    rhs = rng.normal(scale=20.0, size=m)
    posture = rng.normal(size=n) if extra else None
    lower = -rng.uniform(0.2, 2.0, n)
    upper = rng.uniform(0.2, 2.0, n)
    limits = JointLimits(lower, upper, rng.uniform(0.5, 3.0, n), rng.uniform(1.0, 20.0, n))
    q = rng.uniform(lower * 0.9, upper * 0.9)
    qdot = rng.uniform(-0.3, 0.3, n)
    inv = LimitedInverse(limits, order=order)
    lo, hi = inv.bounds(q, qdot, H)
    assert np.all(lo <= hi)
    y, lam, active = inv.solve(jac, rhs, posture, q, qdot, H)
    y_star, _ = DampedInverse().solve(jac, rhs, posture)
    scale = 1.0 + np.abs(y)
    assert np.all(y >= lo - 1e-12 * scale) and np.all(y <= hi + 1e-12 * scale)
    if np.all((y_star >= lo) & (y_star <= hi)):
        np.testing.assert_allclose(y, y_star, atol=1e-9)
        return
    mu2 = lam**2 if lam > 0 else _mu2(inv, jac)
    hess = jac.T @ jac + mu2 * np.eye(n)
    grad = hess @ (y - y_star)
    gtol = 1e-7 * (1.0 + np.abs(hess).max() * np.abs(y - y_star).max())
    at_hi, at_lo = np.isclose(y, hi, rtol=0, atol=1e-10), np.isclose(y, lo, rtol=0, atol=1e-10)
    free = ~(at_hi | at_lo)
    assert np.all(np.abs(grad[free]) <= gtol)  # stationarity where no bound holds
    assert np.all(grad[at_hi & ~at_lo] <= gtol)  # multipliers of active bounds >= 0
    assert np.all(grad[at_lo & ~at_hi] >= -gtol)
    assert np.array_equal(active, ~free)
    chol = np.linalg.cholesky(hess).T
    ref = lsq_linear(chol, chol @ y_star, bounds=(lo, hi), method="bvls", tol=1e-14)
    cost = lambda v: 0.5 * (v - y_star) @ hess @ (v - y_star)  # noqa: E731
    assert cost(y) <= cost(ref.x) * (1 + 1e-9) + 1e-12


# ----------------------------------------------------------------------- the bounds
def test_viability_bound_is_the_root_of_the_stopping_condition() -> None:
    """Upper bound: the next velocity w solves w^2 + 2 a h w - 2 a d = 0 (numpy's roots)."""
    a, d, v = 8.0, 0.05, 0.4
    limits = JointLimits([-1.0], [1.0], [10.0], [a])
    lo, hi = LimitedInverse(limits, order=2).bounds(np.array([1.0 - d]), np.array([v]), H)
    w = max(np.roots([1.0, 2 * a * H, -2 * a * d]).real)
    assert hi[0] == pytest.approx((w - v) / H, rel=1e-10) or hi[0] == a
    assert lo[0] == -a


@SETTINGS
@given(st.integers(0, 10_000), st.sampled_from([1e-3, 1e-2, 0.05]))
@pytest.mark.slow
def test_bounds_are_recursively_feasible(seed: int, h: float) -> None:
    """Any command inside the box, step after step, keeps q and qdot within the limits
    and the box non-empty; braking at the end stops before the bound."""
    rng = np.random.default_rng(seed)
    n = 3
    lower, upper = -rng.uniform(0.1, 2.0, n), rng.uniform(0.1, 2.0, n)
    vel, acc = rng.uniform(0.2, 3.0, n), rng.uniform(0.5, 30.0, n)
    limits = JointLimits(lower, upper, vel, acc)
    inv = LimitedInverse(limits, order=2)
    q, qdot = np.zeros(n), np.zeros(n)
    for _ in range(400):
        lo, hi = inv.bounds(q, qdot, h)
        assert np.all(lo <= hi) and np.all(lo >= -acc) and np.all(hi <= acc)
        pick = rng.choice([0.0, 1.0, rng.uniform()], size=n)  # often on a bound
        qddot = lo + pick * (hi - lo)
        qdot = qdot + h * qddot
        q = q + h * qdot
        tol = 1e-12 * (1 + np.abs(upper) + np.abs(lower))
        assert np.all(q <= upper + tol) and np.all(q >= lower - tol)
        assert np.all(np.abs(qdot) <= vel * (1 + 1e-12))


def test_velocity_level_bounds_are_the_configuration_and_velocity_limits() -> None:
    limits = JointLimits([-1.0, -1.0], [1.0, 1.0], [0.5, 50.0], [1.0, 1.0])
    q = np.array([0.9, -0.99])
    lo, hi = LimitedInverse(limits, order=1).bounds(q, np.zeros(2), H)
    g = CONFIGURATION_GAIN
    np.testing.assert_allclose(lo, [-0.5, -g * 0.01 / H], rtol=1e-12)
    np.testing.assert_allclose(hi, [0.5, min(50.0, g * 1.99 / H)], rtol=1e-12)


def test_margin_and_no_period_and_continuous_joints() -> None:
    limits = JointLimits(
        [-1.0, -math.inf],
        [1.0, math.inf],
        [2.0, 2.0],
        [10.0, 10.0],
        margin=0.1,
        q_index=(0, 1),
        continuous=(False, True),
    )
    inv = LimitedInverse(limits, order=2)
    q = np.array([0.9, 1.0, 0.0])  # joint 1 at upper - margin; joint 2 at angle 0 (cos, sin)
    lo, hi = inv.bounds(q, np.zeros(2), H)
    assert hi[0] == 0.0 and lo[1] == -10.0 and hi[1] == 10.0
    lo, hi = inv.bounds(q, np.zeros(2), 0.0)  # first tick: only the acceleration bound
    np.testing.assert_array_equal(hi, [10.0, 10.0])


def test_state_beyond_a_bound_brakes_within_the_acceleration_bound() -> None:
    inv = LimitedInverse(_limits(1, acc=4.0), order=2)
    y, _, active = inv.solve(np.eye(1), np.array([1.0]), None, [1.2], [1.5], H)
    assert np.isfinite(y).all() and y[0] == -4.0 and active.all()


def test_nonfinite_input_passes_through_for_the_loop_to_stop() -> None:
    inv = LimitedInverse(_limits(2), order=2)
    y, _, active = inv.solve(np.full((1, 2), np.nan), np.ones(1), None, np.zeros(2), np.zeros(2), H)
    assert not np.isfinite(y).any() and not active.any()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"order": 3}, "order 1 or 2"),
        ({"order": 2, "regularization": 0.0}, "regularization"),
        ({"order": 1, "configuration_gain": 1.5}, "configuration_gain"),
    ],
)
def test_constructor_checks(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidInput, match=match):
        LimitedInverse(_limits(1), **kwargs)
    with pytest.raises(InvalidInput, match="JointLimits"):
        LimitedInverse("limits", 2)  # type: ignore[arg-type]


# ----------------------------------------------------------------------- anti-windup
def test_freeze_windup_stops_the_states_only_on_held_axes() -> None:
    rates = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    rhs = np.array([10.0, 0.5, -3.0])
    same = freeze_windup(rates, rhs, rhs + 1e-6)  # redundancy absorbed the limit
    np.testing.assert_array_equal(same, rates)
    held = freeze_windup(rates, rhs, np.array([4.0, 0.5, -3.0]))
    np.testing.assert_array_equal(held, [[0.0, 2.0, 3.0], [0.0, 5.0, 6.0]])
    assert rates[0, 0] == 1.0  # the input is not modified


@SETTINGS
@given(st.integers(0, 10_000), st.sampled_from([1, 2]))
@pytest.mark.slow
def test_clearing_steps_ahead_changes_no_command(seed: int, order: int) -> None:
    """A closed loop of random tasks: the solver that clears steps ahead returns exactly
    the commands of the one that forms the box every step."""
    rng = np.random.default_rng(seed)
    n, m, h = 4, 2, 1e-3
    limits = JointLimits(
        -rng.uniform(0.05, 0.5, n),
        rng.uniform(0.05, 0.5, n),
        rng.uniform(0.2, 2, n),
        rng.uniform(2, 30, n),
    )
    fast, full = LimitedInverse(limits, order), LimitedInverse(limits, order, lookahead=0)
    q, qdot = np.zeros(n), np.zeros(n)
    jac = rng.normal(size=(m, n))
    direction = rng.normal(size=m)
    for k in range(600):
        rhs = direction * (3.0 * math.sin(0.01 * k)) + rng.normal(scale=0.05, size=m)
        a, _, act_a = fast.solve(jac, rhs, -qdot, q, qdot, h)
        b, _, act_b = full.solve(jac, rhs, -qdot, q, qdot, h)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(act_a, act_b)
        qdot = qdot + h * a if order == 2 else a
        q = q + h * qdot
    assert fast._cleared_h == h  # it did clear steps ahead at some point

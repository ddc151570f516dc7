"""Second-opinion tests of the prioritized solve (:mod:`aik_pin.ik.hierarchy`), the one-shot
:func:`aik_pin.solve` and the multi-task loop :func:`aik_pin.track_tasks`.

References written here:

- the projection with explicit null-space projectors: ``N_k = Z Z^T`` with ``Z =
  scipy.linalg.null_space`` of every row above, the level's step ``(A_k N)^# (b_k - A_k y)``
  with ``np.linalg.pinv`` undamped, ``(A N)^T ((A N)(A N)^T + lambda^2 I)^-1`` damped;
- the limited levels as lexicographic QPs solved by ``scipy.optimize`` (``lsq_linear`` for a
  box, SLSQP for general rows and for the lower level, constrained to keep the upper
  level's ``A_1 y``);
- the single-task loop :func:`aik_pin.track`, whose null-space posture term is the
  multi-task loop's lower-priority :class:`~aik_pin.PostureTask` under TIK.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import null_space
from scipy.optimize import lsq_linear, minimize

import aik_pin
from aik_pin import (
    CLIK,
    CSOSMAIK,
    SOSMIK,
    TIK,
    DampedInverse,
    FrameTask,
    JointLimits,
    PostureTask,
    Snapshot,
)
from aik_pin import trajectories as tr
from aik_pin.ik import hierarchy
from aik_pin.limits import joint_limits

RCOND = 1e-9
UR5_Q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


# ----------------------------------------------------------------- the reference projection


def _projection(a, b, starts, threshold, max_damping):
    """``prioritized_projection`` with one damping rule for every level."""
    levels = starts.size - 1
    return hierarchy.prioritized_projection(
        a,
        b,
        starts,
        np.full(levels, float(threshold)),
        np.full(levels, float(max_damping)),
        np.zeros(levels),
    )


def _damping(sigma_min: float, threshold: float, max_damping: float) -> float:
    if max_damping <= 0.0 or sigma_min >= threshold:
        return 0.0
    return max_damping * math.sqrt(1.0 - (sigma_min / threshold) ** 2)


def _reference_projection(
    levels: list[tuple[np.ndarray, np.ndarray]], threshold: float, max_damping: float
) -> tuple[np.ndarray, float]:
    nv = levels[0][0].shape[1]
    y, lam_max = np.zeros(nv), 0.0
    for k, (a, b) in enumerate(levels):
        if k == 0:
            proj = np.eye(nv)
        else:
            z = null_space(np.vstack([lv[0] for lv in levels[:k]]), rcond=RCOND)
            proj = z @ z.T
        an = a @ proj
        s = np.linalg.svd(an, compute_uv=False)
        if s.size == 0 or s[0] <= 0.0 or np.all(s <= RCOND * s[0]):
            continue
        lam = _damping(float(s[s > RCOND * s[0]].min()), threshold, max_damping)
        lam_max = max(lam_max, lam)
        if lam == 0.0:
            step = np.linalg.pinv(an, rcond=RCOND)
        else:
            step = an.T @ np.linalg.inv(an @ an.T + lam**2 * np.eye(a.shape[0]))
        y = y + step @ (b - a @ y)
    return y, lam_max


def _stack(levels: list[tuple[np.ndarray, np.ndarray]]):
    a = np.vstack([lv[0] for lv in levels])
    b = np.concatenate([lv[1] for lv in levels])
    starts = np.cumsum([0] + [lv[0].shape[0] for lv in levels]).astype(np.intp)
    return a, b, starts


def _random_levels(rng: np.random.Generator, sizes: list[int], nv: int, scales=None):
    scales = scales or [1.0] * len(sizes)
    return [
        (s * rng.normal(size=(m, nv)), rng.normal(0.0, 2.0, m))
        for m, s in zip(sizes, scales, strict=True)
    ]


STACKS = {
    "3-2-4 on 7": ([3, 2, 4], None),
    "2-2-2-1 on 7": ([2, 2, 2, 1], None),
    "6-3 on 7 (one free dof below)": ([6, 3], None),
    "7-3 on 7 (nothing left below)": ([7, 3], None),
    "ill-conditioned middle level": ([3, 3, 2], [1.0, 0.02, 1.0]),
}


@pytest.mark.parametrize("damped", [False, True])
@pytest.mark.parametrize("name", sorted(STACKS))
def test_projection_matches_explicit_null_space_projectors(name: str, damped: bool):
    sizes, scales = STACKS[name]
    rng = np.random.default_rng(sum(sizes) * 31 + len(name))
    threshold, max_damping = (0.5, 0.1) if damped else (0.5, 0.0)
    for _ in range(5):
        levels = _random_levels(rng, sizes, 7, scales)
        a, b, starts = _stack(levels)
        y, lam = _projection(a, b, starts, threshold, max_damping)
        y_ref, lam_ref = _reference_projection(levels, threshold, max_damping)
        np.testing.assert_allclose(y, y_ref, atol=1e-9 * (1 + np.abs(y_ref).max()))
        assert lam.max() == pytest.approx(lam_ref, abs=1e-12)
        if damped and name.startswith("ill"):
            assert lam.max() > 0.0  # the damping was exercised


def test_projection_with_a_rank_deficient_level():
    """Level 2 repeats a combination of level 1's rows (a direction already used) and adds
    one new row: only the new row acts, and the repeated one is structural, not damped."""
    rng = np.random.default_rng(1)
    a1 = rng.normal(size=(3, 7))
    a2 = np.vstack([a1[0] + 2 * a1[2], rng.normal(size=7)])
    levels = [
        (a1, rng.normal(size=3)),
        (a2, rng.normal(size=2)),
        (rng.normal(size=(4, 7)), np.ones(4)),
    ]
    a, b, starts = _stack(levels)
    for max_damping in (0.0, 0.1):
        y, lam = _projection(a, b, starts, 0.05, max_damping)
        y_ref, lam_ref = _reference_projection(levels, 0.05, max_damping)
        np.testing.assert_allclose(y, y_ref, atol=1e-9)
        assert lam.max() == lam_ref == 0.0
        np.testing.assert_allclose(a1 @ y, levels[0][1], atol=1e-12)


@pytest.mark.parametrize("max_damping", [0.0, 0.2])
def test_a_top_level_met_exactly_stays_met_whatever_below(max_damping: float):
    rng = np.random.default_rng(2)
    for _ in range(20):
        top = (rng.normal(size=(3, 7)) + 3 * np.eye(3, 7), rng.normal(size=3))
        below = [(rng.normal(size=(m, 7)) * 0.05, rng.normal(0.0, 1e3, m)) for m in (4, 5)]
        a, b, starts = _stack([top, *below])
        y, lam = _projection(a, b, starts, 0.5, max_damping)
        assert (lam.max() > 0.0) == (max_damping > 0.0)  # the lower levels were damped
        scale = np.abs(top[0]).max() * np.abs(y).max()
        np.testing.assert_allclose(top[0] @ y, top[1], atol=1e-13 * scale)


def test_weights_within_a_level_are_the_weighted_least_squares():
    """Two tasks of one priority through :func:`aik_pin.solve`: the command is the
    ``lstsq`` solution of ``sqrt(W) [J_1; J_2] y = sqrt(W) [rhs_1; rhs_2]``, with ``rhs =
    K e`` of an error computed here."""
    arm = aik_pin.robots.example("ur5")
    model = arm.model
    rng = np.random.default_rng(3)
    q = UR5_Q0 + rng.normal(0.0, 0.2, 6)
    snap = Snapshot(model).update(q, np.zeros(6))
    p_d = arm.placement(q).translation + np.array([0.05, -0.02, 0.03])
    q_rest = UR5_Q0.copy()
    w_pos, w_post = np.array([1.0, 4.0, 9.0]), np.array([0.1, 0.1, 0.2, 0.3, 0.5, 0.7])
    tasks = [
        FrameTask("tool0", "position", position=p_d, weight=w_pos),
        PostureTask(q_rest, weight=w_post, name="rest"),
    ]
    gain = 5.0
    law = CLIK(K=gain, inverse=DampedInverse(threshold=0.05, max_damping=0.0))
    res = aik_pin.solve(snap, tasks, law=law)
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId("tool0")
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    rhs_pos = gain * (p_d - data.oMf[fid].translation)
    rhs_post = gain * (q_rest - q)
    np.testing.assert_allclose(res.rhs[res.rows[0]], rhs_pos, atol=1e-12)
    np.testing.assert_allclose(res.rhs[res.rows[1]], rhs_post, atol=1e-12)
    sw = np.sqrt(np.concatenate([w_pos, w_post]))
    big_a = sw[:, None] * np.vstack([jac, np.eye(6)])
    y_ref = np.linalg.lstsq(big_a, sw * np.concatenate([rhs_pos, rhs_post]), rcond=None)[0]
    np.testing.assert_allclose(res.command, y_ref, atol=1e-10 * (1 + np.abs(y_ref).max()))
    # and the weights matter: equal weights give another command
    even = aik_pin.solve(
        snap, [FrameTask("tool0", position=p_d), PostureTask(q_rest, name="rest")], law=law
    )
    assert np.abs(even.command - res.command).max() > 1e-3


# ----------------------------------------------------------------- the limited cascade
def _general(g: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    return SimpleNamespace(matrix=g, lower=lo, upper=hi)


def test_cascade_equals_the_projection_when_nothing_binds():
    rng = np.random.default_rng(4)
    for sizes in ([3, 2, 4], [2, 5], [6, 3]):
        levels = _random_levels(rng, sizes, 7)
        a, b, starts = _stack(levels)
        y_star, lam = _projection(a, b, starts, 0.05, 0.0)
        box = (np.full(7, -1e3), np.full(7, 1e3))
        rows = [_general(rng.normal(size=(2, 7)), np.full(2, -1e4), np.full(2, 1e4))]
        y = hierarchy.limited_cascade(a, b, starts, lam, y_star, box, rows)
        np.testing.assert_allclose(y, y_star, atol=1e-8 * (1 + np.abs(y_star).max()))


def test_cascade_respects_the_box_and_the_general_rows():
    rng = np.random.default_rng(5)
    for _ in range(10):
        levels = _random_levels(rng, [3, 2, 4], 7)
        a, b, starts = _stack(levels)
        y_star, lam = _projection(a, b, starts, 0.05, 0.0)
        lo, hi = -rng.uniform(0.05, 0.3, 7), rng.uniform(0.05, 0.3, 7)
        g = rng.normal(size=(2, 7))
        rows = [_general(g, np.array([-0.1, -np.inf]), np.array([0.1, 0.05]))]
        y = hierarchy.limited_cascade(a, b, starts, lam, y_star, (lo, hi), rows)
        assert np.all(y >= lo - 1e-9) and np.all(y <= hi + 1e-9)
        gy = g @ y
        assert -0.1 - 1e-9 <= gy[0] <= 0.1 + 1e-9 and gy[1] <= 0.05 + 1e-9
        assert hierarchy.within(y, (lo, hi), rows, 1e-8)


def test_one_level_with_a_box_is_the_bounded_least_squares():
    """Against ``scipy.optimize.lsq_linear`` (an overdetermined level: a unique optimum)."""
    rng = np.random.default_rng(6)
    for _ in range(10):
        a, b = rng.normal(size=(10, 7)), rng.normal(0.0, 3.0, 10)
        starts = np.array([0, 10], dtype=np.intp)
        y_star, lam = _projection(a, b, starts, 0.05, 0.0)
        lo, hi = np.full(7, -0.2), np.full(7, 0.25)
        y = hierarchy.limited_cascade(a, b, starts, lam, y_star, (lo, hi), [])
        ref = lsq_linear(a, b, bounds=(lo, hi), tol=1e-12, method="bvls").x
        _same_optimum(y, ref, a, b)


def _same_optimum(y: np.ndarray, ref: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """``y`` is the reference optimum of ``||a y - b||^2``: the cost to 1e-9 (relative), the
    point to 1e-4. The cascade's regularization ``mu^2 ||y - y*||^2`` (``mu^2 = 1e-6`` of the
    mean squared column norm) moves the point by about ``mu^2 |y - y*| / sigma^2``: measured
    up to 2e-5 here, while the cost moves only to second order."""
    cost, best = np.sum((a @ y - b) ** 2), np.sum((a @ ref - b) ** 2)
    assert abs(cost - best) <= 1e-9 * best, (cost, best)
    np.testing.assert_allclose(y, ref, atol=1e-4)


def _slsqp(a, b, y0, lo, hi, upper_rows=None, equal_rows=None):
    """SLSQP on ``min 1/2 ||a y - b||^2`` in the box, with ``g y <= g_hi`` (``upper_rows =
    (g, g_hi)``) and ``c y = d`` (``equal_rows = (c, d)``)."""
    cons = []
    if upper_rows is not None:
        g, g_hi = upper_rows
        cons.append({"type": "ineq", "fun": lambda x: g_hi - g @ x, "jac": lambda x: -g})
    if equal_rows is not None:
        c, d = equal_rows
        cons.append({"type": "eq", "fun": lambda x: c @ x - d, "jac": lambda x: c})
    out = minimize(
        lambda x: 0.5 * np.sum((a @ x - b) ** 2),
        y0,
        jac=lambda x: a.T @ (a @ x - b),
        method="SLSQP",
        bounds=list(zip(lo, hi, strict=True)),
        constraints=cons,
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert out.success, out.message
    return out.x


def test_one_level_with_general_rows_against_slsqp():
    rng = np.random.default_rng(7)
    for _ in range(5):
        a, b = rng.normal(size=(9, 7)), rng.normal(0.0, 3.0, 9)
        starts = np.array([0, 9], dtype=np.intp)
        y_star, lam = _projection(a, b, starts, 0.05, 0.0)
        lo, hi = np.full(7, -1.0), np.full(7, 1.0)
        g, g_hi = rng.normal(size=(2, 7)), np.array([0.1, -0.2])
        y = hierarchy.limited_cascade(
            a, b, starts, lam, y_star, (lo, hi), [_general(g, np.full(2, -np.inf), g_hi)]
        )
        ref = _slsqp(
            a,
            b,
            np.zeros(7),
            lo,
            hi,
            upper_rows=(g, g_hi),
        )
        assert np.all(g @ y <= g_hi + 1e-9)
        _same_optimum(y, ref, a, b)


def test_two_levels_with_a_box_are_the_lexicographic_optimum():
    """Level 1 minimised in the box; level 2 minimised in the box keeping level 1's ``A_1
    y`` (the set of level 1's optima): the upper level loses only what the box forces."""
    rng = np.random.default_rng(8)
    for _ in range(5):
        levels = [(rng.normal(size=(3, 7)), rng.normal(0.0, 2.0, 3)), *_random_levels(rng, [4], 7)]
        (a1, b1), (a2, b2) = levels
        a, b, starts = _stack(levels)
        y_star, lam = _projection(a, b, starts, 0.05, 0.0)
        lo, hi = np.full(7, -0.3), np.full(7, 0.3)
        y = hierarchy.limited_cascade(a, b, starts, lam, y_star, (lo, hi), [])
        y1 = _slsqp(
            a1,
            b1,
            np.zeros(7),
            lo,
            hi,
        )
        best1 = np.sum((a1 @ y1 - b1) ** 2)
        assert np.sum((a1 @ y - b1) ** 2) == pytest.approx(best1, rel=1e-5, abs=1e-9)
        ref = _slsqp(
            a2,
            b2,
            y1,
            lo,
            hi,
            equal_rows=(a1, a1 @ y1),
        )
        np.testing.assert_allclose(y, ref, atol=1e-4)


def test_a_lower_levels_damping_does_not_cost_the_top_level_under_a_box():
    rng = np.random.default_rng(9)
    a1 = rng.normal(size=(3, 7)) + 3 * np.eye(3, 7)  # well conditioned: never damped
    a2 = 0.01 * rng.normal(size=(2, 7))  # near singular: damped
    levels = [(a1, rng.normal(size=3)), (a2, rng.normal(size=2))]
    a, b, starts = _stack(levels)
    y_star, lam = _projection(a, b, starts, 0.5, 0.2)
    assert lam.max() > 0.0
    # a box that the top level's exact solution fits in, but y_star does not
    y_top = np.linalg.pinv(a1) @ levels[0][1]
    over = np.abs(y_star) > np.abs(y_top) + 1e-3
    assert over.any()
    bound = np.where(over, np.abs(y_top) + 1e-3, 10.0)
    y = hierarchy.limited_cascade(a, b, starts, lam, y_star, (-bound, bound), [])
    np.testing.assert_allclose(a1 @ y, levels[0][1], atol=1e-6)


# ----------------------------------------------------------------- solve() on the Panda
def test_solve_on_the_panda_with_joint_limits():
    """A pose task (priority 0) and a posture (priority 1) at order 1 with the Panda's
    limits, ``h = 10 ms``: the command stays in the limits' box (written out here from the
    URDF's bounds), equals the projection when the target is near, and against a
    lexicographic SLSQP of the same rows when the limits bind."""
    arm = aik_pin.robots.example("panda")
    model = arm.model
    limits = joint_limits(JointLimits.from_model(model))
    h, gain = 0.01, 100.0
    cases = (
        (PANDA_Q0, np.array([0.0, 0.0, 5e-4]), 0.0),
        (None, np.array([0.05, -0.04, 0.03]), 0.3),
    )
    for q_given, offset, turn in cases:
        binds = q_given is None
        q = PANDA_Q0.copy()
        if binds:  # the elbow 4 mrad from its upper bound
            q[3] = model.upperPositionLimit[3] - 0.004
        snap = Snapshot(model).update(q, np.zeros(7))
        start = arm.placement(q)
        lo_q, hi_q = model.lowerPositionLimit, model.upperPositionLimit
        box_lo = np.maximum(-model.velocityLimit, -0.5 * (q - lo_q) / h)
        box_hi = np.minimum(model.velocityLimit, 0.5 * (hi_q - q) / h)
        r_d = pin.exp3(np.array([0.0, 0.0, turn])) @ start.rotation
        tasks = [
            FrameTask(
                "panda_hand_tcp", "pose", position=start.translation + offset, orientation=r_d
            ),
            PostureTask(q, priority=1, name="rest"),
        ]
        res = aik_pin.solve(snap, tasks, limits, h=h)
        y = res.command
        assert res.limited == binds
        assert np.all(y >= box_lo - 1e-9) and np.all(y <= box_hi + 1e-9)
        jac, rhs = res.jacobian[res.rows[0]], res.rhs[res.rows[0]]
        rhs_post = res.rhs[res.rows[1]]
        error = np.concatenate([offset, pin.log3(r_d @ start.rotation.T)])
        np.testing.assert_allclose(rhs, gain * error, atol=1e-9)
        if not binds:
            np.testing.assert_allclose(jac @ y, rhs, atol=1e-9)
            continue
        assert res.active.any()
        y1 = _slsqp(
            jac,
            rhs,
            np.zeros(7),
            box_lo,
            box_hi,
        )
        cost = np.sum((jac @ y - rhs) ** 2)
        assert cost == pytest.approx(np.sum((jac @ y1 - rhs) ** 2), rel=1e-4)
        ref = _slsqp(
            np.eye(7),
            rhs_post,
            y1,
            box_lo,
            box_hi,
            equal_rows=(jac, jac @ y1),
        )
        np.testing.assert_allclose(y, ref, atol=1e-4 * (1 + np.abs(ref).max()))


# ----------------------------------------------------------------- track_tasks vs track
@pytest.mark.parametrize(
    ("law", "integrator"),
    [
        (lambda: TIK(Kp=100.0, Kd=20.0), "semi-implicit-euler"),
        (lambda: TIK(Kp=100.0, Kd=20.0), "rk4"),
        # laws with states: RK4 must keep each stage's state rates (not the last stage's)
        (lambda: CSOSMAIK(Kp=2500.0, Kd=100.0, Ki=12500.0, K1=20.0), "semi-implicit-euler"),
        (lambda: CSOSMAIK(Kp=2500.0, Kd=100.0, Ki=12500.0, K1=20.0), "rk4"),
        (lambda: SOSMIK(Kp=2500.0, Kd=100.0, Ki=12500.0, K1=20.0, Kr=50.0), "rk4"),
    ],
)
def test_track_tasks_with_a_posture_equals_the_single_task_track(law, integrator: str):
    """Position task (priority 0) and ``PostureTask(priority=1, TIK(10, 2 sqrt 10))`` is the
    single-task loop's null-space posture term ``-10 (q - q0) - 2 sqrt(10) qdot``."""
    arm = aik_pin.robots.example("ur5")
    start = arm.placement(UR5_Q0).translation
    circle = tr.Circle(
        center=tuple((start - np.array([0.05, 0.0, 0.0])).tolist()),
        radius=0.05,
        period=2.0,
        u=(1.0, 0.0, 0.0),
        v=(0.0, 0.0, 1.0),
    )
    kw = dict(q0=UR5_Q0, duration=0.5, dt=2e-3, integrator=integrator)
    single = aik_pin.track(arm, circle, law(), **kw)
    posture = PostureTask(priority=1, law=TIK(Kp=10.0, Kd=2.0 * math.sqrt(10.0)), name="rest")
    multi = aik_pin.track_tasks(arm, [FrameTask("tool0", position=circle), posture], law(), **kw)
    assert single.success and multi.success
    assert single.q.shape == multi.q.shape
    assert float(np.abs(single.error).max()) > 1e-3  # something to track
    for got, want in ((multi.q, single.q), (multi.qdot, single.qdot), (multi.qddot, single.qddot)):
        np.testing.assert_allclose(got, want, atol=1e-10 * (1 + np.abs(want).max()))
    np.testing.assert_allclose(multi.task("tool0").error, single.error, atol=1e-12)
    np.testing.assert_allclose(multi.damping_factor, single.damping_factor, atol=1e-12)


def test_limited_panda_circle_with_a_posture_runs_through():
    """A position circle over a posture with the Panda's joint limits: the cascade's lower
    level starts at a vertex of the box (several joints on a bound). DAQP at
    ``primal_tol = 1e-12`` called that feasible point infeasible and the run stopped at
    2 ms (radius 0.1 m) and 0.33 s (0.2 m)."""
    arm = aik_pin.robots.example("panda")
    start = arm.placement(PANDA_Q0).translation
    for radius in (0.1, 0.2):
        circle = tr.Circle(
            center=tuple((start - np.array([radius, 0.0, 0.0])).tolist()),
            radius=radius,
            period=1.0,
            u=(1.0, 0.0, 0.0),
            v=(0.0, 1.0, 0.0),
        )
        tasks = [FrameTask("panda_hand_tcp", position=circle), PostureTask(priority=1, name="rest")]
        run = aik_pin.track_tasks(
            arm,
            tasks,
            TIK(Kp=400.0, Kd=40.0),
            q0=PANDA_Q0,
            duration=0.5,
            dt=2e-3,
            joint_limits=True,
        )
        assert run.success, run.message
        assert run.limited.any() and run.within_limits


def test_cascade_never_fails_on_feasible_random_stacks():
    rng = np.random.default_rng(1)
    for it in range(400):
        sizes = [[3, 2, 4], [2, 2, 2, 1], [3, 3], [6, 3]][it % 4]
        levels = _random_levels(rng, sizes, 7)
        a, b, starts = _stack(levels)
        y_star, lam = _projection(a, b, starts, 0.05, 0.0)
        lo, hi = -rng.uniform(0.05, 0.3, 7), rng.uniform(0.05, 0.3, 7)
        rows = [_general(rng.normal(size=(2, 7)), np.array([-0.1, -np.inf]), np.array([0.1, 0.05]))]
        y = hierarchy.limited_cascade(a, b, starts, lam, y_star, (lo, hi), rows)
        assert np.all(y >= lo - 1e-8) and np.all(y <= hi + 1e-8)
        g = rows[0].matrix @ y
        assert np.all(g >= rows[0].lower - 1e-8) and np.all(g <= rows[0].upper + 1e-8)


# ----------------------------------------------------------------- the small SPD inverse
@pytest.mark.parametrize("n", [1, 2, 6, 7])
def test_spd_inverse_against_numpy(n: int):
    rng = np.random.default_rng(n)
    for _ in range(20):
        rows = rng.normal(size=(n, n + 2))
        gram = rows @ rows.T
        np.testing.assert_allclose(
            hierarchy.spd_inverse(gram), np.linalg.inv(gram), rtol=1e-9, atol=1e-12
        )


@pytest.mark.parametrize(
    "gram",
    [np.zeros((2, 2)), np.array([[1.0, 2.0], [2.0, 1.0]]), np.array([[np.nan]]), np.ones((3, 3))],
    ids=["zero", "indefinite", "nan", "rank-one"],
)
def test_spd_inverse_refuses_what_is_not_positive_definite(gram: np.ndarray):
    assert hierarchy.spd_inverse(gram).shape == (0, 0)

"""Tests of the steps :class:`LimitedInverse` clears ahead: they hold only along the state it
predicted.

A clearance is computed from one state; if the next measured state is elsewhere (a robot
jogged between ticks, a plant that does not follow the command), the box must be formed
again from that state, or ``q_ref`` crosses a bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from chain_helpers import JOINT_TYPES, random_chain
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from law_helpers import laws_near_20

import aik_pin
from aik_pin import JointLimits
from aik_pin.controllers import LimitedInverse

H = 1e-3  # control period [s]
#: Rounding allowed beyond a bound, relative to max(1, |bound|).
ROUNDING = 1e-12


def _assert_reference_inside(limits: JointLimits, cmd: aik_pin.Command, where: str) -> None:
    """``q_ref`` within the position bounds and ``qdot_ref`` within the velocity bounds, to
    rounding: the state a kinematic plant reaches next."""
    p = limits.positions(cmd.q_ref)
    slack = ROUNDING * np.maximum(1.0, np.abs(np.where(np.isfinite(limits.upper), limits.upper, 0)))
    assert np.all(p <= limits.upper + slack), (where, (p - limits.upper).max())
    slack = ROUNDING * np.maximum(1.0, np.abs(np.where(np.isfinite(limits.lower), limits.lower, 0)))
    assert np.all(p >= limits.lower - slack), (where, (limits.lower - p).max())
    assert np.all(np.abs(cmd.qdot_ref) <= limits.velocity * (1 + ROUNDING)), where


# ----------------------------------------------------------------------- one solve
def test_a_state_that_jumped_gets_the_full_box() -> None:
    """Cleared far from the bound, then asked at the bound at rest: a command toward the
    bound within the acceleration cap must not pass as it would from the far state."""
    limits = JointLimits([-1.0], [1.0], [2.0], [10.0])
    inv = LimitedInverse(limits, order=2)
    jac, toward = np.array([[1.0]]), np.array([5.0])  # y* = 5 < cap 10
    y, _, _ = inv.solve(jac, toward, None, np.array([0.0]), np.array([0.0]), H)
    assert y[0] == 5.0  # far from the bound: the law's own command
    # the predicted next state: w = h y, q' = h w; the same call there still passes
    y, _, _ = inv.solve(jac, toward, None, np.array([H * H * 5.0]), np.array([H * 5.0]), H)
    assert y[0] == 5.0
    # jumped to the bound at rest: only y <= 0 keeps q' <= 1
    y, _, active = inv.solve(jac, toward, None, np.array([1.0]), np.array([0.0]), H)
    assert y[0] == 0.0 and active.tolist() == [True]


def test_order_one_state_that_jumped_gets_the_configuration_limit() -> None:
    limits = JointLimits([-1.0], [1.0], [2.0], [10.0])
    inv = LimitedInverse(limits, order=1)
    jac, toward = np.array([[1.0]]), np.array([1.5])  # qdot* = 1.5 < 2
    y, _, _ = inv.solve(jac, toward, None, np.array([0.0]), np.array([0.0]), H)
    assert y[0] == 1.5
    q = np.array([1.0 - 1e-4])  # jumped next to the bound: qdot <= g d / h = 0.05
    y, _, _ = inv.solve(jac, toward, None, q, np.array([1.5]), H)
    assert y[0] == pytest.approx(0.5 * 1e-4 / H, rel=1e-12)


def test_following_the_prediction_keeps_the_clearance() -> None:
    """On its own predicted path the clearance is used (no box is formed): the fast path
    of a run that never nears a bound stays fast."""
    limits = JointLimits([-1.0, -2.0], [1.0, 2.0], [2.0, 2.0], [10.0, 10.0])
    inv = LimitedInverse(limits, order=2)
    formed = []
    bounds = inv.bounds
    inv.bounds = lambda *a: formed.append(1) or bounds(*a)  # type: ignore[method-assign]
    jac, rhs = np.eye(2), np.array([0.3, -0.2])
    q, v = np.zeros(2), np.zeros(2)
    for _ in range(50):
        y, _, _ = inv.solve(jac, rhs, None, q, v, H)
        v = v + H * y
        q = q + H * v
    assert not formed


# ----------------------------------------------------------------------- the Panda jog
class JointLine:
    """Task trajectory of the joint motion ``q(t) = qa + (t - t0) w`` for ``t >= t0``
    (``qa`` at rest before): the desired pose, velocity ``J w`` and ``Jdot w``."""

    dim = 3

    def __init__(self, arm: aik_pin.Arm, qa: np.ndarray, w: np.ndarray, t0: float):
        self.arm, self.qa, self.w, self.t0 = arm, qa, w, t0

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x, xd, xdd = (np.zeros((t.size, 3)) for _ in range(3))
        for i, tk in enumerate(t):
            v = self.w if tk >= self.t0 else 0.0 * self.w
            q = self.qa + max(tk - self.t0, 0.0) * self.w
            jac, drift = self.arm.jacobian_and_drift(q, v)
            x[i], xd[i], xdd[i] = self.arm.task_pose(q), jac @ v, drift
        return x, xd, xdd


@pytest.mark.parametrize("name", list(laws_near_20()))
@pytest.mark.parametrize("jogged", [True, False])
def test_panda_tracker_keeps_joint_1_after_a_jog(
    panda_position: aik_pin.Arm, name: str, jogged: bool
) -> None:
    """The tracker starts with joint 1 at 2 rad (0.9 rad from its limit, so about 200 ticks
    are cleared); at the next tick the robot was jogged to 0.02 rad from the limit, moving
    toward it at 0.5 rad/s along a desired motion that continues past it. Steps cleared
    from the first state would let q_ref[0] cross the limit; the jogged tracker,
    like one started at the jogged state (``jogged=False``), stays inside."""
    arm = panda_position
    limits = JointLimits.from_model(arm.model)
    law = laws_near_20()[name]
    q0 = np.array([2.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    qa, w = q0.copy(), np.zeros(7)
    qa[0], w[0] = limits.upper[0] - 0.02, 0.5
    tracker = aik_pin.Tracker(
        arm, JointLine(arm, qa, w, H), law, period=H, joint_limits=limits, q_rest=qa
    )
    q, v = (q0.copy(), np.zeros(7)) if jogged else (qa.copy(), w.copy())
    tracker.reset(q, v)
    for k in range(150):
        if k == 1 and jogged:
            q, v = qa.copy(), w.copy()
        cmd = tracker.step(k * H, q, v)
        assert np.all(np.isfinite(cmd.qddot)), k
        _assert_reference_inside(limits, cmd, f"tick {k}")
        q, v = cmd.q_ref, cmd.qdot_ref
    assert limits.upper[0] - q[0] < 1e-3  # the law did push joint 1 to its limit


# ----------------------------------------------------------------------- random chains
def _configuration(arm: aik_pin.Arm, limits: JointLimits, p: np.ndarray) -> np.ndarray:
    """``q`` (nq,) with joint coordinates ``p`` (nv,): continuous joints as (cos, sin)."""
    q = np.zeros(arm.nq)
    for i, j in enumerate(limits.q_index):
        if limits.continuous[i]:
            q[j], q[j + 1] = math.cos(p[i]), math.sin(p[i])
        else:
            q[j] = p[i]
    return q


def _jump(
    rng: np.random.Generator, limits: JointLimits, order: int, p: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A viable state inside the limits: anywhere, or onto the edge of the viable set
    toward a bound (the hardest place for a clearance made elsewhere)."""
    lo, hi, vmax, amax = limits.lower, limits.upper, limits.velocity, limits.acceleration
    bounded = np.isfinite(lo)
    p, v = p.copy(), v.copy()
    for i in np.flatnonzero(rng.random(p.size) < 0.7):
        if not bounded[i]:
            p[i], v[i] = rng.uniform(-math.pi, math.pi), rng.uniform(-1.0, 1.0) * vmax[i]
            continue
        up = rng.random() < 0.5
        if rng.random() < 0.4:  # anywhere, at a viable speed
            p[i] = rng.uniform(lo[i], hi[i])
            speed = min(vmax[i], math.sqrt(2 * amax[i] * (hi[i] - p[i] if up else p[i] - lo[i])))
            v[i] = rng.uniform(0.0, 1.0) * speed * (1 if up else -1)
        else:  # at (or just inside) the stopping distance of the current speed
            speed = min(abs(v[i]) * rng.uniform(0.0, 1.0), vmax[i])
            d = speed * speed / (2 * amax[i]) + rng.choice([0.0, rng.uniform(0.0, 1e-3)])
            d = min(d, hi[i] - lo[i])
            p[i] = hi[i] - d if up else lo[i] + d
            v[i] = speed if up else -speed
        if order == 1:
            v[i] = rng.uniform(-1.0, 1.0) * min(vmax[i], 1.0)
    return p, v


def _viable(limits: JointLimits, p: np.ndarray, v: np.ndarray) -> bool:
    """Inside the position and velocity bounds, and able to stop before each bound."""
    lo, hi, amax = limits.lower, limits.upper, limits.acceleration
    with np.errstate(invalid="ignore"):
        room = np.where(v > 0, hi - p, p - lo)
        ok = (p >= lo) & (p <= hi) & (np.abs(v) <= limits.velocity)
        return bool(np.all(ok & ((v * v <= 2 * amax * room) | np.isinf(room))))


def _null_space_jump(
    rng: np.random.Generator, arm: aik_pin.Arm, limits: JointLimits, q: np.ndarray, p: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """A jog along the task's null space (no task error for the law to react to), moving
    along it, placed as near the bounds as viability allows; ``None`` if not redundant."""
    jac = arm.jacobian(q)
    if jac.shape[0] >= jac.shape[1]:
        return None
    direction = np.linalg.svd(jac)[2][-1] * rng.choice([-1.0, 1.0])
    if limits.continuous[int(np.argmax(np.abs(direction)))]:
        return None
    lo, hi, amax = limits.lower, limits.upper, limits.acceleration
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(direction > 0, hi - p, p - lo)
        cap = np.minimum(limits.velocity, np.sqrt(2 * amax * room)) / np.abs(direction)
        reach = np.where(np.isfinite(room), room / np.abs(direction), np.inf)
    speed = float(np.min(cap)) * rng.uniform(0.0, 1.0)
    v = speed * direction
    a, b = 0.0, float(np.min(reach))
    if not (math.isfinite(b) and _viable(limits, p, v)):
        return None
    for _ in range(60):  # the farthest viable jog along the direction
        mid = 0.5 * (a + b)
        a, b = (mid, b) if _viable(limits, p + mid * direction, v) else (a, mid)
    return p + a * direction, v


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 6), JOINT_TYPES)
@pytest.mark.slow
def test_random_chains_keep_their_limits_through_state_jumps(
    seed: int, n: int, types: list[str]
) -> None:
    """Random chains and limits, every law, a Tracker whose measured state jumps to a
    random viable state inside the limits before one tick in ten (anywhere, onto the edge
    of the viable set, or along the task's null space): q_ref and qdot_ref never cross a
    bound beyond rounding, and every command is finite."""
    _, arm = random_chain(seed, n, types, False)
    rng = np.random.default_rng(seed)
    model = JointLimits.from_model(arm.model)
    q0 = arm.neutral()
    p0 = model.positions(q0)
    half = rng.uniform(0.05, 1.0, (2, arm.nv))
    limits = JointLimits(
        np.where(model.continuous, -np.inf, p0 - half[0]),
        np.where(model.continuous, np.inf, p0 + half[1]),
        rng.uniform(0.2, 2.0, arm.nv),
        rng.uniform(2.0, 40.0, arm.nv),
        q_index=model.q_index,
        continuous=model.continuous,
    )
    u_svd, sigma, _ = np.linalg.svd(arm.jacobian(q0))
    assume(sigma[-1] > 1e-2 or n > 3)
    x0 = arm.task_pose(q0)
    circle = aik_pin.trajectories.Circle(
        tuple(x0 - 0.1 * u_svd[:, 0]), 0.1, 1.0, tuple(u_svd[:, 0]), tuple(u_svd[:, 1])
    )
    for name, law in laws_near_20().items():
        tracker = aik_pin.Tracker(arm, circle, law, period=H, joint_limits=limits)
        tracker.reset(q0)
        q, v = q0.copy(), np.zeros(arm.nv)
        for k in range(150):
            if k and rng.random() < 0.1:
                p = limits.positions(q)
                jog = _null_space_jump(rng, arm, limits, q, p) if rng.random() < 0.5 else None
                p, v = jog if jog is not None else _jump(rng, limits, law.order, p, v)
                q = _configuration(arm, limits, p)
            cmd = tracker.step(k * H, q, v)
            for field in ("qddot", "qdot_ref", "q_ref"):
                assert np.all(np.isfinite(getattr(cmd, field))), (name, k, field)
            _assert_reference_inside(limits, cmd, f"{name}, tick {k}")
            q, v = cmd.q_ref, cmd.qdot_ref

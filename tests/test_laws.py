"""Tests of the laws (TIK, SOSMIK, CSOSM-AIK, CLIK): properties each must keep, near and
through singular and unreachable targets too, and chattering.

Second opinions: ``np.linalg.solve`` for the feed-forward command at zero error, numpy's SVD
for where the arm is singular, each law's ``task_command`` and ``advance`` for its kernel.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from chain_helpers import JOINT_TYPES, random_chain, random_configuration
from conftest import THREE_LINK_Q0
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, Arm, Controller, DampedInverse, track
from aik_pin import trajectories as tr
from aik_pin.errors import InvalidGain

LawFactory = Callable[..., Controller]

#: Table 1 gains (CSOSM-AIK K1 = 150 as in Table 3); CLIK K = 20 1/s.
PAPER: dict[str, LawFactory] = {
    "tik": lambda **kw: TIK(450.0, 450.0, **kw),
    "sosmik": lambda **kw: SOSMIK(450.0, 250.0, 300.0, 150.0, 600.0, **kw),
    "csosm-aik": lambda **kw: CSOSMAIK(450.0, 200.0, 400.0, 150.0, **kw),
    "clik": lambda **kw: CLIK(20.0, **kw),
}
#: Gains with fast nominal poles: TIK (s + 20)^2; for the sliding laws the surface
#: polynomial Kd s^2 + Kp s + Ki = 400 (s + 20)^2, with Table 3's K1, Kr.
FAST: dict[str, LawFactory] = {
    "tik": lambda **kw: TIK(400.0, 40.0, **kw),
    "sosmik": lambda **kw: SOSMIK(16000.0, 400.0, 160000.0, 150.0, 50.0, **kw),
    "csosm-aik": lambda **kw: CSOSMAIK(16000.0, 400.0, 160000.0, 150.0, **kw),
    "clik": lambda **kw: CLIK(20.0, **kw),
}
LAWS = sorted(PAPER)
ARRAYS = ("t", "q", "qdot", "qddot", "x", "xdot", "error", "damping_factor")


def _all_finite(res) -> bool:
    arrays = [getattr(res, n) for n in ARRAYS] + list(res.states.values())
    arrays += list(res.metrics.values())
    return all(bool(np.all(np.isfinite(a))) for a in arrays)


# ----------------------------------------------------------------------- (a) feed-forward
@pytest.mark.parametrize("arm_name", ["three_link", "anthropomorphic", "two_link", "ur5_pose"])
@pytest.mark.parametrize("law", LAWS)
def test_zero_error_gives_feed_forward(law: str, arm_name: str, request: pytest.FixtureRequest):
    arm: Arm = request.getfixturevalue(arm_name)
    rng = np.random.default_rng(123)
    m = arm.task.dim
    controller = PAPER[law]()
    controller.bind(m)
    checked = 0
    while checked < 5:
        q = arm.integrate(arm.neutral(), rng.uniform(-math.pi, math.pi, arm.nv))
        jac = arm.jacobian(q)
        if np.linalg.svd(jac, compute_uv=False).min() < 0.05:
            continue  # keep clear of the damped region
        v = rng.normal(size=arm.nv)
        xdot_d, xddot_d = rng.normal(size=m), rng.normal(size=m)
        jac, drift = arm.jacobian_and_drift(q, v)
        controller.reset()
        zero = np.zeros(m)
        cmd, lam = controller.command(zero, zero, xdot_d, xddot_d, jac, drift, None, v)
        expected = (
            np.linalg.solve(jac, xddot_d - drift)
            if controller.order == 2
            else np.linalg.solve(jac, xdot_d)
        )
        assert lam == 0.0
        np.testing.assert_allclose(cmd, expected, rtol=1e-10, atol=1e-12)
        checked += 1


@pytest.mark.parametrize("law", LAWS)
def test_first_step_on_the_reference_is_feed_forward(three_link: Arm, law: str):
    """Started on the reference (q0 of the paper, qdot0 = J^-1 xdot_d(0)), ``track`` records
    ``qddot[0] = J^-1 (xddot_d(0) - Jdot qdot0)`` for order-2 laws and ``qdot[1] = qdot0``
    for CLIK."""
    traj = tr.preset("paper-three-link")
    x_d, xdot_d, xddot_d = tr.evaluate(traj, 0.0)
    jac = three_link.jacobian(THREE_LINK_Q0)
    v0 = np.linalg.solve(jac, xdot_d)
    _, drift = three_link.jacobian_and_drift(THREE_LINK_Q0, v0)
    res = track(three_link, traj, PAPER[law](), q0=THREE_LINK_Q0, qdot0=v0, duration=0.01, dt=1e-3)
    assert np.abs(res.error[0]).max() < 1e-15
    feed_forward = np.linalg.solve(jac, xddot_d - drift)
    if law == "clik":
        np.testing.assert_allclose(res.qdot[1], v0, atol=1e-12)
    elif law == "sosmik":
        # sdot is rounding noise (~1e-17), and sign() turns it into the full robust term:
        # each task axis is off by 0 or +-Kr / Kd = 600 / 250 m/s^2, nothing else.
        dev = np.abs(jac @ (res.qddot[0] - feed_forward))
        assert np.all((dev < 1e-9) | (np.abs(dev - 2.4) < 1e-9)), dev
    else:
        np.testing.assert_allclose(res.qddot[0], feed_forward, atol=1e-9)


# ----------------------------------------------------------------------- (b) convergence
@pytest.mark.parametrize("law", LAWS)
def test_nominal_error_converges(three_link: Arm, law: str):
    """Started 0.05 rad off in each joint, the error in the last second is below 1.5 % of
    its peak (measured at dt = 1e-3: TIK 0.66 %, SOSMIK 0.70 %, CSOSM-AIK 0.48 %,
    CLIK 0.36 %; the remainder is the O(dt) floor of the integrator)."""
    q0 = THREE_LINK_Q0 + np.array([0.05, -0.05, 0.05])
    res = track(
        three_link, tr.preset("paper-three-link"), FAST[law](), q0=q0, duration=4.0, dt=1e-3
    )
    assert res.success, res.message
    err = np.abs(res.error).max(axis=1)
    assert err.max() >= 0.05 - 1e-12
    assert err[res.t >= 3.0].max() < 0.015 * err.max()


@pytest.mark.parametrize("law", LAWS)
def test_paper_gains_error_decays(three_link: Arm, law: str):
    """At Table 1's gains the slow poles (-1 1/s for TIK and SOSMIK, -1.125 for
    CSOSM-AIK) leave more: last second / peak measured 0.049 (TIK), 0.154 (SOSMIK),
    0.246 (CSOSM-AIK), 0.0036 (CLIK)."""
    q0 = THREE_LINK_Q0 + np.array([0.05, -0.05, 0.05])
    res = track(
        three_link, tr.preset("paper-three-link"), PAPER[law](), q0=q0, duration=4.0, dt=1e-3
    )
    assert res.success, res.message
    err = np.abs(res.error).max(axis=1)
    assert err[res.t >= 3.0].max() < 0.3 * err.max()


# ----------------------------------------------------------------------- (c) singularities
def _three_link_ik(x: float, y: float, phi: float) -> np.ndarray:
    """Elbow-up closed-form inverse of eq. (41) for a1 = a2 = a3 = 0.5 m."""
    wx, wy = x - 0.5 * math.cos(phi), y - 0.5 * math.sin(phi)
    q2 = math.acos((wx * wx + wy * wy - 0.5) / 0.5)
    q1 = math.atan2(wy, wx) - math.atan2(0.5 * math.sin(q2), 0.5 + 0.5 * math.cos(q2))
    return np.array([q1, q2, phi - q1 - q2])


def _stretch(phase: float) -> tr.Stacked:
    """x = 1.35 + 0.15 sin(pi t + phase), y = 0, phi = 0: between 1.2 m and the full
    reach 1.5 m, where the only solution is the stretched arm q = 0 (rank 2 Jacobian)."""
    x = tr.Sinusoid(amplitude=0.15, frequency=0.5, offset=1.35, phase=phase)
    return tr.Stacked((x, tr.Sinusoid(), tr.Sinusoid()))


def _smallest_sv(arm: Arm, q: np.ndarray) -> np.ndarray:
    """Smallest singular value of the task Jacobian at each configuration (numpy's SVD)."""
    return np.array([np.linalg.svd(arm.jacobian(qi), compute_uv=False)[-1] for qi in q])


@pytest.mark.parametrize("law", LAWS)
def test_command_at_the_stretched_arm_is_finite_and_damped(three_link: Arm, law: str):
    damping = DampedInverse()
    controller = PAPER[law](inverse=damping)
    controller.bind(3)
    rng = np.random.default_rng(5)
    for q1 in (0.0, 0.7, -2.0):
        q = np.array([q1, 0.0, 0.0])
        v = rng.normal(size=3)
        jac, drift = three_link.jacobian_and_drift(q, v)
        assert np.linalg.svd(jac, compute_uv=False).min() < 1e-12  # exactly singular
        e, edot = rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.1
        cmd, lam = controller.command(e, edot, np.ones(3), np.ones(3), jac, drift, None, v)
        assert np.all(np.isfinite(cmd))
        assert lam == pytest.approx(damping.max_damping, rel=1e-3)


@pytest.mark.parametrize("law", LAWS)
def test_start_at_the_singular_configuration(three_link: Arm, law: str):
    """q0 = 0 (stretched, exactly singular), reference moving inward from x = 1.5 m.

    Measured: every law stays finite and damped at every sample. (Surprise: the damped
    inverse ``J^T (J J^T + lambda^2)^-1`` has no component along the lost direction x, so
    the arm never leaves q = 0 and the x error grows to 0.3 m.)
    """
    damping = DampedInverse()
    res = track(
        three_link,
        _stretch(math.pi / 2),
        PAPER[law](inverse=damping),
        q0=np.zeros(3),
        duration=2.0,
        dt=1e-3,
    )
    assert _all_finite(res)
    assert res.damping_factor[0] == pytest.approx(damping.max_damping, rel=1e-3)
    singular = _smallest_sv(three_link, res.q) < damping.threshold
    assert singular[0]
    assert np.all(res.damping_factor[singular] > 0.0)


@pytest.mark.parametrize("gains", ["paper", "fast"])
@pytest.mark.parametrize("law", LAWS)
def test_reference_through_the_stretched_arm(three_link: Arm, law: str, gains: str):
    """From x = 1.2 m out to exactly 1.5 m (t = 1 s) and back, with the default damping
    (from a smallest singular value of 0.05 m/rad).

    No NaN or inf in any case; the damping is on exactly where the recorded arm's
    smallest singular value (independent SVD) is below the threshold, and every law
    succeeds. Max error measured with the fast gains: 7.2e-5 m (TIK), 3.0e-5 (SOSMIK),
    1.0e-4 (CSOSM-AIK), 2.4e-3 (CLIK); with Table 1's gains 3.9e-4 (TIK), 1.0e-2 (SOSMIK),
    1.1e-3 (CSOSM-AIK). About 200 of 2001 samples are damped.
    """
    damping = DampedInverse()
    table = PAPER if gains == "paper" else FAST
    res = track(
        three_link,
        _stretch(-math.pi / 2),
        table[law](inverse=damping),
        q0=_three_link_ik(1.2, 0.0, 0.0),
        duration=2.0,
        dt=1e-3,
    )
    assert _all_finite(res)
    assert not res.unreachable.any()
    sigma = _smallest_sv(three_link, res.q)
    np.testing.assert_array_equal(res.damping_factor > 0.0, sigma < damping.threshold)
    assert res.success, res.message
    bounds = {
        "fast": {"tik": 2e-4, "sosmik": 1e-4, "csosm-aik": 2e-4, "clik": 3e-3},
        "paper": {"tik": 1e-3, "sosmik": 2e-2, "csosm-aik": 3e-3, "clik": 3e-3},
    }
    assert np.abs(res.error).max() < bounds[gains][law]
    assert (res.damping_factor > 0).sum() > 100  # the damped region is actually visited


# ----------------------------------------------------------------------- chattering
@pytest.fixture(scope="module")
def chattering(three_link: Arm) -> dict[tuple[str, float], float]:
    traj = tr.preset("paper-three-link")
    out = {}
    for law in ("sosmik", "csosm-aik"):
        for dt in (1e-3, 5e-4):
            res = track(three_link, traj, PAPER[law](), q0=THREE_LINK_Q0, duration=2.0, dt=dt)
            assert res.success
            out[(law, dt)] = float(res.metrics["chattering"])
    return out


def test_sosmik_chatters_and_csosm_aik_does_not(chattering):
    """Measured at dt = 1e-3, 2 s: SOSMIK 3.30e4 rad/s^3, CSOSM-AIK 48.6 rad/s^3."""
    assert chattering[("sosmik", 1e-3)] > 100 * chattering[("csosm-aik", 1e-3)]


def test_chattering_scaling_with_dt(chattering):
    """Halving dt: SOSMIK x2.06 (the sign flips every step), CSOSM-AIK x0.997."""
    sos = chattering[("sosmik", 5e-4)] / chattering[("sosmik", 1e-3)]
    cs = chattering[("csosm-aik", 5e-4)] / chattering[("csosm-aik", 1e-3)]
    assert 1.7 < sos < 2.3
    assert 0.98 < cs < 1.02


# ----------------------------------------------------------------------- the law's kernel
KERNEL_LAWS = {
    "tik": lambda: TIK(Kp=[450.0, 300.0, 200.0], Kd=[450.0, 50.0, 90.0]),
    "sosmik": lambda: SOSMIK(Kp=450, Kd=[250, 100, 30], Ki=300, K1=150, Kr=[600, 0, 5]),
    "sosmik-printed": lambda: SOSMIK(Kp=450, Kd=250, Ki=300, K1=150, Kr=600, form="printed"),
    "csosm-aik": lambda: CSOSMAIK(Kp=450, Kd=[200, 20, 70], Ki=400, K1=[150, 10, 3]),
    "csosm-aik-eq40": lambda: CSOSMAIK(Kp=450, Kd=200, Ki=400, K1=150, adaptive_gain="eq40"),
    "clik": lambda: CLIK(K=[50.0, 20.0, 5.0]),
}


@pytest.mark.parametrize("name", sorted(KERNEL_LAWS))
def test_kernel_equals_task_command_and_advance(name: str) -> None:
    rng = np.random.default_rng(7)
    law, dt = KERNEL_LAWS[name](), 1e-3
    law.bind(3)
    for _ in range(20):
        law.reset(**{s: rng.normal(size=3) for s in law.state_names})
        e, edot, xdot_d, xddot_d, drift = rng.normal(size=(5, 3))
        kernel = law.kernel(dt)
        ff = xddot_d - drift if law.order == 2 else xdot_d
        kernel.signals[:9] = np.concatenate([e, edot, ff])
        np.dot(kernel.matrix, kernel.signals, out=kernel.out)
        rhs = kernel.out[:3].copy()
        if kernel.robust_gain is not None:
            rhs += kernel.robust_gain * np.sign(kernel.out[kernel.robust])
        plain = law.task_command(e, edot, xdot_d, xddot_d)
        expected = plain - drift if law.order == 2 else plain
        np.testing.assert_allclose(rhs, expected, rtol=1e-13, atol=1e-11)
        before = {s: v.copy() for s, v in law.states.items()}
        law.advance(e, edot, dt)
        steps = kernel.out[3:].reshape(len(law.state_names), 3)
        for i, s in enumerate(law.state_names):
            np.testing.assert_allclose(before[s] + steps[i], law.states[s], rtol=1e-13, atol=1e-13)


# ----------------------------------------------------------------------- states and posture term
@pytest.mark.parametrize("law", [SOSMIK(450, 250, 300, 150, 600), CSOSMAIK(450, 200, 400, 150)])
def test_advance_right_after_reset_moves_no_state(law: SOSMIK | CSOSMAIK):
    e, edot, dt = np.array([0.1, -0.2]), np.array([0.3, 0.4]), 1e-3
    law.bind(2)
    law.advance(e, edot, dt)  # before any task_command: every rate is still zero
    for state in law.states.values():
        np.testing.assert_array_equal(state, 0.0)
    law.task_command(e, edot, np.zeros(2), np.zeros(2))  # sdot != 0 now
    law.reset()
    law.advance(e, edot, dt)
    np.testing.assert_array_equal(law.states["s"], 0.0)
    if "zeta_hat" in law.states:
        np.testing.assert_array_equal(law.states["zeta_hat"], 0.0)


def test_posture_term_is_written_once():
    rng = np.random.default_rng(3)
    offset, qdot = rng.normal(size=4), rng.normal(size=4)
    tik, clik = TIK(1, 1, posture_gain=9.0), CLIK(1, posture_gain=9.0)
    np.testing.assert_allclose(tik.posture(offset, qdot), -9.0 * offset - 6.0 * qdot, rtol=1e-15)
    np.testing.assert_allclose(clik.posture(offset, qdot), -9.0 * offset, rtol=1e-15)
    buf = offset.copy()
    out = tik.posture(buf, qdot, out=buf, work=np.empty(4))
    assert out is buf
    np.testing.assert_array_equal(out, tik.posture(offset, qdot))
    tik.bind(2)
    assert not hasattr(tik, "_q_rest")


# ----------------------------------------------------------------------- gains
@pytest.mark.parametrize(
    "make",
    [
        lambda: TIK(Kp=-1.0, Kd=1.0),
        lambda: TIK(Kp=0.0, Kd=1.0),
        lambda: TIK(Kp=math.nan, Kd=1.0),
        lambda: TIK(Kp=math.inf, Kd=1.0),
        lambda: TIK(Kp="fast", Kd=1.0),
        lambda: TIK(Kp=[[1.0, 2.0]], Kd=1.0),
        lambda: SOSMIK(Kp=1, Kd=1, Ki=1, K1=-1, Kr=1),
        lambda: CSOSMAIK(Kp=1, Kd=1, Ki=math.nan, K1=1),
        lambda: CLIK(K=[1.0, -2.0]),
    ],
)
def test_bad_gains(make: object) -> None:
    with pytest.raises(InvalidGain):
        make()  # type: ignore[operator]


# --------------------------------------------------------- a small circle on random chains
def laws() -> dict[str, aik_pin.Controller]:
    """One of each law, with the paper's Table 1 gains (CLIK: 50 1/s)."""
    return {
        "tik": TIK(Kp=450.0, Kd=450.0),
        "sosmik": SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
        "csosm-aik": CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
        "clik": CLIK(K=50.0),
    }


LAW_NAMES = list(laws())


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


# ---------------------------------------------------- through and beyond the stretched arm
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


THREE_LINK_REACH = 1.5  # [m]


SING_DT, SING_DURATION = 1e-3, 2.0  # [s]


#: Damping that starts when the smallest singular value of J falls below 0.1 m/rad, twice
#: the default threshold.
WIDE_DAMPING = aik_pin.DampedInverse(threshold=0.1, max_damping=0.05)


FIELDS = ("q", "qdot", "qddot", "x", "xdot", "error", "damping_factor")


def laws_with(damping: aik_pin.DampedInverse | None) -> dict[str, aik_pin.Controller]:
    """:func:`laws` with a given damped inverse (``None``: the default)."""
    return {
        "tik": TIK(Kp=450.0, Kd=450.0, inverse=damping),
        "sosmik": SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0, inverse=damping),
        "csosm-aik": CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0, inverse=damping),
        "clik": CLIK(K=50.0, inverse=damping),
    }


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
    q0 = _three_link_ik(1.3, 0.0, 0.0)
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
    assert result.damping_factor[np.abs(result.t - 1.0) < 0.02].min() > 0.0  # engaged at q = 0
    assert result.damping_factor[result.t < 0.5].max() == 0.0  # and not far from it
    assert np.abs(result.error).max() < 0.01  # [m, rad]; measured at most 3.6e-3 (SOSMIK)


@pytest.mark.parametrize("name", LAW_NAMES)
def test_default_damping_engages_at_the_stretched_singularity(
    three_link: aik_pin.Arm, name: str
) -> None:
    result = _through_singularity(three_link, laws()[name])
    assert result.damping_factor.max() > 0.0 and result.success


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
            three_link,
            line,
            law,
            q0=_three_link_ik(1.3, 0.0, 0.0),
            duration=SING_DURATION,
            dt=SING_DT,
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
        assert result.damping_factor[beyond].max() > 0.0

"""Tests of joint limits in the closed loop: every law, random chains, the Panda case,
anti-windup.

- Property tests (hypothesis) on random chains with random limits, every law, circles that
  are reachable, unreachable and too fast: with enforcement ``q`` and ``qdot`` never leave
  their limits (to 1e-9, scaled); without it the report equals what the samples show.
- Limits enforced but never touched change nothing (to 1e-9).
- The Panda case of ``examples/panda_joint_limits.toml`` for every law, with and without.
- Anti-windup: a two-link arm held on a limit for a second, then released.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
from chain_helpers import JOINT_TYPES
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from law_helpers import laws_near_20

import aik_pin
from aik_pin import JointLimits, robots
from aik_pin.experiment import load_experiment, run_experiment
from aik_pin.model.urdfgen import random_chain_urdf

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _inside(limits: JointLimits, result: aik_pin.TrackingResult) -> None:
    """q and qdot within the limits to 1e-9, scaled by max(1, |bound|)."""
    p = limits.positions(result.q)
    scale = np.maximum(1.0, np.where(np.isfinite(limits.upper), np.abs(limits.upper), 1.0))
    assert np.all(p <= limits.upper + 1e-9 * scale)
    scale = np.maximum(1.0, np.where(np.isfinite(limits.lower), np.abs(limits.lower), 1.0))
    assert np.all(p >= limits.lower - 1e-9 * scale)
    assert np.all(np.abs(result.qdot) <= limits.velocity * (1 + 1e-9))


def _sample_excursions(limits: JointLimits, result: aik_pin.TrackingResult) -> tuple:
    """The excursions, from the samples directly."""
    p = limits.positions(result.q)
    pos = np.maximum(np.max(p - limits.upper, axis=0), np.max(limits.lower - p, axis=0))
    vel = np.max(np.abs(result.qdot) - limits.velocity, axis=0)
    return np.maximum(pos, 0.0), np.maximum(vel, 0.0)


# ----------------------------------------------------------------------- random chains
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(0, 10**6),
    st.integers(2, 6),
    JOINT_TYPES,
    st.sampled_from(["reachable", "unreachable", "too fast"]),
)
@pytest.mark.slow
def test_random_chains_keep_their_limits(seed: int, n: int, types: list[str], kind: str) -> None:
    arm = aik_pin.load_arm(random_chain_urdf(seed, n, joint_types=types), "ee", "position")
    rng = np.random.default_rng(seed)
    model = JointLimits.from_model(arm.model)
    q0 = arm.neutral()
    p0 = model.positions(q0)
    # random limits around the start: 0.05 to 1 rad (or m) each side, slow joints
    half = rng.uniform(0.05, 1.0, (2, arm.nv))
    lower = np.where(model.continuous, -np.inf, p0 - half[0])
    upper = np.where(model.continuous, np.inf, p0 + half[1])
    limits = JointLimits(
        lower,
        upper,
        rng.uniform(0.2, 2.0, arm.nv),
        rng.uniform(2.0, 40.0, arm.nv),
        q_index=model.q_index,
        continuous=model.continuous,
    )
    jac = arm.jacobian(q0)
    u_svd, sigma, _ = np.linalg.svd(jac)
    assume(sigma[-1] > 1e-2 or n > 3)
    x0 = arm.task_pose(q0)
    radius, period = {"reachable": (0.02, 2.0), "unreachable": (3.0, 2.0), "too fast": (0.1, 0.2)}[
        kind
    ]
    circle = aik_pin.trajectories.Circle(
        tuple(x0 - radius * u_svd[:, 0]), radius, period, tuple(u_svd[:, 0]), tuple(u_svd[:, 1])
    )
    for name, law in laws_near_20().items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            on = aik_pin.track(arm, circle, law, q0=q0, duration=0.4, dt=1e-3, joint_limits=limits)
            off = aik_pin.track(arm, circle, law, q0=q0, duration=0.4, dt=1e-3)
        assert on.limit_report["enforced"] and on.within_limits, (name, kind, on.limit_report)
        assert np.all(np.isfinite(on.q)) and np.all(np.isfinite(on.qdot))
        _inside(limits, on)
        pos, vel = _sample_excursions(JointLimits.from_model(arm.model), off)
        np.testing.assert_allclose(off.limit_report["position_violation"], pos, atol=1e-9)
        np.testing.assert_allclose(off.limit_report["velocity_violation"], vel, atol=1e-9)
        assert off.within_limits == bool(np.all(pos <= 1e-9) and np.all(vel <= 1e-9))


# ----------------------------------------------------------------------- no bound touched
@pytest.mark.parametrize("name", list(laws_near_20()))
def test_untouched_limits_change_nothing(ur5_position: aik_pin.Arm, name: str) -> None:
    """The UR5 circle is far from every limit; with a large acceleration bound the limited
    solve never engages, and the run equals the unconstrained one to 1e-9."""
    exp = load_experiment(EXAMPLES / "ur5_circle.toml")
    from aik_pin.experiment import build_trajectory

    q0 = np.array(exp.simulation.q0)
    circle = build_trajectory(exp, ur5_position, q0)
    limits = JointLimits.from_model(ur5_position.model, acceleration=1e4)
    free = aik_pin.track(ur5_position, circle, laws_near_20()[name], q0=q0, duration=1.0, dt=1e-3)
    held = aik_pin.track(
        ur5_position,
        circle,
        laws_near_20()[name],
        q0=q0,
        duration=1.0,
        dt=1e-3,
        joint_limits=limits,
    )
    assert held.limit_report["enforced"] and not np.any(held.at_bound)
    for field in ("q", "qdot", "qddot", "error"):
        np.testing.assert_allclose(getattr(held, field), getattr(free, field), atol=1e-9, rtol=0)


# ----------------------------------------------------------------------- the Panda case
@pytest.fixture(scope="module")
def panda_runs() -> dict[str, list[aik_pin.TrackingResult]]:
    exp = load_experiment(EXAMPLES / "panda_joint_limits.toml")
    import dataclasses

    return {
        "on": run_experiment(exp),
        "off": run_experiment(dataclasses.replace(exp, joint_limits=None)),
    }


@pytest.mark.slow
def test_panda_without_limits_reports_the_excursion(panda_runs: dict) -> None:
    for r in panda_runs["off"]:
        assert r.success and r.within_limits is False and not r.limit_report["enforced"]
        assert 0.08 < r.limit_report["position_violation"][0] < 0.12, r.label
        assert r.limit_report["max_position_violation"] == r.limit_report["position_violation"][0]


def test_panda_with_limits_keeps_them_and_the_task(panda_runs: dict) -> None:
    """Within the limits, and after the start transient the error stays under 0.1 mm:
    the redundancy absorbs joint 1's bound."""
    limits = JointLimits.from_model(robots.example("panda").model)
    for on, off in zip(panda_runs["on"], panda_runs["off"], strict=True):
        assert on.success and on.within_limits is True and on.limit_report["enforced"]
        _inside(limits, on)
        assert on.q[:, 0].max() == pytest.approx(limits.upper[0], abs=1e-6)  # it does reach it
        assert on.limit_report["saturated_fraction"][0] > 0.1
        settled = on.t >= 0.5
        error_on = np.linalg.norm(on.error[settled], axis=1).max()
        error_off = np.linalg.norm(off.error[settled], axis=1).max()
        assert error_on < 1e-4, (on.label, error_on)
        assert error_on < 2.0 * error_off + 1e-5, (on.label, error_on, error_off)


@pytest.mark.slow
def test_panda_example_on_the_command_line(tmp_path: Path) -> None:
    """The README's command, with the installed console script, outside the checkout."""
    exe = shutil.which("aik-pin")
    assert exe is not None
    example = str(EXAMPLES / "panda_joint_limits.toml")
    table = subprocess.run(
        [exe, "run", example], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert table.returncode == 0, table.stderr
    rows = [line for line in table.stdout.splitlines() if line.split()[:1] in (["tik"], ["clik"])]
    assert len(rows) == 2 and all(row.rstrip().endswith("ok") for row in rows)
    proc = subprocess.run(
        [exe, "run", example, "--json", "--quiet"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    for c in json.loads(proc.stdout)["controllers"]:
        assert c["limits"]["within"] is True and c["limits"]["max_position_violation"] == 0.0


# ----------------------------------------------------------------------- anti-windup
class JointPath:
    """``x_d = fk(q_d(t))``: ``q_d`` goes from ``qa`` to ``qb`` in 0.25 s (a quintic), holds,
    and returns from t = 1.25 s; the arm's Jacobian gives the velocity and acceleration."""

    def __init__(self, arm: aik_pin.Arm, qa: np.ndarray, qb: np.ndarray):
        self.arm, self.qa, self.qb, self.dim = arm, qa, qb, arm.task.dim

    @staticmethod
    def _profile(t: float) -> tuple[float, float, float]:
        ramp = 0.25
        u = min(max((t if t < 1.25 else t - 1.25) / ramp, 0.0), 1.0)
        s, sd, sdd = (
            u**3 * (10 - 15 * u + 6 * u**2),
            30 * u**2 * (1 - u) ** 2 / ramp,
            60 * u * (1 - u) * (1 - 2 * u) / ramp**2,
        )
        return (s, sd, sdd) if t < 1.25 else (1 - s, -sd, -sdd)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = [], [], []
        dq = self.qb - self.qa
        for tk in np.atleast_1d(t):
            s, sd, sdd = self._profile(float(tk))
            q, qd = self.qa + s * dq, sd * dq
            jac, drift = self.arm.jacobian_and_drift(q, qd)
            for lst, value in zip(
                out, (self.arm.task_pose(q), jac @ qd, jac @ (sdd * dq) + drift), strict=True
            ):
                lst.append(value)
        return tuple(np.array(v) for v in out)  # type: ignore[return-value]


@pytest.mark.parametrize("name", ["sosmik", "csosm-aik", "tik"])
@pytest.mark.slow
def test_anti_windup_after_a_second_on_a_limit(two_link: aik_pin.Arm, name: str) -> None:
    """Joint 1 capped at 0.6 rad while the target asks for 0.9 rad from 0.15 s to 1.3 s."""
    qa, qb = np.array([0.3, 1.2]), np.array([0.9, 0.6])
    limits = JointLimits([-3.0, -3.0], [0.6, 3.0], [10.0, 10.0], [50.0, 50.0])
    path = JointPath(two_link, qa, qb)
    runs = {
        aw: aik_pin.track(
            two_link,
            path,
            laws_near_20()[name],
            q0=qa,
            duration=3.0,
            dt=1e-3,
            joint_limits=limits,
            anti_windup=aw,
        )
        for aw in (True, False)
    }
    for r in runs.values():
        assert r.within_limits and r.success
    held = runs[True].at_bound[:, 0]
    assert 1.0 < held.sum() * 1e-3 < 1.3  # about a second on the limit
    after = runs[True].t >= 1.5
    err = {aw: np.linalg.norm(r.error[after], axis=1) for aw, r in runs.items()}
    iae = {aw: float(e.sum() * 1e-3) for aw, e in err.items()}
    if name == "tik":  # no state to wind up: the same run
        np.testing.assert_allclose(runs[True].q, runs[False].q, atol=1e-12)
        return
    assert iae[True] < 0.1 * iae[False], iae
    assert err[True].max() < 0.5 * err[False].max()
    assert err[True][-1] < 1e-2

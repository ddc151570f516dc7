"""Tests of the compiled step (:mod:`aik_pin.sim.compiled`, :mod:`aik_pin.sim.kernels`): every
law, task, integrator, uncertainty kind and joint limits, in ``track()`` and ``Tracker.step``.

Second opinion: the readable Python path (``AIK_PIN_COMPILED=0``). The two agree to 1e-12 of
each recorded signal's size (a velocity-level law's ``qddot``: to its command's size over
the step, ``|qdot| / dt``). ``tests/test_compiled_coverage.py`` covers the joint kinds.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from path_helpers import both_paths, tick_rows, tick_scale

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK
from aik_pin.model import robots
from aik_pin.model.limits import JointLimits
from aik_pin.sim import compiled
from aik_pin.trajectories import Circle, PoseTrajectory, preset
from aik_pin.uncertainty import (
    JacobianOffset,
    JointOffsets,
    LinkLengths,
    LinkScale,
    RandomPlacements,
    SinusoidLinks,
)

TOL = 1e-12
FIELDS = ("q", "qdot", "qddot", "x", "xdot", "error", "damping_factor")
LAWS: dict[str, Callable[[], Any]] = {
    "tik": lambda: TIK(Kp=450.0, Kd=450.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=50.0),
}
_BOUND = {"qddot": "acceleration", "qdot": "velocity"}
Q3 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
Q5 = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.3])


def _callable_offset(q: np.ndarray) -> np.ndarray:
    """A user's ``Delta J(q)`` (its rate by finite differences)."""
    s, c = math.sin(q[0]), math.cos(q[0])
    return 0.05 * np.array([[s, 0.0, 0.0], [0.0, c, 0.0], [0.0, 0.0, s * c]])


UNCERTAINTIES: dict[str, Callable[[], Any]] = {
    "none": lambda: None,
    "lengths": lambda: LinkLengths([0.55, 0.5, 0.45], at=0.05),
    "lengths-plant": lambda: LinkLengths([0.55, 0.5, 0.45], at=0.05, target="plant"),
    "scale": lambda: LinkScale(1.1, at=0.05),
    "joint-offsets": lambda: JointOffsets([0.05, -0.05, 0.02], at=0.05),
    "random": lambda: RandomPlacements(std_translation=0.01, std_rotation=0.02, seed=1),
    "sinusoid-plant": lambda: SinusoidLinks(
        base=[0.5, 0.5, 0.5], amplitude=[0.05, 0.02, 0.0], frequency=2.0, target="plant"
    ),
    "eq45": lambda: JacobianOffset(builtin="paper-eq45", at=0.05),
    "callable": lambda: JacobianOffset(function=_callable_offset, at=0.05),
}


def _ur5_circle(task: str) -> tuple[aik_pin.Arm, Any]:
    arm = robots.example("ur5", task="position")
    x0 = arm.task_pose(Q5)
    circle = Circle(tuple(x0 - [0.1, 0, 0]), 0.1, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    if task == "pose":
        return robots.example("ur5", task="pose"), PoseTrajectory(circle)
    return arm, circle


def _case(task: str) -> tuple[aik_pin.Arm, Any, np.ndarray]:
    if task == "planar":
        return robots.three_link(), preset("paper-three-link"), Q3
    if task == "planar-position":
        return robots.two_link(), preset("paper-two-link"), np.array([0.3, 1.2])
    arm, trajectory = _ur5_circle(task)
    return arm, trajectory, Q5


def _assert_equal(reference: Any, fast: Any) -> None:
    assert fast.success == reference.success and fast.message == reference.message
    for field in FIELDS:
        a, b = np.asarray(getattr(reference, field)), np.asarray(getattr(fast, field))
        if field == "qddot" and reference.law == "clik":
            # a velocity-level law's qddot is (qdot_cmd - qdot) / dt: compare dt * qddot,
            # the command's own scale, or rounding is counted 1 / dt times
            a, b = a * reference.dt, b * reference.dt
        assert a.shape == b.shape, field
        scale = max(1.0, float(np.max(np.abs(a), initial=0.0)))
        assert float(np.max(np.abs(a - b), initial=0.0)) <= TOL * scale, field
    for name, value in reference.states.items():
        np.testing.assert_allclose(fast.states[name], value, rtol=0, atol=TOL * 10)


def _track(arm: aik_pin.Arm, trajectory: Any, q0: np.ndarray, law: str, **kw: Any) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return aik_pin.track(
            arm, trajectory, LAWS[law](), q0=q0, duration=kw.pop("duration", 0.2), dt=1e-3, **kw
        )


@pytest.mark.parametrize("integrator", ["semi-implicit-euler", "rk4"])
@pytest.mark.parametrize("task", ["planar", "planar-position", "position", "pose"])
@pytest.mark.parametrize("law", list(LAWS))
def test_track_equals_the_readable_path(
    monkeypatch: pytest.MonkeyPatch, law: str, task: str, integrator: str
) -> None:
    arm, trajectory, q0 = _case(task)
    reference, fast = both_paths(
        monkeypatch, lambda: _track(arm, trajectory, q0, law, integrator=integrator)
    )
    assert reference.steps > 100
    _assert_equal(reference, fast)


@pytest.mark.parametrize("kind", list(UNCERTAINTIES))
@pytest.mark.parametrize("law", list(LAWS))
def test_uncertainties_equal_the_readable_path(
    monkeypatch: pytest.MonkeyPatch, law: str, kind: str
) -> None:
    arm, trajectory, q0 = _case("planar")
    for integrator in ("semi-implicit-euler", "rk4"):
        reference, fast = both_paths(
            monkeypatch,
            lambda i=integrator: _track(  # type: ignore[misc]
                arm, trajectory, q0, law, integrator=i, uncertainty=UNCERTAINTIES[kind]()
            ),
        )
        _assert_equal(reference, fast)


@pytest.mark.parametrize("law", list(LAWS))
def test_untouched_joint_limits_equal_the_readable_path(
    monkeypatch: pytest.MonkeyPatch, law: str
) -> None:
    """Limits on, none reached: both paths go through the limited solve's box test."""
    arm, trajectory = _ur5_circle("position")
    limits = JointLimits.from_model(arm.model, acceleration=1e4)
    reference, fast = both_paths(
        monkeypatch, lambda: _track(arm, trajectory, Q5, law, joint_limits=limits, duration=0.5)
    )
    _assert_equal(reference, fast)


@pytest.mark.parametrize("law", list(LAWS))
def test_joint_limits_equal_the_readable_path(monkeypatch: pytest.MonkeyPatch, law: str) -> None:
    """Joints at half the acceleration (CLIK: speed) that the UR5 circle asks for, so that
    the limited solve's QP engages.

    Its Hessian ``J^T J + mu^2 I`` has ``mu^2 = 1e-6 |J|_F^2 / nv``: a condition number near
    1e7, so the readable path itself moves by about 1e-9 when its start moves by 1e-15.
    The compiled path must stay within ten times that spread of the reference.
    """
    arm, trajectory = _ur5_circle("position")
    free = _track(arm, trajectory, Q5, law, duration=0.5)
    held = "qddot" if LAWS[law]().order == 2 else "qdot"  # what the law commands
    bound = 0.5 * float(np.max(np.abs(getattr(free, held))))
    limits = dataclasses.replace(JointLimits.from_model(arm.model), **{_BOUND[held]: bound})

    def run(q0: np.ndarray = Q5) -> Any:
        return _track(arm, trajectory, q0, law, joint_limits=limits, duration=0.5)

    reference, fast = both_paths(monkeypatch, run)
    monkeypatch.setenv(compiled.SWITCH, "0")
    nudged = run(Q5 + 1e-15)
    assert np.max(np.abs(getattr(reference, held))) <= bound + 1e-6
    assert fast.success == reference.success
    for field in FIELDS:
        a, b, c = (np.asarray(getattr(r, field)) for r in (reference, fast, nudged))
        spread = float(np.max(np.abs(a - c), initial=0.0))
        assert float(np.max(np.abs(a - b), initial=0.0)) <= 10.0 * spread + TOL, field


@pytest.mark.parametrize("jitter", [False, True])
@pytest.mark.parametrize("task", ["planar", "position", "pose"])
@pytest.mark.parametrize("law", list(LAWS))
def test_tracker_step_equals_the_readable_path(
    monkeypatch: pytest.MonkeyPatch, law: str, task: str, jitter: bool
) -> None:
    arm, trajectory, q0 = _case(task)
    untouched = JointLimits.from_model(arm.model, acceleration=1e4)  # the QP: see above
    dt = 1e-3
    for kind, limits in (("none", None), ("eq45" if task == "planar" else "none", untouched)):

        def run(kind: str = kind, limits: Any = limits) -> np.ndarray:
            tracker = aik_pin.Tracker(
                arm,
                trajectory,
                LAWS[law](),
                uncertainty=UNCERTAINTIES[kind](),
                period=None if jitter else dt,
                joint_limits=limits,
            )
            return tick_rows(tracker, q0.copy(), dt, 200, jitter)

        reference, fast = both_paths(monkeypatch, run)
        scale = tick_scale(reference, arm.nv)
        assert np.all(np.abs(reference - fast) <= TOL * scale)


@pytest.mark.parametrize("law", list(LAWS))
def test_damped_steps_equal_the_readable_path(monkeypatch: pytest.MonkeyPatch, law: str) -> None:
    """From a stretched-out two-link arm the inverse damps: the kernel's damped solve
    (sigma_min from the singular values) equals DampedInverse.solve."""
    arm = robots.two_link()
    q0 = np.array([0.0, 0.02])
    x0 = arm.task_pose(q0)
    inward = Circle((x0[0] - 0.3, x0[1]), 0.3, 2.0)
    reference, fast = both_paths(monkeypatch, lambda: _track(arm, inward, q0, law, duration=0.6))
    assert np.any(reference.damping_factor > 0.0)
    _assert_equal(reference, fast)


def test_damped_steps_stay_compiled_and_python_solves_are_counted(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A square task driven from a stretched-out arm damps (sigma_min < threshold): the
    kernel damps those steps itself. A 3-row task on 2 joints has more rows than joints:
    every step goes through DampedInverse.solve in Python, and is counted."""
    monkeypatch.setenv(compiled.SWITCH, "1")
    arm = robots.two_link()
    q, v = np.array([0.0, 0.02]), np.zeros(2)  # stretched out: sigma_min ~ 0.026 m/rad
    x0 = arm.task_pose(q)
    inward = Circle((x0[0] - 0.3, x0[1]), 0.3, 2.0)
    tracker = aik_pin.Tracker(arm, inward, LAWS["tik"](), period=1e-3)
    tracker.reset(q, v)
    damped = 0
    for k in range(600):
        cmd = tracker.step(k * 1e-3, q, v)
        q, v = cmd.q_ref, cmd.qdot_ref
        damped += cmd.damping_factor > 0.0
    assert tracker.loop is not None and tracker.loop.compiled is not None
    assert damped > 0 and tracker.loop.compiled.python_solves == 0

    from aik_pin.model.urdfgen import uniform_chain_urdf

    chain = aik_pin.load_arm(uniform_chain_urdf(2), task="position")
    q2 = np.full(2, 0.3)
    x2 = chain.task_pose(q2)
    circle = Circle(tuple(x2 - [0.02, 0, 0]), 0.02, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    tracker = aik_pin.Tracker(chain, circle, LAWS["tik"](), period=1e-3)
    tracker.reset(q2)
    for k in range(50):
        tracker.step(k * 1e-3, q2, np.zeros(2))
    assert tracker.loop is not None and tracker.loop.compiled is not None
    assert tracker.loop.compiled.python_solves == 50


def test_reference_path_is_selected_by_the_switch(monkeypatch: pytest.MonkeyPatch) -> None:
    arm, trajectory, q0 = _case("planar")
    for value, expected in (("0", False), ("1", True)):
        monkeypatch.setenv(compiled.SWITCH, value)
        tracker = aik_pin.Tracker(arm, trajectory, LAWS["tik"](), period=1e-3)
        tracker.reset(q0)
        assert (tracker.loop is not None and tracker.loop.compiled is not None) == expected
    pose_arm, pose_trajectory, _ = _case("pose")
    tracker = aik_pin.Tracker(pose_arm, pose_trajectory, LAWS["tik"]())
    tracker.reset(Q5)
    assert tracker.loop is not None and tracker.loop.compiled is None


def test_automatic_choice(monkeypatch: pytest.MonkeyPatch) -> None:
    """Unset: short runs stay readable while the kernels are not loaded (importing numba
    and loading them costs more than a short run saves), long runs go compiled."""
    monkeypatch.delenv(compiled.SWITCH, raising=False)
    monkeypatch.delitem(sys.modules, "aik_pin.sim.kernels", raising=False)
    assert not compiled.wanted(compiled.AUTO_EVALUATIONS - 1)
    assert compiled.wanted(compiled.AUTO_EVALUATIONS)
    monkeypatch.setenv(compiled.SWITCH, "0")
    assert not compiled.wanted(1e9)
    monkeypatch.setenv(compiled.SWITCH, "1")
    assert compiled.wanted(1)


@pytest.mark.parametrize("law", list(LAWS))
def test_loop_switches_path_between_calls(monkeypatch: pytest.MonkeyPatch, law: str) -> None:
    """Both paths keep their state in one buffer, so a loop made compiled between two ticks
    (``ClosedLoop.use_compiled``, as ``track()`` does after the reset) continues the
    readable run exactly. A tracker itself never switches (tests/test_tick_latency.py)."""
    arm, trajectory, q0 = _case("planar")

    def run(switch_at: int | None) -> np.ndarray:
        tracker = aik_pin.Tracker(arm, trajectory, LAWS[law](), period=1e-3, compiled=False)
        q, v = q0.copy(), np.zeros(arm.nv)
        tracker.reset(q, v)
        assert tracker.loop is not None
        rows = []
        for k in range(200):
            if k == switch_at:
                assert tracker.loop.take_compiled(True)
            cmd = tracker.step(k * 1e-3, q, v)
            q, v = cmd.q_ref, cmd.qdot_ref
            parts = (cmd.qddot, cmd.qdot_ref, cmd.q_ref, cmd.x_d, cmd.x, cmd.error)
            rows.append(np.concatenate([*parts, [cmd.damping_factor, cmd.horizon]]))
        return np.array(rows)

    reference, mixed = run(None), run(50)
    scale = tick_scale(reference, arm.nv)
    assert np.all(np.abs(reference - mixed) <= TOL * scale)


def test_the_reports_switch_sets_the_compiled_path_for_its_workers_and_restores(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``batch_switch`` (the report's Monte Carlo sweep): inside, processes it starts see
    ``AIK_PIN_COMPILED=1``; after, the environment is as before; a user's ``0`` is kept."""
    import os

    monkeypatch.delenv(compiled.SWITCH, raising=False)
    with compiled.batch_switch():
        assert os.environ[compiled.SWITCH] == "1"
        assert compiled.wanted(10)  # a short run goes compiled inside
    assert compiled.SWITCH not in os.environ and not compiled.wanted(10)
    monkeypatch.setenv(compiled.SWITCH, "0")
    with compiled.batch_switch():
        assert os.environ[compiled.SWITCH] == "0" and not compiled.batch_wants()
    monkeypatch.setenv(compiled.SWITCH, "auto")
    with compiled.batch_switch():
        assert os.environ[compiled.SWITCH] == "1"
    assert os.environ[compiled.SWITCH] == "auto"

"""The multi-task loop's two paths agree: ``track_tasks(..., compiled=True)`` (the numba
numerics of :mod:`aik_pin.ik.compiled`) against ``compiled=False`` (the readable
:mod:`aik_pin.ik.numerics` and :mod:`aik_pin.ik.hierarchy`, the second opinion).

Every task kind (position on a circle, orientation, pose, an axes subset relative to another
frame, joint, centre of mass, posture), on a fixed, a planar-root and a free-flyer UR5, a UR5
with a continuous joint and a chain with prismatic joints, under every law, with and without
the URDF's joint limits. Every recorded signal agrees to ``1e-9 (1 + max|signal|)``; the
steps the limits bound agree exactly.

The numba compilation takes about 20 s per process (not cached on disk), so every test here
is marked slow.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, ComTask, FrameTask, JointTask, PostureTask
from aik_pin.ik import compiled, numerics
from aik_pin.model.urdfgen import random_chain_urdf
from aik_pin.trajectories import Circle

pytestmark = pytest.mark.slow

#: The UR5's arm joints at the start: elbow bent, wrist away from singularities [rad].
UR5_Q = (0.0, -1.2, 1.6, -1.9, -1.57, 0.0)
DT = 1e-3

#: The laws and gains of examples/panda_pose.py, each with its posture task's law.
LAWS: dict[str, Callable[[], tuple[Any, Any]]] = {
    "tik": lambda: (TIK(Kp=400.0, Kd=40.0), TIK(Kp=10.0, Kd=2.0 * np.sqrt(10.0))),
    "sosmik": lambda: (
        SOSMIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0, Kr=900.0),
        TIK(Kp=10.0, Kd=2.0 * np.sqrt(10.0)),
    ),
    "csosm-aik": lambda: (
        CSOSMAIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0),
        TIK(Kp=10.0, Kd=2.0 * np.sqrt(10.0)),
    ),
    "clik": lambda: (CLIK(K=20.0), CLIK(K=10.0)),
}


@pytest.fixture(scope="module", autouse=True)
def _numba() -> None:
    """Without numba ``compiled=True`` falls back to the readable numerics: nothing to test."""
    pytest.importorskip("numba")
    assert compiled.numerics_for(True) is not numerics


@functools.cache
def _arm(kind: str) -> tuple[aik_pin.Arm, np.ndarray]:
    """An arm and its start ``q``: ``fixed``, ``planar``, ``free-flyer`` UR5s,
    ``continuous`` (the UR5 with a continuous shoulder pan), ``prismatic`` (a seeded
    4-joint chain, revolute and prismatic)."""
    if kind == "prismatic":
        xml = random_chain_urdf(3, 4, joint_types=["prismatic", "revolute"])
        arm = aik_pin.load_arm(xml, "ee", "position")
        return arm, np.array([0.3, 0.1, -0.4, 0.2])
    if kind == "continuous":
        import example_robot_data as erd

        text = Path(erd.robots_loader.ROBOTS["ur5"]().df_path).read_text(encoding="utf-8")
        head, tail = text.split('<joint name="shoulder_pan_joint" type="revolute">', 1)
        xml = head + '<joint name="shoulder_pan_joint" type="continuous">' + tail
        arm = aik_pin.load_arm(xml, "tool0", "position")
        assert (arm.nq, arm.nv) == (7, 6)
        q = np.array([np.cos(0.4), np.sin(0.4), *UR5_Q[1:]])
        return arm, q
    arm = aik_pin.robots.example("ur5", root=kind)
    q = arm.neutral()
    q[arm.nq - 6 :] = UR5_Q
    return arm, q


def _circle(arm: aik_pin.Arm, q0: np.ndarray, frame: str) -> Circle:
    """A 5 cm circle of period 1 s through ``frame``'s start position, in the x-y plane."""
    snap = aik_pin.Snapshot(arm.model).update(q0, np.zeros(arm.nv))
    start = snap.frame(snap.frame_id(frame)).placement.translation
    return Circle(center=tuple(start - [0.05, 0.0, 0.0]), radius=0.05, period=1.0)


def _every_kind(arm: aik_pin.Arm, q0: np.ndarray) -> list[Any]:
    """Position, orientation, relative axes subset, joint, com and posture on four levels."""
    if arm.frame == "ee":  # the prismatic chain: no orientation or relative frame task
        return [
            FrameTask("ee", "position", position=_circle(arm, q0, "ee"), name="ee"),
            JointTask(["joint2"], values=[0.2], priority=1, name="slide", weight=2.0),
            ComTask(axes=("x", "y"), priority=1, name="com"),
            PostureTask(priority=2, name="posture"),
        ]
    return [
        FrameTask("tool0", "position", position=_circle(arm, q0, "tool0"), name="tcp"),
        FrameTask("wrist_3_link", "orientation", weight=0.5, name="rot"),
        FrameTask(
            "wrist_1_link",
            "position",
            axes=("x", "z"),
            relative_to="upper_arm_link",
            priority=1,
            name="rel",
        ),
        JointTask(["wrist_3_joint"], values=[0.3], priority=1, name="wrist"),
        ComTask(axes=("x", "y"), priority=2, name="com"),
        PostureTask(priority=3, name="posture", weight=0.1),
    ]


def _pose_and_posture(arm: aik_pin.Arm, q0: np.ndarray, posture_law: Any) -> list[Any]:
    """The case of examples/panda_pose.py: a pose on a circle, a posture with its own law."""
    return [
        FrameTask("tool0", "pose", position=_circle(arm, q0, "tool0"), name="tcp"),
        PostureTask(priority=1, law=posture_law, name="posture"),
    ]


def _signals(run: aik_pin.TaskRun) -> dict[str, np.ndarray]:
    out = {"q": run.q, "qdot": run.qdot, "qddot": run.qddot, "damping": run.damping_factor}
    for task in run.tasks:
        out[f"{task.name}.x"], out[f"{task.name}.error"] = task.x, task.error
        for name, values in task.states.items():
            out[f"{task.name}.{name}"] = values
    return out


def _assert_paths_equal(run: Callable[[bool], aik_pin.TaskRun]) -> aik_pin.TaskRun:
    readable, fast = run(False), run(True)
    assert readable.success and fast.success, (readable.message, fast.message)
    np.testing.assert_array_equal(fast.t, readable.t)
    np.testing.assert_array_equal(fast.limited, readable.limited)
    want, got = _signals(readable), _signals(fast)
    assert got.keys() == want.keys()
    for name, ref in want.items():
        atol = 1e-9 * (1.0 + float(np.max(np.abs(ref), initial=0.0)))
        np.testing.assert_allclose(got[name], ref, rtol=0.0, atol=atol, err_msg=name)
    return readable


@pytest.mark.parametrize("limits", [False, True], ids=["free", "limited"])
@pytest.mark.parametrize("kind", ["fixed", "planar", "free-flyer", "continuous", "prismatic"])
def test_every_task_kind_on_every_arm(kind: str, limits: bool) -> None:
    arm, q0 = _arm(kind)

    def run(fast: bool) -> aik_pin.TaskRun:
        return aik_pin.track_tasks(
            arm,
            _every_kind(arm, q0),
            TIK(Kp=400.0, Kd=40.0),
            q0=q0,
            duration=0.15,
            dt=DT,
            joint_limits=limits,
            compiled=fast,
        )

    result = _assert_paths_equal(run)
    assert not limits or result.limited.any()  # the QP cascade ran on both paths


@pytest.mark.parametrize("limits", [False, True], ids=["free", "limited"])
@pytest.mark.parametrize("law", list(LAWS))
def test_every_law_on_pose_and_posture(law: str, limits: bool) -> None:
    arm, q0 = _arm("fixed")

    def run(fast: bool) -> aik_pin.TaskRun:
        main, rest = LAWS[law]()
        return aik_pin.track_tasks(
            arm,
            _pose_and_posture(arm, q0, rest),
            main,
            q0=q0,
            duration=0.15,
            dt=DT,
            joint_limits=limits,
            compiled=fast,
        )

    _assert_paths_equal(run)


def test_rk4_on_the_planar_root() -> None:
    arm, q0 = _arm("planar")

    def run(fast: bool) -> aik_pin.TaskRun:
        return aik_pin.track_tasks(
            arm,
            _every_kind(arm, q0),
            TIK(Kp=400.0, Kd=40.0),
            q0=q0,
            duration=0.1,
            dt=DT,
            integrator="rk4",
            compiled=fast,
        )

    _assert_paths_equal(run)

"""Bad input to the multi-task step: one clear aik_pin error, never a silent success."""

from __future__ import annotations

import numpy as np
import pytest

import aik_pin
from aik_pin import FrameTask, JointTask, PostureTask, Snapshot
from aik_pin.errors import AikPinError, InvalidInput
from aik_pin.limits import joint_limits
from aik_pin.model.limits import JointLimits

UR5_Q0 = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.3])


def _ur5() -> aik_pin.Arm:
    return aik_pin.robots.example("ur5")


def test_an_unreachable_target_stops_the_run_unsuccessfully() -> None:
    arm = _ur5()
    far = FrameTask("tool0", "position", position=[3.0, 0.11, 0.26], name="tool")
    run = aik_pin.track_tasks(arm, [far], aik_pin.CLIK(K=20.0), q0=UR5_Q0, duration=0.5, dt=1e-3)
    assert not run.success
    assert "'tool' task's error passed" in run.message
    joint = JointTask(["elbow_joint"], [10.0])
    run = aik_pin.track_tasks(arm, [joint], aik_pin.CLIK(K=20.0), q0=UR5_Q0, duration=0.5, dt=1e-3)
    assert not run.success


def test_a_posture_far_from_its_rest_is_not_a_divergence() -> None:
    arm = _ur5()
    rest = UR5_Q0 + np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    tasks = [FrameTask("tool0", "position"), PostureTask(rest, priority=1, law=aik_pin.CLIK(K=1.0))]
    run = aik_pin.track_tasks(arm, tasks, aik_pin.CLIK(K=20.0), q0=UR5_Q0, duration=0.2, dt=1e-3)
    assert run.success, run.message


@pytest.mark.parametrize(
    "make",
    [
        lambda: FrameTask("tool0", wieght=1.0),
        lambda: PostureTask(values=[0.0]),
        lambda: FrameTask("tool0", "position", orientation=np.eye(3)),
        lambda: FrameTask("tool0", "orientation", position=[0.0, 0.0, 0.0]),
        lambda: FrameTask("tool0", "position", axes="xz"),
        lambda: FrameTask("tool0", weight=-1.0),
        lambda: FrameTask("tool0", weight=float("nan")),
        lambda: aik_pin.ComTask(axes="xy"),
    ],
)
def test_bad_task_arguments_are_refused_when_the_task_is_made(make) -> None:
    with pytest.raises(InvalidInput):
        make()


def test_an_empty_name_gives_the_frames_name() -> None:
    assert FrameTask("tool0", name="").name == "tool0"


def test_snapshot_update_refuses_bad_states() -> None:
    snap = Snapshot(_ur5().model)
    with pytest.raises(InvalidInput):
        snap.update(np.full(6, np.nan), np.zeros(6))
    with pytest.raises(InvalidInput):
        snap.update(np.zeros(5), np.zeros(6))
    with pytest.raises(AikPinError):
        snap.frame(10**6)


def test_solve_refuses_a_snapshot_without_state_a_foreign_model_and_bad_periods() -> None:
    arm = _ur5()
    task = [FrameTask("tool0", "position", position=[0.4, 0.1, 0.3])]
    with pytest.raises(InvalidInput, match="no state yet"):
        aik_pin.solve(Snapshot(arm.model), task)
    snap = Snapshot(arm.model).update(UR5_Q0, np.zeros(6))
    panda = aik_pin.robots.example("panda")
    other = Snapshot(panda.model).update(panda.neutral(), np.zeros(panda.nv))
    with pytest.raises(InvalidInput, match="another model"):
        aik_pin.solve(snap, task, measured=other)
    with pytest.raises(InvalidInput, match="limit is for 7 joints"):
        aik_pin.solve(snap, task, joint_limits(JointLimits.from_model(panda.model)), h=0.01)
    for h in (float("nan"), -0.01, float("inf")):
        with pytest.raises(InvalidInput, match="h"):
            aik_pin.solve(snap, task, h=h)

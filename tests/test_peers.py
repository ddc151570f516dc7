"""pink and mink as laws of aik_pin (:mod:`aik_pin.peers`).

The second opinion is each library's own loop, written here by hand from its documented
API only: a configuration at ``q``, one frame task whose target is the desired pose (led by
``xdot_d / K``), ``solve_ik`` with its defaults, and ``q`` integrated with the velocity. On
a nominal case the law inside :func:`aik_pin.track` must give the same joint velocities.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import aik_pin
from aik_pin.experiment.loader import build_controller, load_experiment
from aik_pin.experiment.trajectory import trajectory_from_table
from aik_pin.model import robots

pink = pytest.importorskip("pink")
mink = pytest.importorskip("mink")

from aik_pin.peers import MinkLaw, PinkLaw  # noqa: E402
from aik_pin.peers.mink_law import SITE, MuJoCoCopy  # noqa: E402

DT, DURATION, OMEGA = 1e-3, 0.3, 20.0
Q0 = {
    "ur5": [0.0, -1.2, 1.6, -1.9, -1.57, 0.0],
    "panda": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
}
FRAMES = {"ur5": "tool0", "panda": "panda_hand_tcp"}


def _arm(name: str) -> aik_pin.Arm:
    return robots.example(name, frame=FRAMES[name], task="position")


def _circle(arm: aik_pin.Arm, q0: np.ndarray) -> aik_pin.trajectories.Trajectory:
    exp = load_experiment(f"examples/{arm.name}_circle.toml")
    return trajectory_from_table(exp.trajectory, arm, q0)


def _samples(arm: aik_pin.Arm, trajectory: object, t: np.ndarray) -> tuple[np.ndarray, ...]:
    x_d, xdot_d, _ = trajectory.sample(t)  # type: ignore[attr-defined]
    return x_d, xdot_d


def _pink_by_hand(arm: aik_pin.Arm, trajectory: object, q0: np.ndarray) -> np.ndarray:
    model, data = arm.model, arm.model.createData()
    frame = model.frames[arm.frame_id].name
    task = pink.FrameTask(frame, position_cost=1.0, orientation_cost=0.0, gain=OMEGA * DT)
    t = np.arange(int(round(DURATION / DT))) * DT
    x_d, xdot_d = _samples(arm, trajectory, t)
    q, velocities = q0.copy(), []
    for k in range(t.size):
        configuration = pink.Configuration(model, data, q)
        rotation = configuration.get_transform_frame_to_world(frame).rotation
        task.set_target(pin.SE3(rotation, x_d[k] + xdot_d[k] / OMEGA))
        v = pink.solve_ik(configuration, [task], DT, solver="daqp")
        velocities.append(v)
        q = pin.integrate(model, q, v * DT)
    return np.array(velocities)


def _mink_by_hand(arm: aik_pin.Arm, trajectory: object, q0: np.ndarray) -> np.ndarray:
    copy = MuJoCoCopy(arm)
    copy.follow(arm.model, arm.frame_id)
    configuration = mink.Configuration(copy.model)
    task = mink.FrameTask(SITE, "site", position_cost=1.0, orientation_cost=0.0, gain=OMEGA * DT)
    t = np.arange(int(round(DURATION / DT))) * DT
    x_d, xdot_d = _samples(arm, trajectory, t)
    q, velocities = copy.qpos_of(q0).copy(), []
    for k in range(t.size):
        configuration.update(q)
        rotation = configuration.get_transform_frame_to_world(SITE, "site").rotation()
        task.set_target(
            mink.SE3.from_rotation_and_translation(rotation, x_d[k] + xdot_d[k] / OMEGA)
        )
        v = mink.solve_ik(configuration, [task], DT, solver="daqp")
        velocities.append(v[copy.dofs])
        q = q.copy()
        q[copy.qpos] += v[copy.dofs] * DT
    return np.array(velocities)


@pytest.mark.parametrize(
    ("law", "by_hand", "arm_name"),
    [
        (PinkLaw, _pink_by_hand, "ur5"),
        (PinkLaw, _pink_by_hand, "panda"),
        (MinkLaw, _mink_by_hand, "ur5"),
        (MinkLaw, _mink_by_hand, "panda"),
    ],
)
def test_peer_inside_aik_pin_gives_its_own_loops_velocities(law, by_hand, arm_name):
    arm = _arm(arm_name)
    q0 = np.array(Q0[arm_name])
    trajectory = _circle(arm, q0)
    result = aik_pin.track(
        arm, trajectory, law.matched(OMEGA), q0=q0, duration=DURATION - DT, dt=DT
    )
    assert result.success
    expected = by_hand(arm, trajectory, q0)
    # the velocity commanded at sample k is the joint velocity of sample k + 1
    np.testing.assert_allclose(
        result.qdot[1:], expected[: result.qdot.shape[0] - 1], rtol=0.0, atol=1e-9
    )
    assert np.max(np.abs(expected)) > 0.05  # the arm moves: the comparison is not of zeros


def test_mujoco_copy_follows_an_edited_model():
    arm = robots.example("ur5", frame="tool0", task="position")
    edited = arm.copy()
    bound = aik_pin.uncertainty.LinkScale(factor=1.15).bind(edited)
    bound.update(0.0)
    copy = MuJoCoCopy(edited)
    copy.follow(edited.model, edited.frame_id)
    configuration = mink.Configuration(copy.model)
    data = edited.model.createData()
    for q in robots.random_configurations(edited, 5, seed=3):
        configuration.update(copy.qpos_of(q))
        pin.framesForwardKinematics(edited.model, data, q)
        mine = configuration.get_transform_frame_to_world(SITE, "site")
        np.testing.assert_allclose(mine.translation(), data.oMf[edited.frame_id].translation,
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(mine.rotation().as_matrix(),
                                   data.oMf[edited.frame_id].rotation, atol=1e-12)  # fmt: skip


def test_peer_law_from_toml_and_bandwidth():
    law = aik_pin.controllers.law_class("pink").matched(25.0)
    assert law.order == 1 and law.gains_for(3)["K"].tolist() == [25.0] * 3
    text = open("examples/ur5_circle.toml").read().split("[[controller]]")[0]
    text += '[[controller]]\nlaw = "mink"\nbandwidth = 20.0\n'
    text += '[[controller]]\nlaw = "pink"\nK = 15.0\nfeedforward = "none"\n'
    exp = load_experiment(text)
    mink_law, pink_law = (build_controller(spec) for spec in exp.controllers)
    assert isinstance(mink_law, MinkLaw) and mink_law.gains_for(3)["K"].tolist() == [20.0] * 3
    assert isinstance(pink_law, PinkLaw) and pink_law.feedforward == "none"
    for bad in ([1.0, 2.0, 3.0], "fast", []):
        with pytest.raises(aik_pin.InvalidGain, match="one task gain"):
            PinkLaw(bad)
    with pytest.raises(aik_pin.InvalidGain, match="K dt = 2 > 1"):
        MinkLaw(2000.0).task_gain(1e-3)


def test_peer_refuses_aik_pin_joint_limits_and_a_missing_period():
    arm = _arm("ur5")
    q0 = np.array(Q0["ur5"])
    trajectory = _circle(arm, q0)
    with pytest.raises(aik_pin.InvalidInput, match="its own default limits"):
        aik_pin.track(arm, trajectory, PinkLaw(20.0), q0=q0, duration=0.01, dt=DT,
                      joint_limits=True)  # fmt: skip
    tracker = aik_pin.Tracker(arm, trajectory, MinkLaw(20.0))
    tracker.reset(q0)
    with pytest.raises(aik_pin.InvalidInput, match="needs a fixed period"):
        tracker.step(0.0, q0, np.zeros(arm.nv))

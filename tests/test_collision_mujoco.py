"""MuJoCo's world with aik_pin's obstacles (:mod:`aik_pin.plants.mujoco_world`): the MuJoCo
plant counts its contacts with them at every tick, and the replay check
(:func:`aik_pin.collision.mujoco_check.mujoco_contacts`) builds the same world."""

from __future__ import annotations

import numpy as np
import pytest

import aik_pin
from aik_pin import trajectories
from aik_pin.collision import Line
from aik_pin.errors import InvalidInput

pytest.importorskip("mujoco")

from aik_pin.collision.mujoco_check import mujoco_contacts  # noqa: E402
from aik_pin.plants import MuJoCoPlant  # noqa: E402

pytestmark = pytest.mark.mujoco

Q0 = np.array([2.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # examples/panda_obstacle.toml
BOX = dict(shape="box", size=[0.2, 0.1, 0.12], position=[-0.4393, 0.2728, 0.4869])


@pytest.fixture(scope="module")
def panda() -> aik_pin.Arm:
    return aik_pin.robots.example("panda_collision")


def test_each_shape_touches_the_hand_and_none_far_away(panda):
    tcp = panda.placement(Q0).translation
    for shape, size in (("sphere", 0.05), ("box", [0.1, 0.1, 0.1]), ("capsule", [0.03, 0.1])):
        near = aik_pin.Obstacle(shape, size, position=tcp)
        far = aik_pin.Obstacle(shape, size, position=tcp + [0.0, 0.0, 1.5])
        assert mujoco_contacts(panda, [near], Q0[None])[0] > 0, shape
        assert mujoco_contacts(panda, [far], Q0[None])[0] == 0, shape


def test_a_moving_sphere_is_counted_only_while_it_crosses_the_hand(panda):
    tcp = panda.placement(Q0).translation
    side = np.array([0.0, 0.0, 0.5])
    sphere = aik_pin.Obstacle("sphere", 0.03, trajectory=Line(tcp + side, tcp - side, 2.0))
    t = np.array([0.0, 1.0, 2.0])  # above the hand, at it, below it
    counts = mujoco_contacts(panda, [sphere], np.tile(Q0, (3, 1)), t)
    assert counts[0] == 0 and counts[1] > 0 and counts[2] == 0
    with pytest.raises(InvalidInput, match="needs the samples' times"):
        mujoco_contacts(panda, [sphere], Q0[None])


def test_the_plant_refuses_what_its_world_cannot_hold():
    with pytest.raises(InvalidInput, match="aik_pin.Obstacle"):
        MuJoCoPlant(obstacles=["box"])  # type: ignore[list-item]


@pytest.mark.slow
def test_the_plant_counts_the_panda_hitting_the_box_as_the_replay_does(panda):
    """The single-task tracker has no avoidance: on the circle of examples/panda_obstacle.toml
    the hand runs into the box, the MuJoCo plant counts the contacts at its ticks, and the
    replay of the run's samples in the check's world counts the same ones."""
    x0 = panda.task_pose(Q0)
    u = np.array([1.0, 0.0, 0.0])
    circle = trajectories.Circle(tuple(x0 - 0.15 * u), 0.15, 3.0, tuple(u), (0.0, 1.0, 0.0))
    box = aik_pin.Obstacle(**BOX)
    plant = MuJoCoPlant(obstacles=[box])
    law = aik_pin.TIK(Kp=400.0, Kd=40.0)
    run = aik_pin.track(panda, circle, law, q0=Q0, duration=1.5, dt=1e-3, plant=plant)
    assert run.success and run.plant["obstacles"] == 1
    assert run.plant["obstacle_contact_ticks"] > 500
    replay = mujoco_contacts(panda, [box], run.q, run.t)
    assert replay[0] == 0
    # the plant counts at its reset and after each tick: one count per sample
    assert np.array_equal(replay, plant.obstacle_contacts)


@pytest.mark.slow
def test_the_panda_box_case_with_avoidance_has_no_mujoco_contact(tmp_path):
    """examples/panda_obstacle.toml under CSOSM-AIK: without [collision] MuJoCo counts
    contacts where aik_pin reports the penetration; with it, none, as aik_pin says. The
    report's section tabulates both runs and draws their distances."""
    pytest.importorskip("matplotlib")
    from aik_pin.bench.collision import obstacle_rows
    from aik_pin.report.collision import collision_section

    off, on = obstacle_rows(("csosm-aik",))
    assert not off.free and off.mujoco_contacts is not None and off.mujoco_contacts > 100
    assert on.free and on.mujoco_contacts == 0
    text = collision_section([off, on], tmp_path / "figures", tmp_path)
    assert f"| {off.law} | off | yes | NO |" in text and f"| {on.law} | on | yes | yes |" in text
    assert f"| {on.mujoco_contacts} |" in text and "run [s]" not in text
    assert f"{-1e3 * off.min_distance:.1f} mm" in text
    assert "](figures/panda_obstacle_distance.png)" in text
    assert (tmp_path / "figures" / "panda_obstacle_distance.png").stat().st_size > 0


def test_the_plant_moves_a_mocap_obstacle_along_its_trajectory(panda):
    """An arm held still while a sphere crosses its hand: the plant counts contacts only in
    the ticks the sphere is at the hand, as the replay at the same times does."""
    from types import SimpleNamespace

    tcp = panda.placement(Q0).translation
    side = np.array([0.0, 0.0, 0.5])
    sphere = aik_pin.Obstacle("sphere", 0.03, trajectory=Line(tcp + side, tcp - side, 2.0))
    plant = MuJoCoPlant(obstacles=[sphere])
    plant.reset(panda, Q0, np.zeros(panda.nv))
    hold = SimpleNamespace(qddot=np.zeros(panda.nv), qdot_ref=np.zeros(panda.nv), order=2)
    q, t = [], []
    for k in range(100):
        qk, _ = plant.advance(hold, 0.02)
        q.append(qk)
        t.append(0.02 * (k + 1))
    assert plant.obstacle_contacts[0] == 0  # at the reset
    counts = np.array(plant.obstacle_contacts[1:])
    assert counts[0] == 0 and counts[-1] == 0 and counts[45:55].max() > 0
    np.testing.assert_array_equal(counts, mujoco_contacts(panda, [sphere], np.array(q), t))
    assert plant.record()["obstacle_contact_ticks"] == int(np.sum(counts > 0))

"""Defects found by reading the loop's code, each with the run that shows it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import aik_pin as ap
from aik_pin import trajectories as tr
from aik_pin.model import robots
from aik_pin.sim.desired import DesiredSignals
from aik_pin.sim.plant import KinematicPlant

Q0 = [math.pi, -math.pi / 2, -math.pi / 2]
DT, DURATION = 1e-3, 0.1


class _EndsAt:
    """The paper's three-link circle, not defined after ``end`` [s] (NaN), counting its
    ``sample`` calls and the times asked."""

    def __init__(self, end: float):
        self.base, self.end, self.times = tr.preset("paper-three-link"), end, []
        self.dim = self.base.dim

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        t = np.asarray(t, dtype=float)
        self.times.append(t.copy())
        x, xdot, xddot = self.base.sample(t)
        return np.where((t > self.end + 1e-12)[:, None], np.nan, x), xdot, xddot


def test_track_with_a_plant_reads_the_grid_it_sampled():
    """The tracker's reset kept the grid ``track()`` had sampled only until then: a plant
    run sampled the trajectory again in blocks of 256 ticks, past the run's end, where
    this trajectory is not defined (the run was refused)."""
    trajectory = _EndsAt(DURATION)
    run = ap.track(
        robots.three_link(), trajectory, ap.CLIK.matched(20.0), q0=Q0, duration=DURATION,
        dt=DT, plant=KinematicPlant(),
    )  # fmt: skip
    assert run.success, run.message
    assert len(trajectory.times) == 1  # the grid of the run, sampled once
    np.testing.assert_array_equal(trajectory.times[0], run.t)
    plain = ap.track(
        robots.three_link(), trajectory, ap.CLIK.matched(20.0), q0=Q0, duration=DURATION,
        dt=DT,
    )  # fmt: skip
    np.testing.assert_array_equal(run.q, plain.q)


def test_reset_keeps_a_given_grid_at_its_origin_only():
    trajectory = _EndsAt(math.inf)
    signals = DesiredSignals(trajectory, 3, 1, DT)
    t = np.arange(4) * DT
    grid = signals.sample(t)
    signals.use_grid(t, grid)
    calls = len(trajectory.times)
    signals.reset(0.0)
    assert np.shares_memory(signals.at(2 * DT), grid)  # kept: read from the grid
    assert len(trajectory.times) == calls
    signals.reset(DT)  # another origin: sampled anew
    np.testing.assert_array_equal(signals.at(2 * DT), grid[2])
    assert len(trajectory.times) == calls + 1


def test_reset_samples_again_after_the_grid_was_left():
    """A tick past the given grid samples a block of its own; a reset then starts over
    (the block's first tick is not the grid's)."""
    trajectory = _EndsAt(math.inf)
    signals = DesiredSignals(trajectory, 3, 1, DT)
    t = np.arange(4) * DT
    signals.use_grid(t, signals.sample(t))
    beyond = signals.at(10 * DT)
    np.testing.assert_array_equal(beyond, signals.sample(np.array([10 * DT]))[0])
    signals.reset(0.0)
    np.testing.assert_array_equal(signals.at(DT), signals.sample(np.array([DT]))[0])
    assert trajectory.times[-2].size == 256  # a block from the tick asked, on the grid
    np.testing.assert_array_equal(trajectory.times[-2][:2], [DT, 2 * DT])


@pytest.mark.parametrize("law", [ap.CLIK.matched(20.0), ap.TIK([400.0] * 3, [40.0] * 3)])
def test_tracker_reset_after_a_run_restarts_the_same_run(law: ap.Controller):
    """A tracker reset twice at the same state gives the same ticks (the kept grid is the
    trajectory's, not a run's)."""
    tracker = ap.Tracker(robots.three_link(), tr.preset("paper-three-link"), law, period=DT)
    rows = []
    for _ in range(2):
        tracker.reset(Q0)
        q, v, out = np.array(Q0), np.zeros(3), []
        for k in range(20):
            cmd = tracker.step(k * DT, q, v)
            q, v = cmd.q_ref, cmd.qdot_ref
            out.append(q.copy())
        rows.append(np.array(out))
    np.testing.assert_array_equal(rows[0], rows[1])


def test_a_mujoco_run_ends_its_plant_at_the_last_sample():
    """``track()`` advanced the plant once more after its last sample: MuJoCo's contact
    count (in the result's plant record) held the state at ``t_N + dt``, which no sample
    shows, and missed the start. A sphere that reaches the held hand one period after the
    run's end makes it visible."""
    pytest.importorskip("mujoco")
    from aik_pin.collision import Line
    from aik_pin.collision.mujoco_check import mujoco_contacts
    from aik_pin.plants import MuJoCoPlant

    q0 = np.array([2.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    panda = ap.robots.example("panda_collision")
    x0 = panda.task_pose(q0)

    class Hold:
        dim = x0.size

        def sample(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
            n = np.asarray(t).size
            return np.tile(x0, (n, 1)), np.zeros((n, x0.size)), np.zeros((n, x0.size))

    duration, dt = 0.1, 0.01
    tcp = panda.placement(q0).translation
    path = Line(tcp + [0.0, 0.0, 2.2], tcp, duration + dt)  # at the hand at t_N + dt
    sphere = ap.Obstacle("sphere", 0.03, trajectory=path)
    plant = MuJoCoPlant(obstacles=[sphere])
    law = ap.TIK(Kp=400.0, Kd=40.0)
    run = ap.track(panda, Hold(), law, q0=q0, duration=duration, dt=dt, plant=plant)
    assert run.success, run.message
    replay = mujoco_contacts(panda, [sphere], run.q, run.t)
    assert replay[-1] > 0  # the hand touches the sphere's edge at the last sample
    np.testing.assert_array_equal(plant.obstacle_contacts, replay)
    assert run.plant["obstacle_contacts"] == int(replay.sum())
    assert run.plant["obstacle_contact_ticks"] == int(np.count_nonzero(replay))
    assert plant.time == pytest.approx(run.t[-1], abs=1e-12)

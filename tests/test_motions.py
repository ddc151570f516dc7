"""Real motions: waypoints (Ruckig), recorded paths (splines) and streamed targets."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import aik_pin
from aik_pin import robots, trajectories
from aik_pin.controllers import LAWS
from aik_pin.errors import InvalidInput, MissingExtra

LIMITS = {"max_velocity": 0.5, "max_acceleration": 2.0, "max_jerk": 20.0}
POSE_LIMITS = {"max_velocity": (0.5, 1.0), "max_acceleration": (2.0, 4.0), "max_jerk": (20, 40)}
POINTS = [[0.0, 0.0, 0.0], [0.3, 0.1, 0.0], [0.3, 0.3, 0.2], [0.0, 0.2, 0.1]]
POSES = [
    [0.4, 0.0, 0.5, np.pi, 0.0, 0.0],
    [0.5, 0.1, 0.3, 2.8, 0.3, 0.2],
    [0.3, -0.2, 0.4, 2.9, -0.4, 0.6],
]


def central(x: np.ndarray, h: float) -> np.ndarray:
    """Central differences of rows ``x`` sampled every ``h`` (rows 1..N-2)."""
    return (x[2:] - x[:-2]) / (2 * h)


def angular_differences(rvec: np.ndarray, h: float) -> np.ndarray:
    """World angular velocity from rotation vectors ``log3(R(t+h) R(t-h)^T) / 2h``."""
    return np.array(
        [
            pin.log3(pin.exp3(rvec[k + 2]) @ pin.exp3(rvec[k]).T) / (2 * h)
            for k in range(rvec.shape[0] - 2)
        ]
    )


def check_consistent(traj, t: np.ndarray, tol_v: float, tol_a: float, pose: bool) -> None:
    h = float(t[1] - t[0])
    x, v, a = traj.sample(t)
    assert np.max(np.abs(central(x[:, :3], h) - v[1:-1, :3])) < tol_v
    assert np.max(np.abs(central(v, h) - a[1:-1])) < tol_a
    if pose:
        assert np.max(np.abs(angular_differences(x[:, 3:], h) - v[1:-1, 3:])) < tol_v


def check_limits(traj, t: np.ndarray, limits: dict) -> None:
    x, v, a = traj.sample(t)
    h = float(t[1] - t[0])
    jerk = central(a, h)
    assert np.all(np.abs(v) <= traj.max_velocity * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(a) <= traj.max_acceleration * (1 + 1e-9) + 1e-12)
    # jerk from differences of a piecewise-linear acceleration: exact away from switches
    assert np.all(np.abs(jerk) <= traj.max_jerk * (1 + 1e-6) + 1e-9)


# ------------------------------------------------------------------ waypoints
@pytest.mark.parametrize("blend", [0.0, 0.6])
def test_position_waypoints_are_consistent_within_limits_and_pass_the_points(blend):
    wp = trajectories.Waypoints(POINTS, blend=blend, **LIMITS)
    t = np.arange(-0.1, wp.end_time + 0.1, 1e-4)
    # h = 1e-4 s: central differences err by h^2/6 * jerk = 3e-8 m/s; acceleration
    # differences at a jerk switch by h * jerk = 2e-3 m/s^2
    check_consistent(wp, t, tol_v=1e-6, tol_a=2.5e-3, pose=False)
    check_limits(wp, t, LIMITS)
    ends = np.cumsum([0.0] + [s.duration for s in wp.sections])
    x, v, _ = wp.sample(ends)
    assert np.allclose(x, POINTS, atol=1e-9)
    assert np.allclose(v[[0, -1]], 0.0, atol=1e-9)
    assert (np.abs(v[1:-1]).max() > 0.05) == (blend > 0)


def test_blend_makes_the_path_faster():
    stop = trajectories.Waypoints(POINTS, **LIMITS)
    blended = trajectories.Waypoints(POINTS, blend=0.6, **LIMITS)
    assert blended.duration < stop.duration


def test_pose_waypoints_orientation_is_consistent_through_the_log_map():
    wp = trajectories.Waypoints(POSES, **POSE_LIMITS)
    t = np.arange(0.0, wp.end_time, 1e-4)
    check_consistent(wp, t, tol_v=1e-6, tol_a=5e-3, pose=True)
    check_limits(wp, t, POSE_LIMITS)
    x, _, _ = wp.sample(np.array([wp.end_time + 1.0]))
    target = pin.exp3(np.array(POSES[-1][3:]))
    assert np.linalg.norm(pin.log3(pin.exp3(x[0, 3:]) @ target.T)) < 1e-9
    r, w, alpha = wp.sample_orientation(t[:5])
    assert r.shape == w.shape == alpha.shape == (5, 3)
    assert wp.position.dim == 3


def test_times_fix_the_sections_and_too_short_ones_are_refused():
    wp = trajectories.Waypoints(POINTS, times=[1.0, 3.0, 5.0, 6.5], **LIMITS)
    assert wp.start_time == 1.0 and wp.end_time == pytest.approx(6.5)
    x, _, _ = wp.sample(np.array([3.0, 5.0]))
    assert np.allclose(x, POINTS[1:3], atol=1e-9)
    with pytest.raises(InvalidInput, match="waypoint 0 to 1 needs at least"):
        trajectories.Waypoints(POINTS, times=[0.0, 0.1, 5.0, 9.0], **LIMITS)
    with pytest.raises(InvalidInput, match="increasing waypoint times"):
        trajectories.Waypoints(POINTS, times=[0.0, 2.0, 2.0, 9.0], **LIMITS)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"points": [[0, 0, 0]]}, "at least two waypoints"),
        ({"points": [[0, 0, 0], [0, 0, 0, 0, 0, 1]]}, "all positions or all poses"),
        ({"points": POINTS, "blend": 2.0}, "blend between 0 and 1"),
        ({"points": POINTS, "max_velocity": -1.0}, "max_velocity"),
        ({"points": [[0, 0], [1, 1]]}, "waypoint 0"),
    ],
)
def test_bad_waypoints_are_refused(kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        trajectories.Waypoints(**{**LIMITS, **kwargs})


def test_without_ruckig_the_error_names_the_motion_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ruckig", None)
    with pytest.raises(MissingExtra, match=r"aik_pin\[motion\]"):
        trajectories.Waypoints(POINTS, **LIMITS)


# ------------------------------------------------------------------ recorded paths
def write_csv(path, t, values, names=("t", "x", "y", "z")):
    lines = [",".join(names)] + [
        ",".join(f"{v:.12g}" for v in (tk, *row)) for tk, row in zip(t, values, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")


def test_recorded_csv_derivatives_agree_and_follow_the_truth(tmp_path):
    t = np.arange(0.0, 2.0, 0.01)
    truth = np.column_stack([0.1 * np.sin(np.pi * t), 0.05 * np.cos(np.pi * t), 0.02 * t])
    noisy = truth + np.random.default_rng(0).normal(0.0, 1e-4, truth.shape)
    write_csv(tmp_path / "path.csv", t, noisy)
    rec = trajectories.Recorded.from_file(tmp_path / "path.csv")
    assert rec.sample_rate == pytest.approx(100.0) and rec.cutoff == pytest.approx(5.0)
    fine = np.arange(0.2, 1.8, 1e-4)
    # a cubic spline: central differences err by h^2/6 |x'''| (1e-8 m/s here) and, across a
    # knot, by h/4 times the jump of x''' (below 1e-3 m/s^2)
    check_consistent(rec, fine, tol_v=1e-6, tol_a=1e-3, pose=False)
    _, v, _ = rec.sample(fine)
    true_v = np.column_stack(
        [0.1 * np.pi * np.cos(np.pi * fine), -0.05 * np.pi * np.sin(np.pi * fine), 0.02 + 0 * fine]
    )
    assert np.max(np.abs(v - true_v)) < 0.01  # 3 % of the peak speed, from 0.1 mm noise
    assert rec.record()["cutoff"] == pytest.approx(5.0)


def test_recorded_pose_npz_orientation_is_consistent(tmp_path):
    t = np.arange(0.0, 2.0, 0.01)
    angle = 0.5 * np.sin(np.pi * t)
    rvec = np.array(
        [pin.log3(pin.exp3(np.array([0, 0, a])) @ pin.exp3(np.array([3.0, 0, 0]))) for a in angle]
    )
    np.savez(
        tmp_path / "pose.npz",
        time=t,
        x=0.1 * t,
        y=0 * t,
        z=0 * t + 0.3,
        rx=rvec[:, 0],
        ry=rvec[:, 1],
        rz=rvec[:, 2],
    )
    rec = trajectories.Recorded.from_file(
        tmp_path / "pose.npz", columns=("time", "x", "y", "z", "rx", "ry", "rz")
    )
    fine = np.arange(0.2, 1.8, 1e-4)
    check_consistent(rec, fine, tol_v=1e-6, tol_a=1e-3, pose=True)
    _, w, _ = rec.sample_orientation(np.array([1.0]))
    assert w[0] == pytest.approx([0.0, 0.0, 0.5 * np.pi * np.cos(np.pi)], abs=0.02)


@pytest.mark.parametrize("cutoff", [2.0, 5.0])
def test_the_smoothing_gain_is_one_half_at_the_cutoff(cutoff):
    t = np.arange(0.0, 20.0, 0.01)
    values = np.column_stack([np.sin(2 * np.pi * cutoff * t), 0 * t, 0 * t])
    x, _, _ = trajectories.Recorded(t, values, cutoff=cutoff).sample(t[(t > 2) & (t < 18)])
    assert np.max(np.abs(x[:, 0])) == pytest.approx(0.5, abs=0.01)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t, x: (t.__setitem__(7, t[5]), x), "time does not increase at line 9"),
        (lambda t, x: (t, x.__setitem__((4, 1), np.nan)), "line 6 has a NaN"),
        (lambda t, x: (t.__setitem__(slice(30, None), t[30:] + 1.0), x), "gap .* before line 32"),
    ],
)
def test_bad_recordings_are_refused_naming_the_line(tmp_path, edit, message):
    t = np.arange(0.0, 1.0, 0.01)
    x = np.zeros((t.size, 3))
    edit(t, x)
    write_csv(tmp_path / "bad.csv", t, x)
    with pytest.raises(InvalidInput, match=message):
        trajectories.Recorded.from_file(tmp_path / "bad.csv")


def test_recorded_missing_columns_and_files_are_refused(tmp_path):
    write_csv(tmp_path / "p.csv", np.arange(10.0), np.zeros((10, 3)))
    with pytest.raises(InvalidInput, match="no column q"):
        trajectories.Recorded.from_file(tmp_path / "p.csv", columns=("t", "x", "y", "q"))
    with pytest.raises(InvalidInput, match="csv or .npz"):
        trajectories.Recorded.from_file(tmp_path / "p.txt")
    with pytest.raises(InvalidInput):
        trajectories.Recorded.from_file(tmp_path / "absent.csv")


# ------------------------------------------------------------------ streamed targets
def test_stream_filter_is_consistent_and_within_limits():
    stream = trajectories.Stream([0.0, 0.0, 0.0], **LIMITS)
    stream.set_target(0.0, [0.2, -0.1, 0.05])
    stream.set_target(0.15, [0.1, 0.1, 0.0], velocity=[0.1, 0.0, 0.0])  # mid-motion
    t = np.arange(0.15, 1.5, 1e-4)
    check_consistent(stream, t, tol_v=1e-6, tol_a=2.5e-3, pose=False)
    check_limits(stream, t, LIMITS)
    before, _, _ = stream.sample(np.array([0.15 - 1e-4, 0.15, 0.15 + 1e-4]))
    assert np.all(np.abs(np.diff(before, axis=0)) < 1e-4)  # continuous at the switch


def test_stream_pose_orientation_is_consistent():
    start = ([0.4, 0.0, 0.5], pin.exp3(np.array([3.0, 0.0, 0.0])))
    stream = trajectories.Stream(start, **POSE_LIMITS)
    stream.set_target(0.0, [0.45, 0.05, 0.45, 2.6, 0.5, 0.3])
    stream.set_target(0.3, [0.4, 0.0, 0.5, 3.0, -0.3, 0.0])
    t = np.arange(0.3, 1.2, 1e-4)
    # the angular velocity differences of log3 err by h^2 |w'''|: below 1e-6 rad/s
    check_consistent(stream, t, tol_v=1e-6, tol_a=5e-3, pose=True)
    _, v, a = stream.sample(t)
    assert np.all(np.abs(v[:, :3]) <= 0.5 + 1e-12) and np.all(np.abs(a[:, :3]) <= 2.0 + 1e-12)
    # the angular limits hold per component of phidot: |w| <= |phidot| <= sqrt(3) * 1 rad/s
    assert np.all(np.linalg.norm(v[:, 3:], axis=1) <= np.sqrt(3.0) * (1 + 1e-9))


def ur5_tracker(stream):
    arm = robots.example("ur5")
    q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    tracker = aik_pin.Tracker(arm, stream, LAWS["tik"].matched(20.0), period=1e-3)
    tracker.reset(q0)
    return tracker, q0, arm


@pytest.mark.parametrize("horizon", [0.0, 0.1])
def test_a_target_set_after_tick_k_moves_x_d_at_tick_k_plus_1(horizon):
    arm = robots.example("ur5")
    start = arm.task_pose(np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0]))
    desired = []
    for moved in (False, True):
        tracker, q, arm = ur5_tracker(trajectories.Stream(start, **LIMITS, horizon=horizon))
        v = np.zeros(arm.nv)
        rows = []
        for k in range(40):
            if moved and k == 11:  # after tick 10, before tick 11
                tracker.set_target(start + [0.05, 0.0, 0.0])
            cmd = tracker.step(k * 1e-3, q, v)
            q, v = cmd.q_ref, cmd.qdot_ref
            rows.append(cmd.x_d)
        desired.append(np.array(rows))
    changed = np.flatnonzero(np.any(desired[0] != desired[1], axis=1))
    assert changed[0] == 11  # 11 is the first tick after the target, far from a block edge


def test_set_target_needs_a_stream_and_a_reset():
    arm = robots.example("ur5")
    circle = trajectories.Circle(center=(0.4, 0.1, 0.3), radius=0.05, period=2.0)
    tracker = aik_pin.Tracker(arm, circle, LAWS["tik"].matched(20.0), period=1e-3)
    tracker.reset(np.zeros(arm.nv))
    with pytest.raises(InvalidInput, match="trajectories.Stream"):
        tracker.set_target([0.4, 0.1, 0.3])
    streamed = aik_pin.Tracker(arm, trajectories.Stream([0.4, 0.1, 0.3]), LAWS["tik"].matched(5))
    with pytest.raises(InvalidInput, match="reset"):
        streamed.set_target([0.4, 0.1, 0.3])
    streamed.reset(np.zeros(arm.nv))
    with pytest.raises(InvalidInput, match="position target"):
        streamed.set_target([0.4, 0.1, 0.3, 0.0, 0.0, 0.0])


@pytest.mark.slow
def test_the_filter_cuts_the_peak_joint_acceleration_of_a_velocity_level_law_tenfold():
    sys.path.insert(0, "examples")
    try:
        from streamed_target import run_stream
    finally:
        sys.path.pop(0)
    filtered = run_stream("clik", 2.0, raw=False, verbose=False)
    raw = run_stream("clik", 2.0, raw=True, verbose=False)
    assert raw["peak_qddot"] >= 10.0 * filtered["peak_qddot"]
    assert filtered["rms"] < 2e-2


@pytest.mark.slow
def test_an_acceleration_level_law_on_the_raw_stream_peaks_below_ten_times_the_true_hand():
    """Why the tenfold cut holds for CLIK only: TIK's raw-target peak is a step ``Kp dx``, not
    an impulse, and under ten times what following the true hand takes (no filter can go
    below the latter); the filtered peak is the filter's, at its limits."""
    sys.path.insert(0, "examples")
    try:
        from streamed_target import run_stream, true_hand_peak
    finally:
        sys.path.pop(0)
    raw = run_stream("tik", 2.0, raw=True, verbose=False)
    exact, _ = true_hand_peak("tik", 2.0)
    assert 1.0 < exact < raw["peak_qddot"] < 10.0 * exact
    filtered = run_stream("tik", 2.0, raw=False, verbose=False, limits=(0.5, 4.0, 80.0))
    assert 0.8 * 4.0 < filtered["peak_xddot_d"] <= 4.0 * (1 + 1e-9)


# ------------------------------------------------------------------ experiment files
UR5_TOML = """\
name = "motion"
description = "the UR5 along a motion"
[robot]
example = "ur5"
frame = "tool0"
task = "position"
[trajectory]
{trajectory}
[simulation]
q0 = [0.0, -1.2, 1.6, -1.9, -1.57, 0.0]
duration = {duration}
dt = 1e-3
[[controller]]
law = "tik"
Kp = 400.0
Kd = 40.0
"""
START = [0.60387945, 0.10921554, 0.24373718]  # the tool's position at q0 [m]
WAYPOINTS = f"""type = "waypoints"
points = [{START}, [0.62, 0.12, 0.26], [0.6, 0.14, 0.25]]
max_velocity = 0.3
max_acceleration = 2.0
max_jerk = 20.0
blend = 0.5"""


def write_experiment(tmp_path, trajectory: str, duration: float = 0.05):
    path = tmp_path / "motion.toml"
    path.write_text(UR5_TOML.format(trajectory=trajectory, duration=duration))
    return path


def test_waypoints_in_an_experiment_file_run_and_are_recorded(tmp_path):
    from aik_pin.experiment import load_experiment, run_experiment
    from aik_pin.experiment.record import experiment_record

    exp = load_experiment(write_experiment(tmp_path, WAYPOINTS))
    results = run_experiment(exp)
    assert all(r.success for r in results)
    used = experiment_record(exp, results)["trajectory"]["used"]
    assert used["planner"] == "ruckig" and used["blend"] == 0.5
    assert len(used["section_durations"]) == 2 and used["duration"] > 0


def test_a_recorded_file_is_read_relative_to_the_experiment_file(tmp_path):
    from aik_pin.experiment import build_arm, build_trajectory, load_experiment
    from aik_pin.experiment.record import experiment_record

    (tmp_path / "data").mkdir()
    t = np.arange(0.0, 1.0, 0.01)
    write_csv(tmp_path / "data" / "path.csv", t, np.tile(START, (t.size, 1)) + 0.01 * t[:, None])
    exp = load_experiment(
        write_experiment(tmp_path, 'type = "file"\npath = "data/path.csv"\ncutoff = 4.0')
    )
    arm = build_arm(exp)
    assert isinstance(build_trajectory(exp, arm), trajectories.Recorded)
    used = experiment_record(exp, [])["trajectory"]["used"]
    assert used["cutoff"] == 4.0 and used["sample_rate"] == pytest.approx(100.0)
    assert used["path"] == str(tmp_path / "data" / "path.csv")


@pytest.mark.parametrize(
    ("trajectory", "message"),
    [
        (WAYPOINTS + "\nspeed = 1.0", "unknown key 'speed'"),
        (WAYPOINTS.replace("max_jerk = 20.0", ""), "missing key 'max_jerk'"),
        (WAYPOINTS.replace("[0.6, 0.14, 0.25]", "[0.6, 0.14, 0.25, 0, 0, 0]"), "3 numbers"),
        (WAYPOINTS.replace("blend = 0.5", 'blend = "fast"'), "blend to be a number"),
        ('type = "file"\npath = "absent.csv"', r"\(file\): .*absent.csv"),
        ('type = "file"\npath = "p.csv"\ncolumns = ["t", "x"]', "expected 4 columns"),
    ],
)
def test_bad_motion_tables_are_one_line_errors(tmp_path, trajectory, message):
    from aik_pin.errors import InvalidExperiment
    from aik_pin.experiment import load_experiment

    with pytest.raises(InvalidExperiment, match=message):
        load_experiment(write_experiment(tmp_path, trajectory))


def test_pose_waypoints_drive_a_frame_task_of_a_multi_task_run():
    arm = robots.example("panda")
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    start = arm.placement(q0)
    turned = pin.exp3(np.array([0.0, 0.0, 0.3])) @ start.rotation
    wp = trajectories.Waypoints(
        [(start.translation, start.rotation), (start.translation + [0.0, 0.03, -0.02], turned)],
        **POSE_LIMITS,
    )
    tcp = aik_pin.FrameTask("panda_hand_tcp", "pose", position=wp.position, orientation=wp)
    run = aik_pin.track_tasks(
        arm, [tcp], aik_pin.TIK.matched(20.0), q0=q0, duration=wp.end_time + 0.1, dt=1e-3
    )
    error = run.task("panda_hand_tcp").error
    assert run.success and np.abs(error).max() < 1e-3  # [m, rad]
    end = run.task("panda_hand_tcp").x[-1]
    assert np.linalg.norm(pin.log3(pin.exp3(end[3:]) @ turned.T)) < 1e-3


@pytest.mark.slow
def test_a_streamed_tick_costs_at_most_1_5_circle_ticks():
    from aik_pin.bench.motions import tracker_tick_us

    tracker_tick_us(False, 100), tracker_tick_us(True, 100)
    circle, stream = [], []
    for _ in range(3):  # interleaved, medians: the machine's load moves both alike
        circle.append(tracker_tick_us(False, 2000))
        stream.append(tracker_tick_us(True, 2000))
    assert np.median(stream) < 1.5 * np.median(circle)


def test_pose_waypoints_in_a_task_table_refuse_a_second_orientation(tmp_path):
    from aik_pin.errors import InvalidExperiment
    from aik_pin.experiment import load_experiment

    text = (Path(__file__).resolve().parents[1] / "examples" / "panda_waypoints.toml").read_text()
    text = text.replace(
        'frame = "panda_hand_tcp"\n', 'frame = "panda_hand_tcp"\nrpy = [3.14, 0, 0]\n'
    )
    (tmp_path / "p.toml").write_text(text)
    with pytest.raises(InvalidExperiment, match="give no orientation or rpy"):
        load_experiment(tmp_path / "p.toml")


def test_a_reset_brings_the_stream_to_rest_and_the_raw_stream_jumps():
    start = np.array([0.4, 0.1, 0.3])
    tracker, q, arm = ur5_tracker(trajectories.Stream(start, **LIMITS))
    v = np.zeros(arm.nv)
    for k in range(30):
        if k == 1:
            tracker.set_target(start + [0.05, 0.0, 0.0])
        cmd = tracker.step(k * 1e-3, q, v)
    assert not np.allclose(cmd.x_d, start + [0.05, 0.0, 0.0])  # still on its way
    tracker.reset(q)  # back to t = 0: the stream rests at its target, set_target works
    first = tracker.step(0.0, q, v)
    assert np.allclose(first.x_d, start + [0.05, 0.0, 0.0], atol=1e-12)
    tracker.set_target(start)
    raw = trajectories.Stream(start)
    raw.set_target(0.0, start + 0.1, velocity=[1.0, 0.0, 0.0])
    x, xd, xdd = raw.sample(np.array([1e-3]))
    assert np.allclose(x, start + 0.1) and not xd.any() and not xdd.any()


def test_task_table_waypoints_are_checked_and_recorded(tmp_path):
    from aik_pin.errors import InvalidExperiment
    from aik_pin.experiment import load_experiment

    text = (Path(__file__).resolve().parents[1] / "examples" / "panda_waypoints.toml").read_text()
    (tmp_path / "ok.toml").write_text(text)
    exp = load_experiment(tmp_path / "ok.toml")
    used = exp.tasks[0].table["trajectory"]["used"]
    assert used["kind"] == "pose" and len(used["section_durations"]) == 6
    (tmp_path / "bad.toml").write_text(text.replace("max_jerk = [20.0, 40.0]", ""))
    with pytest.raises(InvalidExperiment, match=r"\[task.trajectory\] \(waypoints\): missing"):
        load_experiment(tmp_path / "bad.toml")


def run_example(name: str, *args: str):
    import subprocess

    root = Path(__file__).resolve().parents[1]
    return subprocess.run(
        [sys.executable, str(root / "examples" / name), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=root,
    )


@pytest.mark.slow
def test_streamed_target_example_prints_the_error_as_it_goes():
    done = run_example("streamed_target.py", "--duration", "0.6")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert [line.split()[2] for line in lines[:-1]] == ["0.00", "0.25", "0.50"]
    assert lines[-1].startswith("csosm-aik (Ruckig filter): RMS error")


@pytest.mark.slow
def test_recorded_path_example_tracks_the_shipped_csv_and_refuses_a_bad_file(tmp_path):
    done = run_example("recorded_path.py")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("401 samples at 100 Hz, cut-off 5 Hz")
    assert len(done.stdout.splitlines()) == 5
    (tmp_path / "bad.csv").write_text("t,x,y,z\n0,0,0,0\n0,1,1,1\n")
    done = run_example("recorded_path.py", "--file", str(tmp_path / "bad.csv"))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.startswith("recorded_path.py: error: expected at least 5 recorded")


def test_examples_copy_brings_the_csv_that_recorded_path_py_reads(tmp_path, monkeypatch, capsys):
    from aik_pin.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["examples", "copy", "one", "--only", "recorded_path"]) == 0
    names = sorted(p.name for p in (tmp_path / "one").iterdir())
    assert names == ["recorded_path.csv", "recorded_path.py"]
    shipped = Path(__file__).resolve().parents[1] / "examples" / "recorded_path.csv"
    assert (tmp_path / "one" / "recorded_path.csv").read_bytes() == shipped.read_bytes()
    path = trajectories.Recorded.from_file(tmp_path / "one" / "recorded_path.csv")
    assert path.sample_rate == pytest.approx(100.0)
    assert main(["examples", "copy", "all"]) == 0
    assert (tmp_path / "all" / "recorded_path.csv").is_file()
    assert main(["examples", "copy", "toml", "--only", "ur5_circle"]) == 0
    assert sorted(p.name for p in (tmp_path / "toml").iterdir()) == ["ur5_circle.toml"]


def test_stream_angular_limits_hold_per_component_as_documented():
    """A turn about a diagonal runs every rotation-vector rate at its limit: the world angular
    speed exceeds the limit and stays within sqrt(3) times it; the angular acceleration
    within sqrt(3) a_max + |phi| |phidot|^2 / 6, phi the turn since the target."""
    w_max, a_max = 1.0, 4.0
    limits = {"max_velocity": (0.5, w_max), "max_acceleration": (2.0, a_max), "max_jerk": 40}
    stream = trajectories.Stream(([0.4, 0.0, 0.5], np.eye(3)), **limits)
    stream.set_target(0.0, [0.4, 0.0, 0.5, *(2.0 / np.sqrt(3.0) * np.ones(3))])
    t = np.arange(0.0, 3.0, 1e-3)
    x, v, a = stream.sample(t)
    speed = np.linalg.norm(v[:, 3:], axis=1)
    assert speed.max() > 1.7 * w_max and speed.max() <= np.sqrt(3.0) * w_max * (1 + 1e-9)
    turn = np.linalg.norm(x[:, 3:], axis=1)  # the start is the identity: phi = log3(R)
    bound = np.sqrt(3.0) * a_max + turn * 3.0 * w_max**2 / 6.0
    assert np.all(np.linalg.norm(a[:, 3:], axis=1) <= bound * (1 + 1e-9))
    # a skewed target: the per-component bound with the rotation's curvature term
    stream.set_target(3.0, [0.4, 0.0, 0.5, 0.3, -1.2, 0.8])
    t = np.arange(3.0, 6.0, 1e-3)
    x, v, a = stream.sample(t)
    start = pin.exp3(np.array(2.0 / np.sqrt(3.0) * np.ones(3)))
    turn = np.array([np.linalg.norm(pin.log3(pin.exp3(r) @ start.T)) for r in x[:, 3:]])
    assert np.all(np.linalg.norm(v[:, 3:], axis=1) <= np.sqrt(3.0) * w_max * (1 + 1e-9))
    bound = np.sqrt(3.0) * a_max + turn * 3.0 * w_max**2 / 6.0
    assert np.all(np.linalg.norm(a[:, 3:], axis=1) <= bound * (1 + 1e-9))


UR5_TASK_TOML = """\
name = "task_file"
[robot]
example = "ur5"
[[task]]
kind = "position"
frame = "tool0"
[task.trajectory]
type = "file"
path = "{path}"
cutoff = 4.0
[simulation]
q0 = [0.0, -1.2, 1.6, -1.9, -1.57, 0.0]
duration = 0.05
dt = 1e-3
[[controller]]
law = "tik"
Kp = 400.0
Kd = 40.0
"""


def test_a_task_table_reads_a_recorded_file_relative_to_the_experiment_file(tmp_path, monkeypatch):
    from aik_pin.errors import InvalidExperiment
    from aik_pin.experiment import load_experiment, run_task_experiment
    from aik_pin.experiment.record import task_experiment_record

    (tmp_path / "exp" / "data").mkdir(parents=True)
    t = np.arange(0.0, 1.0, 0.01)
    path = np.tile(START, (t.size, 1)) + 0.01 * t[:, None]
    write_csv(tmp_path / "exp" / "data" / "path.csv", t, path)
    (tmp_path / "exp" / "ok.toml").write_text(UR5_TASK_TOML.format(path="data/path.csv"))
    monkeypatch.chdir(tmp_path)  # not the file's folder
    exp = load_experiment(tmp_path / "exp" / "ok.toml")
    used = exp.tasks[0].table["trajectory"]["used"]
    assert used["cutoff"] == 4.0 and used["sample_rate"] == pytest.approx(100.0)
    runs = run_task_experiment(exp)
    assert all(r.success for r in runs)
    record = task_experiment_record(exp, runs)
    kept = record["tables"]["task"][0]["trajectory"]
    assert kept["used"]["cutoff"] == 4.0 and kept["used"]["samples"] == t.size
    assert Path(kept["path"]) == tmp_path / "exp" / "data" / "path.csv"
    (tmp_path / "exp" / "bad.toml").write_text(UR5_TASK_TOML.format(path="data/absent.csv"))
    with pytest.raises(InvalidExperiment, match=r"\[task.trajectory\] \(file\)") as err:
        load_experiment(tmp_path / "exp" / "bad.toml")
    assert "\n" not in str(err.value)


def test_a_target_with_a_velocity_is_met_where_it_has_moved_to():
    stream = trajectories.Stream([0.0, 0.0, 0.0], **LIMITS)
    stream.set_target(0.0, [0.05, 0.0, 0.0], velocity=[0.1, 0.0, 0.0])
    x, v, _ = stream.sample(np.array([1.0, 1.5]))  # long after the profile's end
    assert np.allclose(x[:, 0], [0.15, 0.2], atol=2e-4)  # on the moving point, not behind it
    assert np.allclose(v, [[0.1, 0.0, 0.0]] * 2, atol=1e-12)
    check_limits(stream, np.arange(0.0, 1.0, 1e-4), LIMITS)
    # a point as fast as the limit (0.9 clipped to 0.5) is never met: the profile aims
    # CATCH_HORIZON s ahead, then moves with it, a little behind
    stream.set_target(2.0, [0.2, 0.0, 0.0], velocity=[0.9, 0.0, 0.0])
    x, v, _ = stream.sample(np.array([6.0]))
    assert 0.0 < 0.2 + 0.5 * (6.0 - 2.0) - x[0, 0] < 0.05 and v[0, 0] == 0.5


def test_velocity_window_estimates_the_velocity_of_a_stream_without_one():
    stream = trajectories.Stream([0.0, 0.0, 0.0], **LIMITS, velocity_window=0.06)
    stop = trajectories.Stream([0.0, 0.0, 0.0], **LIMITS)
    for k in range(51):  # a point moving at 0.1 m/s along x, sent at 50 Hz without velocity
        t = 0.02 * k
        stream.set_target(t, [0.1 * t, 0.0, 0.0])
        stop.set_target(t, [0.1 * t, 0.0, 0.0])
    x, v, _ = stream.sample(np.array([1.0]))
    assert abs(x[0, 0] - 0.1) < 1e-3 and abs(v[0, 0] - 0.1) < 1e-3
    x_stop, _, _ = stop.sample(np.array([1.0]))
    assert 0.1 - x_stop[0, 0] > 2e-3  # stopping at every target trails the point
    assert stream.record()["velocity_window"] == 0.06
    with pytest.raises(InvalidInput, match="velocity_window"):
        trajectories.Stream([0.0, 0.0, 0.0], **LIMITS, velocity_window=-1.0)


def test_velocity_window_estimates_the_angular_velocity_of_a_pose_stream():
    turn = lambda t: pin.exp3(np.array([0.0, 0.0, 0.5 * t])) @ pin.exp3(np.array([3.0, 0, 0]))  # noqa: E731
    stream = trajectories.Stream(([0.4, 0.0, 0.5], turn(0.0)), **POSE_LIMITS, velocity_window=0.06)
    for k in range(51):  # 0.5 rad/s about the world z axis, at 50 Hz
        t = 0.02 * k
        stream.set_target(t, ([0.4, 0.0, 0.5], turn(t)))
    x, v, _ = stream.sample(np.array([1.0]))
    assert np.allclose(v[0, 3:], [0.0, 0.0, 0.5], atol=1e-3)
    # on the turning target, to the bisection's resolution (a few ms of the turn's rate)
    assert np.linalg.norm(pin.log3(pin.exp3(x[0, 3:]) @ turn(1.0).T)) < 5e-3


def test_stream_plans_the_target_ruckig_fails_on_exactly():
    """Ruckig 0.19 raises on the UR5's start plus 2 cm along z from rest; the stream moves
    the target by 1e-9 m and plans."""
    pytest.importorskip("ruckig")
    arm = aik_pin.robots.example("ur5")
    p0 = arm.task_pose(np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0]))
    stream = trajectories.Stream(p0, max_velocity=0.5, max_acceleration=4.0, max_jerk=80.0)
    stream.set_target(0.0, p0 + np.array([0.0, 0.0, 0.02]))
    x_end, _, _ = stream.sample(np.array([5.0]))
    np.testing.assert_allclose(x_end[0], p0 + [0.0, 0.0, 0.02], atol=1e-8)


def test_a_horizon_spreads_a_step_over_it_consistent_and_within_limits():
    fast = trajectories.Stream([0.0, 0.0, 0.0], **LIMITS)
    slow = trajectories.Stream([0.0, 0.0, 0.0], **LIMITS, horizon=0.5)
    t = np.arange(0.0, 1.0, 1e-4)
    for stream in (fast, slow):
        stream.set_target(0.0, [0.01, 0.0, 0.0])
        check_consistent(stream, t, tol_v=1e-6, tol_a=2.5e-3, pose=False)
        check_limits(stream, t, LIMITS)
    _, _, a = slow.sample(t)
    _, _, a_fast = fast.sample(t)
    before, _, _ = slow.sample(np.array([0.45]))
    at, v_at, _ = slow.sample(np.array([0.5, 0.6]))
    assert 0.01 - before[0, 0] > 1e-5  # still on its way 50 ms before the horizon
    assert np.allclose(at[:, 0], 0.01, atol=1e-12) and np.all(np.abs(v_at) < 1e-12)
    assert np.abs(a).max() < 0.3 * np.abs(a_fast).max()  # 1 cm in 0.5 s, not time-optimal
    # mid-motion, to a moving point: met where it has moved to, then moving with it
    slow.set_target(0.2, [0.0, 0.02, 0.0], velocity=[0.0, 0.05, 0.0])
    t = np.arange(0.2, 2.0, 1e-4)  # the motion from the new target's time on
    check_consistent(slow, t, tol_v=1e-6, tol_a=2.5e-3, pose=False)
    check_limits(slow, t, LIMITS)
    x, v, _ = slow.sample(np.array([2.0]))
    assert np.allclose(x[0], [0.0, 0.02 + 1.8 * 0.05, 0.0], atol=1e-6)
    assert np.allclose(v[0], [0.0, 0.05, 0.0], atol=1e-12)
    assert slow.record()["horizon"] == 0.5


def test_a_pose_stream_with_a_horizon_is_consistent():
    start = ([0.4, 0.0, 0.5], pin.exp3(np.array([np.pi, 0.0, 0.0])))
    stream = trajectories.Stream(start, **POSE_LIMITS, horizon=0.2)
    stream.set_target(0.0, [0.45, 0.05, 0.45, 2.6, 0.5, 0.3])
    stream.set_target(0.1, [0.4, 0.0, 0.5, 3.0, -0.3, 0.0])
    t = np.arange(0.1, 2.0, 1e-4)
    check_consistent(stream, t, tol_v=1e-6, tol_a=5e-3, pose=True)
    x, _, _ = stream.sample(np.array([2.0]))
    assert np.allclose(x[0, :3], [0.4, 0.0, 0.5], atol=1e-9)
    end = pin.exp3(np.array([3.0, -0.3, 0.0]))
    assert np.linalg.norm(pin.log3(pin.exp3(x[0, 3:]) @ end.T)) < 1e-9


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({**LIMITS, "horizon": -0.1}, "expected a horizon >= 0 s"),
        ({**LIMITS, "horizon": "long"}, "horizon"),
        ({**LIMITS, "horizon": float("nan")}, "horizon"),
        ({"horizon": 0.1}, "a horizon needs the filter's limits"),
    ],
)
def test_bad_horizons_are_refused(kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        trajectories.Stream([0.0, 0.0, 0.0], **kwargs)


@pytest.mark.slow
def test_a_horizon_with_the_velocity_estimate_gets_closer_to_the_true_hand_floor():
    """TIK on the example's stream, peaks from 0.5 s on (the start left out, for the filter,
    the raw target and the true hand alike): re-plans over 0.1 s with the velocity from the
    last 0.1 s of samples cut the raw peak by at least 35 % of what following the true hand
    allows, with less lag than the time-optimal filter; that one gets about 25 %."""
    sys.path.insert(0, "examples")
    try:
        from streamed_target import run_stream, true_hand_peak
    finally:
        sys.path.pop(0)
    raw = run_stream("tik", 3.0, raw=True, verbose=False)["peak_qddot_after"]
    _, exact = true_hand_peak("tik", 3.0)
    optimal = run_stream("tik", 3.0, raw=False, verbose=False)
    gentle = run_stream("tik", 3.0, raw=False, verbose=False, horizon=0.1, velocity_window=0.1)
    ceiling = raw / exact
    assert raw / gentle["peak_qddot_after"] >= 0.35 * ceiling
    assert raw / optimal["peak_qddot_after"] < 0.3 * ceiling
    assert gentle["rms"] < optimal["rms"]

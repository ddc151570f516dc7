"""``[[task]]`` tables of experiment files (aik_pin.experiment.tasks) and the ``tasks`` of
``aik-pin run --json``.

Second opinions: a file's run is compared sample by sample with the same tasks built by
hand and run through ``aik_pin.track_tasks``; the JSON's metrics with the runs' own; the
shipped ``examples/panda_pose.toml`` with ``examples/panda_pose.py``.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

import aik_pin
from aik_pin import cli
from aik_pin.experiment import load_experiment, run_task_experiment, with_simulation
from aik_pin.experiment.record import task_experiment_record
from aik_pin.tasks import FrameTask, PostureTask
from aik_pin.trajectories import Circle

ROOT = Path(__file__).resolve().parents[1]
Q0 = [0.3, 1.2, 0.9]

#: Three-link arm: the end effector's x, y on a 10 cm circle through its start (priority
#: 0), a posture task with its own law (priority 1); the URDF's joint limits.
TWO_TASKS = f"""
name = "two_tasks"
[robot]
builtin = "three-link"

[[task]]
name = "ee_xy"
kind = "position"
frame = "ee"
axes = ["x", "y"]
[task.trajectory]
type = "circle"
center = [CX, CY]
radius = 0.1
period = 1.0

[[task]]
kind = "posture"
priority = 1
weight = 0.5
[task.law]
law = "tik"
Kp = 4.0
Kd = 4.0

[simulation]
q0 = {Q0}
duration = 0.25
dt = 2e-3

[[controller]]
law = "tik"
Kp = 400.0
Kd = 40.0

[[controller]]
law = "csosm-aik"
label = "csosm"
Kp = 16000.0
Kd = 400.0
Ki = 160000.0
K1 = 40.0
"""


def two_tasks_text() -> str:
    """The file above with the circle's centre 10 cm left of the start position."""
    arm = aik_pin.robots.three_link()
    start = arm.placement(np.array(Q0)).translation
    return TWO_TASKS.replace("CX", repr(float(start[0]) - 0.1)).replace("CY", repr(float(start[1])))


def by_hand(law: aik_pin.Controller) -> aik_pin.TaskRun:
    """The same two tasks built in Python."""
    arm = aik_pin.robots.three_link()
    start = arm.placement(np.array(Q0)).translation
    circle = Circle(center=(start[0] - 0.1, start[1]), radius=0.1, period=1.0)
    ee = FrameTask("ee", "position", position=circle, axes=("x", "y"), name="ee_xy")
    posture = PostureTask(priority=1, weight=0.5, law=aik_pin.TIK(Kp=4.0, Kd=4.0))
    return aik_pin.track_tasks(
        arm, [ee, posture], law, q0=Q0, duration=0.25, dt=2e-3, compiled=False
    )


def test_a_file_runs_the_tasks_of_track_tasks() -> None:
    exp = load_experiment(two_tasks_text())
    assert [t.name for t in exp.tasks] == ["ee_xy", "posture"]
    runs = run_task_experiment(exp, compiled=False)
    assert [r.label for r in runs] == ["tik", "csosm"]
    laws = [
        aik_pin.TIK(Kp=400.0, Kd=40.0),
        aik_pin.CSOSMAIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0),
    ]
    for run, law in zip(runs, laws, strict=True):
        ref = by_hand(law)
        assert run.success and ref.success
        np.testing.assert_array_equal(run.q, ref.q)
        for got, want in zip(run.tasks, ref.tasks, strict=True):
            assert (got.name, got.priority, got.axes) == (want.name, want.priority, want.axes)
            np.testing.assert_array_equal(got.error, want.error)
        # the circle moved the arm: the test compares a motion, not a standstill
        assert float(np.ptp(run.task("ee_xy").x[:, 0])) > 0.02


def test_json_has_one_entry_per_task(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "two.toml"
    path.write_text(two_tasks_text())
    assert cli.main(["run", str(path), "--json", "--quiet"]) == 0
    record = json.loads(capsys.readouterr().out)
    runs = run_task_experiment(load_experiment(path))
    assert record["success"] is True and len(record["controllers"]) == 2
    for entry, run in zip(record["controllers"], runs, strict=True):
        assert entry["label"] == run.label
        assert [t["name"] for t in entry["tasks"]] == ["ee_xy", "posture"]
        ee, posture = entry["tasks"]
        assert (ee["kind"], ee["priority"], ee["axes"], ee["units"]) == (
            "position",
            0,
            ["x", "y"],
            ["m", "m"],
        )
        assert (posture["kind"], posture["priority"]) == ("posture", 1)
        assert posture["axes"] == ["joint1", "joint2", "joint3"]
        assert ee["metric_units"]["IAE"] == ["m s", "m s"]
        for got, samples in zip(entry["tasks"], run.tasks, strict=True):
            for name in ("ISE", "IAE", "max_abs"):
                np.testing.assert_allclose(got["metrics"][name], samples.metrics[name])
    # the text output: one row per controller and task
    assert cli.main(["run", str(path), "--quiet"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if " yes " in line]
    assert len(rows) == 4 and "ee_xy" in rows[0] and "posture" in rows[1]


def test_record_keeps_the_task_tables() -> None:
    exp = load_experiment(two_tasks_text())
    runs = run_task_experiment(with_simulation(exp, duration=0.02))
    record = task_experiment_record(exp, runs)
    assert record["tables"]["task"][0]["trajectory"]["type"] == "circle"
    assert "frame" not in record["robot"] and "task" not in record["robot"]
    json.dumps(record, allow_nan=False)


def _broken(old: str, new: str) -> str:
    text = two_tasks_text()
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('axes = ["x", "y"]', 'axes = ["x", "y"]\nspeed = 1', "unknown key 'speed'"),
        ("priority = 1", 'priority = "high"', "priority as an integer >= 0"),
        ("priority = 1", "priority = -1", "priority as an integer >= 0"),
        ('kind = "posture"', 'kind = "wobble"', "unknown kind 'wobble'"),
        ('frame = "ee"', "frame = 3", "expected frame to be a string"),
        ('frame = "ee"\n', "", "missing key 'frame'"),
        ('axes = ["x", "y"]', 'axes = ["x", "rz"]', "axes of the position task"),
        ("weight = 0.5", 'weight = "heavy"', "weight to be a number"),
        ('name = "ee_xy"', 'name = "posture"', "share the name 'posture'"),
        ('builtin = "three-link"', 'builtin = "three-link"\nframe = "ee"', "[robot] frame"),
        (
            "[simulation]",
            '[trajectory]\nbuiltin = "paper-three-link"\n[simulation]',
            "[trajectory]",
        ),
        ("duration = 0.25", "duration = 0.25\nq_rest = [0.0, 0.0, 0.0]", "q_rest"),
        ('type = "circle"', 'type = "spiral"', 'expected type = "circle"'),
        ("radius = 0.1", "radius = -0.1", "radius > 0"),
        ('type = "circle"', 'type = "circle-relative"', "circle-relative needs the axes x, y, z"),
        ("Kp = 4.0\nKd = 4.0", "Kp = 4.0", "missing gain 'Kd'"),
        (
            'law = "tik"\nKp = 4.0\nKd = 4.0',
            'law = "clik"\nK = 4.0',
            "give [[task.law]] tables",
        ),
        ("[simulation]", '[[limit]]\nkind = "nope"\n[simulation]', "unknown kind 'nope'"),
        (
            "[simulation]",
            '[[uncertainty]]\nkind = "jacobian-offset"\nexpr = "[[0, 0, 0], [0, 0, 0]]"\n'
            "[simulation]",
            'needs task = "NAME"',
        ),
        (
            "[simulation]",
            '[[uncertainty]]\nkind = "jacobian-offset"\ntask = "elbow"\n'
            'expr = "[[0, 0, 0], [0, 0, 0]]"\n[simulation]',
            "no [[task]] named 'elbow'",
        ),
        (
            "[simulation]",
            '[[uncertainty]]\nkind = "jacobian-offset"\ntask = "posture"\n'
            'expr = "[[0, 0, 0], [0, 0, 0]]"\n[simulation]',
            "is a posture task",
        ),
        ("[simulation]", "[sweep]\nruns = 2\nseed = 1\n[simulation]", "[sweep]"),
    ],
)
def test_bad_tables_are_one_line_errors(
    old: str, new: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(aik_pin.InvalidExperiment) as info:
        load_experiment(_broken(old, new))
    assert message in str(info.value)
    path = tmp_path / "bad.toml"
    path.write_text(_broken(old, new))
    assert cli.main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("aik-pin: error:") and message in err[0]


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('frame = "ee"', 'frame = "hand"', "[[task]] #1 (ee_xy): frame 'hand' not in model"),
        ("weight = 0.5", "weight = [1.0, 2.0]", "[[task]] #2 (posture)"),
        ("[simulation]", '[plant]\nengine = "mujoco"\n[simulation]', "kinematic plant"),
    ],
)
def test_tables_that_do_not_fit_the_arm(
    old: str, new: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(_broken(old, new))
    assert cli.main(["run", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_out_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "two.toml"
    path.write_text(two_tasks_text())
    assert cli.main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "takes single-task results" in err[0]
    assert not (tmp_path / "out").exists()


def test_view_serves_the_task_runs_after_the_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``aik-pin run FILE --view`` hands every controller's TaskRun, the file's arm and its
    obstacles to the viewer's server (replaced here by a recorder: the server itself is
    tested in test_viewer_process.py)."""
    import aik_pin.viewer

    served: list[tuple] = []
    monkeypatch.setattr(
        aik_pin.viewer, "serve", lambda runs, arm, **kw: served.append((runs, arm, kw))
    )
    path = tmp_path / "two.toml"
    path.write_text(two_tasks_text())
    assert cli.main(["run", str(path), "--view", "--quiet"]) == 0
    assert "two" in capsys.readouterr().out  # the table came first
    [(runs, arm, kw)] = served
    assert all(isinstance(r, aik_pin.TaskRun) for r in runs) and len(runs) >= 1
    assert arm.nq == runs[0].q.shape[1] and kw == {"obstacles": []}


def test_run_experiment_refuses_a_multi_task_file() -> None:
    from aik_pin.experiment import run_experiment

    with pytest.raises(aik_pin.InvalidExperiment, match="run_task_experiment"):
        run_experiment(load_experiment(two_tasks_text()))


def test_fixed_targets_and_orientation_keys() -> None:
    """position = [...] and rpy = [...] reach FrameTask as a point and a rotation matrix."""
    text = two_tasks_text().replace(
        'kind = "position"\nframe = "ee"\naxes = ["x", "y"]',
        'kind = "pose"\nframe = "ee"\naxes = ["x", "y", "rz"]\nrpy = [0.0, 0.0, 0.4]',
    )
    text = text.replace('[task.trajectory]\ntype = "circle"', '[task.trajectory]\ntype = "circle"')
    exp = load_experiment(text)
    run = run_task_experiment(with_simulation(exp, duration=0.02))[0]
    ee = run.task("ee_xy")
    assert ee.axes == ("x", "y", "rz")
    np.testing.assert_allclose(ee.x_d[0, 2], 0.4)


def _panda_available() -> bool:
    return importlib.util.find_spec("example_robot_data") is not None


@pytest.mark.slow
@pytest.mark.skipif(not _panda_available(), reason="example-robot-data is not installed")
def test_panda_pose_toml_is_panda_pose_py() -> None:
    exp = load_experiment(ROOT / "examples" / "panda_pose.toml")
    assert [(t.name, t.kind) for t in exp.tasks] == [("tcp", "pose"), ("posture", "posture")]
    assert [c.law for c in exp.controllers] == ["tik", "sosmik", "csosm-aik", "clik"]
    assert exp.joint_limits is not None and exp.tasks[0].jacobian_offset is not None
    spec = importlib.util.spec_from_file_location("panda_pose", ROOT / "examples" / "panda_pose.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    short = with_simulation(exp, duration=0.4)
    for i in (0, 3):  # an order-2 law and clik (the posture task's two laws)
        one = dataclasses.replace(short, controllers=(exp.controllers[i],))
        (run,) = run_task_experiment(one)
        ref = script.run(exp.controllers[i].law, duration=0.4)
        assert run.success and ref.success
        np.testing.assert_allclose(run.q, ref.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(run.task("tcp").error, ref.task("tcp").error, atol=1e-9)

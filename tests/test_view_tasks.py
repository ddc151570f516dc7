"""Tests of the playback of multi-task runs (:mod:`aik_pin.viewer.task_runs`): the path
drawn is the first frame task's with position rows, ``aik-pin view`` of a file with
``[[task]]`` tables writes one animated arm per law with the file's obstacles, and runs
that do not fit their arm are refused in one line."""

from __future__ import annotations

import base64
import dataclasses
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from cli_helpers import aik_pin

import aik_pin as ap
from aik_pin import FrameTask, PostureTask, robots, track_tasks, viewer
from aik_pin.errors import InvalidInput
from aik_pin.viewer import task_runs

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([0.3, 0.6, 0.4])  # three-link, away from its singular poses
RATE = 20.0


def _commands(page: Path) -> list[dict]:
    """The meshcat commands the offline page replays, in order."""
    found = re.search(r"var aikCommands = \[(.*?)\];", page.read_text(), re.S)
    assert found, "page has no command list"
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([^"]*)"', found[1])]


def _objects(cmds: list[dict]) -> set[str]:
    return {c["path"] for c in cmds if c["type"] == "set_object"}


def _animated(cmds: list[dict]) -> dict[str, dict]:
    assert cmds[-1]["type"] == "set_animation"
    return {a["path"]: a["clip"] for a in cmds[-1]["animations"]}


def _frame_position(arm: ap.Arm, frame: str, q: np.ndarray) -> np.ndarray:
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, q)
    return data.oMf[arm.model.getFrameId(frame)].translation.copy()


@pytest.fixture(scope="module")
def three() -> ap.Arm:
    return robots.three_link()


@pytest.fixture(scope="module")
def link3_run(three: ap.Arm) -> ap.TaskRun:
    """An orientation-only task first, then link3's x and y (not the arm's frame ``ee``)
    moving 5 cm along x, a posture task last."""
    start = _frame_position(three, "link3", Q0)
    return track_tasks(
        three,
        [
            FrameTask("ee", "orientation", axes=("rz",), name="heading"),
            FrameTask(
                "link3", "position", position=start + [0.05, 0.0, 0.0], axes=("x", "y"),
                priority=1, name="elbow",
            ),
            PostureTask(priority=2),
        ],
        ap.TIK(Kp=100.0, Kd=20.0),
        q0=Q0,
        duration=0.5,
        dt=1e-3,
        label="TIK",
    )  # fmt: skip


def test_the_drawn_task_is_the_first_frame_task_with_position_rows(link3_run):
    shown = task_runs.view_of(link3_run)
    assert shown.drawn is not None and shown.drawn.name == "elbow"
    assert shown.frame == "link3" and shown.rows == (0, 1)
    np.testing.assert_array_equal(shown.x, link3_run.task("elbow").x)
    assert shown.steps == link3_run.t.size and shown.uncertainty == ()
    # a task relative to another frame has no world positions to draw
    elbow = link3_run.task("elbow")
    relative = dataclasses.replace(elbow, record={**elbow.record, "relative_to": "link1"})
    tasks = tuple(relative if t is elbow else t for t in link3_run.tasks)
    assert task_runs.drawn_task(dataclasses.replace(link3_run, tasks=tasks)) is None


def test_a_run_plays_with_its_task_frame_as_the_marker(link3_run, three, tmp_path):
    page = viewer.to_html(link3_run, tmp_path / "elbow.html", three, rate=RATE)
    cmds = _commands(page)
    objects = _objects(cmds)
    assert {"/meshcat/aik/desired/0", "/meshcat/aik/traces/tik/before"} <= objects
    clips = _animated(cmds)
    position = next(
        t for t in clips["/meshcat/aik/markers/tik"]["tracks"] if t["name"] == ".position"
    )
    for key in position["keys"][:: len(position["keys"]) // 4]:
        q = link3_run.q[round(key["time"] / RATE / link3_run.dt)]
        # on link3 (the drawn task's frame), not on the arm's end effector ee
        np.testing.assert_allclose(key["value"], _frame_position(three, "link3", q), atol=1e-9)
    assert not np.allclose(
        _frame_position(three, "link3", Q0), _frame_position(three, "ee", Q0), atol=1e-3
    )


def test_a_run_without_a_frame_task_plays_its_arm_alone(three, tmp_path):
    run = track_tasks(
        three, [PostureTask()], ap.CLIK(K=5.0), q0=Q0, duration=0.2, dt=1e-3, label="CLIK"
    )
    assert task_runs.view_of(run).drawn is None
    cmds = _commands(viewer.to_html(run, tmp_path / "posture.html", rate=RATE))
    objects = _objects(cmds)
    assert any(p.startswith("/meshcat/aik/arms/clik/visuals/") for p in objects)
    assert not any(p.startswith(("/meshcat/aik/traces", "/meshcat/aik/desired")) for p in objects)
    assert not any("markers" in p for p in objects | set(_animated(cmds)))


def test_runs_that_do_not_fit_their_arm_are_refused(link3_run, three):
    with pytest.raises(InvalidInput, match=r"nq = 2 for arm 'two-link'.*run 'TIK'"):
        viewer.play(link3_run, robots.two_link())
    elbow = link3_run.task("elbow")
    moved = dataclasses.replace(elbow, record={**elbow.record, "frame": "gripper"})
    elsewhere = dataclasses.replace(link3_run, tasks=(moved,))
    with pytest.raises(InvalidInput, match="frame 'gripper' of the run 'TIK'"):
        viewer.play(elsewhere, three)
    with pytest.raises(InvalidInput, match="aik_pin.Obstacle"):
        viewer.play(link3_run, three, obstacles=["box"])  # type: ignore[list-item]
    with pytest.raises(InvalidInput, match="TrackingResult or TaskRun"):
        viewer.play([link3_run, "run"], three)  # type: ignore[list-item]


@pytest.mark.slow
def test_view_of_the_obstacle_example_writes_every_law_and_the_box(tmp_path):
    text = (ROOT / "examples" / "panda_obstacle.toml").read_text()
    short, n = re.subn(r"(?m)^duration = 3\.0", "duration = 0.5", text)
    assert n == 1
    (tmp_path / "obstacle.toml").write_text(short)
    proc = aik_pin("view", "obstacle.toml", "--html", "page.html", cwd=tmp_path, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["aik-pin view: wrote page.html"]
    cmds = _commands(tmp_path / "page.html")
    objects, clips = _objects(cmds), _animated(cmds)
    arm = robots.example("panda_collision")
    for slug in ("tik", "sosmik", "csosm-aik", "clik"):
        for g in arm.visual_model.geometryObjects:
            node = f"/meshcat/aik/arms/{slug}/visuals/{g.name}"
            assert node in objects and node in clips
        assert f"/meshcat/aik/contacts/{slug}" in clips
    assert {"/meshcat/aik/obstacles/box/shape/0", "/meshcat/aik/obstacles/box/near/0"} <= objects
    # the path is the tcp task's: the marker starts on panda_hand_tcp at q0
    q0 = np.array([2.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    start = next(t for t in clips["/meshcat/aik/markers/tik"]["tracks"] if t["name"] == ".position")
    tcp = _frame_position(arm, "panda_hand_tcp", q0)
    np.testing.assert_allclose(start["keys"][0]["value"], tcp, atol=1e-9)

"""A task type and a limit type written outside aik_pin, with public names only, run from
Python (both numerics of ``aik_pin.track_tasks``) and from an experiment file's ``imports``
through ``python -m aik_pin.cli run`` in a folder outside the checkout.

Second opinions: the compiled numerics against the readable ones; the limit's bound
against the recorded joint speeds; the file's JSON against the Python run.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import aik_pin
from aik_pin.limits import LIMIT_KINDS
from aik_pin.tasks import TASK_KINDS, FrameTask
from aik_pin.trajectories import Circle

ROOT = Path(__file__).resolve().parents[1]
Q0 = [0.2, 0.8, -1.2]
SPEED = 0.3  # [rad/s] the bound on |qdot_2 + qdot_3|

HEIGHT_TASK = '''
"""A frame's height [m] in the world (one row: z)."""

import numpy as np

import aik_pin
from aik_pin.tasks import KinematicTask, register_task


@register_task
class FrameHeight(KinematicTask):
    kind = "height"

    def __init__(self, frame, target=None, **common):
        common.setdefault("name", frame + "_height")
        super().__init__(**common)
        self.frame, self.target, self.frame_id, self.hold = frame, target, -1, 0.0

    def bind(self, model):
        if not isinstance(self.frame, str) or not model.existFrame(self.frame):
            raise aik_pin.UnknownName(f"no frame {self.frame!r}")
        self.frame_id = model.getFrameId(self.frame)
        self.set_axes(("z",), ("m",))

    def start(self, measured):
        self.hold = float(measured.frame(self.frame_id).placement.translation[2])

    def targets(self, t):
        n = np.size(t)
        value = self.hold if self.target is None else float(self.target)
        return np.full((n, 1), value), np.zeros((n, 1)), np.zeros((n, 1))

    def measure(self, snap, x_d):
        f = snap.frame(self.frame_id)
        x = np.array(f.placement.translation[2:3])
        return x, np.array(f.twist[2:3]), x_d - x

    def model(self, snap):
        f = snap.frame(self.frame_id)
        return np.array(f.jacobian[2:3]), np.array(f.drift[2:3])
'''

SUM_LIMIT = '''
"""|qdot_i + qdot_j| <= speed over the held step, as one general row G y."""

import numpy as np

from aik_pin.limits import Limit, LimitRows, register_limit


@register_limit
class JointSumSpeed(Limit):
    kind = "joint-sum-speed"
    name = "joint-sum-speed"

    def __init__(self, joints, speed):
        self.joints, self.speed = list(joints), float(speed)

    def rows(self, snap, h, order):
        g = np.zeros((1, snap.nv))
        for name in self.joints:
            g[0, snap.model.joints[snap.model.getJointId(name)].idx_v] = 1.0
        if order == 1:
            return LimitRows(g, np.array([-self.speed]), np.array([self.speed]))
        if h <= 0.0:
            return None
        now = float(g[0] @ snap.v)
        return LimitRows(g, np.array([(-self.speed - now) / h]), np.array([(self.speed - now) / h]))
'''


@pytest.fixture
def extension(tmp_path: Path) -> Iterator[tuple[Path, ModuleType, ModuleType]]:
    """The two modules written in ``tmp_path/ext`` and imported; the registries restored."""
    folder = tmp_path / "ext"
    folder.mkdir()
    (folder / "heighttask.py").write_text(textwrap.dedent(HEIGHT_TASK))
    (folder / "sumlimit.py").write_text(textwrap.dedent(SUM_LIMIT))
    tasks, limits = dict(TASK_KINDS), dict(LIMIT_KINDS)
    modules = []
    for name in ("heighttask", "sumlimit"):
        spec = importlib.util.spec_from_file_location(f"ext_{name}", folder / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        modules.append(module)
    try:
        yield folder, modules[0], modules[1]
    finally:
        TASK_KINDS.clear()
        TASK_KINDS.update(tasks)
        LIMIT_KINDS.clear()
        LIMIT_KINDS.update(limits)


def arm() -> aik_pin.Arm:
    return aik_pin.robots.anthropomorphic(a2=0.5, a3=0.5)


def python_run(
    task_module: ModuleType, limit_module: ModuleType, compiled: bool, limited: bool = True
) -> aik_pin.TaskRun:
    """The ee's x, y on a 10 cm circle (priority 0), link3's height 5 cm up (priority 1)."""
    a = arm()
    start = a.placement(np.array(Q0)).translation
    circle = Circle(center=(start[0] - 0.1, start[1]), radius=0.1, period=1.0)
    ee = FrameTask("ee", "position", position=circle, axes=("x", "y"))
    elbow = task_module.FrameHeight("link3", target=0.05 + _link3_height(a), priority=1)
    limits = [limit_module.JointSumSpeed(["joint2", "joint3"], SPEED)] if limited else []
    return aik_pin.track_tasks(
        a,
        [ee, elbow],
        aik_pin.TIK(Kp=100.0, Kd=20.0),
        q0=Q0,
        duration=0.5,
        dt=2e-3,
        limits=limits,
        compiled=compiled,
    )


def _link3_height(a: aik_pin.Arm) -> float:
    import pinocchio as pin

    data = a.model.createData()
    pin.framesForwardKinematics(a.model, data, np.array(Q0))
    return float(data.oMf[a.model.getFrameId("link3")].translation[2])


@pytest.mark.slow  # the compiled numerics compile first
def test_both_numerics_agree_and_the_limit_holds(
    extension: tuple[Path, ModuleType, ModuleType],
) -> None:
    pytest.importorskip("numba")
    _, task_module, limit_module = extension
    readable = python_run(task_module, limit_module, compiled=False)
    fast = python_run(task_module, limit_module, compiled=True)
    assert readable.success and fast.success
    for name in ("q", "qdot", "qddot"):
        ref, got = getattr(readable, name), getattr(fast, name)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * float(np.max(np.abs(ref))))
    for a, b in zip(readable.tasks, fast.tasks, strict=True):
        scale = float(np.max(np.abs(a.x)))
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(b.error, a.error, rtol=0, atol=1e-9 * scale)
    # the bound holds at every sample and binds somewhere; without it the speed goes beyond
    joint_sum = readable.qdot[:, 1] + readable.qdot[:, 2]
    assert float(np.max(np.abs(joint_sum))) <= SPEED * (1 + 1e-6)
    assert readable.limited.any()
    free = python_run(task_module, limit_module, compiled=False, limited=False)
    assert float(np.max(np.abs(free.qdot[:, 1] + free.qdot[:, 2]))) > 1.5 * SPEED
    # the height task moved link3 up by about its 5 cm target
    height = readable.task("link3_height")
    assert height.units == ("m",)
    assert float(height.x[-1, 0] - height.x[0, 0]) > 0.02


@pytest.mark.slow
def test_the_file_imports_both_and_runs_from_outside_the_checkout(
    extension: tuple[Path, ModuleType, ModuleType], tmp_path: Path
) -> None:
    folder, task_module, limit_module = extension
    a = arm()
    start = a.placement(np.array(Q0)).translation
    text = f"""
imports = ["heighttask", "sumlimit"]
[robot]
builtin = "anthropomorphic"
a2 = 0.5
a3 = 0.5

[[task]]
kind = "position"
frame = "ee"
axes = ["x", "y"]
[task.trajectory]
type = "circle"
center = [{float(start[0]) - 0.1!r}, {float(start[1])!r}]
radius = 0.1
period = 1.0

[[task]]
kind = "height"
frame = "link3"
target = {0.05 + _link3_height(a)!r}
priority = 1

[[limit]]
kind = "joint-sum-speed"
joints = ["joint2", "joint3"]
speed = {SPEED}

[simulation]
q0 = {Q0}
duration = 0.5
dt = 2e-3

[[controller]]
law = "tik"
Kp = 100.0
Kd = 20.0
"""
    (folder / "height.toml").write_text(text)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "AIK_PIN_COMPILED": "0"}
    done = subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", "run", str(folder / "height.toml"), "--json"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    (entry,) = json.loads(done.stdout)["controllers"]
    assert [t["kind"] for t in entry["tasks"]] == ["position", "height"]
    assert entry["tasks"][1]["units"] == ["m"] and entry["steps_limited"] > 0
    ref = python_run(task_module, limit_module, compiled=False)
    for got, samples in zip(entry["tasks"], ref.tasks, strict=True):
        for name in ("IAE", "max_abs"):
            np.testing.assert_allclose(got["metrics"][name], samples.metrics[name], rtol=1e-9)
    # a bad key of the registered limit is one line, exit 2
    (folder / "bad.toml").write_text(text.replace("speed = ", "sped = "))
    bad = subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", "run", str(folder / "bad.toml")],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "[[limit]] #1 (joint-sum-speed): unknown key 'sped'" in lines[0]

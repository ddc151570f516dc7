"""Tests of the Python scripts in ``examples/`` (``custom_urdf.py``, ``online_loop.py``): they run
headless and bounded, and refuse bad arguments in one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aik_pin import robots

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "custom_urdf.py"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )


@pytest.mark.slow
def test_custom_urdf_runs_on_ur5_and_prints_every_law() -> None:
    done = _run("--headless", "--duration", "0.6")
    assert done.returncode == 0, done.stderr
    rows = [line.split() for line in done.stdout.splitlines()[2:]]
    assert [row[0] for row in rows] == ["tik", "sosmik", "csosm-aik", "clik"]
    errors = [float(v) for row in rows for v in row[1:]]
    assert all(0.0 <= e < 20.0 for e in errors)  # [mm] on a 5 cm circle


def test_custom_urdf_takes_any_urdf_file() -> None:
    done = _run(str(ROOT / "urdf" / "anthropomorphic.urdf"), "--frame", "ee", "--q0", "0.5",
                "0.3", "0.9", "--headless", "--duration", "0.4")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("anthropomorphic: 3 joints, frame 'ee'")


def test_custom_urdf_bad_frame_is_one_line_and_exit_2() -> None:
    done = _run(str(ROOT / "urdf" / "three_link.urdf"), "--frame", "nope", "--headless")
    assert done.returncode == 2
    assert done.stderr.strip().startswith("custom_urdf: error: frame 'nope' not in model")
    assert "Traceback" not in done.stderr


@pytest.mark.slow
def test_online_loop_prints_the_error_as_it_goes_and_exits_0() -> None:
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "online_loop.py"), "--duration", "0.5"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len([line for line in lines if line.startswith("t = ")]) == 6  # every 100 ticks
    last = float(lines[-1].rsplit("=", 1)[1].split()[0])
    assert 0.0 <= last < 5.0  # [mm]


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["--mujoco", "--payload", "-1"], "expected payload >= 0"),
        (["--bandwidth", "-1"], "expected bandwidth > 0"),
        (["--duration", "-1"], "--duration: expected a finite number > 0"),
    ],
)
@pytest.mark.slow
def test_the_online_loop_refuses_bad_arguments_in_one_line(args: list[str], said: str) -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "online_loop.py"), *args]
        + ([] if "--duration" in args else ["--duration", "0.01"]),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert said in proc.stderr.splitlines()[-1]
    assert proc.stderr.splitlines()[-1].startswith("online_loop.py: error: ")


ARM4 = """\
<robot name="arm4">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="2"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="2"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l4"/><child link="tool"/>
    <origin xyz="0 0 0.1"/></joint>
</robot>
"""


def test_custom_urdf_on_a_new_arm_starts_well_conditioned(tmp_path: Path) -> None:
    (tmp_path / "arm4.urdf").write_text(ARM4)
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "custom_urdf.py"), "arm4.urdf"]
        + ["--frame", "tool", "--headless", "--duration", "1.0"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "beyond the arm's reach" not in proc.stderr  # the circle is inside reach
    head, _, *rows = proc.stdout.splitlines()
    assert head.startswith("arm4: 4 joints, frame 'tool', 5 cm circle")
    q0 = np.array(json.loads(head.split("q0 = ")[1]))
    arm = robots.load_arm(tmp_path / "arm4.urdf", "tool", "position")
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    assert np.all(q0 >= lo + 0.1 * (hi - lo) - 1e-3) and np.all(q0 <= hi - 0.1 * (hi - lo) + 1e-3)
    sigma = np.linalg.svd(arm.jacobian(q0), compute_uv=False)[-1]
    assert sigma > 5 * np.linalg.svd(arm.jacobian(arm.neutral()), compute_uv=False)[-1]
    errors = {row.split()[0]: [float(v) for v in row.split()[1:]] for row in rows}
    assert set(errors) == {"tik", "sosmik", "csosm-aik", "clik"}
    assert all(0.0 <= e < 1.0 for pair in errors.values() for e in pair)  # [mm]

"""Tests of ``<mimic>`` joints in ``load_arm``: one on the chain to the frame is refused, naming
it; one off the chain (a gripper's finger, locked) is fine.

aik_pin moves every joint of the chain independently, so a mimic on the chain would break
its coupling (``|q2 - q1|`` free to reach 0.52 rad in a kinematic run).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import example_robot_data as erd
import pytest

import aik_pin
from aik_pin.errors import InvalidURDF

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("aik-pin")
LIMIT = '<limit lower="-2" upper="2" effort="1" velocity="2"/>'


def mimic_urdf(on_chain: bool) -> str:
    """j1, j2 in series to ``tool``; ``finger`` hangs from l1. ``on_chain``: j2 mimics j1,
    else the finger mimics j1."""
    mimic = '<mimic joint="j1" multiplier="1" offset="0"/>'
    return f"""<robot name="m"><link name="base"/><link name="l1"/><link name="l2"/>
<link name="tool"/><link name="finger"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
<axis xyz="0 0 1"/>{LIMIT}</joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
<axis xyz="0 0 1"/>{LIMIT}{mimic if on_chain else ""}</joint>
<joint name="tip" type="fixed"><parent link="l2"/><child link="tool"/>
<origin xyz="0.5 0 0"/></joint>
<joint name="finger_joint" type="prismatic"><parent link="l1"/><child link="finger"/>
<axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/>
{"" if on_chain else mimic}</joint>
</robot>"""


def test_a_mimic_joint_on_the_chain_is_refused_naming_it() -> None:
    with pytest.raises(InvalidURDF, match=r"joint 'j2' mimics 'j1'.* between the root and 'tool'"):
        aik_pin.load_arm(mimic_urdf(on_chain=True), "tool", "planar-position")


def test_a_mimic_finger_off_the_chain_is_locked_and_accepted() -> None:
    arm = aik_pin.load_arm(mimic_urdf(on_chain=False), "tool", "planar-position")
    assert arm.joint_names == ("j1", "j2")


def test_the_panda_with_its_mimic_finger_still_loads() -> None:
    path = erd.robots_loader.ROBOTS["panda"]().df_path
    assert "<mimic" in Path(path).read_text()
    arm = aik_pin.load_arm(path, "panda_hand_tcp")
    assert arm.nv == 7


def test_the_cli_refuses_it_with_exit_2(tmp_path: Path) -> None:
    assert ROOT not in tmp_path.parents
    (tmp_path / "m.urdf").write_text(mimic_urdf(on_chain=True))
    (tmp_path / "m.toml").write_text(
        'name = "m"\n[robot]\nurdf = "m.urdf"\nframe = "tool"\ntask = "planar-position"\n'
        '[trajectory]\ntype = "circle-relative"\nradius = 0.1\nperiod = 2.0\n'
        "[simulation]\nq0 = [0.3, 0.6]\nduration = 0.1\ndt = 1e-3\n"
        '[[controller]]\nlaw = "clik"\nK = 10.0\n'
    )
    proc = subprocess.run(
        [str(SCRIPT), "run", "m.toml", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    (line,) = proc.stderr.splitlines()
    assert line.startswith("aik-pin: error: ") and "joint 'j2' mimics 'j1'" in line

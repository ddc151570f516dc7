"""Tests of :mod:`aik_pin.model.robots`: the URDFs ``load_arm`` refuses (checked before Pinocchio
reads them), the frames and joints it keeps, the names it lists, how an arm prints."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import aik_pin
from aik_pin.errors import InvalidURDF, UnknownName
from aik_pin.model.urdfgen import JointSpec, random_chain_urdf, serial_chain_urdf, three_link_urdf


def _joint_urdf(kind: str) -> str:
    """Two links joined by one joint of type ``kind``."""
    return (
        '<robot name="r"><link name="a"/><link name="b"/>'
        f'<joint name="j" type="{kind}"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )


@pytest.mark.parametrize(
    ("urdf", "match"),
    [
        ("/no/such/file.urdf", "not found"),
        (Path("/no/such/file.urdf"), "not found"),
        ("<robot", "not well-formed"),
        ("<html></html>", "expected a <robot> root element"),
        (_joint_urdf("floating"), "JointModelFreeFlyer"),
        (_joint_urdf("planar"), "JointModelPlanar"),
        (_joint_urdf("spherical"), "expected type in"),
        (_joint_urdf("fixed"), "no moving joint"),
        ('<robot name="r"><link name="a"/></robot>', "no moving joint"),
        (_joint_urdf("revolute").replace('link="a"/><child', 'link="b"/><child'), "root"),
        (_joint_urdf("revolute").replace('<parent link="a"/>', '<parent link="x"/>'), "'x'"),
        (_joint_urdf("revolute").replace('xyz="0 0 1"', 'xyz="0 nan 1"'), "finite"),
        (_joint_urdf("revolute").replace('xyz="0 0 1"', 'xyz="0 0 0"'), "non-zero axis"),
        (b"<robot/>", "expected a URDF file path or XML string, got bytes"),
    ],
)
def test_load_arm_refuses_bad_urdfs(urdf: object, match: str) -> None:
    with pytest.raises(InvalidURDF, match=match):
        aik_pin.load_arm(urdf, "b")  # type: ignore[arg-type]


def test_not_xml_file(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    with pytest.raises(InvalidURDF, match="arm.urdf"):
        aik_pin.load_arm(path, "ee")


def test_a_cycle_is_refused_before_pinocchio_sees_it() -> None:
    """Pinocchio 4.1.0 segfaults on this input; aik_pin must refuse it in Python."""
    xml = three_link_urdf().replace('<child link="link1"/>', '<child link="base_link"/>')
    with pytest.raises(InvalidURDF, match="child of two joints|root|cycle"):
        aik_pin.load_arm(xml, "ee")


def test_unknown_frame_lists_the_valid_ones() -> None:
    with pytest.raises(UnknownName, match=r"frame 'tool' not in model; frames: .*ee"):
        aik_pin.load_arm(three_link_urdf(), "tool")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: aik_pin.model.robots.builtin("four-link"), "three-link"),
        (lambda: aik_pin.model.robots.example("ur99"), "ur99'; available: a1"),
        (lambda: aik_pin.model.robots.example("ur5", frame="nope"), "tool0"),
        (lambda: aik_pin.load_arm(three_link_urdf(), "ee", "orientation"), "position"),
        (lambda: aik_pin.trajectories.preset("paper-nine-link"), "paper-three-link"),
    ],
)
def test_unknown_names_list_the_choices(call: object, match: str) -> None:
    with pytest.raises(UnknownName, match=match):
        call()  # type: ignore[operator]


def test_continuous_prismatic_and_fixed_joints_in_the_chain() -> None:
    joints = [
        JointSpec("continuous", (0, 0, 1), (0, 0, 0)),
        JointSpec("fixed", (1, 0, 0), (0, 0, 0.2)),
        JointSpec("prismatic", (1, 0, 0), (0.3, 0, 0), lower=-0.5, upper=0.5),
        JointSpec("revolute", (0, 1, 0), (0.3, 0, 0)),
    ]
    arm = aik_pin.load_arm(serial_chain_urdf("mixed", joints, (0.2, 0, 0)), "ee", "position")
    assert (arm.nq, arm.nv) == (4, 3)  # the continuous joint takes (cos, sin)
    assert arm.joint_names == ("joint1", "joint2", "joint3")


def test_joints_off_the_chain_are_locked() -> None:
    """A branch (a second arm off link1) does not move ``ee``: it is removed from the model."""
    xml = random_chain_urdf(4, 3).replace(
        "</robot>",
        '<link name="side"/><joint name="side_joint" type="revolute"><parent link="link1"/>'
        '<child link="side"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>',
    )
    arm = aik_pin.load_arm(xml, "ee")
    assert arm.nv == 3 and "side_joint" not in arm.joint_names
    side = aik_pin.load_arm(xml, "side")
    assert side.joint_names == ("joint1", "side_joint")


# ----------------------------------------------------------------------- printing an arm
@pytest.mark.slow
def test_print_arm_is_one_line() -> None:
    code = "from aik_pin import robots; print(robots.example('ur5')); print([robots.two_link()])"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout.splitlines()
    assert out[0] == "Arm('ur5', 6 joints, frame 'tool0', task 'position' (x, y, z), reach 1.24 m)"
    assert out[1].startswith("[Arm('two-link', 2 joints, frame 'ee', task 'planar-position'")
    assert len(out) == 2

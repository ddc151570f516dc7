"""Tests of URDF joint limits at load: limits that cannot be enforced are refused, naming the
joint, and a velocity limit of 0 (read as no limit) is announced with a warning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import aik_pin
from aik_pin.errors import InvalidURDF


def two_joint_urdf(limit: str, kind: str = "revolute", finger: str = "") -> str:
    """``j1`` (sound) then ``j2`` of ``kind`` with ``limit``; ``finger`` adds a side joint."""
    return f"""<robot name="r"><link name="base"/><link name="l1"/><link name="l2"/>
<link name="finger"/><link name="tool"/>
<joint name="tool_joint" type="fixed"><parent link="l2"/><child link="tool"/>
<origin xyz="0.4 0 0"/></joint>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="j2" type="{kind}"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
<axis xyz="0 0 1"/>{limit}</joint>
<joint name="side" type="revolute"><parent link="l1"/><child link="finger"/>
<axis xyz="0 0 1"/>{finger or '<limit lower="0" upper="0.04" effort="1" velocity="1"/>'}</joint>
</robot>"""


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
@pytest.mark.parametrize(
    "limit",
    [
        '<limit lower="1" upper="-1" effort="1" velocity="1"/>',
        '<limit lower="0.5" upper="0.5" effort="1" velocity="1"/>',
        '<limit effort="1" velocity="1"/>',  # urdfdom reads absent bounds as 0 and 0
    ],
    ids=["reversed", "equal", "absent"],
)
def test_lower_not_below_upper_is_refused_at_load_naming_the_joint(limit: str, kind: str) -> None:
    with pytest.raises(InvalidURDF, match=r"joint 'j2': expected <limit lower < upper>, got"):
        aik_pin.load_arm(two_joint_urdf(limit, kind), "l2")


def test_a_continuous_joint_and_a_locked_side_joint_need_no_position_limits() -> None:
    bad = '<limit lower="1" upper="-1" effort="1" velocity="1"/>'
    arm = aik_pin.load_arm(two_joint_urdf(bad, "continuous"), "l2")  # bounds unused
    assert arm.nv == 2
    arm = aik_pin.load_arm(two_joint_urdf(bad.replace('"1" upper', '"-2" upper'), finger=bad), "l2")
    assert arm.joint_names == ("j1", "j2")  # the side joint is locked, its limits unused


def test_loaded_limits_build_and_track() -> None:
    """Sound limits load without a warning and ``track(joint_limits=True)`` accepts them."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        arm = aik_pin.load_arm(
            two_joint_urdf('<limit lower="-2" upper="2" effort="1" velocity="3"/>'),
            "tool",
            "planar-position",
        )
    x0 = arm.task_pose(np.array([0.1, 0.3]))
    target = aik_pin.trajectories.Circle(center=tuple(x0 - [0.01, 0]), radius=0.01, period=2)
    result = aik_pin.track(
        arm, target, aik_pin.CLIK(K=5.0), q0=[0.1, 0.3], duration=0.05, dt=1e-3, joint_limits=True
    )
    assert result.success and result.within_limits and not result.unreachable.any()


@pytest.mark.parametrize("kind", ["revolute", "prismatic", "continuous"])
def test_velocity_zero_warns_naming_the_joint(kind: str) -> None:
    limit = '<limit lower="-1" upper="1" effort="1" velocity="0"/>'
    unit = "m/s" if kind == "prismatic" else "rad/s"
    with pytest.warns(UserWarning, match=r"joint 'j2' has <limit velocity=\"0\">: .* no velocity"):
        arm = aik_pin.load_arm(two_joint_urdf(limit, kind), "l2")
    with pytest.warns(UserWarning, match=rf"\[{unit}\]"):
        aik_pin.load_arm(two_joint_urdf(limit, kind), "l2")
    assert arm.nv == 2

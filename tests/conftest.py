"""Session fixtures: every arm is loaded once, and the paper's start configurations.

The arms are shared by many tests; tests must not mutate them (``track()`` works on
copies, and tests that edit a model take ``arm.copy()`` first).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aik_pin import Arm, robots

#: Paper, section 4.1: q(0) = (pi, -pi/2, -pi/2) [rad], which puts the tool at (0, 0.5) m.
THREE_LINK_Q0 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
#: Start postures of the example-robot-data arms used in the tracking tests [rad].
UR5_Q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


@pytest.fixture(scope="session")
def three_link() -> Arm:
    """Planar three-link arm, a1 = a2 = a3 = 0.5 m, task (x, y, phi)."""
    return robots.three_link()


@pytest.fixture(scope="session")
def anthropomorphic() -> Arm:
    """Anthropomorphic arm, a2 = a3 = 5 m, task (x, y, z)."""
    return robots.anthropomorphic()


@pytest.fixture(scope="session")
def two_link() -> Arm:
    """Planar two-link arm, l1 = 1.2 m, l2 = 1.3 m, task (x, y)."""
    return robots.two_link()


@pytest.fixture(scope="session")
def ur5_position() -> Arm:
    """UR5 from example-robot-data, frame tool0, position task."""
    return robots.example("ur5", task="position")


@pytest.fixture(scope="session")
def ur5_pose() -> Arm:
    """UR5 from example-robot-data, frame tool0, full pose task."""
    return robots.example("ur5", task="pose")


@pytest.fixture(scope="session")
def panda_position() -> Arm:
    """Franka Panda from example-robot-data, frame panda_hand_tcp, position task."""
    return robots.example("panda", task="position")


ARM_FIXTURES = (
    "three_link",
    "anthropomorphic",
    "two_link",
    "ur5_position",
    "ur5_pose",
    "panda_position",
)


@pytest.fixture(params=ARM_FIXTURES)
def any_arm(request: pytest.FixtureRequest) -> Arm:
    """Each session arm in turn."""
    arm: Arm = request.getfixturevalue(request.param)
    return arm

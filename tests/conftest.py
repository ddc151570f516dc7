"""Session fixtures: every arm is loaded once, and the paper's start configurations.

The arms are shared by many tests; tests must not mutate them (``track()`` works on
copies, and tests that edit a model take ``arm.copy()`` first).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import wheel_helpers

from aik_pin import Arm, robots

#: Paper, section 4.1: q(0) = (pi, -pi/2, -pi/2) [rad], which puts the tool at (0, 0.5) m.
THREE_LINK_Q0 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
#: Start postures of the example-robot-data arms used in the tracking tests [rad].
UR5_Q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
ROOT = Path(__file__).resolve().parents[1]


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


# ----------------------------------------------------------------------- a user's working folder
#: A 0.2 s RK4 run of TIK and CSOSM-AIK on the three-link arm, eq. (45) from 0.1 s.
SHORT = """\
name = "short"
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.2
dt = 1e-3
integrator = "rk4"
[[controller]]
law = "tik"
Kp = 450.0
Kd = 450.0
[[controller]]
law = "csosm-aik"
Kp = 450.0
Kd = 200.0
Ki = 400.0
K1 = 150.0
[[uncertainty]]
kind = "jacobian-offset"
builtin = "paper-eq45"
at = 0.1
"""
#: A 5 m circle on the UR5 (reach 1.24 m): out of reach for every law.
FAR = """\
name = "far"
[robot]
example = "ur5"
frame = "tool0"
task = "position"
[trajectory]
type = "circle-relative"
radius = 5.0
period = 4.0
normal = [0.0, 0.0, 1.0]
[simulation]
q0 = [0.0, -1.2, 1.6, -1.9, -1.57, 0.0]
duration = 0.4
dt = 1e-3
[[controller]]
law = "tik"
Kp = 400.0
Kd = 40.0
[[controller]]
law = "clik"
K = 20.0
"""


@pytest.fixture()
def user(tmp_path: Path) -> Path:
    """A working folder outside the checkout, with the two experiment files."""
    assert ROOT not in tmp_path.parents
    (tmp_path / "short.toml").write_text(SHORT)
    (tmp_path / "far.toml").write_text(FAR)
    return tmp_path


@pytest.fixture(scope="session")
def installed_wheel(tmp_path_factory: pytest.TempPathFactory) -> wheel_helpers.Installed:
    """aik_pin's wheel in a fresh venv: checked as a core install, then with the extras
    ``aik-pin reproduce all`` needs (:mod:`wheel_helpers`). Minutes: slow tests only."""
    return wheel_helpers.install(tmp_path_factory.mktemp("wheel"))

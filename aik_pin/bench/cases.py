"""The benchmark cases: arms, trajectories, start configurations and laws."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, Arm, Controller, robots
from aik_pin.trajectories import Circle, Trajectory, preset

#: Laws with the paper's Table 1 gains (three-link); CLIK's gain is ours (a 20 ms pole).
LAWS: dict[str, Callable[[], Controller]] = {
    "tik": lambda: TIK(Kp=450.0, Kd=450.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=50.0),
}

#: UR5 start: elbow up, wrist away from singularities [rad].
UR5_Q0 = (0.0, -1.2, 1.5, -1.8, -1.57, 0.3)
#: Radius [m] and period [s] of the UR5 circle (in the world x-y plane through the tool).
UR5_RADIUS, UR5_PERIOD = 0.1, 2.0


@dataclass(frozen=True)
class Case:
    """One arm, trajectory and start configuration, tracked at a fixed step.

    Attributes:
        name: Short name used in the tables.
        arm: The arm (plant; the controller gets a copy).
        trajectory: Desired task trajectory.
        q0: Start configuration, shape (nq,).
        dt: Step [s].
        description: One line for the report.
    """

    name: str
    arm: Arm
    trajectory: Trajectory
    q0: np.ndarray
    dt: float
    description: str


def three_link_case() -> Case:
    """The paper's planar three-link arm, eqs. (43)-(44), from q0 = (pi, -pi/2, -pi/2)."""
    return Case(
        "three-link",
        robots.three_link(),
        preset("paper-three-link"),
        np.array([math.pi, -math.pi / 2, -math.pi / 2]),
        1e-4,
        "planar three-link arm (x, y, phi), paper eqs. (43)-(44), dt = 1e-4 s",
    )


def circle_through(arm: Arm, q0: np.ndarray, radius: float, period: float) -> Circle:
    """A circle in the world x-y plane that starts at the tool position at ``q0``."""
    x0 = arm.task_pose(q0)
    center = x0 - np.array([radius, 0.0, 0.0])
    return Circle(tuple(center.tolist()), radius, period, u=(1.0, 0.0, 0.0), v=(0.0, 1.0, 0.0))


def ur5_case() -> Case:
    """UR5 (example-robot-data), tool0 position, a 10 cm circle, dt = 1e-3 s (1 kHz)."""
    arm = robots.example("ur5", task="position")
    q0 = np.array(UR5_Q0)
    return Case(
        "ur5",
        arm,
        circle_through(arm, q0, UR5_RADIUS, UR5_PERIOD),
        q0,
        1e-3,
        "UR5 tool0 position (x, y, z), 10 cm circle in 2 s, dt = 1e-3 s",
    )


def chain_case(n_joints: int) -> Case:
    """A generated chain of ``n_joints`` revolute joints, position task, 5 cm circle."""
    from aik_pin import load_arm
    from aik_pin.model.urdfgen import uniform_chain_urdf

    arm = load_arm(uniform_chain_urdf(n_joints), task="position")
    q0 = np.full(arm.nq, 0.3)
    return Case(
        f"chain-{n_joints}",
        arm,
        circle_through(arm, q0, 0.05, 2.0),
        q0,
        1e-3,
        f"uniform chain of {n_joints} joints, position task",
    )

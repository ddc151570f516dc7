"""Pose tracking on the Panda: ``panda_hand_tcp`` follows a 10 cm horizontal circle while
holding its start orientation, with an eq. (45)-style offset on the controller's position
Jacobian and the joint limits enforced, for every law.

Run it with ``python examples/panda_pose.py`` (add ``--markdown`` for the table of
``docs/guide/multitask.md``). Each law gets two tasks: the frame's pose (priority 0) and
a posture task (priority 1, a law of its own: TIK with ``Kp = 10``,
``Kd = 2 sqrt(10)``, or CLIK with ``K = 10`` under CLIK), and the URDF's joint limits
(configuration, velocity, acceleration rows).

The offset follows the structure of the paper's eq. (45) on the first three joints: rows x
and y are the planar Jacobian of links ``b = (0.25, 0.3, 0.27)`` m over the angles
``q1, q1 + q2, q1 + q2 + q3``, row z is constant ``(0.85, 0.95, 0.87)``; it is scaled by
``SCALE`` and added to the position rows of the controller's Jacobian only.
"""

from __future__ import annotations

import sys

import numpy as np

import aik_pin
from aik_pin.tasks import FrameTask, PostureTask
from aik_pin.trajectories import Circle
from aik_pin.uncertainty import JacobianOffset

#: The Panda's ready pose.
Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
#: Scale of the eq. (45)-style offset.
SCALE = 0.3
LINKS = (0.25, 0.3, 0.27)
ROW_Z = (0.85, 0.95, 0.87)

#: The laws and gains of examples/panda_joint_limits.toml.
LAWS = {
    "tik": lambda: aik_pin.TIK(Kp=400.0, Kd=40.0),
    "sosmik": lambda: aik_pin.SOSMIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0, Kr=900.0),
    "csosm-aik": lambda: aik_pin.CSOSMAIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0),
    "clik": lambda: aik_pin.CLIK(K=20.0),
}


def eq45_style_offset(q: np.ndarray) -> np.ndarray:
    """The offset on the position rows, shape (3, 7) [m/rad]."""
    angles = np.cumsum(q[:3])
    out = np.zeros((3, q.size))
    for j in range(3):
        out[0, j] = -sum(LINKS[k] * np.sin(angles[k]) for k in range(j, 3))
        out[1, j] = sum(LINKS[k] * np.cos(angles[k]) for k in range(j, 3))
        out[2, j] = ROW_Z[j]
    return out


def run(law: str, scale: float = SCALE, duration: float = 2.0) -> aik_pin.TaskRun:
    """One law's run; the offset applies to the x, y, z rows of the pose task."""
    arm = aik_pin.robots.example("panda")
    start = arm.placement(Q0).translation
    circle = Circle(center=tuple(start - np.array([0.1, 0.0, 0.0])), radius=0.1, period=2.0)

    def offset(q: np.ndarray) -> np.ndarray:
        full = np.zeros((6, q.size))
        full[:3] = eq45_style_offset(q)
        return full

    pose = FrameTask(
        "panda_hand_tcp",
        "pose",
        position=circle,
        name="tcp",
        jacobian_offset=JacobianOffset(function=offset, scale=scale),
    )
    main = LAWS[law]()
    rest = aik_pin.TIK(Kp=10.0, Kd=2.0 * np.sqrt(10.0)) if main.order == 2 else aik_pin.CLIK(K=10.0)
    posture = PostureTask(priority=1, law=rest)
    return aik_pin.track_tasks(
        arm, [pose, posture], main, q0=Q0, duration=duration, dt=1e-3, joint_limits=True
    )


def table(markdown: bool = False) -> str:
    """Position and orientation errors after 0.5 s, one row per law."""
    lines = [
        "| law | success | max position error after 0.5 s [mm] | max orientation error "
        "after 0.5 s [mrad] | steps limited | within limits |",
        "|---|---|---|---|---|---|",
    ]
    for law in LAWS:
        result = run(law)
        tcp = result.task("tcp")
        after = result.t >= 0.5
        pos = 1e3 * float(np.max(np.linalg.norm(tcp.error[after, :3], axis=1)))
        rot = 1e3 * float(np.max(np.linalg.norm(tcp.error[after, 3:], axis=1)))
        lines.append(
            f"| {law} | {result.success} | {pos:.3g} | {rot:.3g} | "
            f"{int(result.limited.sum())} | {result.within_limits} |"
        )
    text = "\n".join(lines)
    return text if markdown else text.replace("|---|---|---|---|---|---|\n", "")


if __name__ == "__main__":
    print(table(markdown="--markdown" in sys.argv[1:]))

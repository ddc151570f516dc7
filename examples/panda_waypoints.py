"""Pick and place on the Panda: ``panda_hand_tcp``'s pose through waypoints (Ruckig), every
law at matched gains (bandwidth 20, :mod:`aik_pin.controllers.tuning`), with and without
the eq. (45)-style offset of ``panda_pose.py`` on the controller's position rows.

Run it with ``python examples/panda_waypoints.py`` (add ``--markdown`` for the table of
``docs/guide/motions.md``). The points are those of ``panda_waypoints.toml``, the first one
replaced by the exact start pose; a posture task at priority 1 and the URDF's joint limits
as there. Needs the ``motion`` extra (``pip install "aik_pin[motion]"``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

import aik_pin
from aik_pin.controllers import LAWS
from aik_pin.tasks import FrameTask, PostureTask
from aik_pin.trajectories import Waypoints
from aik_pin.uncertainty import JacobianOffset

sys.path.insert(0, str(Path(__file__).resolve().parent))
from panda_pose import Q0, SCALE, eq45_style_offset  # noqa: E402

DOWN = np.array([np.pi, 0.0, 0.0])  # rotation vector of the hand pointing down [rad]
TURNED = np.pi * np.array([np.cos(0.3), np.sin(0.3), 0.0])  # that, turned 0.6 rad about z
PLACES = [
    ([0.45, 0.15, 0.40], DOWN),
    ([0.45, 0.15, 0.28], DOWN),
    ([0.45, 0.15, 0.40], DOWN),
    ([0.40, -0.20, 0.40], TURNED),
    ([0.40, -0.20, 0.28], TURNED),
    ([0.40, -0.20, 0.40], TURNED),
]
LIMITS = {"max_velocity": (0.5, 1.0), "max_acceleration": (2.0, 4.0), "max_jerk": (20.0, 40.0)}


def path(arm: aik_pin.Arm) -> Waypoints:
    """The waypoints from the tcp's pose at ``Q0``."""
    start = arm.placement(Q0)
    points = [(start.translation, start.rotation)] + [(p, pin.exp3(r)) for p, r in PLACES]
    return Waypoints(points, **LIMITS)


def run(law: str, offset: bool) -> tuple[aik_pin.TaskRun, Waypoints]:
    """One law's run, matched at bandwidth 20; ``offset``: the eq. (45)-style offset."""
    arm = aik_pin.robots.example("panda")
    motion = path(arm)

    def full_offset(q: np.ndarray) -> np.ndarray:
        out = np.zeros((6, q.size))
        out[:3] = eq45_style_offset(q)
        return out

    pose = FrameTask(
        "panda_hand_tcp",
        "pose",
        position=motion.position,
        orientation=motion,
        name="tcp",
        jacobian_offset=JacobianOffset(function=full_offset, scale=SCALE) if offset else None,
    )
    main = LAWS[law].matched(20.0)
    rest = aik_pin.TIK(Kp=10.0, Kd=2.0 * np.sqrt(10.0)) if main.order == 2 else aik_pin.CLIK(K=10.0)
    posture = PostureTask(priority=1, law=rest)
    duration = float(np.ceil(motion.end_time * 10.0) / 10.0) + 0.5
    result = aik_pin.track_tasks(
        arm, [pose, posture], main, q0=Q0, duration=duration, dt=1e-3, joint_limits=True
    )
    return result, motion


def table(markdown: bool = False) -> str:
    """Max position and orientation errors over the whole run, one row per law and offset."""
    lines = [
        "| law | eq. (45)-style offset | success | max position error [mm] | "
        "max orientation error [mrad] | within limits |",
        "|---|---|---|---|---|---|",
    ]
    for law in LAWS:
        for offset in (False, True):
            result, _ = run(law, offset)
            tcp = result.task("tcp")
            pos = 1e3 * float(np.max(np.linalg.norm(tcp.error[:, :3], axis=1)))
            rot = 1e3 * float(np.max(np.linalg.norm(tcp.error[:, 3:], axis=1)))
            lines.append(
                f"| {law} | {'yes' if offset else 'no'} | {result.success} | {pos:.3g} | "
                f"{rot:.3g} | {result.within_limits} |"
            )
    text = "\n".join(lines)
    return text if markdown else text.replace("|---|---|---|---|---|---|\n", "")


if __name__ == "__main__":
    arm = aik_pin.robots.example("panda")
    motion = path(arm)
    durations = ", ".join(f"{s.duration:.3g}" for s in motion.sections)
    print(f"{len(motion.sections)} sections of {durations} s, {motion.duration:.3g} s in all")
    print(table(markdown="--markdown" in sys.argv[1:]))

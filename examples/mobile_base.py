"""The UR5 on a planar mobile base follows a circle wider than the arm can reach.

Usage (from the repository root)::

    python examples/mobile_base.py

``aik_pin.robots.example("ur5", root="planar")`` puts example-robot-data's UR5 on a planar
joint (the base moves in the floor's x-y plane and turns about z: 3 more degrees of
freedom). The tool follows a horizontal circle of 1.5 m radius through its start position,
about 1.2 times the UR5's own reach, under CSOSM-AIK on the position task; the base and the
arm joints share the motion through the law's damped inverse. The script prints the
position error at 0.5 s and over the rest of the run, how far the base travelled and how
far each arm joint turned.
"""

from __future__ import annotations

import numpy as np

import aik_pin
from aik_pin import robots, trajectories

#: Circle radius [m] and period [s]; the run lasts one period, with a 1 ms step.
RADIUS, PERIOD, DT = 1.5, 8.0, 1e-3

#: The UR5's joints at the start: elbow bent, wrist away from singularities [rad].
ARM_Q0 = (0.0, -1.2, 1.6, -1.9, -1.57, 0.0)


def main() -> None:
    arm = robots.example("ur5", root="planar")
    fixed_reach = robots.example("ur5").reach()
    q0 = arm.neutral()  # base at the origin: (x, y, cos yaw, sin yaw) = (0, 0, 1, 0)
    q0[4:] = ARM_Q0
    start = arm.task_pose(q0)
    circle = trajectories.Circle(
        center=tuple(start - RADIUS * np.array([1.0, 0.0, 0.0])),
        radius=RADIUS,
        period=PERIOD,
        u=(1.0, 0.0, 0.0),
        v=(0.0, 1.0, 0.0),
    )
    law = aik_pin.CSOSMAIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0)
    result = aik_pin.track(arm, circle, law, q0=q0, duration=PERIOD, dt=DT)
    print(arm)
    print(f"circle radius {RADIUS} m; the UR5 alone reaches {fixed_reach:.3g} m")
    print(f"run: {result.message}; warnings: {list(result.warnings) or 'none'}")
    error = np.linalg.norm(result.error, axis=1)
    k = int(np.searchsorted(result.t, 0.5))
    print(f"position error at t = 0.5 s: {error[k] * 1e3:.3f} mm")
    print(f"largest position error after 0.5 s: {error[k:].max() * 1e3:.3f} mm")
    base = result.q[:, :2]
    path = float(np.sum(np.linalg.norm(np.diff(base, axis=0), axis=1)))
    farthest = float(np.max(np.linalg.norm(base - base[0], axis=1)))
    print(f"base: travelled {path:.3f} m, at most {farthest:.3f} m from its start")
    turned = np.sum(np.abs(np.diff(result.q[:, 4:], axis=0)), axis=0)
    for name, angle in zip(arm.joint_names[1:], turned, strict=True):
        print(f"  {name}: turned {angle:.3f} rad in all")


if __name__ == "__main__":
    main()

"""A robot's 1 kHz control loop around ``aik_pin.Tracker``: the online use of a law.

Usage (from the repository root)::

    python examples/online_loop.py                    # CSOSM-AIK on the UR5, 2 s
    python examples/online_loop.py --law tik --duration 1.0
    python examples/online_loop.py --mujoco --payload 0.5   # the UR5 simulated in MuJoCo

The loop is what runs on a robot: read ``q`` and ``qdot``, call ``Tracker.step``, send the
command's reference to the joint controller. Here the joints are ideal (they reach the
command's ``q_ref`` and ``qdot_ref`` by the next tick); the controller's model has a seeded
calibration error of 2 mm and 0.01 rad on every joint placement. It prints the task error
every 100 ticks and exits 0 when the last error is under 5 mm, 3 otherwise.

With ``--mujoco`` (``pip install "aik_pin[mujoco]"``) the joints are a MuJoCo simulation of
the UR5 instead, under a computed-torque servo on the nominal model that follows each
command for one tick; ``--payload`` adds a mass at the tool that only MuJoCo knows.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

import aik_pin
from aik_pin import robots, trajectories, uncertainty
from aik_pin.controllers import LAWS
from aik_pin.errors import AikPinError

RATE = 1000.0  # [Hz]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--law", default="csosm-aik", choices=sorted(LAWS))
    parser.add_argument("--duration", type=_positive, default=2.0, help="[s] (default 2)")
    parser.add_argument("--bandwidth", type=float, default=20.0, help="nominal poles [1/s]")
    parser.add_argument("--mujoco", action="store_true", help="simulate the joints in MuJoCo")
    parser.add_argument("--payload", type=float, default=0.0, help="[kg] at the tool (MuJoCo)")
    args = parser.parse_args(argv)
    try:
        return run(args)
    except AikPinError as exc:  # bad input (a negative payload, a bandwidth): one line
        print(f"online_loop.py: error: {exc}", file=sys.stderr)
        return 2


def _positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    """The loop of :func:`main` for parsed arguments; returns the exit code."""
    arm = robots.example("ur5")
    q = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    start = arm.task_pose(q)
    circle = trajectories.Circle(  # 10 cm circle in the x-z plane through the start
        center=(start[0] - 0.1, start[1], start[2]),
        radius=0.1,
        period=2.0,
        u=(1, 0, 0),
        v=(0, 0, 1),
    )
    law = LAWS[args.law].matched(args.bandwidth)
    calibration = uncertainty.RandomPlacements(std_translation=2e-3, std_rotation=0.01, seed=1)
    tracker = aik_pin.Tracker(arm, circle, law, uncertainty=calibration, period=1.0 / RATE)

    qdot = np.zeros(arm.nv)
    tracker.reset(q, qdot)
    plant = None
    if args.mujoco:
        from aik_pin.plants import MuJoCoPlant

        plant = MuJoCoPlant(payload=args.payload)  # MissingExtra without the extra: exit 2
        plant.reset(arm, q, qdot)
    ticks = int(round(args.duration * RATE))
    started = time.perf_counter()
    for k in range(ticks + 1):
        cmd = tracker.step(k / RATE, q, qdot)  # one control tick
        if plant is None:
            q, qdot = cmd.q_ref, cmd.qdot_ref  # ideal joints reach the reference by the next tick
        else:
            q, qdot = plant.advance(cmd, 1.0 / RATE)  # torques in MuJoCo for one tick
        if k % 100 == 0:
            print(f"t = {cmd.t:5.2f} s  |e| = {1e3 * np.linalg.norm(cmd.error):7.3f} mm")
    per_tick = (time.perf_counter() - started) / (ticks + 1)
    final = float(np.linalg.norm(cmd.error))
    summary = f"{ticks + 1} ticks, {1e6 * per_tick:.0f} us per tick"
    if plant is not None:
        record = plant.record()
        summary += (
            f" (MuJoCo: {record['substeps']} steps of {1e3 * record['mujoco_timestep']:.3g} ms "
            f"per tick, {record['joint_controller']['law']}, payload {args.payload:g} kg)"
        )
    print(f"{args.law}: {summary}, last |e| = {1e3 * final:.3f} mm")
    return 0 if final < 5e-3 else 3


if __name__ == "__main__":
    sys.exit(main())

"""Track a circle with any URDF arm while the controller's model is miscalibrated.

Usage (from the repository root)::

    python examples/custom_urdf.py                      # example-robot-data's UR5
    python examples/custom_urdf.py my_arm.urdf --frame tool0 --headless
    python examples/custom_urdf.py --view               # then open the printed URL

Every law runs at the same nominal poles (``aik_pin.controllers.tuning.matched_gains``) on a
circle through the start pose, with a seeded random error on every joint placement of the
controller's model (2 mm, 0.01 rad). The table shows the largest error over the second
half of the run (past the start-up transient), with the exact and the wrong model.

Without ``--q0`` a URDF arm starts where it is well conditioned: of 256 seeded random
configurations, each joint at least 10 % of its range away from its limits (continuous
joints and joints without limits anywhere in [-pi, pi]), the one whose position Jacobian
has the largest smallest singular value (the neutral configuration of most arms is
stretched out, a singular pose). The circle's radius is 5 cm, or less on a small arm, so
that every point of it stays inside the arm's reach.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pinocchio as pin

import aik_pin
from aik_pin import robots, trajectories, uncertainty
from aik_pin.controllers.tuning import matched_controller
from aik_pin.sim.simulate import unreachable_mask

#: Largest circle radius [m] and the share of the reach it may take on a small arm.
RADIUS, RADIUS_SHARE = 0.05, 0.1


def circle_at_start(arm: aik_pin.Arm, q0: np.ndarray, radius: float) -> trajectories.Circle:
    """A circle in the world's x-z plane that starts at the arm's start position."""
    start = arm.task_pose(q0)[:3]
    u, v = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    return trajectories.Circle(
        center=tuple(start - radius * u), radius=radius, period=2.0, u=tuple(u), v=tuple(v)
    )


def well_conditioned_start(
    arm: aik_pin.Arm, samples: int = 256, seed: int = 0, margin: float = 0.1
) -> np.ndarray:
    """The seeded random configuration with the largest smallest singular value of J.

    Args:
        arm: The arm.
        samples: Number of random configurations tried.
        seed: Seed of Pinocchio's random generator.
        margin: Share of each joint's range kept free at both limits.

    Returns:
        The configuration, shape (nq,).
    """
    model = arm.model
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    bounded = np.isfinite(lower) & np.isfinite(upper) & (upper > lower) & (upper - lower < 1e3)
    lower, upper = np.where(bounded, lower, -np.pi), np.where(bounded, upper, np.pi)
    span = upper - lower
    lower, upper = lower + margin * span, upper - margin * span
    pin.seed(seed)
    best, best_sigma = arm.neutral(), -1.0
    for _ in range(samples):
        q = np.asarray(pin.randomConfiguration(model, lower, upper))
        sigma = float(np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1])
        if sigma > best_sigma:
            best, best_sigma = q, sigma
    return best


def circle_inside_reach(arm: aik_pin.Arm, q0: np.ndarray) -> trajectories.Circle:
    """The circle of :func:`circle_at_start`, 5 cm across or less, inside the arm's reach."""
    radius = min(RADIUS, RADIUS_SHARE * arm.reach())
    for _ in range(20):
        circle = circle_at_start(arm, q0, radius)
        x_d = circle.sample(np.linspace(0.0, circle.period, 361))[0]
        if not unreachable_mask(arm, x_d).any():
            break
        radius /= 2
    return circle


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("urdf", nargs="?", help="URDF file (default: example-robot-data's ur5)")
    parser.add_argument("--frame", default=None, help="end-effector frame (default: the last)")
    parser.add_argument("--q0", type=float, nargs="*", help="start configuration [rad, m]")
    parser.add_argument("--duration", type=float, default=2.0, help="[s] (default 2)")
    parser.add_argument("--headless", action="store_true", help="no viewer (the default)")
    parser.add_argument("--view", action="store_true", help="serve the runs in meshcat")
    args = parser.parse_args(argv)

    try:
        if args.urdf:
            arm = aik_pin.load_arm(args.urdf, args.frame, "position")
            q0 = np.asarray(args.q0) if args.q0 else well_conditioned_start(arm)
        else:
            arm = robots.example("ur5")
            q0 = np.asarray(args.q0 or [0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
        circle = circle_inside_reach(arm, q0)
        error = uncertainty.RandomPlacements(std_translation=0.002, std_rotation=0.01, seed=3)
        print(
            f"{arm.name}: {arm.nv} joints, frame {arm.frame!r}, {100 * circle.radius:.3g} cm "
            f"circle, {args.duration} s, q0 = {np.round(q0, 3).tolist()}"
        )
        print(f"{'law':10s} {'exact model [mm]':>18s} {'miscalibrated [mm]':>20s}")
        results = []
        for law in ("tik", "sosmik", "csosm-aik", "clik"):
            runs = [
                aik_pin.track(
                    arm,
                    circle,
                    matched_controller(law, 20.0),
                    q0=q0,
                    duration=args.duration,
                    dt=1e-3,
                    uncertainty=unc,
                    label=law,
                )
                for unc in (None, error)
            ]
            late = [np.abs(r.error[r.t >= args.duration / 2]).max() for r in runs]
            print(f"{law:10s} {1e3 * late[0]:18.3f} {1e3 * late[1]:20.3f}")
            results.append(runs[1])
    except aik_pin.AikPinError as exc:
        print(f"custom_urdf: error: {exc}", file=sys.stderr)
        return 2
    if args.view and not args.headless:
        from aik_pin import viewer

        viewer.serve(results, arm)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Step cost of collision avoidance against the number of obstacles and self pairs, and
against pink's ``SelfCollisionBarrier`` and mink's ``CollisionAvoidanceLimit``.

``python -m aik_pin.bench.collision_speed`` times, on the Panda with its capsule model
(example-robot-data's ``panda_collision``) holding ``panda_hand_tcp``'s position 5 cm off
its start, one velocity-level step (CLIK, DAQP) per library with N spheres of 3 cm spread
over a shell 0.3 to 0.9 m from the base, so that a few are near the arm and most are not:

- aik_pin: :class:`~aik_pin.ik.stack.TaskStack` step with a
  :class:`~aik_pin.limits.CollisionLimit` (broad phase by bounding spheres; the rows of
  the pairs within 0.10 m);
- pink: ``solve_ik`` with a ``SelfCollisionBarrier`` over the same pairs of a
  ``GeometryModel`` (its ``Configuration`` computes every pair's distance each step);
- mink: ``solve_ik`` with a ``CollisionAvoidanceLimit`` between the arm's geoms and the
  spheres in MuJoCo's model of the same URDF (its own broad phase).

Each column is the median over ``--steps`` steps of one run, timed in one process; the
arm moves between steps (each library integrates its own command).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

import numpy as np
import pinocchio as pin

from ..collision.obstacle import Obstacle
from ..ik.stack import TaskStack
from ..kinematics import Snapshot
from ..limits.collision import CollisionLimit
from ..model import robots
from ..model.arm import Arm
from ..tasks import FrameTask

Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
DT = 1e-3
MARGIN, INFLUENCE = 0.02, 0.10
FRAME = "panda_hand_tcp"


def spheres(arm: Arm, count: int, seed: int = 0) -> list[Obstacle]:
    """``count`` spheres of 3 cm radius, 0.3 to 0.9 m from the base, above the floor and at
    least 5 cm from the arm at the start."""
    from ..collision.scene import CollisionScene

    rng = np.random.default_rng(seed)
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, Q0)
    out: list[Obstacle] = []
    while len(out) < count:
        direction = rng.normal(size=3)
        direction[2] = abs(direction[2])
        direction /= np.linalg.norm(direction)
        centre = direction * rng.uniform(0.3, 0.9) + [0.0, 0.0, 0.1]
        candidate = Obstacle("sphere", 0.03, centre, name=f"s{len(out)}")
        scene = CollisionScene(arm, [candidate], self_collision=False)
        scene.place(data, 0.0)
        if not scene.near(0.05):
            out.append(candidate)
    return out


def target(arm: Arm) -> np.ndarray:
    return arm.placement(Q0).translation + [0.05, 0.0, 0.0]


def aik_us(
    arm: Arm, obstacles: list[Obstacle], self_collision: bool, steps: int, compiled: bool
) -> float:
    """Median step [us] of aik_pin (CLIK, K = 20 1/s), on the compiled or readable numerics
    of the step (the collision rows are Python on both)."""
    from ..controllers import CLIK
    from ..ik.compiled import numerics_for

    solver = numerics_for(compiled)

    limit = CollisionLimit(
        arm, MARGIN, INFLUENCE, obstacles=obstacles, self_collision=self_collision
    )
    task = FrameTask(FRAME, "position", position=target(arm))
    stack = TaskStack([task], CLIK(K=20.0), arm.model, [limit])
    snap = Snapshot(arm.model)
    q = Q0.copy()
    snap.update(q, np.zeros(arm.nv))
    stack.start(snap)
    x_d, xdot_d, xddot_d = task.targets(np.zeros(1))
    desired = [(x_d[0], xdot_d[0], xddot_d[0])]
    z = stack.states()
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        snap.update(q, np.zeros(arm.nv), check=False)
        res = stack.step(0.0, desired, snap, snap, z, DT, solver)
        times.append(time.perf_counter() - start)
        q = pin.integrate(arm.model, q, DT * res.command)
    return 1e6 * statistics.median(times)


def _pink_geometry(arm: Arm, obstacles: list[Obstacle], self_collision: bool) -> Any:
    """The arm's collision model with the spheres and the pairs aik_pin checks."""
    from ..collision.scene import CollisionScene

    scene = CollisionScene(arm, obstacles, self_collision=self_collision)
    if arm.collision_model is None:
        raise ValueError(f"arm {arm.name!r} has no collision model")
    gmodel = arm.collision_model.copy()
    for obs in obstacles:
        gmodel.addGeometryObject(
            pin.GeometryObject(obs.name, 0, pin.SE3(obs.rotation, obs.position), obs.geometry)
        )
    for i, j in scene.pairs:
        gmodel.addCollisionPair(pin.CollisionPair(int(i), int(j)))
    return gmodel, int(scene.pairs.shape[0])


def pink_us(arm: Arm, obstacles: list[Obstacle], self_collision: bool, steps: int) -> float:
    """Median step [us] of pink with a ``SelfCollisionBarrier`` over the same pairs."""
    import pink
    from pink.barriers import SelfCollisionBarrier
    from pink.tasks import FrameTask as PinkFrameTask

    gmodel, pairs = _pink_geometry(arm, obstacles, self_collision)
    gdata = pin.GeometryData(gmodel)
    data = arm.model.createData()
    conf = pink.Configuration(
        arm.model, data, Q0.copy(), collision_model=gmodel, collision_data=gdata
    )
    task = PinkFrameTask(FRAME, position_cost=1.0, orientation_cost=0.0, gain=0.02)
    task.set_target(pin.SE3(np.eye(3), target(arm)))
    barrier = SelfCollisionBarrier(n_collision_pairs=pairs, d_min=MARGIN)
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        conf.update()
        v = pink.solve_ik(conf, [task], DT, solver="daqp", barriers=[barrier])
        times.append(time.perf_counter() - start)
        conf.integrate_inplace(v, DT)
    return 1e6 * statistics.median(times)


def mink_us(arm: Arm, obstacles: list[Obstacle], steps: int) -> float:
    """Median step [us] of mink with a ``CollisionAvoidanceLimit`` (arm geoms against the
    spheres)."""
    import mink

    from ..collision.mujoco_check import mujoco_model

    model, contacts = mujoco_model(arm, obstacles, fuse_static=False)
    is_obstacle, moving = contacts.is_obstacle, contacts.moving
    arm_geoms = [int(g) for g in np.flatnonzero(moving & ~is_obstacle)]
    obstacle_geoms = [int(g) for g in np.flatnonzero(is_obstacle)]
    conf = mink.Configuration(model)
    conf.update(model.qpos0.copy())
    body = _tool_body(model)
    task = mink.FrameTask(body, "body", position_cost=1.0, orientation_cost=0.0, gain=0.02)
    site = conf.get_transform_frame_to_world(body, "body")
    task.set_target(mink.SE3.from_rotation_and_translation(site.rotation(), target(arm)))
    limit = mink.CollisionAvoidanceLimit(
        model,
        [(arm_geoms, obstacle_geoms)],
        minimum_distance_from_collisions=MARGIN,
        collision_detection_distance=INFLUENCE,
    )
    qpos = conf.q.copy()
    qpos[: arm.nv] = Q0  # the URDF's joint order is the arm's
    conf.update(qpos)
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        v = mink.solve_ik(conf, [task], DT, "daqp", limits=[limit])
        times.append(time.perf_counter() - start)
        conf.integrate_inplace(v, DT)
    return 1e6 * statistics.median(times)


def _tool_body(model: Any) -> str:
    import mujoco

    for name in ("panda_hand_tcp", "panda_hand", "panda_link8", "panda_link7"):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0:
            return name
    raise RuntimeError("no tool body in MuJoCo's Panda")


Row = tuple[str, int, int, float, float, float | None, float | None]


def rows(counts: list[int], steps: int) -> list[Row]:
    """``(case, obstacles, pairs, aik compiled, aik readable, pink, mink)`` [us] per case."""
    arm = robots.example("panda_collision")
    aik_us(arm, [], True, 5, True)  # compiles the numba kernels before any timing
    out: list[Row] = []
    cases = [("obstacles", n, False) for n in counts]
    cases += [("self pairs", 0, True), ("both", counts[-1], True)]
    for case, n, own in cases:
        obs = spheres(arm, n)
        _, pairs = _pink_geometry(arm, obs, own)
        out.append(
            (
                case,
                n,
                pairs,
                aik_us(arm, obs, own, steps, True),
                aik_us(arm, obs, own, steps, False),
                pink_us(arm, obs, own, steps),
                None if own else mink_us(arm, obs, steps),
            )
        )
    return out


def markdown(table: list[Row]) -> str:
    """The rows as a Markdown table [us per step]."""
    lines = [
        "| pairs checked | obstacles | pairs | aik_pin compiled | aik_pin readable | pink | mink |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for case, n, pairs, fast, aik, pink_t, mink_t in table:
        cell = [("-" if x is None else f"{x:.0f}") for x in (fast, aik, pink_t, mink_t)]
        lines.append(f"| {case} | {n} | {pairs} | {' | '.join(cell)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aik_pin.bench.collision_speed")
    parser.add_argument("--steps", type=int, default=300, help="steps timed per case")
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 10, 100])
    args = parser.parse_args(argv)
    print(markdown(rows(args.counts, args.steps)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``python -m aik_pin.bench.multitask``: the multi-task step against pink, and the
single-task step against the Pinocchio floor, measured in one run.

- Multi-task: the Panda's ``panda_hand_tcp`` follows a 10 cm circle holding its start
  orientation (a pose task) over a posture task, with joint limits. aik_pin runs
  :func:`aik_pin.track_tasks` (CLIK, posture at priority 1, the URDF's configuration,
  velocity and acceleration limits); pink runs ``solve_ik`` (daqp) with its ``FrameTask``
  and ``PostureTask`` and its default limits, then ``integrate_inplace``. Both follow the
  same targets at the same step. Reported per step: aik_pin's whole run (set-up and result
  included) divided by its steps; pink's loop alone.
- Single-task: ``track()`` on the compiled path (``AIK_PIN_COMPILED=1``) against the bare
  Pinocchio calls of one step (:func:`aik_pin.bench.timing.floor_step_us`), ur5 and
  three-link, TIK and CSOSM-AIK.

Repeats are interleaved (pink, aik_pin, ...) and the medians reported, with the ratios.
``--write-docs`` puts the table into ``docs/PERFORMANCE.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import aik_pin

from .. import resources
from ..errors import AikPinError
from ..sim.compiled import SWITCH
from . import env
from .cases import three_link_case, ur5_case
from .timing import aik_step_us, floor_step_us, pink_available

HEADING = "## Multi-task step against pink"
COMMAND = "python -m aik_pin.bench.multitask --write-docs"
#: The Panda's ready pose [rad].
PANDA_Q0 = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
DT = 1e-3


def _panda_circle() -> tuple[aik_pin.Arm, np.ndarray, aik_pin.trajectories.Circle]:
    arm = aik_pin.robots.example("panda")
    q0 = np.array(PANDA_Q0)
    start = arm.placement(q0).translation
    centre = tuple(start - np.array([0.1, 0.0, 0.0]))
    return arm, q0, aik_pin.trajectories.Circle(center=centre, radius=0.1, period=2.0)


def aik_multitask_us(steps: int, compiled: bool) -> float:
    """aik_pin's pose + posture run with joint limits, per step [us] (whole call)."""
    arm, q0, circle = _panda_circle()
    tasks = [
        aik_pin.FrameTask("panda_hand_tcp", "pose", position=circle),
        aik_pin.PostureTask(priority=1, law=aik_pin.CLIK(K=10.0)),
    ]
    start = time.perf_counter()
    run = aik_pin.track_tasks(
        arm,
        tasks,
        aik_pin.CLIK(K=20.0),
        q0=q0,
        duration=(steps - 1) * DT,
        dt=DT,
        joint_limits=True,
        compiled=compiled,
    )
    elapsed = time.perf_counter() - start
    if not run.success:
        raise RuntimeError(f"the multi-task run stopped: {run.message}")
    return elapsed / run.t.size * 1e6


def pink_multitask_us(steps: int) -> float:
    """pink's ``solve_ik`` with a pose ``FrameTask`` and a ``PostureTask`` and its default
    limits, plus ``integrate_inplace``, per step [us] (the loop alone)."""
    import pink
    import pinocchio as pin
    from pink.tasks import FrameTask, PostureTask

    arm, q0, circle = _panda_circle()
    config = pink.Configuration(arm.model, arm.model.createData(), q0.copy())
    frame = FrameTask("panda_hand_tcp", position_cost=1.0, orientation_cost=1.0)
    posture = PostureTask(cost=1e-3)
    posture.set_target(q0)
    rotation = config.get_transform_frame_to_world("panda_hand_tcp").rotation
    x_d, _, _ = circle.sample(np.arange(steps) * DT)
    targets = [pin.SE3(rotation, x) for x in x_d]
    solve_ik = pink.solve_ik
    start = time.perf_counter()
    for target in targets:
        frame.set_target(target)
        velocity = solve_ik(config, [frame, posture], DT, solver="daqp")
        config.integrate_inplace(velocity, DT)
    return (time.perf_counter() - start) / steps * 1e6


def measure(steps: int, single_steps: int, repeats: int) -> list[str]:
    """The section's lines: both tables, measured now (progress on stderr)."""
    lines = [HEADING, ""]
    load = os.getloadavg()[0]
    lines += [
        f"Measured by `{COMMAND}` ({repeats} interleaved repeats, medians; {steps} steps "
        f"of {DT:g} s for the multi-task case, {single_steps} for the single-task one), "
        f"on {os.cpu_count()} cores at a load average of {load:.2f} when it started.",
        "",
    ]
    aik_multitask_us(20, True)  # load (or compile) the numba kernels before timing
    pinks, compiled, readable = [], [], []
    for i in range(repeats):
        print(f"multi-task repeat {i + 1}/{repeats}", file=sys.stderr, flush=True)
        if pink_available():
            pinks.append(pink_multitask_us(steps))
        compiled.append(aik_multitask_us(steps, True))
        readable.append(aik_multitask_us(steps, False))
    aik_c, aik_r = statistics.median(compiled), statistics.median(readable)
    lines += [
        "| Panda pose + posture, joint limits | per step [us] | pink / this |",
        "|---|---|---|",
    ]
    pink_us = statistics.median(pinks) if pinks else None
    for label, value in (("aik_pin, compiled", aik_c), ("aik_pin, readable", aik_r)):
        ratio = f"{pink_us / value:.2f}" if pink_us else "n/a"
        lines.append(f"| {label} | {value:.1f} | {ratio} |")
    lines.append(f"| pink 4 (daqp) | {pink_us:.1f} | 1 |" if pink_us else "| pink | n/a | n/a |")
    lines += [
        "",
        "| single task | aik_pin [us] | floor [us] | aik_pin / floor |",
        "|---|---|---|---|",
    ]
    for case in (three_link_case(), ur5_case()):
        for law in ("tik", "csosm-aik"):
            aiks, floors = [], []
            for _ in range(repeats):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    us, result = aik_step_us(case, law, single_steps)
                aiks.append(us)
                floors.append(floor_step_us(case, result))
            a, f = statistics.median(aiks), statistics.median(floors)
            lines.append(f"| {case.name} {law} | {a:.2f} | {f:.2f} | {a / f:.2f} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    """The command line; 0 on success, 2 on bad arguments."""
    parser = argparse.ArgumentParser(
        prog="python -m aik_pin.bench.multitask",
        description="The multi-task step against pink and the single-task step against the "
        "Pinocchio floor, in one run (BLAS on one thread).",
    )
    parser.add_argument("--steps", type=int, default=4000, help="multi-task steps per repeat")
    parser.add_argument("--single-steps", type=int, default=5000, help="single-task steps")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repeats")
    parser.add_argument("--write-docs", action="store_true", help="update docs/PERFORMANCE.md")
    parser.add_argument("--docs-dir", type=Path, default=None, help="where PERFORMANCE.md is")
    args = parser.parse_args(argv)
    if min(args.steps, args.single_steps, args.repeats) < 1 or args.steps < 20:
        print(f"{parser.prog}: error: expected steps >= 20 and repeats >= 1", file=sys.stderr)
        return 2
    docs = args.docs_dir
    if args.write_docs and docs is None:
        try:
            docs = resources.docs_dir(f"{parser.prog} --write-docs", "pass --docs-dir DIR")
        except AikPinError as exc:
            print(f"{parser.prog}: error: {exc}", file=sys.stderr)
            return 2
    os.environ[SWITCH] = "1"  # every aik_pin row on the compiled path (track_tasks: compiled=)
    with env.one_blas_thread():
        lines = measure(args.steps, args.single_steps, args.repeats)
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write_docs and docs is not None:
        from .docs import write_section

        write_section(docs / "PERFORMANCE.md", HEADING, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

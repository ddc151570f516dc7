"""Cost of streamed targets: ``python -m aik_pin.bench.motions [--write-docs]``.

In one run, with interleaved repeats (medians): the stream filter alone per tick
(:meth:`~aik_pin.trajectories.Stream.row_into`, what a tracker's tick reads) and per new target
(:meth:`~aik_pin.trajectories.Stream.set_target`: one Ruckig calculation), and a 1 kHz
UR5 ``Tracker.step`` (``TIK.matched(20)``, position task, joints taking the command's
reference) on a stream whose target moves at 50 Hz (``set_target`` every 20 ticks,
counted in the tick) against the same tracker on a 5 cm circle (its block sampling). The
ratio must stay below 1.5. Needs the ``motion`` extra. ``--write-docs`` replaces the
section ``HEADING`` of ``docs/PERFORMANCE.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

COMMAND = "python -m aik_pin.bench.motions --write-docs"
HEADING = "## Streamed targets [us]"
Q0 = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.3])
LIMITS = {"max_velocity": 0.5, "max_acceleration": 4.0, "max_jerk": 80.0}


def tracker_tick_us(streamed: bool, ticks: int) -> float:
    """Mean ``Tracker.step`` time [us] over ``ticks`` ticks after 50 warm-up ticks."""
    import aik_pin
    from aik_pin.model import robots
    from aik_pin.trajectories import Circle, Stream

    arm = robots.example("ur5", task="position")
    x0 = arm.task_pose(Q0)
    if streamed:
        trajectory: object = Stream(x0, **LIMITS)
    else:
        trajectory = Circle(tuple(x0 - [0.05, 0, 0]), 0.05, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    tracker = aik_pin.Tracker(arm, trajectory, aik_pin.TIK.matched(20.0), period=1e-3)  # type: ignore[arg-type]
    tracker.reset(Q0)
    q, v = Q0.copy(), np.zeros(arm.nv)
    targets = [x0 + 0.05 * np.array([np.sin(k / 8.0), 0.0, 1 - np.cos(k / 8.0)]) for k in range(64)]
    step, set_target = tracker.step, tracker.set_target
    elapsed = 0.0
    for k in range(50 + ticks):
        start = time.perf_counter()
        if streamed and k % 20 == 0:
            set_target(targets[(k // 20) % 64])
        cmd = step(k * 1e-3, q, v)
        took = time.perf_counter() - start
        if k >= 50:
            elapsed += took
        q, v = cmd.q_ref, cmd.qdot_ref
    return elapsed / ticks * 1e6


def filter_us(ticks: int) -> tuple[float, float]:
    """The filter's cost [us]: per tick between targets, and per new target."""
    from aik_pin.trajectories import Stream

    stream = Stream(np.zeros(3), **LIMITS)
    row = np.empty(9)
    start = time.perf_counter()
    for k in range(ticks):
        if k % 200 == 0:  # keep it moving: a target every 200 ticks (timed too)
            stream.set_target(k * 1e-4, [0.05 * np.sin(k), 0.02, -0.03])
        stream.row_into(k * 1e-4, row, 2)
    per_tick = (time.perf_counter() - start) / ticks * 1e6
    start = time.perf_counter()
    targets = [np.array([0.05 * np.sin(k), 0.02, -0.03]) for k in range(ticks // 10)]
    t0 = ticks * 1e-4
    for k in range(ticks // 10):
        stream.set_target(t0 + k * 1e-3, targets[k])
    per_target = (time.perf_counter() - start) / (ticks // 10) * 1e6
    return per_tick, per_target


def measure(ticks: int, repeats: int) -> list[str]:
    """The section's lines, measured now (progress on stderr)."""
    tracker_tick_us(False, 100), tracker_tick_us(True, 100)  # imports, numba kernels loaded
    circle, stream, at, target = [], [], [], []
    for i in range(repeats):
        print(f"motions repeat {i + 1}/{repeats}", file=sys.stderr, flush=True)
        circle.append(tracker_tick_us(False, ticks))
        stream.append(tracker_tick_us(True, ticks))
        a, t = filter_us(ticks)
        at.append(a)
        target.append(t)
    c, s = statistics.median(circle), statistics.median(stream)
    return [
        HEADING,
        "",
        f"Measured by `{COMMAND}` ({repeats} interleaved repeats, medians of {ticks} ticks "
        "each): the UR5 position task at 1 kHz, `TIK.matched(20)`, compiled path where "
        "numba is installed; the streamed target moves at 50 Hz (its `set_target` counted "
        f"in the tick). Load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
        "at the end.",
        "",
        "| what | [us] |",
        "|---|---|",
        f"| `Stream.row_into` per tick (the filter; a target every 200 ticks) | "
        f"{statistics.median(at):.2f} |",
        "| `Stream.set_target` (its checks, the state now, one Ruckig calculation) | "
        f"{statistics.median(target):.2f} |",
        f"| `Tracker.step` on a circle (block sampling) | {c:.2f} |",
        f"| `Tracker.step` on a 50 Hz stream | {s:.2f} |",
        f"| ratio stream / circle (must stay below 1.5) | {s / c:.2f} |",
    ]


def main(argv: list[str] | None = None) -> int:
    """The command line; 0 on success, 2 on bad arguments or without the motion extra."""
    parser = argparse.ArgumentParser(
        prog="python -m aik_pin.bench.motions",
        description="The stream filter's cost and a Tracker tick on a stream against one on "
        "a circle, in one run.",
    )
    parser.add_argument("--ticks", type=int, default=5000, help="ticks per repeat")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats")
    parser.add_argument("--write-docs", action="store_true", help="update docs/PERFORMANCE.md")
    parser.add_argument("--docs-dir", type=Path, default=None, help="where PERFORMANCE.md is")
    args = parser.parse_args(argv)
    if args.ticks < 100 or args.repeats < 1:
        print(f"{parser.prog}: error: expected ticks >= 100 and repeats >= 1", file=sys.stderr)
        return 2
    from .. import resources
    from ..errors import AikPinError
    from . import env

    docs = args.docs_dir
    try:
        if args.write_docs and docs is None:
            docs = resources.docs_dir(f"{parser.prog} --write-docs", "pass --docs-dir DIR")
        with env.one_blas_thread():
            lines = measure(args.ticks, args.repeats)
    except AikPinError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write_docs and docs is not None:
        from .docs import write_section

        write_section(docs / "PERFORMANCE.md", HEADING, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Tick latency of a UR5 ``Tracker``: ``python -m aik_pin.bench.tick_latency [--write-docs]``.

A robot's control loop needs every tick, not the average one, inside its period. Each
configuration (readable or compiled path; numba's cache warm, or cold: a fresh
``NUMBA_CACHE_DIR``) runs in a child process of its own, with fresh imports. The child
times the first ``reset()`` (on the compiled path it imports numba, loads or compiles the
kernels and runs the tick kernel once), a second one, and each of ``--ticks`` ticks
(``time.perf_counter_ns`` around ``Tracker.step``) of a 1 kHz loop whose joints take the
command's reference: a UR5 position task on a 5 cm circle, ``TIK.matched(20)``. The
garbage collector stays on, as in a user's loop. ``--write-docs`` replaces the section
``HEADING`` of ``docs/PERFORMANCE.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

COMMAND = "python -m aik_pin.bench.tick_latency --write-docs"
HEADING = "## Tracker tick latency [us]"
CONFIGS = (("readable", "warm"), ("readable", "cold"), ("compiled", "warm"), ("compiled", "cold"))


def child(path: str, ticks: int) -> dict[str, Any]:
    """Measure one configuration in this (fresh) process."""
    import numpy as np

    import aik_pin
    from aik_pin.model import robots
    from aik_pin.trajectories import Circle

    q0 = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.3])
    arm = robots.example("ur5", task="position")
    x0 = arm.task_pose(q0)
    circle = Circle(tuple(x0 - [0.05, 0, 0]), 0.05, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    dt = 1e-3
    tracker = aik_pin.Tracker(
        arm, circle, aik_pin.TIK.matched(20.0), period=dt, compiled=path == "compiled"
    )
    start = time.perf_counter()
    tracker.reset(q0)
    first_reset = time.perf_counter() - start
    start = time.perf_counter()
    tracker.reset(q0)
    second_reset = time.perf_counter() - start
    if tracker.path != path:
        raise RuntimeError(f"expected the {path} path, got {tracker.path}")
    lat = np.empty(ticks, dtype=np.int64)
    q, v = q0.copy(), np.zeros(arm.nv)
    clock, step = time.perf_counter_ns, tracker.step
    for k in range(ticks):
        t0 = clock()
        cmd = step(k * dt, q, v)
        lat[k] = clock() - t0
        q, v = cmd.q_ref, cmd.qdot_ref
    us = lat / 1e3
    return {
        "path": path,
        "first_reset_ms": first_reset * 1e3,
        "second_reset_ms": second_reset * 1e3,
        "median": float(np.median(us)),
        "p99": float(np.percentile(us, 99)),
        "p999": float(np.percentile(us, 99.9)),
        "max": float(us.max()),
        "over_1ms": int(np.count_nonzero(us > 1000.0)),
        "worst_tick": int(np.argmax(us)),
        "final_error_m": float(np.linalg.norm(cmd.error)),
    }


def _run_child(path: str, cache: str, ticks: int) -> dict[str, Any]:
    env = dict(os.environ)
    tmp = tempfile.mkdtemp(prefix="aik-pin-numba-") if cache == "cold" else None
    if tmp is not None:
        env["NUMBA_CACHE_DIR"] = tmp
    try:
        cmd = [sys.executable, "-m", "aik_pin.bench.tick_latency", "--child", path]
        out = subprocess.run(
            [*cmd, "--ticks", str(ticks)], env=env, check=True, capture_output=True, text=True
        ).stdout
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    row: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
    row["cache"] = cache
    return row


def measure(ticks: int) -> list[dict[str, Any]]:
    """Every configuration, each in its own child process (a priming run first fills the
    default numba cache, so that "warm" means warm)."""
    _run_child("compiled", "warm", 10)
    return [_run_child(path, cache, ticks) for path, cache in CONFIGS]


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def section(rows: list[dict[str, Any]], ticks: int, load: tuple[float, float]) -> str:
    """The page's section, in Markdown."""
    import numba
    import numpy

    header = (
        "| path | numba cache | first reset [ms] | second reset [ms] | median | p99 | "
        "p99.9 | max | ticks > 1 ms |"
    )
    lines = [
        HEADING,
        "",
        "A UR5 `Tracker` (position task, 5 cm circle, `TIK.matched(20)`, `period = 1 ms`)",
        f"over {ticks:,} ticks of a loop whose joints take the command's reference; each row",
        "is a fresh process. *First reset* includes, on the compiled path, importing numba",
        "and loading (warm cache) or compiling (cold: an empty `NUMBA_CACHE_DIR`) the tick",
        "kernel and running it once: a tick never compiles (`tests/test_tick_latency.py`).",
        "Tick columns are microseconds per `Tracker.step`, garbage collector on.",
        "",
        header,
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['path']} | {r['cache']} | {r['first_reset_ms']:.1f} | "
            f"{r['second_reset_ms']:.2f} | {r['median']:.1f} | {r['p99']:.1f} | "
            f"{r['p999']:.1f} | {r['max']:.0f} | {r['over_1ms']} |"
        )
    lines += [
        "",
        f"Measured with `python -m aik_pin.bench.tick_latency --write-docs` on {_cpu()} "
        f"({os.cpu_count()} cores shared with other work; load average {load[0]:.2f} before, "
        f"{load[1]:.2f} after), Python {platform.python_version()}, numpy {numpy.__version__}, "
        f"numba {numba.__version__}. On a machine whose load exceeds its cores, ticks also "
        "wait for the scheduler's time slices (a few ms) given to other processes: the tail "
        "(p99.9, max, ticks > 1 ms) then measures the machine as much as the code. A robot's "
        "loop belongs on an isolated core (`taskset`, `chrt`), where this benchmark measures "
        "its bound.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aik_pin.bench.tick_latency")
    parser.add_argument("--ticks", type=int, default=100_000, help="ticks per configuration")
    parser.add_argument("--write-docs", action="store_true", help=f"update {HEADING!r}")
    parser.add_argument(
        "--page", type=Path, help="the page to update (default: the checkout's docs/PERFORMANCE.md)"
    )
    parser.add_argument("--child", choices=("readable", "compiled"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.ticks < 10:
        parser.error(f"expected --ticks >= 10, got {args.ticks}")
    if args.child:
        print(json.dumps(child(args.child, args.ticks)))
        return 0
    page = args.page
    if args.write_docs and page is None:
        from aik_pin import resources
        from aik_pin.errors import AikPinError

        try:
            page = resources.docs_dir(COMMAND, "pass --page FILE") / "PERFORMANCE.md"
        except AikPinError as exc:
            print(f"{parser.prog}: error: {exc}", file=sys.stderr)
            return 2
    before = os.getloadavg()[0]
    rows = measure(args.ticks)
    text = section(rows, args.ticks, (before, os.getloadavg()[0]))
    print(text)
    if args.write_docs:
        from .docs import write_section  # the page-section splice every benchmark shares

        write_section(page, HEADING, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

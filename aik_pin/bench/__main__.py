"""``aik-pin bench``: step costs against the Pinocchio floor and pink, scaling, memory, and
sweep throughput per engine (:mod:`aik_pin.bench.sweep_scaling`).

BLAS is pinned to one thread: ``python -m benchmarks`` (the checkout's entry point) sets
the environment variables before numpy is imported, and threadpoolctl (the ``bench``
extra) limits an already loaded BLAS when ``main`` is called from ``aik-pin bench``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any, TextIO

from .. import resources
from ..errors import AikPinError
from ..extras import require
from . import env, limits, paths, report, scaling, sweep_scaling
from .cases import LAWS, three_link_case, ur5_case
from .online import baseline_rows, online_rows
from .timing import aik_step_us, floor_step_us, pink_available, pink_step_us

COMMAND = "python -m benchmarks --write-docs"
#: ``aik-pin bench --help`` (plain text: argparse prints it as it is).
DESCRIPTION = (
    "Step costs of aik_pin against the bare Pinocchio calls and pink, scaling with joints "
    "and steps, memory, and sweep throughput per engine. The tables go to stdout, progress "
    "to stderr. BLAS runs on one thread."
)

#: What the benchmark needs of the ``bench`` extra: the compiled path, the sweep engines'
#: measure (a Dask cluster, the workers' CPU time), the figures. pink is optional.
NEEDS = ("numba", "distributed", "psutil", "matplotlib")

#: Sizes of a full and a quick run.
FULL: dict[str, Any] = {
    "steps": {"three-link": 40_000, "ur5": 10_000},
    "repeats": 5,
    "pink_steps": 2_000,
    "joints": list(range(2, 31)),
    "joint_steps": 2_000,
    "joint_repeats": 3,
    "run_steps": [1_000, 10_000, 100_000, 1_000_000],
    "memory_steps": [10_000, 100_000, 1_000_000],
    "online_steps": {"three-link": 20_000, "ur5": 5_000},
    "baseline_steps": 40_000,
    "path_steps": 10_000,
    "sweep": {"runs": 1_000, "workers": 2, "blocks": 4},
    "fresh_compile": True,
}
QUICK: dict[str, Any] = {
    "steps": {"three-link": 2_000, "ur5": 1_000},
    "repeats": 1,
    "pink_steps": 200,
    "joints": [3, 12],
    "joint_steps": 300,
    "joint_repeats": 1,
    "run_steps": [1_000, 10_000],
    "memory_steps": [1_000, 10_000],
    "online_steps": {"three-link": 1_000, "ur5": 500},
    "baseline_steps": 1_000,
    "path_steps": 1_000,
    "sweep": {"runs": 8, "workers": 2, "blocks": 2},
    "fresh_compile": False,
}


def ratio_rows(cfg: dict[str, Any], log: TextIO) -> list[report.RatioRow]:
    """Medians over repeats of floor, aik_pin and (ur5) pink, interleaved per repeat."""
    rows = []
    with_pink = pink_available()
    for case in (three_link_case(), ur5_case()):
        steps = cfg["steps"][case.name]
        for law in LAWS:
            floors, aiks, pinks, bares, slow = [], [], [], [], []
            for _ in range(cfg["repeats"]):
                us, result = aik_step_us(case, law, steps)
                aiks.append(us)
                floors.append(floor_step_us(case, result))
                with paths.readable_path(True):
                    slow.append(aik_step_us(case, law, steps)[0])
                if with_pink and case.name == "ur5":
                    pinks.append(pink_step_us(case, cfg["pink_steps"]))
                    bares.append(pink_step_us(case, cfg["pink_steps"], limits=False))
            row = report.RatioRow(
                case.name,
                law,
                statistics.median(floors),
                statistics.median(aiks),
                statistics.median(pinks) if pinks else None,
                statistics.median(bares) if bares else None,
                statistics.median(slow),
            )
            print(
                f"  {case.name:10s} {law:10s} floor {row.floor_us:6.2f} us  aik_pin "
                f"{row.aik_us:6.2f} us  ratio {row.ratio:5.2f}",
                file=log,
                flush=True,
            )
            rows.append(row)
    return rows


def paper_runs(cfg: dict[str, Any]) -> dict[str, tuple[int, float]]:
    """The paper's 4 s three-link case per law: at dt = 1e-4 with semi-implicit Euler, nominal,
    with eq. (45) and with time-varying (plant) link lengths; and as the reproduction runs it
    (RK4 at dt = 5e-4, a quarter of the steps, four evaluations each)."""
    from aik_pin.uncertainty import JacobianOffset, SinusoidLinks

    from .timing import _timed, track_case

    case = three_link_case()
    steps = cfg["steps"]["three-link"]
    variants: list[tuple[str, dict[str, Any], int]] = [
        ("", {}, steps),
        (" + eq. (45) at 2 s", {"uncertainty": "eq45"}, steps),
        (" + sinusoidal links (plant)", {"uncertainty": "sinusoid"}, steps),
        (" RK4 at dt = 5e-4 s", {"integrator": "rk4", "dt": 5e-4}, max(steps // 5, 10)),
    ]
    out = {}
    for law in LAWS:
        for label, options, n in variants:
            kwargs: dict[str, Any] = dict(options)
            if kwargs.get("uncertainty") == "eq45":
                kwargs["uncertainty"] = JacobianOffset(builtin="paper-eq45", at=2.0)
            elif kwargs.get("uncertainty") == "sinusoid":
                kwargs["uncertainty"] = SinusoidLinks(amplitude=0.05, frequency=1.0, target="plant")
            times = [_timed(track_case, case, law, n, **kwargs)[0] for _ in range(3)]
            out[f"three-link {law}{label}"] = (n, statistics.median(times))
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the tables; with ``--write-docs`` regenerate the docs."""
    parser = argparse.ArgumentParser(prog="aik-pin bench", description=DESCRIPTION)
    parser.add_argument("--quick", action="store_true", help="short run (CI), about a minute")
    parser.add_argument(
        "--write-docs", action="store_true", help="write PERFORMANCE.md and its plots"
    )
    parser.add_argument(
        "--docs-dir",
        type=Path,
        metavar="DIR",
        help="folder of --write-docs (default: the checkout's docs/)",
    )
    args = parser.parse_args(argv)
    if args.write_docs and args.docs_dir is None:  # refused before anything is measured
        try:
            args.docs_dir = resources.docs_dir(f"{parser.prog} --write-docs", "pass --docs-dir DIR")
        except AikPinError as exc:
            print(f"{parser.prog}: error: {exc}", file=sys.stderr)
            return 2
    for module in NEEDS:
        require(module, "bench", "aik-pin bench")
    cfg = QUICK if args.quick else FULL
    log = sys.stderr
    with ExitStack() as stack:
        stack.enter_context(env.one_blas_thread())
        start = time.perf_counter()
        info = env.environment()
        print(env.environment_text(info))
        first = paths.first_call(cfg["fresh_compile"])
        print("\n## First call (fresh processes)\n")
        print("\n".join(paths.first_call_lines(first)))
        os.environ[paths.SWITCH] = "1"  # every aik_pin row on the compiled path
        paths.warm_up()
        print("step cost (medians):", file=log)
        rows = ratio_rows(cfg, log)
        print("\n## Step cost against the floor and pink\n")
        print(report.ratio_table(rows))
        print("step cost with joint limits (medians):", file=log)
        with_limits = limits.limits_rows(cfg, log)
        print("\n## Step cost with joint limits\n")
        print(limits.limits_table(with_limits))
        by_path = paths.path_rows(cfg["path_steps"], cfg["repeats"])
        print("\n## Compiled and readable paths\n")
        print(paths.path_table(by_path))
        runs = paper_runs(cfg)
        print("\n## Whole runs\n")
        print(report.runs_table(runs))
        joints = scaling.joints_table(
            cfg["joints"], "csosm-aik", cfg["joint_steps"], cfg["joint_repeats"]
        )
        print("\n## Step cost against joints (CSOSM-AIK, position task)\n")
        print(report.joints_table(joints))
        steps = scaling.steps_table(cfg["run_steps"], "csosm-aik")
        print("\n## Whole-run time against steps (ur5, CSOSM-AIK)\n")
        print(report.steps_table(steps))
        memory = scaling.memory_table(cfg["memory_steps"], "csosm-aik")
        print("\n## Peak memory (tracemalloc, ur5, CSOSM-AIK)\n")
        print(report.memory_table(memory))
        primitives = env.primitive_costs()
        print("\n## Cost of the primitives of a step\n")
        print(report.primitives_table(primitives))
        online_cases = [three_link_case(), ur5_case()]
        online = online_rows(online_cases, cfg["online_steps"], cfg["repeats"])
        print("\n" + "\n".join(report.online_section(online, None)))
        baseline = baseline_rows(cfg["baseline_steps"], cfg["repeats"])
        if baseline:
            print("\n".join(report.online_section(online, baseline)[len(online) + 9 :]))
        else:
            note = "no comparison with the loop before the online core (needs a git checkout)"
            print(note, file=log)
        print("\n".join(report.online_targets(online, baseline)))
        print("sweep:", file=log, flush=True)
        sweep = paths.sweep_rows(**cfg["sweep"])
        print("\n## Sweep\n")
        print("\n".join(paths.sweep_lines(sweep)))
        profile = env.profile_excerpt()
        if profile:
            print("\n## Line profile of the step loop (ur5, CSOSM-AIK)\n")
            print(profile)
        sweeps = sweep_scaling.run(args.quick)
        print("\n" + sweeps)
        print(f"\nbenchmark time {time.perf_counter() - start:.1f} s", file=log)
        if args.write_docs:
            from .docs import write_docs

            write_docs(
                args.docs_dir,
                COMMAND,
                info,
                rows,
                runs,
                joints,
                steps,
                memory,
                primitives,
                profile,
                online,
                baseline,
                with_limits=with_limits,
                by_path=by_path,
                sweep=sweep,
                first=first,
                sweeps=sweeps,
            )
            print(f"wrote {args.docs_dir / 'PERFORMANCE.md'}", file=log)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Sweep throughput: runs per second on 1 and 2 local workers and on a Dask LocalCluster.

``python -m aik_pin.bench.sweep_scaling [--quick] [--write-docs]`` measures one sweep of the
three-link Monte Carlo file (fewer runs) on each engine, in one process, and prints the
``## Sweeps`` section of ``docs/PERFORMANCE.md``; ``--write-docs`` replaces that section
only. ``python -m benchmarks --write-docs`` includes it in the whole page.

Per-run overhead of an engine = (workers x wall time - the runs' own time) / runs, where the
runs' own time is the sum of ``wall_s`` over the table: what an engine adds per run
(sampling, parsing the file, pickling, scheduling, the CSV appends) beyond tracking.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import os
import pickle
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aik_pin import resources
from aik_pin.errors import AikPinError
from aik_pin.extras import require

#: The shipped Monte Carlo file (the checkout's ``examples/`` or the wheel's copy).
EXAMPLE = resources.examples_dir() / "sweep_three_link.toml"
COMMAND = "python -m aik_pin.bench.sweep_scaling --write-docs"
HEADING = "## Sweeps"
#: What needs the ``bench`` extra here (:func:`aik_pin.extras.require`).
FEATURE = "the sweep benchmark"


@dataclass(frozen=True)
class EngineRow:
    """One engine's sweep: ``runs`` runs of every law in ``wall_s``."""

    engine: str
    workers: int
    runs: int
    wall_s: float
    own_s: float  # sum of the table's wall_s [s]
    cpu_s: float  # CPU time of this process, its children and the Dask workers [s]
    call_s: float  # the whole call, fixed cost included [s]

    @property
    def rate(self) -> float:
        return self.runs / self.wall_s

    @property
    def overhead_ms(self) -> float:
        return 1e3 * (self.workers * self.wall_s - self.own_s) / self.runs


def _cpu() -> float:
    """CPU time [s] of this process, its finished children, and its live descendants."""
    import resource

    psutil = require("psutil", "bench", FEATURE)

    total = sum(
        resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
        for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
    )
    for child in psutil.Process().children(recursive=True):
        try:
            times = child.cpu_times()
            total += times.user + times.system
        except psutil.Error:
            pass
    return total


def _own(directory: Path) -> float:
    with open(directory / "runs.csv", newline="") as handle:
        return sum(float(r["wall_s"]) for r in csv.DictReader(handle))


def measure(runs: int, work: Path, repeats: int) -> tuple[list[list[EngineRow]], dict[str, float]]:
    """Run the same sweep on each engine; also the Dask cost per empty task and sizes."""
    distributed = require("distributed", "bench", FEATURE)
    Client, LocalCluster = distributed.Client, distributed.LocalCluster

    import aik_pin
    from aik_pin.sweep import load_plan
    from aik_pin.sweep.runs import run_batch

    text = EXAMPLE.read_text().replace("runs = 200", f"runs = {runs}")
    path = work / "bench_sweep.toml"
    path.write_text(text)

    def timed(name: str, count: int, **kwargs: Any) -> EngineRow:
        """The sweep's time less the fixed cost of a call: the same call again, resumed."""
        directory = work / f"{name}-{len(fixed)}"
        cpu = _cpu()
        start = time.perf_counter()
        aik_pin.run_sweep(path, directory, progress=None, **kwargs)
        wall = time.perf_counter() - start
        cpu = _cpu() - cpu
        start = time.perf_counter()
        aik_pin.run_sweep(path, directory, progress=None, **kwargs)
        fixed.append(time.perf_counter() - start)
        return EngineRow(name, count, runs, wall - fixed[-1], _own(directory), cpu, wall)

    fixed: list[float] = []
    extra: dict[str, float] = {}
    rounds: list[list[EngineRow]] = []
    start = time.perf_counter()
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        extra["dask_start_s"] = time.perf_counter() - start
        with Client(cluster, set_as_default=False) as client:
            start = time.perf_counter()
            client.run(importlib.import_module, "aik_pin.sweep.runs")
            extra["dask_import_s"] = time.perf_counter() - start
            for _ in range(repeats):  # interleaved, so a change of load hits every engine
                rounds.append(
                    [
                        timed("local 1", 1, workers=1),
                        timed("local 2", 2, workers=2),
                        timed("dask", 2, scheduler=cluster.scheduler_address),
                    ]
                )
            n = 500
            start = time.perf_counter()
            client.gather(client.map(abs, range(n), pure=False))
            extra["dask_task_ms"] = 1e3 * (time.perf_counter() - start) / n
    plan = load_plan(path)
    batch = run_batch(plan, [0])
    from aik_pin.sweep.engines import batches
    from aik_pin.sweep.table import RunTable

    with RunTable(work / "append", plan) as table:
        start = time.perf_counter()
        for i in range(runs):
            table.append([{**row, "run": i} for row in batch])
        extra["append_ms"] = 1e3 * (time.perf_counter() - start) / runs
    split = batches(plan, list(range(10_000)), 200)
    extra["tasks_10k"] = float(len(split))
    extra["batch_10k"] = float(len(split[0]))
    extra["row_bytes"] = len(pickle.dumps(batch)) / len(batch)
    extra["plan_bytes"] = float(len(pickle.dumps(plan)))
    with open(work / "local 1-0" / "runs.csv") as handle:
        lines = handle.read().splitlines()[1:]
    extra["csv_bytes"] = sum(len(x) + 1 for x in lines) / len(lines)
    extra["laws"] = float(len(plan.nominal.controllers))
    extra["fixed_s"] = max(fixed)
    return rounds, extra


def section(
    rounds: list[list[EngineRow]], extra: dict[str, float], load: tuple[float, float]
) -> str:
    """The Markdown section: per engine, the round with the median rate, and every rate."""
    table = [
        "| engine | workers | runs | wall [s] | runs/s (median) | vs 1 worker | overhead per "
        "run [ms] | CPU per run [s] | cores used | runs/s in each round |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    medians = []
    for column in zip(*rounds, strict=True):
        ordered = sorted(column, key=lambda r: r.rate)
        medians.append((ordered[len(ordered) // 2], [r.rate for r in column]))
    one = medians[0][0]
    ratios = [b.rate / a.rate for a, b, _ in rounds]
    for r, rates in medians:
        table.append(
            f"| {r.engine} | {r.workers} | {r.runs} | {r.wall_s:.2f} | {r.rate:.2f} | "
            f"{r.rate / one.rate:.2f}x | {r.overhead_ms:.1f} | {r.cpu_s / r.runs:.3f} | "
            f"{r.cpu_s / r.call_s:.2f} | " + ", ".join(f"{x:.2f}" for x in rates) + " |"
        )
    per_run = one.own_s / one.runs
    laws = int(extra["laws"])
    return "\n".join(
        [
            HEADING,
            "",
            f"Generated by `{COMMAND}` (or the whole page). `examples/sweep_three_link.toml` "
            f"with runs = {one.runs}: each run is {laws} laws x 4 s at dt = 1 ms (semi-implicit "
            f"Euler). Rounds: {len(rounds)}, each one sweep per engine, one after the other in one "
            "process; *local 1* runs "
            "in the calling process, *local 2* is a pool of two processes (started inside the "
            "timing), *dask* a `LocalCluster` of two worker processes on 127.0.0.1, started "
            f"({extra['dask_start_s']:.1f} s) and made to import aik_pin "
            f"({extra['dask_import_s']:.1f} s) before the timing, as a long-lived cluster would "
            "be. *wall* leaves out the fixed cost of an `aik_pin.run_sweep` call (checking every "
            "sample, the summary and the figure; at most "
            f"{extra['fixed_s']:.2f} s), measured by the same call again on the finished "
            "folder. Load average (1 min) before and after: "
            f"{load[0]:.2f}, {load[1]:.2f} on {os.cpu_count()} cores: other processes shared "
            "the machine, so the speed-up is a lower bound of what two idle cores give.",
            "",
            *table,
            "",
            "Local 2 workers against 1 within each round: "
            + ", ".join(f"{x:.2f}x" for x in ratios)
            + ".",
            "",
            "*overhead per run* = (workers x wall - sum of the runs' own `wall_s`) / runs: "
            "sampling and parsing, pickling, scheduling, the CSV appends and any idle worker "
            "at the end. It includes time lost to the other processes on the machine. *CPU per "
            "run* counts this process, its pool processes and the Dask workers over the whole "
            "call; *cores used* is that CPU time over the call's wall time: the cores the "
            "sweep actually got. On an idle machine local 2 and dask would use close to 2.",
            "",
            "At 100 nodes, on paper:",
            "",
            f"- granularity: a run costs {per_run:.2f} s here ({laws} laws). A task is a "
            "batch of about 2 s of estimated work (`aik_pin.sweep.engines.BATCH_SECONDS`), "
            "never more than a quarter of a worker's share: 10,000 runs on 100 nodes x 2 "
            f"cores make {extra['tasks_10k']:.0f} tasks of {extra['batch_10k']:.0f} runs;",
            f"- scheduler cost: {extra['dask_task_ms']:.2f} ms per task, measured here as the "
            "wall time of 500 empty tasks through the same LocalCluster, i.e. about "
            f"{1e3 / extra['dask_task_ms']:.0f} tasks/s. Those tasks cost it "
            f"{extra['tasks_10k'] * extra['dask_task_ms'] / 1e3:.1f} s in all; with tasks of "
            "2 s, W workers ask for W/2 tasks per second, so the scheduler keeps up to about "
            f"{2e3 / extra['dask_task_ms']:.0f} workers;",
            f"- result size: a row is {extra['row_bytes']:.0f} bytes pickled "
            f"({extra['csv_bytes']:.0f} bytes of CSV), so 10,000 runs x {laws} laws return "
            f"about {10_000 * laws * extra['row_bytes'] / 1e6:.0f} MB in total; the file is "
            f"sent once to every worker ({extra['plan_bytes']:.0f} bytes, scattered);",
            "- the client alone appends to `runs.csv`: one write and fsync per batch, "
            f"{extra['append_ms']:.2f} ms measured here, so it keeps up with about "
            f"{1e3 / extra['append_ms']:.0f} batches per second.",
            "",
        ]
    )


def run(quick: bool) -> str:
    """Measure and return the section."""
    before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        rounds, extra = measure(4 if quick else 40, Path(tmp), 1 if quick else 3)
    return section(rounds, extra, (before, os.getloadavg()[0]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aik_pin.bench.sweep_scaling")
    parser.add_argument("--quick", action="store_true", help="a few runs (CI)")
    parser.add_argument("--write-docs", action="store_true", help=f"update {HEADING} in the page")
    parser.add_argument(
        "--page", type=Path, help="the page to update (default: the checkout's docs/PERFORMANCE.md)"
    )
    args = parser.parse_args(argv)
    page = args.page
    if args.write_docs and page is None:
        try:
            page = resources.docs_dir(COMMAND, "pass --page FILE") / "PERFORMANCE.md"
        except AikPinError as exc:
            print(f"{parser.prog}: error: {exc}", file=sys.stderr)
            return 2
    text = run(args.quick)
    print(text)
    if args.write_docs:
        from .docs import write_section  # the page-section splice every benchmark shares

        write_section(page, HEADING, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

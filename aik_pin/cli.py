"""The ``aik-pin`` command.

Each subcommand is registered by a small ``_add_<name>(subparsers)`` function that sets
``func``, the callable that runs it. ``reproduce``, ``view``, ``examples`` and ``bench``
live in other modules and are imported only when used.

Exit codes (:data:`EXIT_CODES`): 0 success; 2 bad input (an
:class:`~aik_pin.errors.AikPinError`, printed as one ``aik-pin: error: ...`` line) or a
usage error; 3 a run failed (``success = False``; the table or JSON is still printed in
full); 1 an unexpected failure (with a traceback). ``aik-pin run`` also exits 3 when a run
kept ``success = True`` while part of its target lay beyond the arm's reach (the
``unreachable`` column).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .errors import AikPinError
from .sim.limits_report import describe as describe_limits

PROG = "aik-pin"
#: Exit status of ``aik-pin run`` when any controller's run failed or left the arm's reach.
RUN_FAILED = 3
EXIT_CODES = """exit status:
  0  every run succeeded, its target within the arm's reach
  1  internal error (a bug; a traceback follows)
  2  bad input: unknown key, wrong type, missing file, broken URDF, usage error
  3  a run failed (success = false) or its target left the arm's reach (unreachable
     above 0 %); the table or JSON is still printed in full"""


class UnavailableCommand(AikPinError):
    """A subcommand whose module is not installed in this tree."""


def _lazy(module: str, function: str) -> Callable[..., Any]:
    """Import ``module.function`` when called; a missing module is a one-line error."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise UnavailableCommand(f"module {module} is not available in this installation")
    target = getattr(importlib.import_module(module), function, None)
    if not callable(target):
        raise UnavailableCommand(f"{module} has no function {function}()")
    return target  # type: ignore[no-any-return]


# ----------------------------------------------------------------------- run
def _fmt(values: Sequence[float]) -> str:
    return " ".join(f"{v:9.3g}" for v in values)


def metrics_table(results: Sequence[Any]) -> str:
    """A text table: one row per result, per-axis values side by side in each column.

    Three header lines: the metric, the task axis, and the unit of each column. The
    ``*_after`` columns are from 0.5 s on (:func:`aik_pin.sim.metrics.after_transient`).
    """
    from .sim.metrics import CHATTERING_UNIT, metric, metric_units, unreachable_fraction

    names = ("ISE", "IAE", "ITAE", "max_abs", "IAE_after", "max_abs_after")
    axes = list(results[0].axes) if results else []
    units = metric_units(list(results[0].units)) if results else {}
    width = 10 * len(axes) - 1
    label_w = max([5, *(len(r.label) for r in results)])
    law_w = max([3, *(len(r.law) for r in results)])
    lead = " " * (label_w + law_w + 9)
    head = f"{'label':<{label_w}}  {'law':<{law_w}}  {'ok':<3}  "
    head += "  ".join(f"{n:<{width}}" for n in names) + "  chattering  unreachable"
    axis_line = lead + "  ".join(" ".join(f"{a:>9}" for a in axes) for _ in names)
    unit_line = lead + "  ".join(" ".join(f"{'[' + u + ']':>9}" for u in units[n]) for n in names)
    lines = [head, axis_line, unit_line + f"  {'[' + CHATTERING_UNIT + ']':>10}  {'[%]':>11}"]
    lines[0] += "  limits"  # the joint-limit report (see aik_pin.sim.limits_report)
    lines[2] += "  [excess: rad or m, rad/s or m/s]"
    for r in results:
        row = f"{r.label:<{label_w}}  {r.law:<{law_w}}  {'yes' if r.success else 'NO':<3}  "
        row += "  ".join(_fmt(list(metric(r, n))) for n in names)
        row += f"  {float(r.metrics['chattering']):10.4g}"
        reach = 100 * unreachable_fraction(r)
        lines.append(row + f"  {reach:11.3g}  {describe_limits(r.limit_report)}")
    for r in results:
        if not r.success:
            lines.append(f"{r.label}: {r.message}")
        elif unreachable_fraction(r) > 0.0:
            lines.append(f"{r.label}: unreachable: {_reach_note(r)}")
    return "\n".join(lines)


def _reach_note(result: Any) -> str:
    """What the run says of its samples beyond reach (its reach warning, else the count)."""
    notes = [n for n in result.warnings if "beyond the arm's reach" in n]
    count = int(sum(result.unreachable))
    return notes[0] if notes else f"{count} of {result.steps} samples beyond the arm's reach"


def run_failed(results: Sequence[Any]) -> bool:
    """True when any run failed (``success = False``) or left the arm's reach."""
    from .sim.metrics import unreachable_fraction

    return any(not r.success or unreachable_fraction(r) > 0.0 for r in results)


def _warnings(results: Sequence[Any]) -> list[str]:
    """Warning lines: a note every run shares once, the others with their run's label."""
    shared = set(results[0].warnings).intersection(*(r.warnings for r in results[1:]))
    lines = [f"{PROG}: warning: {note}" for note in results[0].warnings if note in shared]
    for r in results:
        lines += [f"{PROG}: warning: {r.label}: {n}" for n in r.warnings if n not in shared]
    return lines


def describe_collision(report: dict[str, Any]) -> str:
    """``free`` or ``HIT``, with the closest distance [mm] when a pair came near."""
    verdict = "free" if report.get("free", True) else "HIT"
    closest = report.get("min_distance")
    return verdict if closest is None else f"{verdict} {1e3 * closest:.1f} mm"


def task_metrics_table(runs: Sequence[Any]) -> str:
    """A text table of multi-task runs: one row per controller and task, with the largest
    ``|e|`` of the task's axes of each unit and the axis it was on (every axis and metric is
    in ``--json``)."""
    rows = [(r, s) for r in runs for s in r.tasks]
    label_w = max([5, *(len(r.label) for r in runs)])
    law_w = max([3, *(len(r.law) for r in runs)])
    task_w = max([4, *(len(s.name) for _, s in rows)])
    kind_w = max([4, *(len(s.kind) for _, s in rows)])
    lines = [
        f"{'label':<{label_w}}  {'law':<{law_w}}  {'ok':<3}  {'task':<{task_w}}  "
        f"{'kind':<{kind_w}}  priority  limits  collision       max |e| (axis)"
    ]
    for run, task in rows:
        worst: dict[str, tuple[float, str]] = {}
        for axis, unit, value in zip(task.axes, task.units, task.metrics["max_abs"], strict=True):
            if unit not in worst or float(value) > worst[unit][0]:
                worst[unit] = (float(value), axis)
        cells = ", ".join(f"{v:.3g} {unit} ({axis})" for unit, (v, axis) in worst.items())
        lines.append(
            f"{run.label:<{label_w}}  {run.law:<{law_w}}  {'yes' if run.success else 'NO':<3}  "
            f"{task.name:<{task_w}}  {task.kind:<{kind_w}}  {task.priority:>8}  "
            f"{describe_limits(run.limit_report):<6}  "
            f"{describe_collision(run.collision_report):<14}  {cells}"
        )
    lines += [f"{r.label}: {r.message}" for r in runs if not r.success]
    return "\n".join(lines)


def _run_tasks(args: argparse.Namespace, exp: Any) -> int:
    """``aik-pin run`` of a file with ``[[task]]`` tables (one :class:`~aik_pin.TaskRun` per
    controller)."""
    from .errors import InvalidExperiment
    from .experiment import build_arm, initial_configuration, run_task_experiment
    from .experiment.record import task_experiment_record

    if args.out is not None:
        raise InvalidExperiment(
            f"{args.file}: --out takes single-task results; a file with [[task]] tables "
            "prints its runs (--json for every metric)"
        )
    # the viewer (its extra) is found before the runs, not after them
    serve = _lazy("aik_pin.viewer", "serve") if args.view else None

    def progress(line: str) -> None:
        if not args.quiet:
            print(f"{exp.name} {line}", file=sys.stderr, flush=True)

    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the runs report their outcome
        runs = run_task_experiment(exp, progress=progress)
    if not args.quiet:
        print(
            f"{exp.name}: {len(runs)} runs in {time.perf_counter() - start:.1f} s",
            file=sys.stderr,
        )
    if args.json:
        record = task_experiment_record(exp, runs, initial_configuration(exp, build_arm(exp)))
        print(json.dumps(record, allow_nan=False))
    else:
        print(f"{exp.name}" + (f": {exp.description}" if exp.description else ""))
        print(task_metrics_table(runs))
    if serve is not None:
        serve(runs, build_arm(exp), obstacles=list(exp.obstacles))
    return RUN_FAILED if any(not r.success for r in runs) else 0


def run_command(args: argparse.Namespace) -> int:
    """``aik-pin run FILE``: run every controller of an experiment file.

    A file with ``[[task]]`` tables prints one row per controller and task (or, with
    ``--json``, each controller's ``tasks``; ``--view`` plays them with the file's
    obstacles); ``--out`` is refused for it.

    Returns:
        0 when every run succeeded within the arm's reach; 3 when any run failed
        (``success = False``) or had samples beyond reach (``unreachable`` > 0).
    """
    from .experiment import (
        build_arm,
        initial_configuration,
        load_experiment,
        result_stem,
        run_experiment,
    )
    from .experiment.record import experiment_record

    exp = load_experiment(Path(args.file))
    if exp.multi_task:
        return _run_tasks(args, exp)
    # the viewer (its extra) is found before the runs, not after them
    serve = _lazy("aik_pin.viewer", "serve") if args.view else None

    def progress(line: str) -> None:
        if not args.quiet:
            print(f"{exp.name} {line}", file=sys.stderr, flush=True)

    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # reported from the results below
        results = run_experiment(exp, progress=progress)
    if not args.quiet:
        for line in _warnings(results) if results else []:
            print(line, file=sys.stderr)
        print(
            f"{exp.name}: {len(results)} runs in {time.perf_counter() - start:.1f} s",
            file=sys.stderr,
        )
    if args.out is not None:
        out = Path(args.out)
        for r in results:
            npz, _ = r.save(out / result_stem(exp, r.label))
            if not args.quiet:
                print(f"{PROG}: saved {npz.with_suffix('')}.{{npz,json}}", file=sys.stderr)
    if args.json:
        arm = build_arm(exp)
        record = experiment_record(exp, results, initial_configuration(exp, arm))
        print(json.dumps(record, allow_nan=False))
    else:
        print(f"{exp.name}" + (f": {exp.description}" if exp.description else ""))
        print(metrics_table(results))
    if serve is not None:
        serve(results, build_arm(exp))
    return RUN_FAILED if run_failed(results) else 0


def _add_run(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "run",
        help="run an experiment file (TOML)",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", help="experiment file, e.g. examples/three_link_eq45.toml")
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.add_argument("--out", metavar="DIR", help="save each result as DIR/<experiment>_<label>")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--view", action="store_true", help="play the results in the viewer")
    p.set_defaults(func=run_command)


# ----------------------------------------------------------------------- other modules
def _add_reproduce(subparsers: Any) -> None:
    p = subparsers.add_parser("reproduce", help="reproduce the paper's experiments and report")
    p.add_argument(
        "which",
        nargs="?",
        default="all",
        choices=("three-link", "anthropomorphic", "two-link", "evidence", "all"),
        help="which section to reproduce (default: all); evidence: the study of which law "
        "to use (docs/REPRODUCTION.md), at full size unless --runs",
    )
    p.add_argument("--out", metavar="DIR", default="reproduction", help="output folder")
    p.add_argument(
        "--update-docs",
        action="store_true",
        help="also copy the report to docs/REPRODUCTION.md and the figures to docs/figures/",
    )
    p.add_argument(
        "--workers", type=int, default=None, metavar="N", help="processes (default: up to 2)"
    )
    p.add_argument(
        "--keep-results",
        action="store_true",
        help="also keep every raw result in OUT/results/ (about 190 MB for all)",
    )
    p.add_argument(
        "--runs",
        type=int,
        default=None,
        metavar="N",
        help="evidence: Monte Carlo runs per random cell (default: 50, the full size)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="evidence: run on a Dask cluster (tcp://HOST:PORT) instead of local processes",
    )
    p.set_defaults(func=lambda a: _lazy("aik_pin.report", "reproduce_command")(a))


def _add_sweep(subparsers: Any) -> None:
    p = subparsers.add_parser("sweep", help="Monte Carlo sweep of a file with a [sweep] table")
    p.add_argument("file", help="experiment file with a [sweep] table")
    p.add_argument("--out", metavar="DIR", required=True, help="runs.csv, summary.json, sweep.png")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local processes (default: one per core)"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, tcp://HOST:PORT")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--force", action="store_true", help="replace DIR if it holds another sweep")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=lambda a: _lazy("aik_pin.sweep.command", "sweep_command")(a))


def _add_view(subparsers: Any) -> None:
    p = subparsers.add_parser("view", help="play an experiment or saved results in meshcat")
    p.add_argument("file", nargs="?", help="experiment file (TOML) to run and show")
    p.add_argument(
        "--result", metavar="NPZ", action="append", default=[], help="saved result (repeatable)"
    )
    p.add_argument("--html", metavar="OUT", help="write a self-contained HTML page and exit")
    p.add_argument("--serve", action="store_true", help="serve on 127.0.0.1 even with --html")
    p.add_argument("--port", type=int, help="meshcat server port")
    p.add_argument("--no-serve", action="store_true", help="do not start a server")
    p.set_defaults(func=lambda a: _lazy("aik_pin.viewer", "view_command")(a))


def _add_live(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "live", help="drag a target in the browser and watch the laws follow it (viser)"
    )
    p.add_argument("file", help="single-task experiment file (TOML), position or pose task")
    p.add_argument("--port", type=int, help="page port on 127.0.0.1 (default 8090)")
    p.add_argument("--out", metavar="DIR", help="folder of recorded result files (default .)")
    p.set_defaults(func=lambda a: _lazy("aik_pin.live", "live_command")(a))


def _add_examples(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "examples",
        help="list the shipped example files, or copy them into a folder",
        description="Without an action, list the shipped examples (name and description).",
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    c = actions.add_parser(
        "copy", help="copy the examples into DIR", description="Copy the examples into DIR."
    )
    c.add_argument("dir", metavar="DIR", help="target folder (created if missing)")
    c.add_argument(
        "--only", nargs="+", metavar="NAME", help="only these examples (file name or stem)"
    )
    c.add_argument("--force", action="store_true", help="overwrite files that exist in DIR")
    p.set_defaults(func=lambda a: _lazy("aik_pin.example_files", "examples_command")(a))


def _add_bench(subparsers: Any) -> None:
    p = subparsers.add_parser("bench", help="run the benchmarks (arguments pass through)")
    p.add_argument("args", nargs=argparse.REMAINDER, help="arguments of the benchmark runner")
    p.set_defaults(func=_bench_command)


def _bench_command(args: argparse.Namespace) -> int:
    code = _lazy("aik_pin.bench.__main__", "main")(list(args.args))
    return int(code) if code is not None else 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    from . import __version__

    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Inverse kinematics under model uncertainty, on Pinocchio.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for add in (
        _add_run,
        _add_reproduce,
        _add_sweep,
        _add_view,
        _add_live,
        _add_examples,
        _add_bench,
    ):
        add(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``aik-pin``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        if argv[:1] == ["bench"]:  # pass everything through, options and -h included
            args = argparse.Namespace(command="bench", args=argv[1:], func=_bench_command)
        else:
            args = parser.parse_args(argv)
    except SystemExit as exc:  # usage errors (2) and --help (0)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        code = args.func(args)
        return int(code) if code is not None else 0
    except AikPinError as exc:
        message = " ".join(str(exc).split())
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 1
    except Exception as exc:  # noqa: BLE001 - the last line of defence
        print(f"{PROG}: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        traceback.print_exc()
        return 1


if __name__ == "__main__":
    sys.exit(main())

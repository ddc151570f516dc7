"""``aik-pin sweep FILE.toml --out DIR``: the command around :func:`aik_pin.sweep.api.run_sweep`.

Exit codes (those of ``aik-pin run``): 0 every run of every controller succeeded; 2 bad
input, refused before any run (one ``aik-pin: error:`` line); 3 the sweep finished but
some run has ``success = false``; 130 interrupted (Ctrl-C): the finished runs stay in
``runs.csv`` and the same command resumes. A failed tracking run is a result, not an
error: every output is still written, and ``--json`` still prints the summary.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from .api import run_sweep

#: Exit status after Ctrl-C (128 + SIGINT), as the shell reports it.
INTERRUPTED = 130


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g}"


def summary_table(summary: dict[str, Any]) -> str:
    """One line per controller and unit: runs, success rate, and median / p95 / max of IAE,
    max |e| over the whole run and max |e| after the transient, over the axes of that unit.

    A summary without ``by_unit`` (written before it existed) gives one line per controller
    with its all-axes IAE and max |e|.
    """
    after = summary.get("after_t")
    cols = ("IAE", "max_abs", "max_abs_after")
    lines = []
    for label, c in summary["controllers"].items():
        rate = "-" if c["success_rate"] is None else f"{100 * c['success_rate']:.1f}%"
        groups = c.get("by_unit") or {"": {k: c[k] for k in cols[:2]}}
        for unit, g in groups.items():
            cells = [
                "/".join(_fmt(g[name][k]) for k in ("median", "p95", "max")) if name in g else "-"
                for name in cols
            ]
            lines.append(
                f"{label:<12} {c['law']:<10} {c['runs']:>5} {rate:>6}  {unit:<4} "
                + "  ".join(f"{cell:<26}" for cell in cells).rstrip()
            )
    units = {u for c in summary["controllers"].values() for u in c.get("by_unit", {})}
    iae = "IAE [unit s]" if units else "IAE"
    worst = "max |e| [unit]" if units else "max |e|"
    late = f"max |e| after {after:g} s [unit]" if after is not None else "-"
    head = f"{'label':<12} {'law':<10} {'runs':>5} {'ok':>6}  {'unit':<4} "
    head += "  ".join(f"{h + ' med/p95/max':<26}" for h in (iae, worst)) + f"  {late}"
    return "\n".join([head, *lines])


def sweep_command(args: argparse.Namespace) -> int:
    """Entry point of ``aik-pin sweep``; returns the exit code."""
    try:
        outcome = run_sweep(
            args.file,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            force=args.force,
            progress=None if args.quiet else sys.stderr,
        )
    except KeyboardInterrupt:
        print(
            f"\naik-pin: interrupted; the finished runs are kept in {args.out}/runs.csv, "
            "run the same command to resume",
            file=sys.stderr,
        )
        return INTERRUPTED
    if args.json:
        print(json.dumps(outcome.summary, allow_nan=False))
    else:
        print(f"{outcome.summary['experiment']}: {outcome.total} runs in {outcome.directory}")
        print(summary_table(outcome.summary))
    if not outcome.success and not args.quiet:
        print(
            f"aik-pin: {outcome.failed} run(s) with success = false (see runs.csv)",
            file=sys.stderr,
        )
    return 0 if outcome.success else 3

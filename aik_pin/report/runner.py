"""``aik-pin reproduce``: run every study and write ``REPORT.md`` and its figures.

``aik-pin reproduce all --out DIR`` writes ``DIR/REPORT.md`` and ``DIR/figures/*.png``
(about 3.9 MB); the raw results go to a temporary folder that is removed at the end,
unless ``--keep-results`` keeps them in ``DIR/results/*.npz|json`` (about 190 MB). With
``--update-docs`` it also copies the report to ``docs/REPRODUCTION.md`` and the figures
to ``docs/figures/`` of the source checkout (refused, before any run, from a wheel); a test
regenerates the numbers and fails when the committed report has gone stale.
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import plotting, resources
from ..bench.collision import obstacle_rows
from ..controllers.analysis import closed_loop_poles
from ..errors import InvalidInput, MissingExtra
from ..experiment.loader import build_controller
from ..plants.mujoco_urdf import INSTALL_HINT, import_mujoco
from ..sim.results import TrackingResult
from . import evidence
from . import sections as text
from .cases import (
    FAIR_OMEGA,
    GROUPS,
    SWEEP_DT,
    SWEEPS,
    fair_cases,
    paper_cases,
    printed_cases,
    run_cases,
    sweep_cases,
)
from .collision import EXPERIMENT as COLLISION_CASE
from .collision import collision_section
from .conclusions import conclusions
from .dynamics import dynamic_cases, dynamics_figure, dynamics_section
from .limits import limits_cases, limits_section
from .machine import load, timing
from .monte_carlo import monte_carlo_section, run_monte_carlo

_CHECKOUT = resources.checkout()
#: The checkout's ``docs/``, or ``None`` when aik_pin is installed from a wheel.
DOCS = None if _CHECKOUT is None else _CHECKOUT / "docs"
UPDATE_DOCS = "aik-pin reproduce --update-docs"


def reproduce(
    which: str = "all",
    out: str | Path = "reproduction",
    *,
    workers: int | None = None,
    progress: bool = True,
    keep_results: bool = False,
) -> Path:
    """Run the studies of ``which`` (a group of :data:`GROUPS` or ``"all"``); returns REPORT.md
    (``"evidence"``: the evidence study at full size; returns ``EVIDENCE.md``).

    Args:
        which: ``"all"``, ``"evidence"`` or a group name.
        out: Output folder: ``REPORT.md`` and ``figures/``.
        workers: Processes (default: up to 2).
        progress: Print progress lines on stderr.
        keep_results: Also keep every raw result in ``out/results/`` (npz + JSON).
    """
    if which not in ("all", "evidence") and which not in GROUPS:
        raise InvalidInput(
            f"unknown group {which!r}; expected one of: all, evidence, {', '.join(GROUPS)}"
        )
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise InvalidInput(f"expected workers >= 1, got {workers!r}")
    groups = list(GROUPS) if which in ("all", "evidence") else [which]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures = out / "figures"
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else None
    start, start_load = time.perf_counter(), load()
    if which == "evidence":  # at full size: aik-pin reproduce evidence --runs N for another
        rows, info = evidence.run_study(evidence.FULL_RUNS, workers=workers, progress=say)
        return evidence.write_evidence(out, rows, info)
    cases = paper_cases(groups)
    dynamic = which == "all" and _has_mujoco()
    if "three-link" in groups:
        cases += printed_cases() + fair_cases() + sweep_cases()
    if dynamic:
        cases += dynamic_cases()
    elif which == "all" and say:
        say(f"aik-pin reproduce: the dynamic-plant study needs {INSTALL_HINT}; skipped")
    if which == "all":
        cases += limits_cases()
    elif which != "all":
        cases += [c for c in fair_cases() if c["experiment"] in GROUPS[which]]
    if say:
        say(f"aik-pin reproduce {which}: {len(cases)} runs on {workers or 2} worker(s)")
    with contextlib.ExitStack() as stack:
        if keep_results:
            results_dir = out / "results"
        else:
            results_dir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="aik-pin-")))
        runs = run_cases(cases, results_dir, workers=workers, progress=say)

    sections = [text.header(which, runs)]
    sections.append(text.choices())
    if "three-link" in groups:
        sections.append(text.defects(_poles_table(), runs))
    for group in groups:
        for name in GROUPS[group]:
            results = runs[name]
            paths = plotting.experiment_figures(results, name, figures, text.TITLES[name])
            sections.append(text.experiment_section(name, results, runs, paths, out))
    fair = {k: v for k, v in runs.items() if k.startswith("fair:")}
    if fair:
        sections.append(text.fair_section(fair))
    if "three-link" in groups:
        sweep_path = plotting.save(
            plotting.sweep_figure(
                _sweep_curves(runs),
                "IAE, x + y [m s]",
                xlabels=[s.xlabel for s in SWEEPS.values()],
                title="Three-link circle, every law at matched gains "
                f"(nominal poles at -{FAIR_OMEGA:g} 1/s), dt = {SWEEP_DT:g} s",
            ),
            figures / "robustness_sweeps.png",
        )
        sections.append(text.sweep_section(_sweep_curves(runs), sweep_path, out))
        if say:
            say("Monte Carlo: examples/sweep_three_link.toml on the sweep engine")
        with tempfile.TemporaryDirectory(prefix="aik-pin-") as tmp:
            table = out / "results" / "monte_carlo" if keep_results else Path(tmp)
            rows = run_monte_carlo(table, workers=workers)
        sections.append(monte_carlo_section(rows, figures, out))
    if dynamic:
        sections.append(dynamics_section(runs, dynamics_figure(runs, figures), out))
    elif which == "all":
        sections.append(
            f"## A dynamic plant: the laws drive the arm in MuJoCo\n\nNot run: {INSTALL_HINT}."
        )
    if which == "all":
        sections.append(limits_section(runs, figures, out))
        if say:
            say(f"collision: examples/{COLLISION_CASE}.toml, every law without and with avoidance")
        sections.append(collision_section(obstacle_rows(), figures, out))
        if say:
            say(f"evidence study: {evidence.SMALL_RUNS} run(s) per random cell")
        rows, info = evidence.run_study(
            evidence.SMALL_RUNS, duration=evidence.SMALL_DURATION, workers=workers, progress=say
        )
        sections.append(evidence.evidence_section(rows, info))
    sections.append(text.convergence_section(runs))
    sections.append(conclusions(runs))
    report = out / "REPORT.md"
    report.write_text("\n\n".join(sections).rstrip() + "\n")
    if say:
        say(f"wrote {report} ({timing(time.perf_counter() - start, start_load)})")
    return report


def _has_mujoco() -> bool:
    try:
        import_mujoco()
    except MissingExtra:
        return False
    return True


def _poles_table() -> list[tuple[str, str, complex]]:
    """(variant, gains, dominant non-zero pole) at Table 1's and Table 3's gains."""
    t1 = {"Kp": 450.0, "Ki": 400.0, "K1": 150.0, "Kd": 200.0}
    t3 = {"Kp": 500.0, "Ki": 500.0, "K1": 150.0, "Kd": 400.0}
    s1 = {"law": "sosmik", "Kp": 450.0, "Kd": 250.0, "Ki": 300.0, "K1": 150.0, "Kr": 0.0}
    s3 = {"law": "sosmik", "Kp": 500.0, "Kd": 400.0, "Ki": 500.0, "K1": 150.0, "Kr": 0.0}
    rows = []
    for gains_name, tik, sos, cs in (
        ("Table 1", {"law": "tik", "Kp": 450.0, "Kd": 450.0}, s1, t1),
        ("Table 3", {"law": "tik", "Kp": 500.0, "Kd": 600.0}, s3, t3),
    ):
        variants = [
            ("TIK", tik),
            ("SOSMIK, Kr = 0, proof sign", sos),
            ("SOSMIK, Kr = 0, printed sign", {**sos, "form": "printed"}),
            ("CSOSM-AIK eq. (26), proof sign", {"law": "csosm-aik", **cs}),
            ("CSOSM-AIK eq. (26), printed sign", {"law": "csosm-aik", **cs, "form": "printed"}),
            ("CSOSM-AIK eq. (40), proof sign", {"law": "csosm-aik", **cs, "adaptive_gain": "eq40"}),
            (
                "CSOSM-AIK eq. (40), printed sign",
                {"law": "csosm-aik", **cs, "adaptive_gain": "eq40", "form": "printed"},
            ),
        ]
        for label, table in variants:
            poles = closed_loop_poles(build_controller(table))
            nonzero = poles[np.abs(poles) > 1e-9]
            rows.append((label, gains_name, complex(nonzero[0])))
    return rows


def _sweep_curves(
    runs: dict[str, list[TrackingResult]],
) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    curves: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    for title, sweep in SWEEPS.items():
        per_law: dict[str, tuple[list[float], list[float]]] = {}
        for size in sweep.sizes:
            for key, results in runs.items():
                if key.startswith(f"sweep:{title}:{size}:"):
                    r = results[0]
                    xs, ys = per_law.setdefault(r.law, ([], []))
                    xs.append(size)
                    ys.append(float(r.metrics["IAE"][0] + r.metrics["IAE"][1]))
        curves[title] = {law: (np.array(x), np.array(y)) for law, (x, y) in per_law.items()}
    return curves


def update_docs(report: Path, docs: Path | None = None) -> Path:
    """Copy a report and its figures to ``docs/REPRODUCTION.md`` and ``docs/figures/``.

    The evidence section already there (written by ``aik-pin reproduce evidence
    --update-docs``, at a larger sample than ``reproduce all``'s) is kept.

    ``docs`` defaults to the checkout's (:class:`~aik_pin.resources.NeedsCheckout` from a
    wheel).
    """
    docs = resources.docs_dir(UPDATE_DOCS) if docs is None else docs
    (docs / "figures").mkdir(parents=True, exist_ok=True)
    for png in sorted((report.parent / "figures").glob("*.png")):
        shutil.copy2(png, docs / "figures" / png.name)
    target = docs / "REPRODUCTION.md"
    kept = evidence.section_of(target.read_text()) if target.is_file() else ""
    if kept:  # the evidence study's section changes with aik-pin reproduce evidence only
        target.write_text(evidence.replace_section(report.read_text(), kept))
    else:
        shutil.copy2(report, target)
    return target


def reproduce_command(args: argparse.Namespace) -> int:
    """Entry point of ``aik-pin reproduce``."""
    update = getattr(args, "update_docs", False)
    docs = resources.docs_dir(UPDATE_DOCS) if update else None  # refused before any run
    if args.which == "evidence":
        return evidence_command(args, docs)
    if getattr(args, "runs", None) is not None or getattr(args, "scheduler", None) is not None:
        raise InvalidInput("--runs and --scheduler size and place aik-pin reproduce evidence only")
    report = reproduce(
        args.which,
        args.out,
        workers=getattr(args, "workers", None),
        keep_results=getattr(args, "keep_results", False),
    )
    if docs is not None:
        print(f"updated {update_docs(report, docs)}", file=sys.stderr)
    print(report)
    return 0


def evidence_command(args: argparse.Namespace, docs: Path | None) -> int:
    """``aik-pin reproduce evidence``: the study at ``--runs`` (default: full size) into
    ``OUT/EVIDENCE.md`` and ``OUT/evidence.csv``; ``--update-docs`` puts the section into
    ``docs/REPRODUCTION.md`` in place of the older one."""
    runs = evidence.FULL_RUNS if getattr(args, "runs", None) is None else args.runs
    say = None if getattr(args, "quiet", False) else _say
    rows, info = evidence.run_study(
        runs,
        workers=getattr(args, "workers", None),
        scheduler=getattr(args, "scheduler", None),
        progress=say,
    )
    path = evidence.write_evidence(Path(args.out), rows, info)
    if docs is not None:
        target = docs / "REPRODUCTION.md"
        text_ = target.read_text() if target.is_file() else ""
        target.write_text(evidence.replace_section(text_, path.read_text()))
        print(f"updated {target}", file=sys.stderr)
    print(path)
    return 0


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)

"""The report's Monte Carlo study: ``examples/sweep_three_link.toml`` on the sweep engine.

The three-link circle at matched gains (every law's nominal poles at -20 1/s), 200 runs per
law; in each run the controller's three link lengths are scaled by independent
U(0.8, 1.2) factors from t = 0 and eq. (45), scaled by U(0, 2), joins at t = 2 s.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import InvalidExperiment
from ..experiment.loader import load_experiment
from ..sim.compiled import batch_switch
from ..sim.metrics import AFTER_T
from ..style import LAW_NAMES
from ..sweep import run_sweep
from ..sweep.figure import sweep_plot
from ..sweep.summary import controller_values
from .cases import EXAMPLES, FAIR_OMEGA
from .format import fmt, rel, table

FILE = EXAMPLES / "sweep_three_link.toml"
POSITION_AXES = ("x", "y")

Rows = list[dict[str, str]]


def run_monte_carlo(directory: Path, *, workers: int | None = None) -> Rows:
    """Run the study into ``directory`` (replacing an older one); return its rows."""
    with batch_switch():  # 600 short runs: one kernel load per worker serves them all
        run_sweep(FILE, directory, workers=workers or 2, force=True, progress=None)
    with open(directory / "runs.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def monte_carlo_section(rows: Rows, figures: Path, out: Path) -> str:
    """Success rate, median and p95 per law, and the figure."""
    exp = load_experiment(FILE)
    if exp.sweep is None:
        raise InvalidExperiment(f"{FILE}: expected a [sweep] table")
    laws = {c.label: c.law for c in exp.controllers}
    values = controller_values(rows, POSITION_AXES)
    path = sweep_plot(
        values,
        laws,
        figures / "monte_carlo.png",
        title=f"three-link circle, matched gains: {exp.sweep.total} runs per law",
        units="m",
    )
    lines = []
    medians: dict[str, float] = {}
    for label, law in laws.items():
        v = values[label]
        ok = v["success"]
        iae, worst, late = v["IAE"][ok], v["max_abs"][ok], v["max_abs_after"][ok]
        cells = [LAW_NAMES.get(law, law), str(ok.size), f"{100 * ok.mean():.1f} %"]
        for data in (iae, worst):
            cells += [fmt(float(np.median(data))), fmt(float(np.percentile(data, 95.0)))]
        cells.append(fmt(float(worst.max())) if worst.size else "-")
        checked = [r["within_limits"] for r in rows if r["label"] == label and r["within_limits"]]
        within = f"{100 * checked.count('true') / len(checked):.1f} %" if checked else "-"
        cells += [fmt(float(np.median(late))), fmt(float(np.percentile(late, 95.0))), within]
        lines.append(cells)
        if iae.size:
            medians[LAW_NAMES.get(law, law)] = float(np.median(iae))
    base = medians.get("TIK")
    ratios = (
        "Median IAE against TIK's: "
        + ", ".join(f"{name} {m / base:.2f}x" for name, m in medians.items() if name != "TIK")
        + "."
        if base
        else ""
    )
    return "\n\n".join(
        [
            "## Monte Carlo: random calibration errors",
            f"Three-link circle at matched gains (-{FAIR_OMEGA:g} 1/s), "
            f"{exp.sweep.runs} runs per law (`examples/{FILE.name}`, seed "
            f"{exp.sweep.seed}, run by `aik_pin.run_sweep` on a local process pool). In each "
            "run the controller's three link lengths are scaled by independent U(0.8, 1.2) factors "
            "from t = 0, and the offset of eq. (45), scaled by U(0, 2), joins at t = 2 s. "
            f"Semi-implicit Euler at dt = {fmt(exp.simulation.dt)} s (RK4 at the same step costs "
            "about six times as much per run). Errors are over the successful runs; positions "
            "only. The whole-run maximum includes the transient from rest at the start; the "
            f"largest error after {AFTER_T:g} s leaves it out. The three-link arm has no joint "
            "limits (`urdf/three_link.urdf`), so every run is within them.",
            table(
                (
                    "law",
                    "runs",
                    "success",
                    "IAE x+y median [m s]",
                    "IAE x+y p95 [m s]",
                    "max position error median [m]",
                    "p95 [m]",
                    "max [m]",
                    f"max position error after {AFTER_T:g} s median [m]",
                    "p95 [m]",
                    "within joint limits",
                ),
                lines,
            ),
            ratios,
            f"![monte carlo]({rel(path, out)})",
        ]
    )

"""Run the paper's experiments and the extra studies behind ``aik-pin reproduce``.

Every run is one *case*: an experiment file from ``examples/`` with, optionally, one
controller table, replaced ``[simulation]`` values or replaced uncertainty. Cases are plain
dicts, so they run in a process pool (both cores of a small machine); each worker saves its
result with :meth:`TrackingResult.save` and the parent loads it back.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

from .. import resources
from ..controllers.tuning import matched_gains
from ..experiment.loader import load_experiment, run_experiment
from ..experiment.plant import parse_plant
from ..experiment.schema import ControllerSpec
from ..sim.compiled import batch_wants
from ..sim.results import TrackingResult
from ..uncertainty import from_table

#: The shipped experiment files (the checkout's ``examples/`` or the wheel's copy).
EXAMPLES = resources.examples_dir()

#: The paper's experiments, by ``aik-pin reproduce`` group.
GROUPS = {
    "three-link": (
        "three_link_eq45",
        "three_link_length_step_plant",
        "three_link_length_step_controller",
    ),
    "anthropomorphic": ("anthropomorphic_eq50",),
    "two-link": ("two_link_sinusoid_on_circle", "two_link_sinusoid"),
}

#: Pole magnitude of the fair comparison [1/s].
FAIR_OMEGA = 20.0
FAIR_LAWS = ("tik", "sosmik", "csosm-aik")

Case = dict[str, Any]


def case(
    experiment: str,
    key: str,
    *,
    controller: Mapping[str, Any] | None = None,
    simulation: Mapping[str, Any] | None = None,
    uncertainty: Sequence[Mapping[str, Any]] | None = None,
    label: str | None = None,
    limits: bool = True,
    plant: Mapping[str, Any] | None = None,
) -> Case:
    """Describe one run; ``key`` names its result file; ``limits=False`` drops ``[limits]``;
    ``plant`` replaces ``[plant]``."""
    return {
        "plant": None if plant is None else dict(plant),
        "experiment": experiment,
        "key": key,
        "controller": dict(controller) if controller is not None else None,
        "simulation": dict(simulation or {}),
        "uncertainty": None if uncertainty is None else [dict(u) for u in uncertainty],
        "label": label,
        "limits": limits,
    }


def file_stem(key: str) -> str:
    """A file name for a case key: characters outside ``[A-Za-z0-9._-]`` become ``-``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", key).strip("-")


def run_case(item: Case, results_dir: str, examples: str) -> list[str]:
    """Run one case in this process; returns the stems of the saved results."""
    exp = load_experiment(Path(examples) / f"{item['experiment']}.toml")
    if item["simulation"]:
        sim = dataclasses.replace(exp.simulation, **item["simulation"])
        exp = dataclasses.replace(exp, simulation=sim)
    if item["controller"] is not None:
        table = item["controller"]
        spec = ControllerSpec(table["law"], item["label"] or table["law"], table)
        exp = dataclasses.replace(exp, controllers=(spec,))
    if item["uncertainty"] is not None:
        exp = dataclasses.replace(
            exp, uncertainty=tuple(from_table(u) for u in item["uncertainty"])
        )
    if not item.get("limits", True):
        exp = dataclasses.replace(exp, joint_limits=None)
    if item.get("plant") is not None:
        exp = dataclasses.replace(exp, plant=parse_plant(item["plant"]))
    stems = []
    for result in run_experiment(exp, compiled=batch_wants()):  # the report's many runs
        stem = file_stem(f"{item['key']}__{result.label}")
        result.save(Path(results_dir) / stem)
        stems.append(stem)
    return stems


def run_cases(
    cases: Iterable[Case],
    results_dir: Path,
    *,
    examples: Path = EXAMPLES,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, list[TrackingResult]]:
    """Run cases (in parallel when ``workers > 1``); returns results by case key."""
    items = list(cases)
    results_dir.mkdir(parents=True, exist_ok=True)
    workers = workers or min(2, os.cpu_count() or 1)
    out: dict[str, list[TrackingResult]] = {}
    if workers == 1:
        stems_by_key = {}
        for i, item in enumerate(items, 1):
            stems_by_key[item["key"]] = run_case(item, str(results_dir), str(examples))
            if progress:
                progress(f"[{i}/{len(items)}] {item['key']}")
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {
                item["key"]: pool.submit(run_case, item, str(results_dir), str(examples))
                for item in items
            }
            stems_by_key = {}
            for i, (key, future) in enumerate(futures.items(), 1):
                stems_by_key[key] = future.result()
                if progress:
                    progress(f"[{i}/{len(items)}] {key}")
    for key, stems in stems_by_key.items():
        out[key] = [TrackingResult.load(results_dir / stem) for stem in stems]
    return out


# ----------------------------------------------------------------------- the studies
#: The convergence check's second run of each paper experiment: its step times this.
COARSEN = 2


def paper_cases(groups: Iterable[str]) -> list[Case]:
    """Each paper experiment as written, and again at ``COARSEN * dt`` (the convergence
    check: the change between the two bounds the error of the run as written, at a quarter
    of the cost of a run at ``dt / 2``)."""
    out = []
    for group in groups:
        for name in GROUPS[group]:
            exp = load_experiment(EXAMPLES / f"{name}.toml")
            out.append(case(name, name))
            coarse = {"dt": exp.simulation.dt * COARSEN}
            out.append(case(name, f"{name}@coarse", simulation=coarse))
    return out


def printed_cases() -> list[Case]:
    """The laws with the signs as printed (and eq. (40)'s adaptive term), Table 1 gains."""
    table1 = {"Kp": 450.0, "Ki": 400.0, "K1": 150.0}
    variants = [
        ("sosmik-printed", {"law": "sosmik", "Kp": 450.0, "Kd": 250.0, "Ki": 300.0, "K1": 150.0,
                            "Kr": 600.0, "form": "printed"}),
        ("csosm-aik-printed", {"law": "csosm-aik", "Kd": 200.0, **table1, "form": "printed"}),
        ("csosm-aik-eq40", {"law": "csosm-aik", "Kd": 200.0, **table1, "adaptive_gain": "eq40"}),
        ("csosm-aik-printed-eq40", {"law": "csosm-aik", "Kd": 200.0, **table1, "form": "printed",
                                    "adaptive_gain": "eq40"}),
    ]  # fmt: skip
    return [
        case("three_link_eq45", f"printed:{label}", controller=table, label=label)
        for label, table in variants
    ]


def fair_controller(law: str, omega: float = FAIR_OMEGA) -> dict[str, Any]:
    """A ``[[controller]]`` table with :func:`~aik_pin.controllers.tuning.matched_gains`."""
    return {"law": law, **matched_gains(law, omega)}


#: Fair-comparison scenarios: experiment file and the uncertainty that replaces its own.
FAIR_SCENARIOS: dict[str, tuple[str, list[dict[str, Any]] | None]] = {
    "three-link nominal": ("three_link_eq45", []),
    "three-link eq. (45) at 2 s": ("three_link_eq45", None),
    "three-link links 0.75 m at 0.2 s (plant)": ("three_link_length_step_plant", None),
    "three-link links 0.75 m at 0.2 s (controller)": ("three_link_length_step_controller", None),
    "anthropomorphic eq. (50) at 4 s": ("anthropomorphic_eq50", None),
    "two-link sinusoidal links (plant)": ("two_link_sinusoid_on_circle", None),
}


def fair_cases() -> list[Case]:
    """Every law at matched poles, in every fair-comparison scenario."""
    return [
        case(
            exp,
            f"fair:{scenario}:{law}",
            controller=fair_controller(law),
            uncertainty=unc,
            label=law,
        )
        for scenario, (exp, unc) in FAIR_SCENARIOS.items()
        for law in FAIR_LAWS
    ]


class Sweep(NamedTuple):
    """One robustness sweep: the sizes tried, the ``[[uncertainty]]`` table of a size, and
    what the size is (the figure's x label)."""

    sizes: tuple[float, ...]
    table: Callable[[float], dict[str, Any]]
    xlabel: str


#: Robustness sweeps on the three-link arm at matched gains, by panel title.
SWEEPS: dict[str, Sweep] = {
    "Controller's link lengths scaled from t = 0": Sweep(
        (0.5, 0.67, 0.8, 1.0, 1.25, 1.5, 2.0),
        lambda f: {"kind": "link-scale", "factor": f, "target": "controller"},
        "scale factor of the controller's links",
    ),
    "Jacobian offset of eq. (45) from t = 2 s, scaled": Sweep(
        (0.0, 0.5, 1.0, 1.5, 2.0),
        lambda k: {"kind": "jacobian-offset", "builtin": "paper-eq45", "at": 2.0, "scale": k},
        "scale of the offset (1: as printed)",
    ),
}
SWEEP_DT = 1e-3


def sweep_cases() -> list[Case]:
    """Every law at matched poles for each size of each sweep."""
    out = []
    for title, sweep in SWEEPS.items():
        for size in sweep.sizes:
            for law in FAIR_LAWS:
                out.append(
                    case(
                        "three_link_eq45",
                        f"sweep:{title}:{size}:{law}",
                        controller=fair_controller(law),
                        uncertainty=[sweep.table(size)],
                        simulation={"dt": SWEEP_DT},
                        label=law,
                    )
                )
    return out

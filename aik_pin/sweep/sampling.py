"""Sampling a ``[sweep]`` table into one experiment per run.

Run ``r`` of a sweep with seed ``S`` draws its values from
``numpy.random.default_rng(SeedSequence([S, r]))``, one draw per non-grid distribution in
file order, and takes grid point ``r // runs`` of the full-factorial grid (last grid key
fastest). An uncertainty of kind ``random`` gets the seed
``SeedSequence([S, r, i]).generate_state(1)[0]`` (``i``: its index). So a run's sample
depends only on the file, ``S`` and ``r``, never on which worker draws it or in what order.
"""

from __future__ import annotations

import hashlib
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import AikPinError, InvalidExperiment
from ..experiment import Experiment, experiment_from_data
from ..experiment.imports import import_modules
from ..experiment.loader import parse_toml
from ..experiment.sweep_table import Distribution, SweepSpec, set_value, split_sweep
from ..files import read_text
from ..model.tasks import get_task
from ..sim.metrics import SWEEP_METRICS

#: Most runs a sweep may have. Its table is held in memory while it runs (about 4 KB per
#: run and controller, :data:`aik_pin.sweep.table.CELL_MEMORY`), so the cap is about 8 GB
#: with two laws; :func:`aik_pin.sweep.table.check_size` refuses less on a smaller machine.
MAX_RUNS = 1_000_000
#: Runs whose experiment :func:`load_plan` builds before any run (about 10 ms each).
PRECHECK_RUNS = 16


@dataclass(frozen=True)
class SweepPlan:
    """A sweep file, parsed: everything a worker needs to run any of its runs.

    A plan is small and plain (the file's text and path), so it travels to worker
    processes and to Dask workers as it is; they import the file's ``imports``
    (:meth:`import_modules`) and parse it again.

    Attributes:
        text: The TOML text.
        source: The file's path (relative URDF paths resolve against its folder).
        spec: Its checked ``[sweep]`` table.
        imports: The modules of the file's ``imports`` key.
        folder: The file's folder as an absolute path, put first on ``sys.path`` while
            those modules are imported (a worker's current folder may be another).
    """

    text: str
    source: str
    spec: SweepSpec
    imports: tuple[str, ...] = ()
    folder: str = ""

    @classmethod
    def from_text(cls, text: str, source: str) -> SweepPlan:
        """Parse a sweep file's text (``source``: its path)."""
        nominal = experiment_from_data(parse_toml(text, source), Path(source))
        spec = nominal.sweep
        if spec is None:
            raise InvalidExperiment(
                f"{source}: no [sweep] table (runs = N, seed = S); run it with aik-pin run"
            )
        if spec.total > MAX_RUNS:
            grid = f" ({spec.runs:,} per grid point)" if spec.grid else ""
            raise InvalidExperiment(
                f"{source}: [sweep] asks for {spec.total:,} runs{grid}; at most {MAX_RUNS:,} "
                "are allowed: split the sweep or lower runs"
            )
        return cls(text, source, spec, nominal.imports, str(Path(source).parent.absolute()))

    def import_modules(self) -> None:
        """Import the file's ``imports`` in this process (a worker's first step).

        Raises:
            InvalidExperiment: A module fails to import.
        """
        import_modules(self.imports, self.folder or None, self.source)

    @property
    def nominal(self) -> Experiment:
        """The nominal case (every distribution at its nominal value)."""
        self.import_modules()
        return experiment_from_data(tomllib.loads(self.text), Path(self.source))

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the file's text: which file a table of runs came from."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    def sample(self, index: int) -> dict[str, float | int]:
        """The sampled values of run ``index``, by column (see the module docstring)."""
        return draw(self.spec, index)

    def experiment(self, index: int) -> Experiment:
        """The experiment of run ``index``: the file with its sampled values (the file's
        ``imports`` are imported first, from :attr:`folder`)."""
        self.import_modules()
        data, _ = split_sweep(tomllib.loads(self.text), self.source)
        for column, value in draw(self.spec, index).items():
            set_value(data, _path(column), value)
        return experiment_from_data(data, Path(self.source))

    def checked_experiment(self, index: int) -> Experiment:
        """:meth:`experiment`, with a refusal naming the run and its sample."""
        try:
            return self.experiment(index)
        except AikPinError as exc:
            raise type(exc)(
                f"{self.source}: run {index} ({_shown(self.sample(index))}): {exc}"
            ) from None

    def columns(self) -> tuple[str, ...]:
        """Columns of ``runs.csv``, in order (the metric names use the task's axes)."""
        nominal = self.nominal
        axes = get_task(nominal.robot.task).axes
        metrics = [f"{m}_{a}" for m in SWEEP_METRICS for a in axes]
        outcome = ("success", "within_limits", *metrics, "chattering", "wall_s")
        return ("run", "label", "law", *self.spec.columns, *outcome)


def load_plan(path: str | os.PathLike[str]) -> SweepPlan:
    """Read a sweep file; check it, its size and the first runs' samples before any run.

    The ``[sweep]`` table is checked once. Each run's experiment is built when the run
    runs (:func:`aik_pin.sweep.runs.run_batch`), so a plan of a million runs is ready at
    once; the first :data:`PRECHECK_RUNS` are built here, so a distribution that the
    experiment refuses in most draws is refused before any work. A later run whose sample
    is refused stops the sweep with that run's index; the finished runs are kept.

    Raises:
        InvalidExperiment: A missing file, a file without ``[sweep]``, a bad key, bad
            distribution parameters, more than :data:`MAX_RUNS` runs, or one of the first
            runs whose sample the experiment refuses (a negative gain drawn from a normal
            distribution, say), named by its index.
    """
    source = Path(path)
    text = read_text(source, "experiment file", error=InvalidExperiment)
    plan = SweepPlan.from_text(text, str(source))
    for index in range(min(plan.spec.total, PRECHECK_RUNS)):
        plan.checked_experiment(index)
    return plan


def draw(spec: SweepSpec, index: int) -> dict[str, float | int]:
    """The values of run ``index`` of ``spec``, by column, in :attr:`SweepSpec.columns` order."""
    if not 0 <= index < spec.total:
        raise InvalidExperiment(f"run index {index} outside 0..{spec.total - 1}")
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, index]))
    grid = spec.grid
    point = np.unravel_index(index // spec.runs, [len(d.values) for d in grid]) if grid else ()
    chosen = {d.column: d.values[int(k)] for d, k in zip(grid, point, strict=True)}
    out: dict[str, float | int] = {}
    for dist in spec.distributions:
        out[dist.column] = chosen[dist.column] if dist.kind == "grid" else _one(dist, rng)
    for i in spec.random_seeds:
        sequence = np.random.SeedSequence([spec.seed, index, i])
        out[f"uncertainty.{i}.seed"] = int(sequence.generate_state(1)[0])
    return out


def _one(dist: Distribution, rng: np.random.Generator) -> float:
    if dist.kind == "uniform":
        return float(rng.uniform(dist.values[0], dist.values[1]))
    if dist.kind == "normal":
        return float(rng.normal(dist.values[0], dist.values[1]))
    return dist.values[int(rng.integers(len(dist.values)))]


def _path(column: str) -> tuple[str | int, ...]:
    return tuple(int(p) if p.isdigit() else p for p in column.split("."))


def _shown(sample: dict[str, float | int]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in sample.items()) or "no sampled values"

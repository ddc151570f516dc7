"""``aik_pin.run_sweep()``: a sweep file into ``DIR/runs.csv``, ``summary.json``, ``sweep.png``.

``sweep.png`` needs the ``plot`` extra and ``scheduler`` the ``dask`` extra; both are
checked before any run, so a sweep never stops at its end for want of a package.
"""

from __future__ import annotations

import json
import numbers
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from ..errors import InvalidInput
from ..extras import require
from ..model.tasks import get_task
from .engines import DaskEngine, Engine, LocalEngine, batches
from .figure import FEATURE as FIGURE_FEATURE
from .figure import sweep_plot_by_unit
from .progress import Progress
from .sampling import load_plan
from .scheduler import FEATURE as DASK_FEATURE
from .scheduler import parse_address
from .summary import controller_values, summarize, unit_groups
from .table import RunTable, atomic_write


@dataclass(frozen=True)
class SweepOutcome:
    """What a finished sweep wrote.

    Attributes:
        directory: The output folder.
        summary: The content of ``summary.json``.
        total: Runs in the sweep.
        resumed: Runs that were already in the table when this call started.
        failed: Rows (run, controller) with ``success = false``.
    """

    directory: Path
    summary: dict[str, Any]
    total: int
    resumed: int
    failed: int

    @property
    def success(self) -> bool:
        """Whether every run of every controller succeeded."""
        return self.failed == 0


def run_sweep(
    file: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: TextIO | None = sys.stderr,
) -> SweepOutcome:
    """Run every run of a sweep file, resuming what ``out`` already holds.

    Args:
        file: An experiment file with a ``[sweep]`` table (``examples/README.md``).
        out: The output folder: ``runs.csv`` (one row per run and controller),
            ``summary.json``, ``sweep.png`` and the manifest ``sweep.json``.
        workers: Local processes (default: one per core); not with ``scheduler``.
        scheduler: A ``dask.distributed`` scheduler address, e.g. ``tcp://10.0.0.1:8786``.
        force: Replace a folder that holds another file's or seed's sweep.
        progress: Where the progress bar goes; ``None`` for none.

    Returns:
        The outcome; its ``summary`` is what ``summary.json`` holds.

    Raises:
        InvalidExperiment: A bad file, distribution or sample (before any run).
        InvalidInput: A bad ``workers``, an unreachable scheduler, or an ``out`` that holds
            another sweep (:class:`~aik_pin.sweep.table.SweepDirError`).
        MissingExtra: matplotlib (the ``plot`` extra) or, with ``scheduler``, distributed
            (the ``dask`` extra) is not installed (before any run).
    """
    if scheduler is not None and workers is not None:
        raise InvalidInput("--workers sets the local pool; a --scheduler's cluster has its own")
    if scheduler is not None:
        parse_address(scheduler)  # a malformed address is refused before any work
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1
    ):
        raise InvalidInput(f"expected workers as an integer >= 1 (or None), got {workers!r}")
    require("matplotlib", "plot", FIGURE_FEATURE)
    if scheduler is not None:
        require("distributed", "dask", DASK_FEATURE)
    plan = load_plan(file)
    nominal = plan.nominal
    task = get_task(nominal.robot.task)
    laws = {c.label: c.law for c in nominal.controllers}
    total = plan.spec.total
    engine: Engine = DaskEngine(scheduler) if scheduler is not None else LocalEngine(workers)
    try:
        with RunTable(out, plan, force=force) as table:
            resumed = len(table.finished)
            if progress is not None and table.previous_pid is not None:
                progress.write(
                    f"sweep {nominal.name}: taking over {out} from a sweep (pid "
                    f"{table.previous_pid}) that did not finish\n"
                )
            pending = [i for i in range(total) if i not in table.finished]
            bar = Progress(nominal.name, total, resumed, stream=progress)
            if progress is not None and resumed:
                progress.write(
                    f"sweep {nominal.name}: {resumed} of {total} runs already in {out}\n"
                )

            def done(batch: tuple[int, ...], rows: list[dict[str, Any]]) -> None:
                table.append(rows)
                bar.update(len(batch))

            if pending:
                engine.run(plan, batches(plan, pending, engine.workers), done)
            rows = table.finish()
    finally:
        if isinstance(engine, DaskEngine):
            engine.close()
    directory = Path(out)
    summary = {
        "experiment": nominal.name,
        "file": plan.source,
        "seed": plan.spec.seed,
        "runs": total,
        **summarize(rows, task.axes, laws=laws, units=task.units),
    }
    atomic_write(directory / "summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")
    sweep_plot_by_unit(
        {u: controller_values(rows, a) for u, a in unit_groups(task.axes, task.units).items()},
        laws,
        directory / "sweep.png",
        title=f"{nominal.name}: {total} runs",
    )
    failed = sum(row["success"] != "true" for row in rows)
    return SweepOutcome(directory, summary, total, resumed, failed)

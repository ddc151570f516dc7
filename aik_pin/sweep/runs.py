"""One batch of a sweep's runs, in whatever process runs it: samples in, table rows out.

This is the task both engines ship to their workers. It needs only the plan (the file's
text, and the modules of its ``imports`` with the folder to find them in) and run indices,
and returns plain rows, so a Dask worker needs nothing but aik_pin and those modules.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from ..errors import AikPinError
from ..experiment import run_experiment
from ..sim.metrics import SWEEP_METRICS
from .sampling import SweepPlan

Row = dict[str, Any]


def run_batch(plan: SweepPlan, indices: Sequence[int]) -> list[Row]:
    """Run each run of ``indices``: every ``[[controller]]`` of the file, in file order.

    Args:
        plan: The sweep.
        indices: Run indices, each in ``0 .. plan.spec.total - 1``.

    Returns:
        One row per (run, controller): ``run``, ``label``, ``law``, the sampled values,
        ``success``, ``within_limits`` (``None`` for an arm without joint limits),
        ``IAE_<axis>``, ``ISE_<axis>``, ``ITAE_<axis>``, ``max_abs_<axis>`` (paper eq. (46)
        and the largest error), the same after the transient (``IAE_after_<axis>``,
        ``ISE_after_<axis>``, ``max_abs_after_<axis>``, ``band_entry_<axis>``,
        ``max_abs_band_<axis>``: :func:`aik_pin.sim.metrics.after_transient`),
        ``chattering`` [1/s^3 times the unit of qddot] and ``wall_s`` (the run's wall time [s]).

    Raises:
        InvalidExperiment: A module of the file's ``imports`` fails to import here.
        AikPinError: A run the experiment refuses at run time, named by its index.
    """
    plan.import_modules()  # the laws the file's imports register, before any run
    rows: list[Row] = []
    for index in indices:
        sample = plan.sample(index)
        exp = plan.checked_experiment(index)  # built here, when the run runs
        try:
            done: list[float] = [time.perf_counter()]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # the row reports the outcome
                results = run_experiment(exp, progress=_clock(done))
        except AikPinError as exc:
            raise type(exc)(f"run {index}: {exc}") from None
        for i, result in enumerate(results):
            row: Row = {"run": index, "label": result.label, "law": result.law, **sample}
            row["success"] = bool(result.success)
            row["within_limits"] = result.within_limits  # None: the arm has no joint limits
            for metric in SWEEP_METRICS:
                for axis, value in zip(result.axes, result.metrics[metric], strict=True):
                    row[f"{metric}_{axis}"] = float(value)
            row["chattering"] = float(result.metrics["chattering"])
            row["wall_s"] = done[i + 1] - done[i]
            rows.append(row)
    return rows


def _clock(times: list[float]) -> Callable[[str], None]:
    """A progress callback that appends the time each controller's run ends."""
    return lambda _: times.append(time.perf_counter())

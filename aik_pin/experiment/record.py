"""The JSON record of an experiment run (``aik-pin run --json``): enough to rerun it.

One object: the experiment's name, file and tables (``robot``, ``trajectory``,
``simulation`` with ``dt`` and ``duration`` in seconds, ``uncertainty``), the units, and
one summary per controller (:meth:`~aik_pin.sim.results.TrackingResult.summary`: the gains
it ran with, success, metrics with their units, among them ``unreachable``, the fraction of
samples beyond the arm's reach). ``success`` is true when every run succeeded; ``reached``
when no run had a sample beyond reach (``aik-pin run`` exits 3 unless both hold).

A multi-task experiment (``[[task]]`` tables, :func:`task_experiment_record`) has the same
top-level keys but ``frame``, ``task`` and ``axes``; each controller's record has a
``tasks`` list, one entry per task: ``name``, ``kind``, ``priority``, ``axes``, ``units``,
``weight``, ``metrics`` (:attr:`aik_pin.ik.TaskSamples.metrics`, in the task's units) and
``metric_units``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..ik import TaskRun, TaskSamples
from ..sim.limits_report import summary as limits_summary
from ..sim.metrics import metric_units, unreachable_fraction
from ..sim.results import TrackingResult, jsonable
from .loader import Experiment, build_controller

FORMAT = "aik_pin.run/1"


def _fields(spec: Any) -> dict[str, Any]:
    """A parsed table (a dataclass of plain values and read-only mappings) as JSON data."""
    return jsonable({f.name: getattr(spec, f.name) for f in dataclasses.fields(spec)})  # type: ignore[no-any-return]


def experiment_record(
    exp: Experiment, results: Sequence[TrackingResult], q0: np.ndarray | None = None
) -> dict[str, Any]:
    """The JSON-ready record of ``exp`` run as ``results``.

    Args:
        exp: The parsed experiment.
        results: One result per controller, in file order.
        q0: The start configuration used [rad, m] (``[simulation] q0`` or the neutral one).
    """
    sim = _fields(exp.simulation)
    if q0 is not None:
        sim["q0"] = np.asarray(q0, dtype=float).tolist()
    first = results[0] if results else None
    record = {
        "format": FORMAT,
        "experiment": exp.name,
        "description": exp.description,
        "source": str(exp.source) if exp.source is not None else None,
        "robot": _fields(exp.robot),
        "arm": first.arm if first else None,
        "frame": first.frame if first else None,
        "task": first.task if first else exp.robot.task,
        "axes": list(first.axes) if first else [],
        "units": {
            "axes": list(first.units) if first else [],
            "time": "s",
            "dt": "s",
            "duration": "s",
            "joints": "rad (revolute), m (prismatic)",
        },
        "trajectory": jsonable(exp.trajectory),
        "simulation": sim,
        "uncertainty": jsonable(first.uncertainty) if first else [],
        "success": all(r.success for r in results),
        "reached": all(unreachable_fraction(r) == 0.0 for r in results),
        "controllers": [r.summary() for r in results],
    }
    return jsonable(record)  # type: ignore[no-any-return]  # non-finite numbers as null


def task_experiment_record(
    exp: Experiment, runs: Sequence[TaskRun], q0: np.ndarray | None = None
) -> dict[str, Any]:
    """The JSON-ready record of a multi-task ``exp`` run as ``runs`` (one per controller).

    Args:
        exp: The parsed experiment (with ``[[task]]`` tables).
        runs: One run per controller, in file order.
        q0: The start configuration used [rad, m].
    """
    sim = _fields(exp.simulation)
    if q0 is not None:
        sim["q0"] = np.asarray(q0, dtype=float).tolist()
    robot = _fields(exp.robot)
    for key in ("frame", "task"):  # each task names its own
        robot.pop(key, None)
    offsets = {t.name: t.jacobian_offset.record() for t in exp.tasks if t.jacobian_offset}
    record = {
        "format": FORMAT,
        "experiment": exp.name,
        "description": exp.description,
        "source": str(exp.source) if exp.source is not None else None,
        "robot": robot,
        "arm": runs[0].arm if runs else None,
        "units": {
            "time": "s",
            "dt": "s",
            "duration": "s",
            "joints": "rad (revolute), m (prismatic)",
        },
        "tables": {
            "task": [jsonable(t.table) for t in exp.tasks],
            "limit": [jsonable(t.table) for t in exp.limit_tables],
            "collision": None if exp.collision is None else _fields(exp.collision),
            "obstacle": [o.record() for o in exp.obstacles],
        },
        "simulation": sim,
        "uncertainty": [u.record() for u in exp.uncertainty],
        "success": all(r.success for r in runs),
        "reached": True,  # no reach test on multi-task runs
        "controllers": [
            _run_summary(r, spec.table, offsets)
            for r, spec in zip(runs, exp.controllers, strict=True)
        ],
    }
    return jsonable(record)  # type: ignore[no-any-return]  # non-finite numbers as null


def _run_summary(run: TaskRun, table: Any, offsets: dict[str, Any]) -> dict[str, Any]:
    """One controller's multi-task record: what ran, how it ended, and its tasks."""
    options = build_controller(table).options()
    return {
        "law": run.law,
        "label": run.label,
        "arm": run.arm,
        "integrator": run.integrator,
        "dt": run.dt,
        "t_end": float(run.t[-1]) if run.t.size else 0.0,
        "gains": options.get("gains", {}),
        "options": options,
        "success": run.success,
        "message": run.message,
        "steps_limited": int(np.sum(run.limited)),
        "limits": limits_summary(run.limit_report),
        "collision": collision_summary(run.collision_report),
        "tasks": [_task_entry(s, offsets.get(s.name)) for s in run.tasks],
    }


def collision_summary(report: dict[str, Any]) -> dict[str, Any]:
    """``{"free", "min_distance", "pair", "time", "margin", "relaxed_steps", "pairs"}`` of a
    run's collision report (distances [m], time [s]; ``None`` when no pair came near)."""
    keys = ("free", "min_distance", "pair", "time", "margin", "relaxed_steps", "pairs")
    out = {key: report.get(key) for key in keys}
    out["free"] = bool(report.get("free", True))
    out["relaxed_steps"] = int(report.get("relaxed_steps") or 0)
    out["pairs"] = list(report.get("pairs") or [])
    return out


def _task_entry(samples: TaskSamples, offset: Any) -> dict[str, Any]:
    entry = {
        "name": samples.name,
        "kind": samples.kind,
        "priority": samples.priority,
        "axes": list(samples.axes),
        "units": list(samples.units),
        "weight": samples.record.get("weight"),
        "metrics": {k: np.asarray(v).tolist() for k, v in samples.metrics.items()},
        "metric_units": metric_units(samples.units),
    }
    if offset is not None:
        entry["jacobian_offset"] = offset
    return entry

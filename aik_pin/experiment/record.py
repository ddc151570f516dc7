"""The JSON record of an experiment run (``aik-pin run --json``): enough to rerun it.

One object: the experiment's name, file and tables (``robot``, ``trajectory``,
``simulation`` with ``dt`` and ``duration`` in seconds, ``uncertainty``), the units, and
one summary per controller (:meth:`~aik_pin.sim.results.TrackingResult.summary`: the gains
it ran with, success, metrics with their units, among them ``unreachable``, the fraction of
samples beyond the arm's reach). ``success`` is true when every run succeeded; ``reached``
when no run had a sample beyond reach (``aik-pin run`` exits 3 unless both hold).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..sim.metrics import unreachable_fraction
from ..sim.results import TrackingResult, jsonable
from .loader import Experiment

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

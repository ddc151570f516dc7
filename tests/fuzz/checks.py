"""What one fuzz input must do: end in an ``AikPinError`` or a valid, finite run.

:func:`check_urdf` loads a mutated URDF with :func:`aik_pin.load_arm` and, if it loads,
evaluates the kinematics and runs a short CLIK track; :func:`check_toml` loads a mutated
experiment file and runs it briefly. Each returns ``(outcome, detail)``. Pinocchio's raw
parser, to learn which inputs crash it, is in :mod:`fuzz.raw`.
"""

from __future__ import annotations

import math
import tempfile
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

import aik_pin
from aik_pin.errors import AikPinError

Outcome = tuple[str, str]
TRACK_DURATION = 0.05  # [s]
TRACK_DT = 0.01  # [s]
TOML_STEPS = 50


def _guard(run: Callable[[], str]) -> Outcome:
    """Run ``run`` and name what happened; ``run`` returns ``"ok"`` or a failure note."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            note = run()
    except AikPinError as exc:
        return f"aikpin:{type(exc).__name__}", str(exc)[:200]
    except Exception as exc:  # noqa: BLE001 - the point is to catch everything else
        return f"error:{type(exc).__name__}", str(exc)[:200]
    return ("ok", "") if note == "ok" else ("nan", note)


def _finite_result(result: aik_pin.TrackingResult) -> str:
    for name in ("t", "q", "qdot", "qddot", "x", "x_d", "xdot", "error", "damping_factor"):
        if not np.all(np.isfinite(getattr(result, name))):
            return f"non-finite {name} in the tracking result"
    for name, arr in result.states.items():
        if not np.all(np.isfinite(arr)):
            return f"non-finite state {name}"
    if not all(math.isfinite(v) for v in _metric_values(result.metrics)):
        return "non-finite metric"
    return "ok"


def _metric_values(metrics: Any) -> list[float]:
    if isinstance(metrics, Mapping):
        return [v for m in metrics.values() for v in _metric_values(m)]
    if isinstance(metrics, (list, tuple, np.ndarray)):
        return [float(v) for v in np.ravel(metrics)]
    return [float(metrics)]


def short_track(arm: aik_pin.Arm) -> str:
    """Kinematics at two configurations and a 0.05 s CLIK run around the start pose."""
    q0 = arm.neutral()
    q1 = aik_pin.model.robots.random_configurations(arm, 1, seed=3)[0]
    for q in (q0, q1):
        jac, drift = arm.jacobian_and_drift(q, np.ones(arm.nv))
        if not (np.all(np.isfinite(arm.task_pose(q))) and np.all(np.isfinite(jac))):
            return "non-finite kinematics"
        if not np.all(np.isfinite(drift)):
            return "non-finite drift"
    x0 = arm.task_pose(q0)
    circle = aik_pin.trajectories.Circle(
        tuple(x0 - [0.01, 0.0, 0.0]), 0.01, 2.0, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    )
    result = aik_pin.track(
        arm, circle, aik_pin.CLIK(10.0), q0=q0, duration=TRACK_DURATION, dt=TRACK_DT
    )
    return _finite_result(result)


def _as_urdf_argument(payload: bytes, folder: str) -> str | Path:
    """The payload as an XML string when it is text starting with '<', else as a file."""
    try:
        text = payload.decode("utf-8")
    except UnicodeDecodeError:
        text = ""
    if text.lstrip().startswith("<"):
        return text
    path = Path(folder) / "case.urdf"
    path.write_bytes(payload)
    return path


def check_urdf(payload: bytes, frame: str) -> Outcome:
    """Load a URDF with :func:`aik_pin.load_arm`; if it loads, run :func:`short_track`."""
    with tempfile.TemporaryDirectory(prefix="aik_pin_case_") as folder:
        source = _as_urdf_argument(payload, folder)
        return _guard(lambda: short_track(aik_pin.load_arm(source, frame, "position")))


def check_toml(payload: bytes, frame: str = "") -> Outcome:
    """Load an experiment file and run it for :data:`TRACK_DURATION` seconds."""
    from aik_pin import experiment  # written alongside; imported only when TOML is fuzzed

    with tempfile.TemporaryDirectory(prefix="aik_pin_case_") as folder:
        path = Path(folder) / "case.toml"
        path.write_bytes(payload)

        def run() -> str:
            exp = experiment.load_experiment(path)
            # a short run: at most TOML_STEPS steps; a tiny dt is kept to exercise it
            duration = min(TRACK_DURATION, TOML_STEPS * exp.simulation.dt)
            results = experiment.run_experiment(experiment.with_simulation(exp, duration=duration))
            for result in results:
                note = _finite_result(result)
                if note != "ok":
                    return note
            return "ok"

        return _guard(run)


def _calls(name: str) -> Callable[[bytes, str], Outcome]:
    """A check of :mod:`fuzz.calls`, imported when first used."""

    def check(payload: bytes, frame: str) -> Outcome:
        from . import calls

        return getattr(calls, name)(payload, frame)  # type: ignore[no-any-return]

    return check


CHECKS: dict[str, Callable[[bytes, str], Outcome]] = {
    "load_arm": check_urdf,
    "toml": check_toml,
    "result": _calls("check_result"),
    "trajectory": _calls("check_trajectory"),
    "tracker": _calls("check_tracker"),
}

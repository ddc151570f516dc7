"""Record one live law into an ordinary result file (``aik-pin view --result`` plays it)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ResultFileError
from ..model.limits import JointLimits
from ..sim.limits_report import result_fields
from ..sim.metrics import tracking_metrics
from ..sim.results import TrackingResult
from ..sim.simulate import unreachable_mask
from ..sim.tracker import Command, Tracker

if TYPE_CHECKING:
    from .loop import Lane

#: Longest recording [s of simulated time]; the samples stop there (the run goes on).
MAX_SECONDS = 300.0


class Recording:
    """The ticks of one tracker from the moment recording starts.

    Args:
        tracker: The recorded law's tracker (its desired signals and states are read).
        dt: The tick period [s].
    """

    def __init__(self, tracker: Tracker, dt: float):
        self.tracker, self.dt = tracker, dt
        self.limit = int(MAX_SECONDS / dt) + 1
        self.rows: dict[str, list[np.ndarray]] = {
            k: [] for k in ("q", "qdot", "qddot", "x", "x_d", "xdot_d", "error")
        }
        self.t: list[float] = []
        self.damping: list[float] = []
        self.states: dict[str, list[np.ndarray]] = {n: [] for n in tracker.controller.state_names}

    @property
    def samples(self) -> int:
        """Ticks recorded so far."""
        return len(self.t)

    def add(self, cmd: Command, q: np.ndarray, qdot: np.ndarray) -> None:
        """One tick: its command and the measured ``q`` (nq,), ``qdot`` (nv,) it saw."""
        if len(self.t) >= self.limit:
            return
        m = cmd.x.size
        rows = self.rows
        self.t.append(cmd.t)
        for key, value in (("q", q), ("qdot", qdot), ("qddot", cmd.qddot), ("x", cmd.x)):
            rows[key].append(np.array(value, dtype=float))
        rows["x_d"].append(cmd.x_d)
        rows["xdot_d"].append(self.tracker.desired.at(cmd.t)[m : 2 * m].copy())
        rows["error"].append(cmd.error)
        self.damping.append(cmd.damping_factor)
        for name, value in self.tracker.states().items():
            self.states[name].append(value)

    def result(self, label: str, plant: dict[str, Any]) -> TrackingResult:
        """The recording as a :class:`TrackingResult` (time from 0 at the first tick)."""
        tracker = self.tracker
        arm = tracker.measured_arm
        t = np.array(self.t) - self.t[0]
        arrays = {k: np.array(v) for k, v in self.rows.items()}
        xdot = np.array(
            [arm.task_state(q, v)[1] for q, v in zip(arrays["q"], arrays["qdot"], strict=True)]
        )
        unreachable = unreachable_mask(arm, arrays["x_d"])
        limits = tracker.joint_limits
        return TrackingResult(
            t=t,
            q=arrays["q"],
            qdot=arrays["qdot"],
            qddot=arrays["qddot"],
            x=arrays["x"],
            x_d=arrays["x_d"],
            xdot=xdot,
            xdot_d=arrays["xdot_d"],
            error=arrays["error"],
            damping_factor=np.array(self.damping),
            unreachable=unreachable,
            states={k: np.array(v) for k, v in self.states.items()},
            axes=arm.task.axes,
            units=arm.task.units,
            joint_names=arm.joint_names,
            law=tracker.controller.law,
            options=tracker.controller.options(),
            uncertainty=tuple(b.record for b in tracker.bound),
            integrator=plant.get("integrator", plant.get("engine", "kinematic")),
            dt=self.dt,
            success=True,
            message=f"recorded live, {t[-1]:.3f} s of a dragged target",
            metrics=tracking_metrics(t, arrays["error"], arrays["qddot"], unreachable),
            arm=arm.name,
            frame=arm.frame,
            task=arm.task.name,
            label=label,
            plant=plant,
            **result_fields(
                limits or JointLimits.from_model(arm.model),
                arrays["q"],
                arrays["qdot"],
                enforced=limits is not None,
            ),
        )

    def save(self, folder: str, stem: str, lane: Lane) -> Path:
        """Write ``FOLDER/STEM_N.npz`` and ``.json`` (the first free ``N``); returns the
        ``.npz`` path.

        Raises:
            ResultFileError: The folder or a file cannot be written.
        """
        out = Path(folder)
        if not out.is_dir():
            raise ResultFileError(f"expected a folder for recordings, got {str(out)!r}")
        n = 1
        while (out / f"{stem}_{n}.npz").exists():
            n += 1
        result = self.result(lane.label, lane.plant.record())
        npz, _ = result.save(out / f"{stem}_{n}")
        return npz

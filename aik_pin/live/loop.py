"""The live control loop: one :class:`~aik_pin.Tracker` per shown law, paced to real time.

The loop runs on its own thread at the experiment's ``dt``. Each law is a :class:`Lane`:
its tracker on a :class:`~aik_pin.trajectories.Stream` (the dragged target, through the
stream's jerk-limited filter), its plant and its joint state. The page never touches a
tracker: it puts requests on a queue that the loop drains between ticks, and reads the
latest :class:`Snapshot`, which the loop publishes under a lock.

Pacing: simulated time follows the wall clock. When the ticks fall behind by more than
:data:`MAX_LAG` seconds (the machine cannot keep real time) the loop drops the backlog
instead of catching up, so simulated time runs slower than the clock; the real-time factor
(simulated seconds per wall second, over the last second) is published and shown.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..controllers.base import Controller
from ..controllers.tuning import matched_controller
from ..errors import AikPinError, InvalidExperiment
from ..experiment.loader import Experiment, build_controller
from ..experiment.plant import build_plant
from ..model.arm import Arm
from ..model.limits import JointLimits
from ..sim.plant import KinematicPlant, Plant
from ..sim.tracker import Command, Tracker
from ..trajectories import Stream
from ..uncertainty import Uncertainty
from .recording import Recording

#: Largest backlog of simulated time the loop catches up [s]; beyond it the loop slows.
MAX_LAG = 0.5
#: Task-space limits of the target's filter: (linear, angular) [m/s, rad/s and up].
STREAM_LIMITS = {"max_velocity": (0.5, 1.5), "max_acceleration": (4.0, 12.0)}
STREAM_JERK = (80.0, 240.0)


def stream_for(start: np.ndarray) -> Stream:
    """The filter of a dragged target starting at the task pose ``start`` (3 or 6)."""
    pose = start.size == 6

    def pick(pair: tuple[float, float]) -> Any:
        return pair if pose else pair[0]

    return Stream(
        start,
        max_velocity=pick(STREAM_LIMITS["max_velocity"]),
        max_acceleration=pick(STREAM_LIMITS["max_acceleration"]),
        max_jerk=pick(STREAM_JERK),
    )


def send_target(tracker: Tracker, target: np.ndarray) -> None:
    """``tracker.set_target(target)`` (the stream's filter handles Ruckig's failures on a
    few exact inputs itself).

    Raises:
        InvalidInput: The filter found no profile to the target.
    """
    tracker.set_target(target)


@dataclass
class Lane:
    """One law on the arm: its tracker, plant and joint state."""

    index: int
    label: str
    law: str
    tracker: Tracker
    plant: Plant
    q: np.ndarray
    v: np.ndarray
    command: Command | None = None
    failed: str = ""


@dataclass
class Snapshot:
    """What the page draws: the loop's state at one moment (copies)."""

    t: float
    rtf: float
    paused: bool
    active: int
    target: np.ndarray
    q: dict[int, np.ndarray] = field(default_factory=dict)
    error: dict[int, float] = field(default_factory=dict)
    failed: dict[int, str] = field(default_factory=dict)
    recording: bool = False
    saved: str = ""


class ControlLoop:
    """The laws of an experiment following a streamed target in real time.

    Args:
        exp: A single-task experiment whose task is a position or a pose.
        arm: Its arm.
        q0: The start configuration (nq,).
        joint_limits: Limits to enforce, or ``None``.
        out_dir: Where ``record`` writes its result files.

    Raises:
        InvalidExperiment: A task other than a position or a pose.
    """

    def __init__(
        self,
        exp: Experiment,
        arm: Arm,
        q0: np.ndarray,
        joint_limits: JointLimits | None = None,
        out_dir: str = ".",
    ):
        if arm.task.dim not in (3, 6) or arm.task.name not in ("position", "pose"):
            raise InvalidExperiment(
                f"{exp.name}: aik-pin live drags a position or pose target; the task "
                f"{arm.task.name!r} has {arm.task.dim} coordinates"
            )
        self.exp, self.arm, self.q0 = exp, arm, q0.copy()
        self.dt = float(exp.simulation.dt)
        self.joint_limits = joint_limits
        self.out_dir = out_dir
        self.labels = [spec.label for spec in exp.controllers]
        self.laws = [spec.law for spec in exp.controllers]
        self.uncertainty: list[Uncertainty] = list(exp.uncertainty)
        self.enabled = [True] * len(self.uncertainty)
        self.bandwidth: float | None = None
        self.start_pose = arm.task_pose(q0)
        self.target = self.start_pose.copy()
        self.active = 0
        self.ghosts: set[int] = set()
        self.lanes: dict[int, Lane] = {}
        self.t = 0.0
        self.ticks = 0
        self.paused = False
        self.rtf = 1.0
        self.recording: Recording | None = None
        self.saved = ""
        self._requests: queue.Queue[tuple[str, Any]] = queue.Queue()
        self._lock = threading.Lock()
        self._snapshot: Snapshot | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.lanes[0] = self._lane(0, q0, np.zeros(arm.nv))
        self._publish()

    # ------------------------------------------------------------------ requests
    def request(self, kind: str, value: Any = None) -> None:
        """Ask the loop for a change between two ticks (thread-safe).

        Kinds: ``target`` (a task pose), ``law`` (an index), ``ghost`` (``(index, on)``),
        ``uncertainty`` (``(index, on)``), ``bandwidth`` (a number, or ``None`` for the
        file's gains), ``pause`` (bool), ``reset``, ``record`` (bool).
        """
        self._requests.put((kind, value))

    def snapshot(self) -> Snapshot:
        """The latest published state."""
        with self._lock:
            assert self._snapshot is not None
            return self._snapshot

    def _apply(self, kind: str, value: Any) -> None:
        if kind == "target":
            self.target = np.asarray(value, dtype=float).copy()
            for lane in self.lanes.values():
                send_target(lane.tracker, self.target)
        elif kind == "law":
            self._finish_recording()
            index = int(value)
            if index not in self.lanes:
                lead = self.lanes[self.active]
                self.lanes[index] = self._lane(index, lead.q, lead.v)
            self.active = index
            self._prune()
        elif kind == "ghost":
            index, on = value
            if on:
                self.ghosts.add(int(index))
                if index not in self.lanes:
                    lead = self.lanes[self.active]
                    self.lanes[index] = self._lane(index, lead.q, lead.v)
            else:
                self.ghosts.discard(int(index))
                self._prune()
        elif kind in ("uncertainty", "bandwidth"):
            self._finish_recording()
            if kind == "uncertainty":
                self.enabled[int(value[0])] = bool(value[1])
            else:
                self.bandwidth = None if value is None else float(value)
            self.lanes = {i: self._lane(i, lane.q, lane.v) for i, lane in self.lanes.items()}
        elif kind == "pause":
            self.paused = bool(value)
        elif kind == "reset":
            self._finish_recording()
            self.target = self.start_pose.copy()
            self.lanes = {i: self._lane(i, self.q0, np.zeros(self.arm.nv)) for i in self.lanes}
        elif kind == "record":
            if value and self.recording is None:
                self.recording = Recording(self.lanes[self.active].tracker, self.dt)
            elif not value:
                self._finish_recording()

    def _prune(self) -> None:
        keep = {self.active} | self.ghosts
        self.lanes = {i: lane for i, lane in self.lanes.items() if i in keep}

    def _finish_recording(self) -> None:
        recording, self.recording = self.recording, None
        if recording is None or recording.samples == 0:
            return
        lane = self.lanes[self.active]
        stem = f"{self.exp.name}_live_{lane.label}"
        try:
            self.saved = str(recording.save(self.out_dir, stem, lane))
        except AikPinError as exc:
            self.saved = f"not saved: {exc}"

    # ------------------------------------------------------------------ lanes
    def controller(self, index: int) -> Controller:
        """A fresh controller of law ``index``: the file's gains, or matched at the chosen
        bandwidth."""
        spec = self.exp.controllers[index]
        if self.bandwidth is not None:
            return matched_controller(spec.law, self.bandwidth)
        return build_controller(spec, where=f"[[controller]] #{index + 1} ({spec.law})")

    def _lane(self, index: int, q: np.ndarray, v: np.ndarray) -> Lane:
        uncertainty = [u for u, on in zip(self.uncertainty, self.enabled, strict=True) if on]
        stream = stream_for(self.arm.task_pose(q))
        tracker = Tracker(
            self.arm,
            stream,
            self.controller(index),
            uncertainty=uncertainty,
            q_rest=self.exp.simulation.q_rest,
            period=self.dt,
            joint_limits=self.joint_limits,
        )
        tracker.reset(q, v, self.t)
        send_target(tracker, self.target)
        plant = build_plant(self.exp.plant) or KinematicPlant()
        plant.reset(tracker.measured_arm, q.copy(), v.copy())
        label, law = self.labels[index], self.laws[index]
        return Lane(index, label, law, tracker, plant, q.copy(), v.copy())

    # ------------------------------------------------------------------ ticks
    def tick(self) -> None:
        """One control tick of every lane at ``t + dt``."""
        t = self.t + self.dt
        for lane in self.lanes.values():
            if lane.failed:
                continue
            q, v = lane.q, lane.v
            try:
                cmd = lane.tracker.step(t, q, v)
                q_next, v_next = lane.plant.advance(cmd, self.dt)
            except Exception as exc:  # noqa: BLE001 - one law stops, the page stays up
                lane.failed = " ".join(str(exc).split())
                continue
            lane.q, lane.v = np.array(q_next, dtype=float), np.array(v_next, dtype=float)
            lane.command = cmd
            if self.recording is not None and lane.index == self.active:
                self.recording.add(cmd, q, v)
        self.t = t
        self.ticks += 1

    def run(self, stop: threading.Event | None = None) -> None:
        """Tick in real time until :meth:`stop` (or ``stop`` is set)."""
        halt = stop or self._stop
        wall0, sim0 = time.perf_counter(), self.t
        window: list[tuple[float, float]] = [(wall0, self.t)]
        last_publish = 0.0
        while not halt.is_set() and not self._stop.is_set():
            self._drain()
            now = time.perf_counter()
            if self.paused:
                time.sleep(0.01)
                wall0, sim0 = time.perf_counter(), self.t
                window = [(wall0, self.t)]
                self.rtf = 0.0
                self._publish()
                continue
            due = sim0 + (now - wall0)
            if due - self.t > MAX_LAG:  # behind: drop the backlog, simulated time slows
                sim0 = self.t + MAX_LAG - (now - wall0)
                due = self.t + MAX_LAG
            while self.t + self.dt <= due + 1e-12:
                self.tick()
                if time.perf_counter() - now > 0.02:
                    break  # let requests and the page in
            window.append((time.perf_counter(), self.t))
            while len(window) > 2 and window[-1][0] - window[0][0] > 1.0:
                window.pop(0)
            span = window[-1][0] - window[0][0]
            if span > 0.2:
                self.rtf = (window[-1][1] - window[0][1]) / span
            if now - last_publish >= 0.01:
                self._publish()
                last_publish = now
            wait = sim0 + (time.perf_counter() - wall0)
            ahead = self.t + self.dt - wait
            if ahead > 0:
                time.sleep(min(ahead, 0.005))

    def _drain(self) -> None:
        while True:
            try:
                kind, value = self._requests.get_nowait()
            except queue.Empty:
                return
            try:
                self._apply(kind, value)
            except Exception as exc:  # noqa: BLE001 - shown on the page, the loop goes on
                lane = self.lanes.get(self.active)
                if lane is not None:
                    lane.failed = " ".join(str(exc).split())

    def _publish(self) -> None:
        snap = Snapshot(
            t=self.t,
            rtf=self.rtf,
            paused=self.paused,
            active=self.active,
            target=self.target.copy(),
            q={i: lane.q.copy() for i, lane in self.lanes.items()},
            error={
                i: math.nan if lane.command is None else float(np.linalg.norm(lane.command.error))
                for i, lane in self.lanes.items()
            },
            failed={i: lane.failed for i, lane in self.lanes.items() if lane.failed},
            recording=self.recording is not None,
            saved=self.saved,
        )
        with self._lock:
            self._snapshot = snap

    # ------------------------------------------------------------------ thread
    def start(self) -> None:
        """Run :meth:`run` on a daemon thread."""
        self._thread = threading.Thread(target=self.run, name="aik-pin-live-loop", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the thread (a recording in progress is saved) and wait for it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
        self._finish_recording()

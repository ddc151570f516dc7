"""A multi-task run (:class:`aik_pin.TaskRun`) as the playback scene reads a result.

The scene plays :class:`~aik_pin.TrackingResult`-shaped records: times, joint positions,
the desired and traced end-effector positions, the joints at a bound, the law and label.
:class:`TaskRunView` gives those of a :class:`~aik_pin.TaskRun`, with the path of its
*drawn task*: the first frame task with position rows (x, y, z in world axes; a task
``relative_to`` another frame is not drawn). A run without one plays its arm with no path.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInput
from ..ik.loop import TaskRun, TaskSamples
from ..model.arm import Arm
from ..model.tasks import get_task

#: Position axes of a frame task, in world axes.
POSITION_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class TaskRunView:
    """What the scene reads of one :class:`~aik_pin.TaskRun`.

    Attributes:
        run: The run shown.
        drawn: The drawn task's samples, or ``None`` (no frame task with position rows).
        frame: The drawn task's frame, or ``""``.
    """

    run: TaskRun
    drawn: TaskSamples | None
    frame: str

    #: The scene's task name: the path is drawn from world positions.
    task = "position"

    @property
    def uncertainty(self) -> tuple[dict[str, Any], ...]:
        """None: no uncertainty onset is drawn for a multi-task run."""
        return ()

    @property
    def t(self) -> np.ndarray:
        """Sample times [s], shape (N,)."""
        return self.run.t

    @property
    def q(self) -> np.ndarray:
        """Joint positions, shape (N, nq)."""
        return self.run.q

    @property
    def dt(self) -> float:
        """Control step [s]."""
        return self.run.dt

    @property
    def steps(self) -> int:
        """Number of samples."""
        return int(self.run.t.size)

    @property
    def at_bound(self) -> np.ndarray | None:
        """True where a joint sat at a bound, shape (N, nv), or ``None``."""
        return self.run.at_bound

    @property
    def law(self) -> str:
        return self.run.law

    @property
    def label(self) -> str:
        return self.run.label

    @property
    def arm(self) -> str:
        """The arm's name (:func:`~aik_pin.viewer.arm_for` rebuilds it from it)."""
        return self.run.arm

    @property
    def has_path(self) -> bool:
        """Whether a task's path is drawn."""
        return self.drawn is not None

    @property
    def x(self) -> np.ndarray:
        """The drawn task's measured positions [m], shape (N, k): its position columns."""
        return self._positions(None if self.drawn is None else self.drawn.x)

    @property
    def x_d(self) -> np.ndarray:
        """The drawn task's desired positions [m], shape (N, k): its position columns."""
        return self._positions(None if self.drawn is None else self.drawn.x_d)

    @property
    def rows(self) -> tuple[int, ...]:
        """The world axes (0 x, 1 y, 2 z) of the columns of :attr:`x` and :attr:`x_d`."""
        if self.drawn is None:
            return ()
        return tuple(POSITION_AXES.index(a) for a in self.drawn.axes if a in POSITION_AXES)

    def _positions(self, samples: np.ndarray | None) -> np.ndarray:
        if samples is None or self.drawn is None:
            return np.zeros((self.steps, 0))
        columns = [k for k, a in enumerate(self.drawn.axes) if a in POSITION_AXES]
        return np.asarray(samples, dtype=float)[:, columns]

    def fit(self, arm: Arm) -> Arm:
        """``arm`` with the drawn task's frame as its end effector and a position task
        (``arm`` itself when nothing is drawn).

        Raises:
            InvalidInput: The run's joints do not fit the arm, or the frame is not the arm's.
        """
        if not isinstance(arm, Arm):
            raise InvalidInput(f"expected an aik_pin.Arm, got {type(arm).__name__}")
        if self.run.q.ndim != 2 or self.run.q.shape[1] != arm.nq:
            raise InvalidInput(
                f"expected a run with nq = {arm.nq} for arm {arm.name!r}, got q of shape "
                f"{self.run.q.shape} (run {self.label!r} on arm {self.arm!r})"
            )
        if not self.frame or (self.frame == arm.frame and arm.task.name == self.task):
            return arm
        if not arm.model.existFrame(self.frame):
            raise InvalidInput(
                f"expected arm {arm.name!r} to have the frame {self.frame!r} of the run "
                f"{self.label!r}; it has not"
            )
        position = get_task(self.task)
        return dataclasses.replace(arm, frame=self.frame, task=position)  # the whole model


def drawn_task(run: TaskRun) -> TaskSamples | None:
    """The run's first frame task with position rows in world axes, or ``None``."""
    for samples in run.tasks:
        record = samples.record
        if not record.get("frame") or record.get("relative_to") is not None:
            continue
        if any(a in POSITION_AXES for a in samples.axes):
            return samples
    return None


def view_of(run: TaskRun) -> TaskRunView:
    """The run as the scene reads it.

    Raises:
        InvalidInput: A run without samples.
    """
    if run.t.size == 0 or run.q.ndim != 2 or run.q.shape[0] != run.t.size:
        raise InvalidInput(
            f"expected a run with samples, got t of shape {run.t.shape} and q of shape "
            f"{run.q.shape}"
        )
    drawn = drawn_task(run)
    frame = "" if drawn is None else str(drawn.record["frame"])
    return TaskRunView(run, drawn, frame)

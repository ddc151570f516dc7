"""Tasks of the multi-task solve (:func:`aik_pin.solve`, multi-task :func:`aik_pin.track`).

- :mod:`aik_pin.tasks.base` — :class:`KinematicTask`, the interface of every task.
- :mod:`aik_pin.tasks.frame` — :class:`FrameTask` (position, orientation or pose of a
  frame, or of a frame relative to another), :class:`RotationAboutAxis`.
- :mod:`aik_pin.tasks.joints` — :class:`PostureTask`, :class:`JointTask`.
- :mod:`aik_pin.tasks.com` — :class:`ComTask`.

:data:`TASK_KINDS` maps each ``kind`` of an experiment's ``[[task]]`` table to its class;
:func:`register_task` adds a user's (read at call time, like the laws' registry).
"""

from __future__ import annotations

from ..errors import InvalidInput
from .base import KinematicTask, Targets
from .com import ComTask
from .frame import FrameTask, OrientationTrajectory, RotationAboutAxis
from .joints import JointTask, PostureTask

#: ``[[task]] kind`` -> class. The three frame kinds build a :class:`FrameTask`.
TASK_KINDS: dict[str, type[KinematicTask]] = {
    "position": FrameTask,
    "orientation": FrameTask,
    "pose": FrameTask,
    "posture": PostureTask,
    "joint": JointTask,
    "com": ComTask,
}


def register_task(cls: type[KinematicTask]) -> type[KinematicTask]:
    """Make a task class known to experiment files under its ``kind`` (a class decorator).

    Raises:
        InvalidInput: Not a :class:`KinematicTask` subclass, or no ``kind``.
    """
    if not (isinstance(cls, type) and issubclass(cls, KinematicTask)) or not cls.kind:
        raise InvalidInput(f"expected a KinematicTask subclass with a kind, got {cls!r}")
    TASK_KINDS[cls.kind] = cls
    return cls


__all__ = [
    "TASK_KINDS",
    "ComTask",
    "FrameTask",
    "JointTask",
    "KinematicTask",
    "OrientationTrajectory",
    "PostureTask",
    "RotationAboutAxis",
    "Targets",
    "register_task",
]

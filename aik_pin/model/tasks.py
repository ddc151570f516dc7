"""Task-space maps: which part of the end-effector pose a law controls.

A task picks rows of the frame Jacobian expressed in ``LOCAL_WORLD_ALIGNED`` (origin at the
frame, axes of the world), whose 6-vector twist is ``[v_x, v_y, v_z, w_x, w_y, w_z]``.

- ``planar``: ``(x, y, phi)`` with ``phi`` the continuous (unwrapped) angle about world z.
- ``planar-position``: ``(x, y)``.
- ``position``: ``(x, y, z)``.
- ``pose``: ``(x, y, z, r_x, r_y, r_z)``. The orientation coordinates are a rotation vector;
  the orientation error is the log map ``log3(R_d R^T)`` in the world frame, and the task
  velocity of the orientation rows is the world angular velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import UnknownName, names_list


@dataclass(frozen=True)
class Task:
    """A task-space map.

    Attributes:
        name: Task name, one of :data:`TASK_NAMES`.
        rows: Rows of the 6-row ``LOCAL_WORLD_ALIGNED`` frame Jacobian that the task uses.
        axes: Name of each task coordinate, e.g. ``("x", "y", "phi")``.
        units: Unit of each task coordinate, e.g. ``("m", "m", "rad")``.
    """

    name: str
    rows: tuple[int, ...]
    axes: tuple[str, ...]
    units: tuple[str, ...]

    @property
    def dim(self) -> int:
        """Number of task coordinates ``m``."""
        return len(self.rows)

    @property
    def has_log_orientation(self) -> bool:
        """True when orientation errors need the SO(3) log map (the ``pose`` task)."""
        return self.name == "pose"

    def pose(self, oMf: pin.SE3, phi_previous: float | None = None) -> np.ndarray:
        """Task coordinates of a frame placement.

        Args:
            oMf: Placement of the end-effector frame in the world.
            phi_previous: For ``planar``, the previous angle [rad]; the new angle is
                unwrapped to lie within pi of it. ``None`` gives the wrapped angle.

        Returns:
            Task coordinates, shape (m,).
        """
        p = oMf.translation
        if self.name == "planar":
            rot = oMf.rotation
            phi = math.atan2(rot[1, 0], rot[0, 0])
            if phi_previous is not None:
                phi = unwrap_angle(phi, phi_previous)
            return np.array([p[0], p[1], phi])
        if self.name == "planar-position":
            return np.array([p[0], p[1]])
        if self.name == "position":
            return np.array(p, dtype=float)
        return np.concatenate([p, pin.log3(oMf.rotation)])

    def error(self, x_d: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Task error ``e = x_d - x``, with the log map for orientations of ``pose``.

        Args:
            x_d: Desired task coordinates, shape (m,).
            x: Measured task coordinates, shape (m,).

        Returns:
            Error, shape (m,). For ``pose`` the last three entries are
            ``log3(exp3(r_d) exp3(r)^T)`` [rad], expressed in the world frame.
        """
        if not self.has_log_orientation:
            return x_d - x
        rot_err = pin.exp3(x_d[3:]) @ pin.exp3(x[3:]).T
        return np.concatenate([x_d[:3] - x[:3], pin.log3(rot_err)])


def unwrap_angle(phi: float, phi_previous: float) -> float:
    """Return ``phi + 2 pi k`` closest to ``phi_previous`` [rad]."""
    return phi_previous + math.remainder(phi - phi_previous, 2.0 * math.pi)


_TASKS = {
    "planar": Task("planar", (0, 1, 5), ("x", "y", "phi"), ("m", "m", "rad")),
    "planar-position": Task("planar-position", (0, 1), ("x", "y"), ("m", "m")),
    "position": Task("position", (0, 1, 2), ("x", "y", "z"), ("m", "m", "m")),
    "pose": Task(
        "pose", (0, 1, 2, 3, 4, 5), ("x", "y", "z", "rx", "ry", "rz"), ("m",) * 3 + ("rad",) * 3
    ),
}

TASK_NAMES: tuple[str, ...] = tuple(_TASKS)


def get_task(task: str | Task) -> Task:
    """Look up a task by name (a :class:`Task` passes through).

    Raises:
        UnknownName: The name is not one of :data:`TASK_NAMES`.
    """
    if isinstance(task, Task):
        return task
    try:
        return _TASKS[task]
    except (KeyError, TypeError):
        raise UnknownName(
            f"unknown task {task!r}; expected one of: {names_list(list(TASK_NAMES))}"
        ) from None

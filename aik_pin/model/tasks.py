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
from typing import ClassVar

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, UnknownName, names_list
from ..trajectories import Trajectory, declared_axes


@dataclass(frozen=True)
class Task:
    """A task-space map: which rows of the frame Jacobian, and how to read the pose.

    Subclass it for a new task: set the rows, axes and units, and give :meth:`pose` (and
    :meth:`error` when the error is not ``x_d - x``). Nothing else in aik_pin switches on
    a task's name.

    Attributes:
        name: Task name, e.g. ``"planar"``.
        rows: Rows of the 6-row ``LOCAL_WORLD_ALIGNED`` frame Jacobian that the task uses.
        axes: Name of each task coordinate, e.g. ``("x", "y", "phi")``.
        units: Unit of each task coordinate, e.g. ``("m", "m", "rad")``.
    """

    name: str
    rows: tuple[int, ...]
    axes: tuple[str, ...]
    units: tuple[str, ...]

    #: True when the error is the plain difference ``x_d - x`` (the step loop then forms it
    #: in the same subtraction as the velocity error).
    linear_error: ClassVar[bool] = True
    #: True when :meth:`pose` unwraps angles against the previous coordinates.
    unwrapped: ClassVar[bool] = False

    def __post_init__(self) -> None:
        rows = tuple(self.rows)
        contiguous = rows == tuple(range(rows[0], rows[0] + len(rows))) if rows else False
        index = slice(rows[0], rows[0] + len(rows)) if contiguous else np.array(rows)
        object.__setattr__(self, "_index", index)

    @property
    def dim(self) -> int:
        """Number of task coordinates ``m``."""
        return len(self.rows)

    @property
    def row_index(self) -> slice | np.ndarray:
        """The task's rows of a 6-row array: a slice when contiguous (a cheap view)."""
        return self._index  # type: ignore[attr-defined, no-any-return]

    @property
    def has_log_orientation(self) -> bool:
        """True when the error is not ``x_d - x`` (the ``pose`` task's log map)."""
        return not self.linear_error

    def pose(self, oMf: pin.SE3, previous: np.ndarray | float | None = None) -> np.ndarray:
        """Task coordinates of a frame placement, shape (m,).

        Args:
            oMf: Placement of the end-effector frame in the world.
            previous: The previous task coordinates (or, for ``planar``, the previous angle
                [rad]), for tasks whose coordinates are unwrapped; ``None`` gives the
                wrapped value.

        The base class reads the translation rows; a task with rotation rows overrides it.
        """
        return np.array(oMf.translation[self.row_index], dtype=float)

    def pose_into(self, oMf: pin.SE3, out: np.ndarray, previous: np.ndarray) -> None:
        """:meth:`pose` written into ``out`` (shape (m,)), for the step loops."""
        np.copyto(out, oMf.translation[self.row_index])

    def error(self, x_d: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Task error ``e = x_d - x``, shape (m,)."""
        return x_d - x

    def describe_axes(self) -> str:
        """``"x [m], y [m], phi [rad]"``."""
        return ", ".join(f"{a} [{u}]" for a, u in zip(self.axes, self.units, strict=True))

    def check_trajectory(self, trajectory: Trajectory) -> None:
        """Refuse a trajectory of another dimension, or one whose declared axes or units
        (:func:`aik_pin.trajectories.declared_axes`) are not this task's; coordinates it
        does not declare are accepted.

        Raises:
            InvalidInput: The message names the trajectory's axes and the task's.
        """
        dim = getattr(trajectory, "dim", None)
        if dim != self.dim:
            raise InvalidInput(
                f"expected a trajectory of dimension {self.dim} for the task {self.name!r} "
                f"({self.describe_axes()}), got {dim}"
            )
        axes, units = declared_axes(trajectory)
        given = ", ".join(f"{a or '?'} [{u or '?'}]" for a, u in zip(axes, units, strict=True))
        for i, (a, u) in enumerate(zip(axes, units, strict=True)):
            if (a is not None and a != self.axes[i]) or (u is not None and u != self.units[i]):
                raise InvalidInput(
                    f"the trajectory's axes ({given}) are not the axes of the task "
                    f"{self.name!r} ({self.describe_axes()}): coordinate {i + 1} is "
                    f"{a or '?'} [{u or '?'}] where the task has {self.axes[i]} [{self.units[i]}]"
                )


@dataclass(frozen=True)
class PlanarTask(Task):
    """``(x, y, phi)``: ``phi`` is the continuous (unwrapped) angle about world z."""

    unwrapped: ClassVar[bool] = True

    def pose(self, oMf: pin.SE3, previous: np.ndarray | float | None = None) -> np.ndarray:
        p, rot = oMf.translation, oMf.rotation
        phi = math.atan2(rot[1, 0], rot[0, 0])
        if previous is not None:
            last = previous[2] if isinstance(previous, np.ndarray) else previous
            phi = unwrap_angle(phi, float(last))
        return np.array([p[0], p[1], phi])

    def pose_into(self, oMf: pin.SE3, out: np.ndarray, previous: np.ndarray) -> None:
        p, rot = oMf.translation, oMf.rotation
        out[0], out[1] = p[0], p[1]
        out[2] = unwrap_angle(math.atan2(rot[1, 0], rot[0, 0]), previous[2])


@dataclass(frozen=True)
class PoseTask(Task):
    """``(x, y, z, r_x, r_y, r_z)``: a rotation vector, with the SO(3) log-map error."""

    linear_error: ClassVar[bool] = False

    def pose(self, oMf: pin.SE3, previous: np.ndarray | float | None = None) -> np.ndarray:
        return np.concatenate([oMf.translation, pin.log3(oMf.rotation)])

    def pose_into(self, oMf: pin.SE3, out: np.ndarray, previous: np.ndarray) -> None:
        out[:3], out[3:] = oMf.translation, pin.log3(oMf.rotation)

    def error(self, x_d: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Position difference, then ``log3(exp3(r_d) exp3(r)^T)`` [rad] in the world frame."""
        rot_err = pin.exp3(x_d[3:]) @ pin.exp3(x[3:]).T
        return np.concatenate([x_d[:3] - x[:3], pin.log3(rot_err)])


def remainder(x: float, y: float) -> float:
    """``x - n y`` with ``n`` the integer nearest ``x / y`` (ties to even), for ``y > 0``:
    :func:`math.remainder`'s exact value from exact ``fmod`` steps (numba has no
    ``math.remainder``). Shared with the compiled step."""
    r = float(np.fmod(x, 2.0 * y))
    if r > y:
        r -= 2.0 * y
    elif r < -y:
        r += 2.0 * y
    if r > 0.5 * y:
        r -= y
    elif r < -0.5 * y:
        r += y
    return math.copysign(0.0, x) if r == 0.0 else r


def unwrap_angle(phi: float, phi_previous: float) -> float:
    """Return ``phi + 2 pi k`` closest to ``phi_previous`` [rad]. Shared with the compiled
    step."""
    return phi_previous + remainder(phi - phi_previous, 2.0 * math.pi)


def builtin_measurement(task: Task) -> bool:
    """Whether :func:`measurement_into` reads ``task``'s pose: a :class:`Task` of
    translation rows, or a :class:`PlanarTask` ``(x, y, phi)``. Another task map reads its
    own (:meth:`Task.pose_into`)."""
    if type(task) is Task:
        return all(0 <= r < 3 for r in task.rows)
    return type(task) is PlanarTask and tuple(task.rows) == (0, 1, 5)


def measurement_into(
    placement: np.ndarray,
    jacobian: np.ndarray,
    jacobian_dot: np.ndarray,
    v: np.ndarray,
    rows: np.ndarray,
    drift: bool,
    previous: np.ndarray,
    commit: bool,
    out: np.ndarray,
    jac: np.ndarray,
    jac_dot: np.ndarray,
) -> None:
    """The task's measurement from Pinocchio's frame quantities in ``LOCAL_WORLD_ALIGNED``
    (a :func:`builtin_measurement` task): ``out = [x, J v, Jdot v]``, shape (3m,).

    Row ``r < 3`` of the pose is the translation ``placement[r, 3]`` [m]; row 5 the angle
    about world z [rad], unwrapped against ``previous`` (:func:`unwrap_angle`). Shared with
    the compiled step (numba-compatible).

    Args:
        placement: The frame's 4x4 homogeneous placement in the world.
        jacobian, jacobian_dot: The 6xnv frame Jacobian and its time variation.
        v: Joint velocity, shape (nv,).
        rows: The task's rows, shape (m,) (integers, or floats holding them).
        drift: Whether ``Jdot v`` is formed (order 2); else ``out[2m:]`` is left alone.
        previous: Unwrapping reference, shape (m,); set to ``x`` when ``commit``.
        commit: Whether ``previous`` moves (a task with angles, not an RK4 inner stage).
        jac, jac_dot: The task's rows of ``jacobian`` and ``jacobian_dot``, shape (m, nv),
            written (``jac_dot`` only with ``drift``).
    """
    m = rows.size
    for i in range(m):
        r = int(rows[i])
        jac[i, :] = jacobian[r]
        if r < 3:
            out[i] = placement[r, 3]
        else:
            phi = math.atan2(placement[1, 0], placement[0, 0])
            out[i] = unwrap_angle(phi, previous[i])
        if commit:
            previous[i] = out[i]
    np.dot(jac, v, out[m : 2 * m])
    if drift:
        for i in range(m):
            jac_dot[i, :] = jacobian_dot[int(rows[i])]
        np.dot(jac_dot, v, out[2 * m : 3 * m])


_TASKS: dict[str, Task] = {
    "planar": PlanarTask("planar", (0, 1, 5), ("x", "y", "phi"), ("m", "m", "rad")),
    "planar-position": Task("planar-position", (0, 1), ("x", "y"), ("m", "m")),
    "position": Task("position", (0, 1, 2), ("x", "y", "z"), ("m", "m", "m")),
    "pose": PoseTask(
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

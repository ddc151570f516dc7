"""Shared parts of the planned motions: points, limits, Ruckig, and pose halves.

Ruckig computes time-optimal, jerk-limited profiles between two full states (position,
velocity, acceleration) of several coordinates in closed form, in microseconds, with the
coordinates synchronised to arrive together. That one calculation serves both an offline
path through waypoints (one profile per section) and an online filter (a new profile from
the current state whenever a target arrives), so aik_pin uses it for both; it comes with
the ``motion`` extra.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pinocchio import exp3

from ..checks import finite_vector, number_array
from ..errors import InvalidInput
from ..extras import require

POSITION_AXES = ("x", "y", "z")
POSE_AXES = ("x", "y", "z", "rx", "ry", "rz")
POSE_UNITS = ("m", "m", "m", "rad", "rad", "rad")


def ruckig_module() -> Any:
    """The ``ruckig`` module, or :class:`~aik_pin.errors.MissingExtra` (``motion``)."""
    return require("ruckig", "motion", "a jerk-limited motion (waypoints, streamed targets)")


def as_rotation(value: Any, what: str) -> np.ndarray:
    """A 3x3 rotation matrix from a matrix or a rotation vector [rad].

    Raises:
        InvalidInput: Neither, or not a proper rotation.
    """
    arr = number_array(value, what)
    if arr.shape == (3,):
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(f"expected {what} to be finite, got {arr.tolist()}")
        return exp3(arr)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
        raise InvalidInput(f"expected {what} as a 3x3 rotation matrix or a rotation vector")
    if not np.allclose(arr.T @ arr, np.eye(3), atol=1e-8) or np.linalg.det(arr) < 0:
        raise InvalidInput(f"{what} is not a rotation matrix")
    return arr


def as_pose(value: Any, what: str) -> tuple[np.ndarray, np.ndarray | None]:
    """``(position (3,), rotation (3, 3) or None)`` from a 3-vector, a 6-vector ``[p, log3
    R]`` or a pair ``(p, R)``."""
    if type(value) is np.ndarray and value.shape == (3,) and value.dtype == np.float64:
        if np.isfinite(value).all():  # the common streamed target: no conversion
            return value.copy(), None
    if isinstance(value, (tuple, list)) and len(value) == 2:
        return finite_vector(value[0], f"{what} position", 3), as_rotation(value[1], what)
    arr = finite_vector(value, what)
    if arr.size == 3:
        return arr, None
    if arr.size == 6:
        return arr[:3].copy(), as_rotation(arr[3:], f"{what} rotation vector")
    raise InvalidInput(
        f"expected {what} as a position (3 numbers), a pose [x, y, z, rx, ry, rz] or a pair "
        f"(position, rotation), got {arr.size} numbers"
    )


def limits_of(value: Any, what: str, pose: bool) -> np.ndarray:
    """Per-coordinate limits, shape (3,) or (6,) for a pose: one number for all, two
    ``(linear, angular)`` for a pose, or one per coordinate; each > 0."""
    size = 6 if pose else 3
    arr = finite_vector(value, what)
    if arr.size == 1:
        arr = np.full(size, arr[0])
    elif arr.size == 2 and pose:
        arr = np.repeat(arr, 3)
    if arr.size != size or not np.all(arr > 0):
        shapes = "one number, (linear, angular) or 6" if pose else "one number or 3"
        raise InvalidInput(f"expected {what} as {shapes} positive numbers, got {value!r}")
    return arr


class PositionPart:
    """The position rows of a pose motion, for ``FrameTask(..., position=...)``."""

    dim = 3
    axes = POSITION_AXES
    units = ("m", "m", "m")

    def __init__(self, pose_motion: Any):
        self.pose_motion = pose_motion

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, v, a = self.pose_motion.sample(t)
        return x[:, :3], v[:, :3], a[:, :3]

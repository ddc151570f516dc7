"""``Obstacle``: a rigid shape in the world, fixed or moving along a trajectory.

Shapes and their ``size`` [m]:

- ``sphere``: ``radius`` (one number);
- ``box``: ``[x, y, z]``, the full edge lengths;
- ``capsule``, ``cylinder``: ``[radius, length]`` (the length along the shape's local z,
  a capsule's caps not counted);
- ``mesh``: a ``mesh`` file (STL, OBJ, DAE: what coal's loader reads) and ``size`` as its
  scale ``[sx, sy, sz]`` (one number scales all three); the distance is computed to the
  mesh's convex hull.

``position`` [m] is the shape's centre in the world and ``orientation`` its rotation (a 3x3
matrix, identity by default). A moving obstacle takes ``trajectory``: an
:class:`aik_pin.trajectories.Trajectory` of dimension 3 whose samples are the centre
[m] and its velocity [m/s] at a time [s] (``position`` is then only its start, read back
from the trajectory).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import coal
import numpy as np

from ..errors import InvalidInput

SHAPES = ("sphere", "box", "capsule", "cylinder", "mesh")


def _numbers(value: Any, what: str) -> np.ndarray:
    """A finite float array from ``value``, or InvalidInput."""
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInput(f"expected {what} as numbers, got {value!r}") from None
    if isinstance(value, (bool, str)) or not np.all(np.isfinite(arr)):
        raise InvalidInput(f"expected {what} as finite numbers, got {value!r}")
    return arr


class Obstacle:
    """A sphere, box, capsule, cylinder or mesh in the world (see the module docstring).

    Args:
        shape: One of :data:`SHAPES`.
        size: The shape's dimensions [m] (a mesh's scale).
        position: The centre in the world [m], shape (3,).
        orientation: Rotation matrix (3, 3); identity by default.
        trajectory: A 3-dimensional trajectory of the centre, or ``None`` (fixed).
        mesh: The mesh file (``shape="mesh"`` only).
        name: Label in reports (``obstacle`` and its index when left out).

    Raises:
        InvalidInput: An unknown shape, a size of the wrong length or not positive, a
            position that is not three finite numbers, an orientation that is not a
            rotation, a trajectory that is not 3-dimensional, or an unreadable mesh.
    """

    def __init__(
        self,
        shape: str,
        size: float | Sequence[float],
        position: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
        orientation: Sequence[Sequence[float]] | np.ndarray | None = None,
        trajectory: Any = None,
        *,
        mesh: str | Path | None = None,
        name: str = "",
    ):
        if not isinstance(shape, str) or shape not in SHAPES:
            raise InvalidInput(
                f"unknown obstacle shape {shape!r}; expected one of: {', '.join(SHAPES)}"
            )
        self.shape = shape
        sizes = _numbers(size, f"the {shape}'s size [m]")
        wanted = {"sphere": (1,), "box": (3,), "capsule": (2,), "cylinder": (2,), "mesh": (1, 3)}
        if sizes.size not in wanted[shape]:
            form = {
                "sphere": "a radius",
                "box": "[x, y, z]",
                "capsule": "[radius, length]",
                "cylinder": "[radius, length]",
                "mesh": "a scale or [sx, sy, sz]",
            }[shape]
            raise InvalidInput(f"expected the {shape}'s size as {form} [m], got {size!r}")
        if not np.all(sizes > 0.0):
            raise InvalidInput(f"expected the {shape}'s size > 0 [m], got {size!r}")
        self.size = sizes
        pos = _numbers(position, "the obstacle's position [m]")
        if pos.size != 3:
            raise InvalidInput(
                f"expected the obstacle's position as [x, y, z] [m], got {position!r}"
            )
        rot = np.eye(3) if orientation is None else _numbers(orientation, "the orientation")
        if rot.size != 9:
            raise InvalidInput(
                f"expected the orientation as a 3x3 rotation matrix, got {orientation!r}"
            )
        rot = rot.reshape(3, 3)
        if not (np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) and np.linalg.det(rot) > 0.0):
            raise InvalidInput("expected the orientation as a rotation matrix (R R^T = I, det 1)")
        self.rotation = rot
        if mesh is not None and shape != "mesh":
            raise InvalidInput(f"mesh= is for shape 'mesh', not {shape!r}")
        self.mesh = None if mesh is None else Path(mesh)
        self.geometry = self._geometry()
        if trajectory is not None:
            if (
                not callable(getattr(trajectory, "sample", None))
                or getattr(trajectory, "dim", 0) != 3
            ):
                raise InvalidInput(
                    "expected the obstacle's trajectory as an aik_pin trajectory of dimension 3 "
                    f"(its centre [m]), got {trajectory!r}"
                )
            x, _, _ = trajectory.sample(np.zeros(1))
            pos = np.asarray(x, dtype=float).reshape(3)
        self.trajectory = trajectory
        self.position = pos
        if not isinstance(name, str):
            raise InvalidInput(f"expected the obstacle's name as a string, got {name!r}")
        self.name = name

    def _geometry(self) -> Any:
        s = self.size
        if self.shape == "sphere":
            geom: Any = coal.Sphere(float(s[0]))
        elif self.shape == "box":
            geom = coal.Box(float(s[0]), float(s[1]), float(s[2]))
        elif self.shape == "capsule":
            geom = coal.Capsule(float(s[0]), float(s[1]))
        elif self.shape == "cylinder":
            geom = coal.Cylinder(float(s[0]), float(s[1]))
        else:
            if self.mesh is None:
                raise InvalidInput("an obstacle of shape 'mesh' needs mesh= (a mesh file)")
            if not self.mesh.is_file():
                raise InvalidInput(f"mesh file {str(self.mesh)!r} not found")
            scale = np.full(3, s[0]) if s.size == 1 else s
            try:
                bvh = coal.MeshLoader().load(str(self.mesh), np.asarray(scale, dtype=float))
                bvh.buildConvexRepresentation(False)
                geom = bvh.convex
            except Exception as exc:  # noqa: BLE001 - assimp's errors come as RuntimeError or worse
                raise InvalidInput(f"cannot read mesh {str(self.mesh)!r}: {exc}") from None
        geom.computeLocalAABB()
        return geom

    @property
    def moving(self) -> bool:
        """Whether the obstacle follows a trajectory."""
        return self.trajectory is not None

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Centre [m] and velocity [m/s] at time ``t`` [s]."""
        if self.trajectory is None:
            return self.position, np.zeros(3)
        x, xdot, _ = self.trajectory.sample(np.array([float(t)]))
        return np.asarray(x, dtype=float).reshape(3), np.asarray(xdot, dtype=float).reshape(3)

    def bounding_radius(self) -> float:
        """Radius of a sphere about the centre that holds the shape [m]."""
        s = self.size
        if self.shape == "sphere":
            return float(s[0])
        if self.shape == "box":
            return 0.5 * float(np.linalg.norm(s))
        if self.shape == "capsule":
            return float(s[0] + 0.5 * s[1])
        if self.shape == "cylinder":
            return float(math.hypot(s[0], 0.5 * s[1]))
        center = np.asarray(self.geometry.aabb_center, dtype=float)
        return float(np.linalg.norm(center) + self.geometry.aabb_radius)

    def record(self) -> dict[str, Any]:
        """The obstacle as plain data (for result files)."""
        out: dict[str, Any] = {
            "name": self.name,
            "shape": self.shape,
            "size": self.size.tolist(),
            "position": self.position.tolist(),
            "orientation": self.rotation.tolist(),
            "moving": self.moving,
        }
        if self.mesh is not None:
            out["mesh"] = str(self.mesh)
        return out

    def __repr__(self) -> str:
        where = "moving" if self.moving else f"at {np.round(self.position, 4).tolist()}"
        return f"Obstacle({self.shape}, size {self.size.tolist()}, {where})"


class Line:
    """A point moving at constant velocity from ``start`` to ``end`` [m] over ``duration``
    [s], then resting at ``end`` (a trajectory of dimension 3 for a moving obstacle).

    Raises:
        InvalidInput: ``start`` or ``end`` not three finite numbers, ``duration <= 0``.
    """

    dim = 3
    axes = ("x", "y", "z")
    units = ("m", "m", "m")

    def __init__(self, start: Sequence[float], end: Sequence[float], duration: float):
        self.start = _numbers(start, "the line's start [m]")
        self.end = _numbers(end, "the line's end [m]")
        if self.start.size != 3 or self.end.size != 3:
            raise InvalidInput("expected the line's start and end as [x, y, z] [m]")
        if (
            isinstance(duration, bool)
            or not isinstance(duration, (int, float))
            or not (math.isfinite(duration) and duration > 0.0)
        ):
            raise InvalidInput(f"expected the line's duration > 0 [s], got {duration!r}")
        self.duration = float(duration)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position [m], velocity [m/s] and acceleration (zero) at times ``t`` [s]."""
        t = np.asarray(t, dtype=float).reshape(-1)
        s = np.clip(t / self.duration, 0.0, 1.0)[:, None]
        x = self.start + s * (self.end - self.start)
        moving = ((t >= 0.0) & (t < self.duration))[:, None]
        v = np.where(moving, (self.end - self.start) / self.duration, 0.0)
        return x, v, np.zeros_like(x)

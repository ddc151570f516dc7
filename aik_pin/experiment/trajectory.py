"""Trajectories of experiment files: presets, circles, circles through the start pose."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import InvalidExperiment, InvalidInput
from ..model.arm import Arm
from ..trajectories import Circle, PoseTrajectory, Sinusoid, Stacked, Trajectory, preset


def plane_basis(
    normal: np.ndarray, u: np.ndarray | None, where: str = "[trajectory] (circle-relative)"
) -> tuple[np.ndarray, np.ndarray]:
    """Unit ``u`` in the plane of ``normal`` and ``v = n x u`` (travel counter-clockwise);
    ``where`` names the table in messages."""
    size = float(np.linalg.norm(normal))
    if size < 1e-12:
        raise InvalidExperiment(f"{where}: expected a non-zero normal, got {normal.tolist()}")
    n = normal / size
    if u is None:
        axis = np.eye(3)[0] if abs(n[0]) < 0.9 else np.eye(3)[1]
        u = axis - (axis @ n) * n
    elif abs(float(u @ n)) > 1e-9 * max(float(np.linalg.norm(u)), 1.0):
        raise InvalidExperiment(f"{where}: expected u perpendicular to normal, got u.n = {u @ n}")
    if np.linalg.norm(u) < 1e-12:
        raise InvalidExperiment(f"{where}: expected a non-zero u")
    u = u / np.linalg.norm(u)
    return u, np.cross(n, u)


def trajectory_from_table(table: Mapping[str, Any], arm: Arm, q0: np.ndarray) -> Trajectory:
    """The desired trajectory of a checked ``[trajectory]`` table for ``arm`` starting at ``q0``.

    ``circle-relative`` puts a circle of the given radius and period through the start
    position: ``center = p(q0) - radius u``, travelling from ``u`` towards ``v = n x u``.
    For the ``planar`` task the angle is ``orientation`` (a sinusoid; its ``offset``
    defaults to the start angle), held at the start angle without one. For the ``pose``
    task the orientation is held at the start orientation.
    """
    task = arm.task.name
    if "builtin" in table:
        traj = preset(table["builtin"])
        if traj.dim != arm.task.dim:
            raise InvalidExperiment(
                f"[trajectory]: preset {table['builtin']!r} has dimension {traj.dim}, the task "
                f"{task!r} of arm {arm.name!r} needs {arm.task.dim}"
            )
        try:
            arm.task.check_trajectory(traj)
        except InvalidInput as exc:
            raise InvalidExperiment(
                f"[trajectory]: preset {table['builtin']!r} does not fit arm {arm.name!r}: {exc}"
            ) from None
        return traj
    start = arm.placement(q0)
    planar = task in ("planar", "planar-position")
    radius, period = float(table["radius"]), float(table["period"])
    if table["type"] == "circle":
        size = len(table["center"])
        defaults = ((1.0, 0.0), (0.0, 1.0)) if size == 2 else ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
        circle = Circle(
            center=tuple(table["center"]),
            radius=radius,
            period=period,
            u=tuple(table.get("u", defaults[0])),
            v=tuple(table.get("v", defaults[1])),
            phase=float(table.get("phase", 0.0)),
        )
    else:
        normal = np.array(table.get("normal", (0.0, 0.0, 1.0)), dtype=float)
        given_u = np.array(table["u"], dtype=float) if "u" in table else None
        if planar:
            if abs(normal[0]) > 1e-12 or abs(normal[1]) > 1e-12:
                raise InvalidExperiment(
                    f"[trajectory] (circle-relative): a planar task needs normal = [0, 0, +-1], "
                    f"got {normal.tolist()}"
                )
            given_u = None if given_u is None else np.append(given_u, 0.0)
        u, v = plane_basis(normal, given_u)
        p0 = np.asarray(start.translation, dtype=float)
        keep = slice(0, 2) if planar else slice(0, 3)
        circle = Circle(
            center=tuple((p0 - radius * u)[keep].tolist()),
            radius=radius,
            period=period,
            u=tuple(u[keep].tolist()),
            v=tuple(v[keep].tolist()),
        )
    if circle.dim != (2 if planar else 3):
        raise InvalidExperiment(
            f"[trajectory]: task {task!r} needs a {2 if planar else 3}-D circle"
        )
    if task == "planar":
        phi0 = float(arm.task_pose(q0)[2])
        profile = dict(table.get("orientation", {}))
        angle = Sinusoid(**{"offset": phi0, **profile, "axis": "phi", "unit": "rad"})
        return Stacked((circle, angle))
    if task == "pose":
        rotation = tuple(tuple(row) for row in np.asarray(start.rotation).tolist())
        return PoseTrajectory(position=circle, rotation0=rotation)
    return circle

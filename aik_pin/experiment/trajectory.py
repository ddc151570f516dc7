"""Trajectories of experiment files: presets, circles, circles through the start pose, and
motions: ``type = "waypoints"`` and ``type = "file"``.

``waypoints`` (:class:`~aik_pin.trajectories.Waypoints`, the ``motion`` extra): ``points``
(positions ``[x, y, z]`` [m], or poses ``[x, y, z, rx, ry, rz]`` with a rotation vector
[rad]), optional ``times`` [s], ``max_velocity``, ``max_acceleration``, ``max_jerk`` (a
number, or a list: per coordinate, or ``[linear, angular]`` for poses) and ``blend`` (0 to
1). ``file`` (:class:`~aik_pin.trajectories.Recorded`): ``path`` (relative to the
experiment file), ``columns`` (the time's name, then 3 or 6 names; ``["t", "x", "y", "z"]``
by default) and ``cutoff`` [Hz] (sample rate / 20 by default). Both are planned or read when
the file is loaded; the table then carries ``used``, the motion's record (section
durations, sample rate, cut-off), which the result's JSON keeps with the table.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import AikPinError, InvalidExperiment, InvalidInput
from ..model.arm import Arm
from ..trajectories import (
    Circle,
    PoseTrajectory,
    Recorded,
    Sinusoid,
    Stacked,
    Trajectory,
    Waypoints,
    preset,
)

MOTION_TYPES = ("waypoints", "file")
MOTION_KEYS = {
    "waypoints": (
        "type",
        "points",
        "times",
        "max_velocity",
        "max_acceleration",
        "max_jerk",
        "blend",
    ),
    "file": ("type", "path", "columns", "cutoff"),
}
LIMIT_KEYS = ("max_velocity", "max_acceleration", "max_jerk")


def parse_motion(
    table: Mapping[str, Any], sizes: tuple[int, ...], where: str, base: Path | None
) -> Mapping[str, Any]:
    """Check a ``waypoints`` or ``file`` table and build its motion once (errors now, not
    at the run); returns a read-only copy with ``path`` made absolute and ``used`` added.

    Args:
        table: The table (its ``type`` is one of :data:`MOTION_TYPES`).
        sizes: The coordinates the task accepts per point (3, or 3 and 6 for a pose).
        where: The table's name in messages.
        base: The experiment file's folder (``path`` is relative to it); ``None``: the
            current folder.

    Raises:
        InvalidExperiment: Unknown or missing keys, wrong types, or the motion's refusal.
    """
    from .schema import as_number, as_numbers, as_string, check_keys

    kind = table["type"]
    where = f"{where} ({kind})"
    check_keys(table, MOTION_KEYS[kind], where)
    out = dict(table)
    if kind == "waypoints":
        for key in ("points", *LIMIT_KEYS):
            if key not in table:
                raise InvalidExperiment(f"{where}: missing key {key!r}")
        points = table["points"]
        if not isinstance(points, list) or len(points) < 2:
            raise InvalidExperiment(f"{where}: expected points as a list of two or more points")
        rows = [as_numbers(p, f"points[{i}]", where) for i, p in enumerate(points)]
        if any(len(r) not in sizes for r in rows) or len({len(r) for r in rows}) != 1:
            shown = " or ".join(str(n) for n in sizes)
            raise InvalidExperiment(f"{where}: expected every point of {shown} numbers")
        for key in LIMIT_KEYS:
            value = table[key]
            if isinstance(value, list):
                as_numbers(value, key, where)
            else:
                as_number(value, key, where, positive=True)
        if "times" in table:
            as_numbers(table["times"], "times", where, len(rows))
        if "blend" in table:
            as_number(table["blend"], "blend", where)
    else:
        if "path" not in table:
            raise InvalidExperiment(f"{where}: missing key 'path' (a .csv or .npz file)")
        path = Path(as_string(table["path"], "path", where))
        if not path.is_absolute():
            path = (base if base is not None else Path.cwd()) / path
        out["path"] = str(path)
        if "columns" in table:
            columns = table["columns"]
            if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns):
                raise InvalidExperiment(f"{where}: expected columns as a list of names")
            if len(columns) - 1 not in sizes:
                shown = " or ".join(str(n + 1) for n in sizes)
                raise InvalidExperiment(
                    f"{where}: expected {shown} columns (the time's name first), got {len(columns)}"
                )
        if "cutoff" in table:
            as_number(table["cutoff"], "cutoff", where, positive=True)
    try:
        motion = motion_from_table(out)
    except AikPinError as exc:
        raise InvalidExperiment(f"{where}: {' '.join(str(exc).split())}") from None
    if motion.dim not in sizes:
        raise InvalidExperiment(
            f"{where}: the task takes {' or '.join(str(n) for n in sizes)} coordinates, "
            f"the file has {motion.dim}"
        )
    out["used"] = MappingProxyType(motion.record())
    return MappingProxyType(out)


def motion_from_table(table: Mapping[str, Any]) -> Waypoints | Recorded:
    """The :class:`Waypoints` or :class:`Recorded` of a checked motion table."""
    if table["type"] == "waypoints":
        times = table.get("times")
        return Waypoints(
            [list(p) for p in table["points"]],
            times=None if times is None else list(times),
            **{k: _plain(table[k]) for k in LIMIT_KEYS},
            blend=float(table.get("blend", 0.0)),
        )
    columns = tuple(table.get("columns", ("t", "x", "y", "z")))
    cutoff = table.get("cutoff")
    return Recorded.from_file(
        table["path"], columns=columns, cutoff=None if cutoff is None else float(cutoff)
    )


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (list, tuple)) else value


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
    if table.get("type") in MOTION_TYPES:
        return motion_from_table(table)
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

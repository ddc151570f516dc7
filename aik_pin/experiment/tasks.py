"""The ``[[task]]`` and ``[[limit]]`` tables of experiment files (multi-task runs).

A file with ``[[task]]`` tables runs every ``[[controller]]`` on all its tasks through
:func:`aik_pin.track_tasks`. Each table names a ``kind`` of :data:`aik_pin.tasks.TASK_KINDS`
(read at call time, so a kind registered by a module of ``imports`` works):

- ``position``, ``orientation``, ``pose`` (a :class:`~aik_pin.tasks.FrameTask`): ``frame``,
  optional ``relative_to``, ``axes``, ``position = [x, y, z]`` [m] or a
  ``[task.trajectory]`` (``circle``, ``circle-relative``, ``waypoints`` or ``file``, as
  ``[trajectory]``, for the position axes kept), ``orientation`` (a 3x3 rotation matrix)
  or ``rpy = [r, p, y]`` [rad]; a target left out holds the start value;
- ``posture``: ``q_rest`` (nq numbers; ``q0`` by default); ``joint``: ``joints`` and
  optional ``values`` [rad or m]; ``com``: optional ``target`` [m] and ``axes``;
- a registered kind: its class's keyword arguments.

Every kind takes ``priority`` (0, the highest, by default), ``weight`` (one number or one
per axis), ``name`` (the frame, else the kind) and ``law``: a ``[[controller]]``-like table,
or a list of them with at most one per order, whose law of the run's order replaces the
``[[controller]]``'s for this task.

``[[limit]]`` tables name a ``kind`` of :data:`aik_pin.limits.LIMIT_KINDS`; the table's
other keys are the class's keyword arguments.

This module checks and builds the tables; :mod:`aik_pin.experiment.loader` runs them.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import AikPinError, InvalidExperiment
from ..kinematics import Snapshot
from ..limits import LIMIT_KINDS, Limit
from ..model.arm import Arm
from ..tasks import TASK_KINDS, ComTask, FrameTask, JointTask, KinematicTask, PostureTask
from ..trajectories import Circle
from ..uncertainty.jacobian import JacobianOffset
from .schema import (
    ControllerSpec,
    as_gain,
    as_numbers,
    as_string,
    as_table,
    check_keys,
    frozen,
    parse_trajectory,
)
from .trajectory import MOTION_TYPES, motion_from_table, parse_motion, plane_basis

#: Keys of every ``[[task]]`` table.
COMMON_TASK_KEYS = ("kind", "priority", "weight", "name", "law")
FRAME_KINDS = ("position", "orientation", "pose")
#: Keys of the built-in task classes besides the common ones.
BUILTIN_TASK_KEYS: dict[type[KinematicTask], tuple[str, ...]] = {
    FrameTask: ("frame", "relative_to", "axes", "position", "trajectory", "orientation", "rpy"),
    PostureTask: ("q_rest",),
    JointTask: ("joints", "values"),
    ComTask: ("target", "axes"),
}


@dataclass(frozen=True)
class TaskSpec:
    """One checked ``[[task]]`` table.

    Attributes:
        index: Its position in the file, from 1.
        kind: The ``kind`` key.
        name: The task's name (unique in the file).
        table: The table, read-only, without ``law``.
        laws: The task's own laws (``law``), at most one per order; empty: the run's law.
        jacobian_offset: A ``jacobian-offset`` ``[[uncertainty]]`` with ``task = name``.
    """

    index: int
    kind: str
    name: str
    table: Mapping[str, Any]
    laws: tuple[ControllerSpec, ...] = ()
    jacobian_offset: JacobianOffset | None = None

    @property
    def where(self) -> str:
        """How messages name the table."""
        return f"[[task]] #{self.index} ({self.name})"


@dataclass(frozen=True)
class LimitTableSpec:
    """One checked ``[[limit]]`` table: its position (from 1), kind and read-only table."""

    index: int
    kind: str
    table: Mapping[str, Any]


def task_class(kind: str, where: str) -> type[KinematicTask]:
    """The class of ``kind`` in :data:`aik_pin.tasks.TASK_KINDS`, read now."""
    cls = TASK_KINDS.get(kind)
    if cls is None:
        raise InvalidExperiment(
            f"{where}: unknown kind {kind!r}; expected one of: {', '.join(TASK_KINDS)} "
            "(or a kind registered with aik_pin.tasks.register_task, see imports)"
        )
    return cls


def _keyword_names(cls: type) -> tuple[str, ...]:
    """The keyword arguments of ``cls(...)``; the common ones too when it takes ``**``."""
    params = inspect.signature(cls).parameters.values()
    names = [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    if any(p.kind is p.VAR_KEYWORD for p in params):
        names += [k for k in ("weight", "priority", "name") if k not in names]
    return tuple(names)


def task_keys(cls: type[KinematicTask]) -> tuple[str, ...]:
    """The keys a ``[[task]]`` table of class ``cls`` takes."""
    if cls in BUILTIN_TASK_KEYS:
        return (*COMMON_TASK_KEYS, *BUILTIN_TASK_KEYS[cls])
    own = tuple(k for k in _keyword_names(cls) if k not in ("law", "kind"))
    return ("kind", "law", *own)


def parse_task(
    table: Any, index: int, laws: tuple[ControllerSpec, ...] = (), base: Path | None = None
) -> tuple[TaskSpec, KinematicTask]:
    """Check one ``[[task]]`` table; returns its spec and a task built from it (unbound, with
    its targets held: the trajectory needs the arm).

    Args:
        table: The table.
        index: Its position in the file, from 1.
        laws: Its ``law`` tables, checked by the loader.
        base: The experiment file's folder (a ``type = "file"`` path is relative to it);
            ``None``: the current folder.

    Raises:
        InvalidExperiment: Missing or unknown kind, an unknown key, a wrong type or value.
    """
    where = f"[[task]] #{index}"
    table = as_table(table, where)
    if "kind" not in table:
        raise InvalidExperiment(
            f"{where}: missing key 'kind'; expected one of: {', '.join(TASK_KINDS)}"
        )
    kind = as_string(table["kind"], "kind", where)
    cls = task_class(kind, where)
    where = f"{where} ({kind})"
    check_keys(table, task_keys(cls), where)
    if "priority" in table:
        value = table["priority"]
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InvalidExperiment(
                f"{where}: expected priority as an integer >= 0 (0 is the highest), got {value!r}"
            )
    if "weight" in table:
        as_gain(table["weight"], "weight", where)
    if "name" in table and not as_string(table["name"], "name", where).strip():
        raise InvalidExperiment(f"{where}: expected a non-empty name, got {table['name']!r}")
    if cls is FrameTask:
        _check_frame_table(table, kind, where)
    elif cls in BUILTIN_TASK_KEYS:
        _check_joint_space_table(table, where)
    kept = frozen({k: v for k, v in table.items() if k != "law"})
    probe = _built(kept, kind, where, None, None, None, None)
    spec = TaskSpec(index, kind, probe.name, kept, laws)
    if cls is FrameTask and "trajectory" in table:
        checked = _check_trajectory(table["trajectory"], probe, spec.where, base)
        if checked is not None:  # waypoints, file: the table as planned (its record: "used")
            spec = TaskSpec(index, kind, probe.name, frozen({**kept, "trajectory": checked}), laws)
    return spec, probe


def _check_frame_table(table: Mapping[str, Any], kind: str, where: str) -> None:
    if kind not in FRAME_KINDS:
        raise InvalidExperiment(
            f"{where}: a FrameTask's kind is one of {', '.join(FRAME_KINDS)}, got {kind!r}"
        )
    if "frame" not in table:
        raise InvalidExperiment(f"{where}: missing key 'frame' (a frame of the arm's model)")
    as_string(table["frame"], "frame", where)
    if "relative_to" in table:
        as_string(table["relative_to"], "relative_to", where)
    if "axes" in table:
        _strings(table["axes"], "axes", where)
    if kind == "orientation" and ("position" in table or "trajectory" in table):
        raise InvalidExperiment(f"{where}: position and trajectory apply to position axes")
    if kind == "position" and ("orientation" in table or "rpy" in table):
        raise InvalidExperiment(f"{where}: orientation and rpy apply to orientation axes")
    if "position" in table and "trajectory" in table:
        raise InvalidExperiment(f"{where}: give position or [task.trajectory], not both")
    if "orientation" in table and "rpy" in table:
        raise InvalidExperiment(f"{where}: give orientation or rpy, not both")
    motion = table.get("trajectory")
    if isinstance(motion, Mapping) and motion.get("type") in MOTION_TYPES:
        points, columns = motion.get("points"), motion.get("columns")
        poses = isinstance(points, list) and any(
            isinstance(p, list) and len(p) == 6 for p in points
        )
        poses = poses or (isinstance(columns, list) and len(columns) == 7)
        if poses and ("orientation" in table or "rpy" in table):
            raise InvalidExperiment(
                f"{where}: a pose {motion['type']} trajectory sets the orientation: give no "
                "orientation or rpy"
            )
    if "position" in table:
        as_numbers(table["position"], "position [m]", where, 3)
    if "rpy" in table:
        as_numbers(table["rpy"], "rpy [rad]", where, 3)
    if "orientation" in table:
        rows = table["orientation"]
        if not isinstance(rows, list) or len(rows) != 3:
            raise InvalidExperiment(
                f"{where}: expected orientation as a 3x3 rotation matrix (3 rows of 3 numbers)"
            )
        for i, row in enumerate(rows):
            as_numbers(row, f"orientation[{i}]", where, 3)


def _check_joint_space_table(table: Mapping[str, Any], where: str) -> None:
    for key in ("q_rest", "values"):
        if key in table:
            as_numbers(table[key], key, where)
    if "target" in table:
        as_numbers(table["target"], "target [m]", where, 3)
    if "axes" in table:
        _strings(table["axes"], "axes", where)
    if "joints" in table:
        _strings(table["joints"], "joints", where)


def _strings(value: Any, key: str, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise InvalidExperiment(f"{where}: expected {key} as a list of names, got {value!r}")
    return tuple(value)


def _check_trajectory(
    value: Any, probe: KinematicTask, where: str, base: Path | None
) -> Mapping[str, Any] | None:
    """``[task.trajectory]``: a circle of the position axes the task keeps, or waypoints or
    a file (returned as planned or read, with ``used``; ``base``: the file's folder)."""
    shown = f"{where} [task.trajectory]"
    table = as_table(value, shown)
    n_pos = int(np.sum(getattr(probe, "rows", np.zeros(0)) < 3))
    if table.get("type") in MOTION_TYPES and "builtin" not in table:
        return _check_motion(table, probe, n_pos, shown, base)
    if "builtin" in table or table.get("type") not in ("circle", "circle-relative"):
        raise InvalidExperiment(
            f'{shown}: expected type = "circle", "circle-relative", "waypoints" or "file"'
        )
    if n_pos < 2:
        raise InvalidExperiment(f"{shown}: a circle needs two or three position axes")
    if table["type"] == "circle-relative" and n_pos != 3:
        raise InvalidExperiment(
            f'{shown}: circle-relative needs the axes x, y, z; use type = "circle" with a '
            f"center of {n_pos} numbers"
        )
    try:
        parse_trajectory(table, "position" if n_pos == 3 else "planar-position")
    except InvalidExperiment as exc:
        raise InvalidExperiment(str(exc).replace("[trajectory]", shown, 1)) from None
    if "orientation" in table:
        raise InvalidExperiment(f"{shown}: unknown key 'orientation'")
    return None


def _check_motion(
    table: Mapping[str, Any], probe: KinematicTask, n_pos: int, shown: str, base: Path | None
) -> Mapping[str, Any]:
    """``[task.trajectory]`` of ``type = "waypoints"`` or ``"file"``: positions for the x, y,
    z axes, or poses for a ``pose`` task of all six axes."""
    rows = getattr(probe, "rows", np.zeros(0))
    if n_pos != 3:
        raise InvalidExperiment(f"{shown}: {table['type']} needs the axes x, y, z")
    return parse_motion(table, (3, 6) if rows.size == 6 else (3,), shown, base)


def build_task(spec: TaskSpec, arm: Arm, q0: np.ndarray, law: Any = None) -> KinematicTask:
    """A fresh task of ``spec`` for ``arm`` started at ``q0`` (trajectories placed there).

    Args:
        spec: The checked table.
        arm: The arm (its model names the frames and joints).
        q0: The start configuration.
        law: The task's own law (an unbound controller), or ``None``.

    Raises:
        InvalidExperiment: The class refuses the table's values (the message names it).
    """
    return _built(spec.table, spec.kind, spec.where, arm, q0, law, spec.jacobian_offset)


def _built(
    table: Mapping[str, Any],
    kind: str,
    where: str,
    arm: Arm | None,
    q0: np.ndarray | None,
    law: Any,
    offset: JacobianOffset | None,
) -> KinematicTask:
    cls = task_class(kind, where)
    common: dict[str, Any] = {k: _plain(table[k]) for k in ("priority", "weight") if k in table}
    if "name" in table:
        common["name"] = table["name"]
    if law is not None:
        common["law"] = law
    try:
        if cls is FrameTask:
            return _frame_task(table, kind, where, arm, q0, offset, common)
        if cls is PostureTask:
            return PostureTask(_plain(table.get("q_rest")), **common)
        if cls is JointTask:
            return JointTask(list(table["joints"]), _plain(table.get("values")), **common)
        if cls is ComTask:
            axes = tuple(table.get("axes", ("x", "y", "z")))
            return ComTask(_plain(table.get("target")), axes=axes, **common)
        own = {k: _plain(v) for k, v in table.items() if k not in ("kind", "law", *common)}
        return cls(**own, **common)
    except (AikPinError, TypeError, ValueError) as exc:
        raise InvalidExperiment(f"{where}: {' '.join(str(exc).split())}") from None


def _frame_task(
    table: Mapping[str, Any],
    kind: str,
    where: str,
    arm: Arm | None,
    q0: np.ndarray | None,
    offset: JacobianOffset | None,
    common: dict[str, Any],
) -> FrameTask:
    orientation = None
    if "orientation" in table:
        orientation = np.array(_plain(table["orientation"]), dtype=float)
    elif "rpy" in table:
        orientation = np.asarray(pin.rpy.rpyToMatrix(*(float(a) for a in table["rpy"])))
    kwargs: dict[str, Any] = {
        "kind": kind,
        "orientation": orientation,
        "axes": tuple(table["axes"]) if "axes" in table else None,
        "relative_to": table.get("relative_to"),
        "jacobian_offset": offset,
        **common,
    }
    position = _plain(table.get("position"))
    if table.get("trajectory", {}).get("type") in MOTION_TYPES and arm is not None:
        motion = motion_from_table(table["trajectory"])
        if motion.dim == 6:
            if kwargs["orientation"] is not None:
                raise InvalidExperiment(
                    "a pose trajectory sets the orientation: give no orientation or rpy"
                )
            kwargs["orientation"] = motion
        return FrameTask(table["frame"], position=motion.position, **kwargs)
    if "trajectory" in table and arm is not None and q0 is not None:
        axes_of = FrameTask(table["frame"], **kwargs)  # the rows the circle covers
        position = _circle(table["trajectory"], axes_of, arm, q0, where)
    return FrameTask(table["frame"], position=position, **kwargs)


def _circle(
    table: Mapping[str, Any], task: FrameTask, arm: Arm, q0: np.ndarray, where: str
) -> Circle:
    """The circle of ``[task.trajectory]`` on the task's position axes."""
    radius, period = float(table["radius"]), float(table["period"])
    pos_rows = task.rows[task.rows < 3]
    if table["type"] == "circle":
        n = pos_rows.size
        basis = np.eye(n)
        return Circle(
            center=tuple(float(c) for c in table["center"]),
            radius=radius,
            period=period,
            u=tuple(float(c) for c in table.get("u", basis[0])),
            v=tuple(float(c) for c in table.get("v", basis[1])),
            phase=float(table.get("phase", 0.0)),
        )
    normal = np.array(table.get("normal", (0.0, 0.0, 1.0)), dtype=float)
    given_u = np.array(table["u"], dtype=float) if "u" in table else None
    u, v = plane_basis(normal, given_u, f"{where} [task.trajectory]")
    start = start_position(task, arm, q0)
    return Circle(
        center=tuple((start - radius * u).tolist()),
        radius=radius,
        period=period,
        u=tuple(u.tolist()),
        v=tuple(v.tolist()),
    )


def start_position(task: FrameTask, arm: Arm, q0: np.ndarray) -> np.ndarray:
    """The task frame's position at ``q0`` [m]: in the world, or in ``relative_to``'s axes."""
    snap = Snapshot(arm.model).update(np.asarray(q0, dtype=float), np.zeros(arm.nv))
    a = snap.frame(snap.frame_id(task.frame)).placement
    if task.relative_to is None:
        return np.array(a.translation, dtype=float)
    b = snap.frame(snap.frame_id(task.relative_to)).placement
    return np.asarray(b.rotation.T @ (a.translation - b.translation), dtype=float)


def _plain(value: Any) -> Any:
    """A frozen table's value as TOML gave it (tuples back to lists, tables to dicts)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


# ----------------------------------------------------------------------- [[limit]]
def parse_limit_table(table: Any, index: int) -> LimitTableSpec:
    """Check one ``[[limit]]`` table (a kind of :data:`aik_pin.limits.LIMIT_KINDS`).

    Raises:
        InvalidExperiment: Missing or unknown kind, an unknown key, or a value the class
            refuses.
    """
    where = f"[[limit]] #{index}"
    table = as_table(table, where)
    kinds = ", ".join(LIMIT_KINDS) or "none registered"
    if "kind" not in table:
        raise InvalidExperiment(f"{where}: missing key 'kind'; registered kinds: {kinds}")
    kind = as_string(table["kind"], "kind", where)
    cls = LIMIT_KINDS.get(kind)
    if cls is None:
        raise InvalidExperiment(
            f"{where}: unknown kind {kind!r}; registered kinds: {kinds} (a module of imports "
            "registers one with aik_pin.limits.register_limit)"
        )
    check_keys(table, ("kind", *_keyword_names(cls)), f"{where} ({kind})")
    spec = LimitTableSpec(index, kind, frozen(table))
    build_limit(spec)
    return spec


def build_limit(spec: LimitTableSpec) -> Limit:
    """A fresh limit of a checked ``[[limit]]`` table."""
    where = f"[[limit]] #{spec.index} ({spec.kind})"
    cls = LIMIT_KINDS.get(spec.kind)
    if cls is None:
        raise InvalidExperiment(f"{where}: kind {spec.kind!r} is no longer registered")
    kwargs = {k: _plain(v) for k, v in spec.table.items() if k != "kind"}
    try:
        return cls(**kwargs)
    except (AikPinError, TypeError, ValueError) as exc:
        raise InvalidExperiment(f"{where}: {' '.join(str(exc).split())}") from None

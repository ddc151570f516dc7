"""The schema of experiment (TOML) files: allowed keys, types, and the parsed tables.

This module only checks and normalises tables; :mod:`aik_pin.experiment` turns them into
arms, trajectories, controllers and runs. Every error is an :class:`InvalidExperiment`
whose message names the table and the key, and lists the allowed keys when a key is unknown.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..controllers.registry import find_law, registered_laws, unknown_law
from ..errors import InvalidExperiment
from ..model.robots import BUILTINS, ROOTS
from ..model.tasks import TASK_NAMES
from ..sim.simulate import INTEGRATORS
from ..trajectories import PRESETS

TOP_KEYS = (
    "imports",
    "name",
    "description",
    "robot",
    "trajectory",
    "simulation",
    "controller",
    "uncertainty",
    "limits",
    "plant",
    "sweep",
    "task",
    "limit",
    "collision",
    "obstacle",
)

#: Default task of each built-in arm, and the parameters its factory takes.
BUILTIN_TASKS = {
    "three-link": "planar",
    "anthropomorphic": "position",
    "two-link": "planar-position",
}
BUILTIN_PARAMS = {
    "three-link": ("lengths",),
    "anthropomorphic": ("a2", "a3"),
    "two-link": ("l1", "l2"),
}
ROBOT_SOURCES = ("builtin", "urdf", "example")
ROBOT_KEYS = (
    *ROBOT_SOURCES,
    "frame",
    "task",
    "root",
    "package_dirs",
    "lengths",
    "a2",
    "a3",
    "l1",
    "l2",
)

TRAJECTORY_TYPES = ("circle", "circle-relative")
TRAJECTORY_KEYS = {
    "circle": ("type", "center", "radius", "period", "u", "v", "phase", "orientation"),
    "circle-relative": ("type", "radius", "period", "normal", "u", "orientation"),
}
ORIENTATION_KEYS = ("amplitude", "frequency", "offset", "phase")

SIMULATION_KEYS = (
    "q0",
    "qdot0",
    "q_rest",
    "duration",
    "dt",
    "integrator",
    "max_error",
    "max_joint_speed",
)

#: Keys of every ``[[controller]]`` table besides its law's gains and options. ``inverse``
#: is the damped inverse's table; ``damping`` is its older name, still read.
COMMON_CONTROLLER_KEYS = ("law", "label", "posture_gain", "inverse", "damping", "bandwidth")
INVERSE_KEYS = ("threshold", "max_damping")


def law_gains() -> Mapping[str, tuple[str, ...]]:
    """Gains of each registered law, by law (read from the registry, user laws included)."""
    return MappingProxyType({law: cls.gain_names for law, cls in registered_laws().items()})


def law_options() -> Mapping[str, tuple[str, ...]]:
    """Keyword options of each registered law, by law."""
    return MappingProxyType(
        {law: tuple(cls.option_values) for law, cls in registered_laws().items()}
    )


def inverse_table(table: Mapping[str, Any], where: str) -> Mapping[str, Any] | None:
    """The damped inverse's table of a ``[[controller]]``: ``inverse``, or its older name
    ``damping``; ``None`` without either.

    Raises:
        InvalidExperiment: Both are given.
    """
    if "inverse" in table and "damping" in table:
        raise InvalidExperiment(
            f"{where}: give the damped inverse's table once, as inverse = {{...}} "
            "(damping = {...} is its older name)"
        )
    key = "inverse" if "inverse" in table else "damping"
    return as_table(table[key], f"{where} {key}") if key in table else None


# ----------------------------------------------------------------------- primitives
def check_keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str) -> None:
    """Raise if ``table`` has a key outside ``allowed``."""
    for key in table:
        if key not in allowed:
            raise InvalidExperiment(
                f"{where}: unknown key {key!r}; allowed keys: {', '.join(allowed)}"
            )


def as_table(value: Any, where: str) -> Mapping[str, Any]:
    """Return ``value`` if it is a TOML table."""
    if not isinstance(value, Mapping):
        raise InvalidExperiment(f"expected {where} to be a table, got {_kind(value)}")
    return value


def as_string(value: Any, key: str, where: str) -> str:
    """Return ``value`` if it is a string."""
    if not isinstance(value, str):
        raise InvalidExperiment(f"{where}: expected {key} to be a string, got {_shown(value)}")
    return value


def as_number(value: Any, key: str, where: str, *, positive: bool = False) -> float:
    """Return ``value`` as a finite float (``positive``: also > 0)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidExperiment(f"{where}: expected {key} to be a number, got {_shown(value)}")
    out = float(value)
    if not math.isfinite(out) or (positive and out <= 0.0):
        bound = "> 0 and finite" if positive else "finite"
        raise InvalidExperiment(f"{where}: expected {key} {bound}, got {value!r}")
    return out


def as_numbers(value: Any, key: str, where: str, size: int | None = None) -> tuple[float, ...]:
    """Return a list of finite numbers as a tuple (``size``: its required length)."""
    if not isinstance(value, list):
        raise InvalidExperiment(
            f"{where}: expected {key} to be a list of numbers, got {_shown(value)}"
        )
    out = tuple(as_number(v, f"{key}[{i}]", where) for i, v in enumerate(value))
    if size is not None and len(out) != size:
        raise InvalidExperiment(f"{where}: expected {key} of {size} numbers, got {len(out)}")
    return out


def as_gain(value: Any, key: str, where: str) -> float | tuple[float, ...]:
    """A gain: a number, or a list of numbers (one per task axis)."""
    if isinstance(value, list):
        return as_numbers(value, key, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidExperiment(
            f"{where}: expected gain {key} to be a number or a list of numbers, got {_shown(value)}"
        )
    return float(value)


def _kind(value: Any) -> str:
    names = {
        str: "a string",
        bool: "a boolean",
        int: "an integer",
        float: "a float",
        list: "a list",
    }
    return names.get(type(value), f"a {type(value).__name__}")


def _shown(value: Any) -> str:
    return f"{_kind(value)} ({value!r})"


def frozen(table: Mapping[str, Any]) -> Mapping[str, Any]:
    """A read-only copy of a table (nested tables too; lists become tuples)."""

    def freeze(value: Any) -> Any:
        if isinstance(value, Mapping):
            return MappingProxyType({k: freeze(v) for k, v in value.items()})
        if isinstance(value, list):
            return tuple(freeze(v) for v in value)
        return value

    return freeze(table)  # type: ignore[no-any-return]


# ----------------------------------------------------------------------- parsed tables
@dataclass(frozen=True)
class RobotSpec:
    """The ``[robot]`` table.

    Attributes:
        source: ``"builtin"``, ``"urdf"`` or ``"example"``.
        name: Built-in or example name, or the URDF path (resolved against the TOML file).
        frame: End-effector frame, or ``None`` for the source's default.
        task: Task name (``planar``, ``planar-position``, ``position``, ``pose``).
        params: Parameters of a built-in arm (``lengths``, ``a2``, ``a3``, ``l1``, ``l2``).
        package_dirs: Folders for ``package://`` meshes of a URDF.
        root: ``"fixed"``, ``"planar"`` or ``"free-flyer"`` (see :func:`aik_pin.load_arm`).
    """

    source: str
    name: str
    frame: str | None
    task: str
    params: Mapping[str, Any]
    package_dirs: tuple[str, ...] = ()
    root: str = "fixed"


@dataclass(frozen=True)
class SimulationSpec:
    """The ``[simulation]`` table; times in [s], ``q0`` ``None`` means the neutral pose."""

    duration: float
    dt: float
    q0: tuple[float, ...] | None = None
    qdot0: tuple[float, ...] | None = None
    q_rest: tuple[float, ...] | None = None
    max_error: float | None = None
    max_joint_speed: float = 1e3
    integrator: str = "semi-implicit-euler"


@dataclass(frozen=True)
class ControllerSpec:
    """One ``[[controller]]`` table: law, label and the (read-only) table itself."""

    law: str
    label: str
    table: Mapping[str, Any]


def parse_robot(table: Mapping[str, Any], base_dir: Path) -> RobotSpec:
    """Check the ``[robot]`` table; relative URDF paths are resolved against ``base_dir``."""
    where = "[robot]"
    table = as_table(table, where)
    check_keys(table, ROBOT_KEYS, where)
    sources = [k for k in ROBOT_SOURCES if k in table]
    if len(sources) != 1:
        got = ", ".join(sources) if sources else "none"
        raise InvalidExperiment(
            f"{where}: expected exactly one robot source (builtin, urdf or example), got {got}"
        )
    source = sources[0]
    name = as_string(table[source], source, where)
    frame = as_string(table["frame"], "frame", where) if "frame" in table else None
    default_task = BUILTIN_TASKS.get(name, "position") if source == "builtin" else "position"
    task = as_string(table.get("task", default_task), "task", where)
    if task not in TASK_NAMES:
        raise InvalidExperiment(
            f"{where}: unknown task {task!r}; expected one of: {', '.join(TASK_NAMES)}"
        )
    root = as_string(table.get("root", "fixed"), "root", where)
    if root not in ROOTS:
        raise InvalidExperiment(
            f"{where}: unknown root {root!r}; expected one of: {', '.join(ROOTS)}"
        )
    if source == "builtin" and name not in BUILTINS:
        raise InvalidExperiment(
            f"{where}: unknown builtin {name!r}; expected one of: {', '.join(BUILTINS)}"
        )
    allowed_params = BUILTIN_PARAMS.get(name, ()) if source == "builtin" else ()
    params: dict[str, Any] = {}
    for key in ("lengths", "a2", "a3", "l1", "l2"):
        if key not in table:
            continue
        if key not in allowed_params:
            owner = f"builtin {name!r}" if source == "builtin" else f"a robot from {source}"
            ok = ", ".join(allowed_params) or "none"
            raise InvalidExperiment(
                f"{where}: key {key!r} does not apply to {owner}; its parameters: {ok}"
            )
        if key == "lengths":
            params[key] = as_numbers(table[key], key, where, 3)
        else:
            params[key] = as_number(table[key], key, where, positive=True)
    dirs: tuple[str, ...] = ()
    if "package_dirs" in table:
        if source != "urdf" or not isinstance(table["package_dirs"], list):
            raise InvalidExperiment(f"{where}: package_dirs is a list of folders for a urdf robot")
        dirs = tuple(
            str(base_dir / as_string(d, "package_dirs", where)) for d in table["package_dirs"]
        )
    if source == "urdf":
        name = str(base_dir / name)
    return RobotSpec(source, name, frame, task, MappingProxyType(params), dirs, root)


def parse_simulation(table: Mapping[str, Any]) -> SimulationSpec:
    """Check the ``[simulation]`` table."""
    where = "[simulation]"
    table = as_table(table, where)
    check_keys(table, SIMULATION_KEYS, where)
    for key in ("duration", "dt"):
        if key not in table:
            raise InvalidExperiment(f"{where}: missing key {key!r} [s]")
    kwargs: dict[str, Any] = {
        key: as_number(table[key], key, where, positive=True)
        for key in ("duration", "dt", "max_error", "max_joint_speed")
        if key in table
    }
    if kwargs["dt"] > kwargs["duration"]:
        raise InvalidExperiment(
            f"{where}: expected dt <= duration, got dt = {kwargs['dt']} s, "
            f"duration = {kwargs['duration']} s"
        )
    if table.get("q0") != "neutral" and "q0" in table:
        kwargs["q0"] = as_numbers(table["q0"], "q0", where)
    for key in ("qdot0", "q_rest"):
        if key in table:
            kwargs[key] = as_numbers(table[key], key, where)
    if "integrator" in table:
        integrator = as_string(table["integrator"], "integrator", where)
        if integrator not in INTEGRATORS:
            raise InvalidExperiment(
                f"{where}: unknown integrator {integrator!r}; expected one of: "
                + ", ".join(INTEGRATORS)
            )
        kwargs["integrator"] = integrator
    return SimulationSpec(**kwargs)


def check_controller_table(table: Any, where: str) -> tuple[str, str]:
    """Check the keys and types of a ``[[controller]]`` table; return ``(law, label)``."""
    table = as_table(table, where)
    if "law" not in table:
        laws = ", ".join(registered_laws())
        raise InvalidExperiment(f"{where}: missing key 'law'; expected one of: {laws}")
    law = as_string(table["law"], "law", where)
    cls = find_law(law)
    if cls is None:
        raise InvalidExperiment(f"{where}: {unknown_law(law)}")
    where = f"{where} ({law})"
    gains, options = cls.gain_names, tuple(cls.option_values)
    check_keys(table, (*COMMON_CONTROLLER_KEYS, *gains, *options), where)
    if "bandwidth" in table:
        as_number(table["bandwidth"], "bandwidth", where, positive=True)
        given = [g for g in gains if g in table]
        if given:
            raise InvalidExperiment(
                f"{where}: give either bandwidth or the gains, not both (got bandwidth and "
                f"{', '.join(given)})"
            )
    for gain in () if "bandwidth" in table else gains:
        if gain not in table:
            raise InvalidExperiment(
                f"{where}: missing gain {gain!r}; {law} needs {', '.join(gains)} "
                "(or bandwidth = omega [1/s] for gains with every nominal pole at -omega)"
            )
        as_gain(table[gain], gain, where)
    for option in ("label", *options):
        if option in table:
            as_string(table[option], option, where)
    if "posture_gain" in table:
        as_number(table["posture_gain"], "posture_gain", where)
    inverse = inverse_table(table, where)
    if inverse is not None:
        name = "inverse" if "inverse" in table else "damping"
        check_keys(inverse, INVERSE_KEYS, f"{where} {name}")
        for key, value in inverse.items():
            as_number(value, key, f"{where} {name}")
    label = str(table.get("label", law))
    if not label.strip():
        raise InvalidExperiment(f"{where}: expected a non-empty label, got {label!r}")
    return law, label


def parse_trajectory(table: Any, task: str, base: Path | None = None) -> Mapping[str, Any]:
    """Check the ``[trajectory]`` table against the task; return a read-only copy (``base``:
    the folder a ``type = "file"`` path is relative to)."""
    from .trajectory import MOTION_TYPES, parse_motion

    where = "[trajectory]"
    table = as_table(table, where)
    if ("builtin" in table) == ("type" in table):
        raise InvalidExperiment(
            f"{where}: expected exactly one of builtin = <preset> or type = "
            f"{' | '.join((*TRAJECTORY_TYPES, *MOTION_TYPES))}"
        )
    if table.get("type") in MOTION_TYPES:
        sizes = {"position": (3,), "pose": (6,)}.get(task)
        if sizes is None:
            raise InvalidExperiment(
                f"{where}: type = {table['type']!r} needs the position or pose task, "
                f"the task is {task!r}"
            )
        return parse_motion(table, sizes, where, base)
    if "builtin" in table:
        check_keys(table, ("builtin",), where)
        name = as_string(table["builtin"], "builtin", where)
        if name not in PRESETS:
            raise InvalidExperiment(
                f"{where}: unknown builtin {name!r}; expected one of: {', '.join(PRESETS)}"
            )
        return frozen(table)
    kind = as_string(table["type"], "type", where)
    if kind not in TRAJECTORY_TYPES:
        raise InvalidExperiment(
            f"{where}: unknown type {kind!r}; expected one of: "
            f"{', '.join((*TRAJECTORY_TYPES, *MOTION_TYPES))}"
        )
    where = f"{where} ({kind})"
    check_keys(table, TRAJECTORY_KEYS[kind], where)
    for key in (
        ("radius", "period") if kind == "circle-relative" else ("center", "radius", "period")
    ):
        if key not in table:
            raise InvalidExperiment(f"{where}: missing key {key!r}")
    size = 2 if task in ("planar", "planar-position") else 3
    as_number(table["radius"], "radius", where, positive=True)
    as_number(table["period"], "period", where, positive=True)
    if "phase" in table:
        as_number(table["phase"], "phase", where)
    for key in ("center", "u", "v"):
        if key in table:
            as_numbers(table[key], key, where, size)
    if "normal" in table:
        as_numbers(table["normal"], "normal", where, 3)
    if "orientation" in table:
        if task != "planar":
            raise InvalidExperiment(
                f"{where}: orientation applies to the planar task only, the task is {task!r}"
            )
        orientation = as_table(table["orientation"], f"{where} orientation")
        check_keys(orientation, ORIENTATION_KEYS, f"{where} orientation")
        for key, value in orientation.items():
            as_number(value, key, f"{where} orientation")
    return frozen(table)

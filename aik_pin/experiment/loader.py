"""Experiment files: a TOML description of one arm, one trajectory and several laws.

An experiment runs every ``[[controller]]`` on the same case (arm, trajectory, start,
uncertainty) and returns one :class:`~aik_pin.sim.results.TrackingResult` per law. The paper's
experiments ship as such files in ``examples/``; the keys are listed in
``examples/README.md`` and checked by :mod:`aik_pin.experiment.schema`.

A file with ``[[task]]`` tables (:mod:`aik_pin.experiment.tasks`) is a multi-task
experiment instead: :func:`run_task_experiment` runs every ``[[controller]]`` on all its
tasks through :func:`aik_pin.track_tasks` and returns one :class:`~aik_pin.TaskRun` per law.
Its tasks name their own frames and targets, so ``[robot] frame``/``task`` and
``[trajectory]`` are refused there, as are the keys ``track_tasks`` does not take
(``[simulation] q_rest``, ``max_error``, a dynamic ``[plant]``, a ``[sweep]``).
"""

from __future__ import annotations

import dataclasses
import os
import re
import time
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..collision.obstacle import Obstacle
from ..controllers import Controller, DampedInverse, law_class
from ..errors import AikPinError, InvalidExperiment
from ..files import read_text
from ..ik import TaskRun, TaskStack, track_tasks
from ..model import robots
from ..model.arm import Arm
from ..model.tasks import get_task
from ..renames import RenamedAttribute, renamed_keywords
from ..sim.metrics import unreachable_fraction
from ..sim.results import TrackingResult
from ..sim.simulate import track
from ..trajectories import Trajectory
from ..uncertainty import Uncertainty, from_table
from ..uncertainty.jacobian import JacobianOffset
from .collision import CollisionSpec, build_collision, parse_collision, parse_obstacles
from .imports import KEY as IMPORTS_KEY
from .imports import import_modules, module_names
from .limits import LimitsSpec, build_limits, parse_limits
from .plant import PlantSpec, build_plant, parse_plant
from .schema import (
    TOP_KEYS,
    ControllerSpec,
    RobotSpec,
    SimulationSpec,
    as_string,
    as_table,
    check_controller_table,
    check_keys,
    frozen,
    inverse_table,
    parse_robot,
    parse_simulation,
    parse_trajectory,
)
from .sweep_table import SweepSpec, split_sweep
from .tasks import (
    LimitTableSpec,
    TaskSpec,
    build_limit,
    build_task,
    parse_limit_table,
    parse_task,
)
from .trajectory import trajectory_from_table


@renamed_keywords(limits="joint_limits")
@dataclass(frozen=True)
class Experiment:
    """A parsed experiment file.

    Attributes:
        name: Experiment name (the file's stem unless ``name`` is given).
        description: Free text.
        robot: The ``[robot]`` table: how to build the arm.
        trajectory: The ``[trajectory]`` table (read-only); built by :func:`build_trajectory`.
        simulation: The ``[simulation]`` table.
        controllers: One spec per ``[[controller]]``, in file order.
        uncertainty: One description per ``[[uncertainty]]``, in file order.
        source: The TOML file, or ``None`` for text.
        joint_limits: The ``[limits]`` table (the joint limits to enforce), or ``None``
            without one.
        plant: The ``[plant]`` table: the engine the laws drive (kinematic by default).
        sweep: The ``[sweep]`` table, or ``None``; the other fields then hold the nominal
            case (``aik-pin run`` runs it, ``aik-pin sweep`` draws the runs).
        imports: The modules of the top-level ``imports`` key, imported before the tables
            were checked (:mod:`aik_pin.experiment.imports`).
        tasks: One spec per ``[[task]]`` (:mod:`aik_pin.experiment.tasks`); empty for a
            single-task file. In a multi-task file :attr:`uncertainty` holds the
            uncertainties besides the Jacobian offsets, which sit on their tasks.
        limit_tables: One spec per ``[[limit]]`` (multi-task files only).
        collision: The ``[collision]`` table, or ``None`` (:mod:`aik_pin.experiment.collision`).
        obstacles: One per ``[[obstacle]]`` (multi-task files only).
    """

    name: str
    description: str
    robot: RobotSpec
    trajectory: Mapping[str, Any]
    simulation: SimulationSpec
    controllers: tuple[ControllerSpec, ...]
    uncertainty: tuple[Uncertainty, ...]
    source: Path | None = None
    joint_limits: LimitsSpec | None = None
    plant: PlantSpec = PlantSpec()
    sweep: SweepSpec | None = None
    imports: tuple[str, ...] = ()
    tasks: tuple[TaskSpec, ...] = ()
    limit_tables: tuple[LimitTableSpec, ...] = ()
    collision: CollisionSpec | None = None
    obstacles: tuple[Obstacle, ...] = ()

    @property
    def multi_task(self) -> bool:
        """Whether the file has ``[[task]]`` tables (run by :func:`run_task_experiment`)."""
        return bool(self.tasks)

    #: Deprecated name of :attr:`joint_limits`.
    limits = RenamedAttribute("limits", "joint_limits")


def _read(path_or_text: str | os.PathLike[str]) -> tuple[str, Path | None]:
    """``(text, path)``: a string with a newline, or not naming a ``.toml`` file, is text."""
    if isinstance(path_or_text, str):
        one_line = "\n" not in path_or_text
        if not (one_line and (path_or_text.strip().endswith(".toml") or _is_file(path_or_text))):
            return path_or_text, None
    path = Path(path_or_text)
    return read_text(path, "experiment file", error=InvalidExperiment), path


def _is_file(text: str) -> bool:
    """Whether ``text`` names something on disk (a FIFO or a folder is refused by the read)."""
    try:
        return os.path.lexists(text)
    except (OSError, ValueError):
        return False


def load_experiment(path_or_text: str | os.PathLike[str]) -> Experiment:
    """Parse an experiment from a ``.toml`` path or from TOML text.

    A string is read as a path when it has no newline and ends in ``.toml`` (or names a
    file); otherwise it is TOML text. Relative URDF paths are resolved against the file's
    folder (the current folder for text).

    Raises:
        InvalidExperiment: Missing file, TOML syntax error, unknown key, wrong type,
            missing table, a module of ``imports`` that fails to import. Controller gain
            errors are :class:`~aik_pin.errors.InvalidGain`.
    """
    text, path = _read(path_or_text)
    shown = str(path) if path is not None else "<text>"
    return experiment_from_data(parse_toml(text, shown), path)


#: Deepest nesting of tables and arrays an experiment file may have (the shipped files
#: nest 3 levels); deeper documents are refused before any code walks them.
MAX_DEPTH = 32


def parse_toml(text: str, shown: str) -> dict[str, Any]:
    """The TOML document of ``text`` (``shown``: where it came from, for messages).

    Raises:
        InvalidExperiment: A syntax error, or nesting deeper than :data:`MAX_DEPTH`.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidExperiment(f"{shown}: TOML syntax error: {exc}") from None
    except RecursionError:
        raise InvalidExperiment(
            f"{shown}: arrays or tables nested too deeply (more than {MAX_DEPTH} levels)"
        ) from None
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise InvalidExperiment(
                f"{shown}: arrays or tables nested more than {MAX_DEPTH} levels deep"
            )
        items = value.values() if isinstance(value, dict) else value
        stack += [(v, depth + 1) for v in items if isinstance(v, (dict, list))]
    return data


def experiment_from_data(data: Mapping[str, Any], path: Path | None = None) -> Experiment:
    """Check a parsed TOML document and build the experiment (see :func:`load_experiment`).

    The modules of ``imports`` are imported first (with the file's folder on ``sys.path``),
    so the laws they register are known to every check. A ``[sweep]`` table is checked and
    kept in :attr:`Experiment.sweep`; its distributions take their nominal values
    (:mod:`aik_pin.experiment.sweep_table`).

    Args:
        data: The document, as ``tomllib`` returns it (not changed).
        path: The file it came from (relative URDF paths), or ``None``.
    """
    shown = str(path) if path is not None else "<text>"
    check_keys(data, TOP_KEYS, "top level")
    imports = module_names(data[IMPORTS_KEY], shown) if IMPORTS_KEY in data else ()
    import_modules(imports, path.parent if path is not None else None, shown)
    data, sweep = split_sweep(data, shown)
    multi = "task" in data
    if multi:
        _refuse_single_task_keys(data, sweep, shown)
    elif "limit" in data:
        raise InvalidExperiment(
            f"{shown}: [[limit]] tables apply to files with [[task]] tables; joint limits "
            "are the [limits] table"
        )
    else:
        for key, table in (("collision", "[collision]"), ("obstacle", "[[obstacle]]")):
            if key in data:
                raise InvalidExperiment(
                    f"{shown}: {table} applies to files with [[task]] tables (aik-pin run "
                    "drives them through the multi-task step)"
                )
    for table in ("robot", "simulation") if multi else ("robot", "trajectory", "simulation"):
        if table not in data:
            raise InvalidExperiment(f"{shown}: missing table [{table}]")
    robot = parse_robot(data["robot"], path.parent if path is not None else Path.cwd())
    base = path.parent if path is not None else None
    trajectory = frozen({}) if multi else parse_trajectory(data["trajectory"], robot.task, base)
    simulation = parse_simulation(data["simulation"])
    plant = parse_plant(data.get("plant", {}))
    if plant.engine != "kinematic" and simulation.integrator != "semi-implicit-euler":
        raise InvalidExperiment(
            f"{shown}: [simulation] integrator = {simulation.integrator!r} is for the "
            f'kinematic plant; engine = "{plant.engine}" integrates itself'
        )
    if multi and plant.engine != "kinematic":
        raise InvalidExperiment(
            f'{shown}: [plant] engine = "{plant.engine}": files with [[task]] tables run on '
            "the kinematic plant"
        )

    tables = data.get("controller")
    if not isinstance(tables, list) or not tables:
        raise InvalidExperiment(f"{shown}: expected at least one [[controller]] table")
    dim = None if multi else get_task(robot.task).dim
    controllers = []
    for i, table in enumerate(tables, start=1):
        law, label = check_controller_table(table, f"[[controller]] #{i}")
        where = f"[[controller]] #{i} ({law})"
        try:
            built = build_controller(table, where=where)
            if dim is not None:
                built.bind(dim)  # checks the gain shapes too (a multi-task run: per task)
        except AikPinError as exc:
            raise _prefixed(exc, where) from None
        controllers.append(ControllerSpec(law, label, frozen(table)))
    labels = [c.label for c in controllers]
    for label in labels:
        if labels.count(label) > 1:
            raise InvalidExperiment(
                f"{shown}: two [[controller]] tables share the label {label!r}; "
                'give each a distinct label = "..."'
            )

    extra = data.get("uncertainty", [])
    if not isinstance(extra, list):
        raise InvalidExperiment(f"{shown}: expected [[uncertainty]] tables, got a single value")
    task_specs: tuple[TaskSpec, ...] = ()
    limit_tables: tuple[LimitTableSpec, ...] = ()
    if multi:
        task_specs = _task_specs(data["task"], controllers, shown, base)
        task_specs, uncertainty = _task_uncertainty(extra, task_specs)
        limit_tables = _limit_tables(data.get("limit", []), shown)
    else:
        uncertainty = tuple(
            from_table(as_table(t, f"[[uncertainty]] #{i}"), where=f"[[uncertainty]] #{i}")
            for i, t in enumerate(extra, start=1)
        )
    base = path.parent if path is not None else Path.cwd()
    collision = parse_collision(data["collision"], base, shown) if "collision" in data else None
    obstacles = parse_obstacles(data.get("obstacle", []), base, shown)
    default_name = path.stem if path is not None else "experiment"
    return Experiment(
        name=as_string(data.get("name", default_name), "name", "top level"),
        description=as_string(data.get("description", ""), "description", "top level"),
        robot=robot,
        trajectory=trajectory,
        simulation=simulation,
        controllers=tuple(controllers),
        uncertainty=uncertainty,
        source=path,
        joint_limits=_limits_table(data, simulation),
        plant=plant,
        sweep=sweep,
        imports=imports,
        tasks=task_specs,
        limit_tables=limit_tables,
        collision=collision,
        obstacles=obstacles,
    )


def _refuse_single_task_keys(data: Mapping[str, Any], sweep: Any, shown: str) -> None:
    """The keys of single-task files that a file with ``[[task]]`` tables may not have."""
    if sweep is not None:
        raise InvalidExperiment(
            f"{shown}: [sweep] runs files without [[task]] tables; sweep a multi-task case "
            "from Python (aik_pin.track_tasks)"
        )
    if "trajectory" in data:
        raise InvalidExperiment(
            f"{shown}: [trajectory] is for files without [[task]] tables; give each "
            "[[task]] its own [task.trajectory]"
        )
    robot = data.get("robot")
    for key in ("frame", "task"):
        if isinstance(robot, Mapping) and key in robot:
            raise InvalidExperiment(
                f"{shown}: [robot] {key} is for files without [[task]] tables; each [[task]] "
                "names its own frame and kind"
            )
    simulation = data.get("simulation")
    for key, instead in (("q_rest", "a posture task's q_rest"), ("max_error", "max_joint_speed")):
        if isinstance(simulation, Mapping) and key in simulation:
            raise InvalidExperiment(
                f"{shown}: [simulation] {key} is for files without [[task]] tables; use {instead}"
            )


def _task_specs(
    tables: Any, controllers: list[ControllerSpec], shown: str, base: Path | None
) -> tuple[TaskSpec, ...]:
    """The ``[[task]]`` tables checked, their laws against every ``[[controller]]``'s order
    (``base``: the file's folder, for a ``[task.trajectory]`` of ``type = "file"``)."""
    if not isinstance(tables, list) or not tables:
        raise InvalidExperiment(f"{shown}: expected [[task]] tables, got a single value")
    run_orders = [build_controller(c).order for c in controllers]
    specs = []
    for index, table in enumerate(tables, start=1):
        where = f"[[task]] #{index}"
        laws = _task_laws(as_table(table, where).get("law"), where)
        spec, _ = parse_task(table, index, tuple(law for law, _ in laws), base)
        orders = [order for _, order in laws]
        for i, (ctrl, order) in enumerate(zip(controllers, run_orders, strict=True), start=1):
            if orders and order not in orders:
                raise InvalidExperiment(
                    f"{spec.where}: its law is of order {orders[0]}, [[controller]] #{i} "
                    f"({ctrl.law}) of order {order}: give [[task.law]] tables, one per order"
                )
        specs.append(spec)
    names = [s.name for s in specs]
    for name in names:
        if names.count(name) > 1:
            raise InvalidExperiment(
                f"{shown}: two [[task]] tables share the name {name!r}; give each a distinct "
                'name = "..."'
            )
    return tuple(specs)


def _task_laws(value: Any, where: str) -> list[tuple[ControllerSpec, int]]:
    """A ``[[task]]``'s ``law``: one table or a list of them, at most one per order."""
    if value is None:
        return []
    tables = [value] if isinstance(value, Mapping) else value
    if not isinstance(tables, list) or not tables:
        raise InvalidExperiment(f"{where}: expected law as a table or a list of tables")
    out: list[tuple[ControllerSpec, int]] = []
    for j, table in enumerate(tables, start=1):
        shown = f"{where} law" if len(tables) == 1 else f"{where} law #{j}"
        law, label = check_controller_table(table, shown)
        order = build_controller(table, where=f"{shown} ({law})").order
        if any(order == o for _, o in out):
            raise InvalidExperiment(
                f"{where}: two laws of order {order}; give at most one per order"
            )
        out.append((ControllerSpec(law, label, frozen(table)), order))
    return out


def _task_uncertainty(
    tables: list[Any], specs: tuple[TaskSpec, ...]
) -> tuple[tuple[TaskSpec, ...], tuple[Uncertainty, ...]]:
    """``[[uncertainty]]`` of a multi-task file: each ``jacobian-offset`` (``task = NAME``)
    goes on its FrameTask; the others apply to the whole run."""
    by_name = {s.name: s for s in specs}
    others = []
    for i, raw in enumerate(tables, start=1):
        where = f"[[uncertainty]] #{i}"
        table = dict(as_table(raw, where))
        name = table.pop("task", None)
        if table.get("kind") != "jacobian-offset":
            if name is not None:
                raise InvalidExperiment(f"{where}: task applies to kind 'jacobian-offset' only")
            others.append(from_table(table, where=where))
            continue
        if name is None:
            raise InvalidExperiment(
                f'{where}: a jacobian-offset in a file with [[task]] tables needs task = "NAME" '
                f"(one of: {', '.join(by_name)})"
            )
        spec = by_name.get(as_string(name, "task", where))
        if spec is None:
            raise InvalidExperiment(
                f"{where}: no [[task]] named {name!r}; tasks: {', '.join(by_name)}"
            )
        if spec.table.get("kind") not in ("position", "orientation", "pose"):
            raise InvalidExperiment(
                f"{where}: task {name!r} is a {spec.kind} task; a Jacobian offset goes on a "
                "position, orientation or pose task"
            )
        if spec.jacobian_offset is not None:
            raise InvalidExperiment(f"{where}: task {name!r} has a Jacobian offset already")
        offset = from_table(table, where=where)
        assert isinstance(offset, JacobianOffset)
        by_name[spec.name] = dataclasses.replace(spec, jacobian_offset=offset)
    return tuple(by_name[s.name] for s in specs), tuple(others)


def _limit_tables(tables: Any, shown: str) -> tuple[LimitTableSpec, ...]:
    if not isinstance(tables, list):
        raise InvalidExperiment(f"{shown}: expected [[limit]] tables, got a single value")
    return tuple(parse_limit_table(t, i) for i, t in enumerate(tables, start=1))


def _limits_table(data: Mapping[str, Any], simulation: SimulationSpec) -> LimitsSpec | None:
    """The ``[limits]`` table, checked against the integrator (limits hold per held step)."""
    if "limits" not in data:
        return None
    if simulation.integrator != "semi-implicit-euler":
        raise InvalidExperiment(
            '[limits]: joint limits are enforced with integrator = "semi-implicit-euler" '
            f"(the command held over each step), not {simulation.integrator!r}"
        )
    return parse_limits(data["limits"])


def build_controller(
    table: Mapping[str, Any] | ControllerSpec, *, where: str = "[[controller]]"
) -> Controller:
    """A fresh, unbound controller from a ``[[controller]]`` table (or its spec).

    Raises:
        InvalidExperiment: Unknown law or key, or a wrong type.
        InvalidGain: A gain is not positive or finite (message prefixed with ``where``).
    """
    if isinstance(table, ControllerSpec):
        table = table.table
    law, _ = check_controller_table(table, where)
    cls = law_class(law)
    kwargs: dict[str, Any] = {}
    for gain in () if "bandwidth" in table else cls.gain_names:
        value = table[gain]
        kwargs[gain] = list(value) if isinstance(value, (list, tuple)) else float(value)
    for option in cls.option_values:
        if option in table:
            kwargs[option] = table[option]
    if "posture_gain" in table:
        kwargs["posture_gain"] = float(table["posture_gain"])
    inverse = inverse_table(table, where)
    if inverse is not None:
        kwargs["inverse"] = DampedInverse(**{k: float(v) for k, v in inverse.items()})
    try:
        if "bandwidth" in table:  # every nominal pole at -bandwidth (the law's own rule)
            return cls.matched(float(table["bandwidth"]), **kwargs)
        return cls(**kwargs)  # type: ignore[call-arg]
    except AikPinError as exc:
        raise _prefixed(exc, where) from None


def _prefixed(exc: AikPinError, where: str) -> AikPinError:
    """The same error with ``where`` in front of its message (once)."""
    return exc if str(exc).startswith(where) else type(exc)(f"{where}: {exc}")


def build_arm(spec: RobotSpec | Experiment) -> Arm:
    """Load the arm a ``[robot]`` table describes."""
    if isinstance(spec, Experiment):
        spec = spec.robot
    if spec.source == "urdf":
        return robots.load_arm(
            spec.name, spec.frame, spec.task, package_dirs=spec.package_dirs, root=spec.root
        )
    if spec.source == "example":
        return robots.example(spec.name, spec.frame, spec.task, root=spec.root)
    arm = robots.BUILTINS[spec.name](**dict(spec.params), root=spec.root)
    if (spec.frame or arm.frame) == arm.frame and spec.task == arm.task.name:
        return arm
    return robots.arm_from_model(
        arm.model,
        spec.frame or arm.frame,
        spec.task,
        name=arm.name,
        visual_model=arm.visual_model,
        collision_model=arm.collision_model,
        source=arm.source,
        urdf=arm.urdf,
    )


def initial_configuration(exp: Experiment, arm: Arm) -> np.ndarray:
    """``q0`` of ``[simulation]``, or the arm's neutral configuration; shape (nq,)."""
    if exp.simulation.q0 is None:
        return arm.neutral()
    q0 = np.array(exp.simulation.q0, dtype=float)
    if q0.shape != (arm.nq,):
        raise InvalidExperiment(
            f"[simulation]: expected q0 of {arm.nq} numbers for arm {arm.name!r} "
            f"(joints {', '.join(arm.joint_names)}), got {q0.size}"
        )
    return q0


def build_trajectory(exp: Experiment, arm: Arm, q0: np.ndarray | None = None) -> Trajectory:
    """The desired trajectory of ``[trajectory]`` for ``arm`` starting at ``q0``.

    See :func:`aik_pin.experiment.trajectory.trajectory_from_table`; ``q0`` defaults to the
    experiment's start.
    """
    start = initial_configuration(exp, arm) if q0 is None else q0
    return trajectory_from_table(exp.trajectory, arm, start)


def with_simulation(exp: Experiment, **changes: Any) -> Experiment:
    """A copy of ``exp`` with some ``[simulation]`` values replaced (e.g. a shorter run)."""
    unknown = set(changes) - {f.name for f in dataclasses.fields(SimulationSpec)}
    if unknown:
        raise InvalidExperiment(f"unknown [simulation] keys {sorted(unknown)}")
    return dataclasses.replace(exp, simulation=dataclasses.replace(exp.simulation, **changes))


def result_stem(exp: Experiment, label: str) -> str:
    """File stem ``<experiment>_<label>`` with characters outside ``[A-Za-z0-9._-]`` as ``-``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", f"{exp.name}_{label}")


def run_experiment(
    exp: Experiment,
    *,
    progress: Callable[[str], None] | None = None,
    compiled: bool | None = None,
) -> list[TrackingResult]:
    """Run every ``[[controller]]`` of ``exp`` on the same case.

    The arm is loaded once; ``track()`` copies it for the plant and the controller, so each
    run starts from the nominal model.

    Args:
        exp: A parsed experiment.
        progress: Called with one line of text after each controller's run.
        compiled: As :func:`aik_pin.track`.

    Returns:
        One result per controller, in file order, labelled as in the file.

    Raises:
        InvalidExperiment: ``exp`` has ``[[task]]`` tables (:func:`run_task_experiment`
            runs those).
    """
    if exp.multi_task:
        raise InvalidExperiment(
            f"{exp.name}: a file with [[task]] tables runs its tasks with `aik-pin run` "
            "(from Python: aik_pin.experiment.run_task_experiment); this takes single-task "
            "files only"
        )
    arm = build_arm(exp)
    q0 = initial_configuration(exp, arm)
    trajectory = build_trajectory(exp, arm, q0)
    sim = exp.simulation
    limits = None if exp.joint_limits is None else build_limits(exp.joint_limits, arm)
    results = []
    for i, spec in enumerate(exp.controllers, start=1):
        where = f"[[controller]] #{i} ({spec.law})"
        start = time.perf_counter()
        result = track(
            arm,
            trajectory,
            build_controller(spec, where=where),
            q0=q0,
            duration=sim.duration,
            dt=sim.dt,
            qdot0=sim.qdot0,
            uncertainty=exp.uncertainty,
            q_rest=sim.q_rest,
            max_error=sim.max_error,
            max_joint_speed=sim.max_joint_speed,
            integrator=sim.integrator,
            plant=build_plant(exp.plant),  # a fresh plant per law
            label=spec.label,
            joint_limits=limits,
            compiled=compiled,
        )
        results.append(result)
        if progress is not None:
            worst = float(np.max(result.metrics["max_abs"]))
            beyond = unreachable_fraction(result)
            status = "ok" if result.success else f"FAILED ({result.message})"
            if result.success and beyond > 0.0:
                status = f"UNREACHABLE ({beyond:.1%} of the targets beyond the arm's reach)"
            progress(
                f"[{i}/{len(exp.controllers)}] {spec.label}: {status}, max |e| = "
                f"{worst:.3g}, {time.perf_counter() - start:.1f} s"
            )
    return results


def run_task_experiment(
    exp: Experiment,
    *,
    progress: Callable[[str], None] | None = None,
    compiled: bool | None = None,
) -> list[TaskRun]:
    """Run every ``[[controller]]`` of a multi-task ``exp`` on all its ``[[task]]`` tables.

    Each law gets fresh tasks (a task keeps its start value) with the ``[limits]`` table as
    ``joint_limits`` and the ``[[limit]]`` tables as ``limits``. Every law's tasks are built
    and bound before the first run, so a bad frame or gain stops the file at once.

    Args:
        exp: A parsed experiment with ``[[task]]`` tables.
        progress: Called with one line of text after each controller's run.
        compiled: As :func:`aik_pin.track_tasks`.

    Returns:
        One :class:`~aik_pin.TaskRun` per controller, in file order, labelled as in the file.

    Raises:
        InvalidExperiment: ``exp`` has no ``[[task]]`` tables, or a table does not fit the
            arm (the message names it).
    """
    if not exp.multi_task:
        raise InvalidExperiment(f"{exp.name}: no [[task]] tables; run it with run_experiment")
    arm = build_arm(exp)
    q0 = initial_configuration(exp, arm)
    sim = exp.simulation
    joint_limits = None if exp.joint_limits is None else build_limits(exp.joint_limits, arm)
    for i, spec in enumerate(exp.controllers, start=1):  # every table against the arm first
        where = f"[[controller]] #{i} ({spec.label})"
        tasks = _built_tasks(exp, spec, arm, q0)
        try:
            TaskStack(tasks, build_controller(spec, where=where), arm.model)
        except AikPinError as exc:
            raise InvalidExperiment(f"{where}: {' '.join(str(exc).split())}") from None
    runs = []
    for i, spec in enumerate(exp.controllers, start=1):
        where = f"[[controller]] #{i} ({spec.label})"
        start = time.perf_counter()
        try:
            avoid, reported = build_collision(exp.collision, exp.obstacles, arm)
            run = track_tasks(
                arm,
                _built_tasks(exp, spec, arm, q0),
                build_controller(spec, where=where),
                q0=q0,
                duration=sim.duration,
                dt=sim.dt,
                qdot0=sim.qdot0,
                uncertainty=exp.uncertainty,
                joint_limits=joint_limits,
                limits=[*(build_limit(t) for t in exp.limit_tables), *avoid],
                integrator=sim.integrator,
                max_joint_speed=sim.max_joint_speed,
                label=spec.label,
                compiled=compiled,
                obstacles=reported,
            )
        except AikPinError as exc:
            raise InvalidExperiment(f"{where}: {' '.join(str(exc).split())}") from None
        runs.append(run)
        if progress is not None:
            status = "ok" if run.success else f"FAILED ({run.message})"
            worst = ", ".join(
                f"{s.name} {float(np.max(s.metrics['max_abs'], initial=0.0)):.3g}"
                for s in run.tasks
            )
            progress(
                f"[{i}/{len(exp.controllers)}] {spec.label}: {status}, max |e| {worst}, "
                f"{time.perf_counter() - start:.1f} s"
            )
    return runs


def _built_tasks(exp: Experiment, spec: ControllerSpec, arm: Arm, q0: np.ndarray) -> list[Any]:
    """Fresh tasks of ``exp`` for the run of ``spec``: each with its law of that law's order."""
    order = build_controller(spec).order
    tasks = []
    for task in exp.tasks:
        own = None
        for law in task.laws:
            candidate = build_controller(law, where=f"{task.where} law")
            if candidate.order == order:
                own = candidate
        built = build_task(task, arm, q0, own)
        try:
            built.bind(arm.model)
        except AikPinError as exc:
            raise InvalidExperiment(f"{task.where}: {' '.join(str(exc).split())}") from None
        tasks.append(built)
    return tasks

"""Multi-task runs: :func:`track_tasks` (what ``track(arm, [tasks], law)`` runs) and its
result, :class:`TaskRun`.

The loop is the single-task loop's, over a :class:`~aik_pin.ik.stack.TaskStack`: the
measured arm and the controller's model copy (edited by the uncertainties) each get one
:class:`~aik_pin.kinematics.Snapshot` pass per evaluation (one shared pass without
uncertainty), the stack forms and solves the command, and the kinematic plant advances by
semi-implicit Euler (``w = qdot + dt qddot``, ``q' = q (+) dt w``; the law states by
explicit Euler with the same rates) or RK4. The compiled path swaps the numerics of the
solve for their numba compilation (:mod:`aik_pin.ik.compiled`); everything else is this
module's code on both paths.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..checks import positive_number
from ..collision.obstacle import Obstacle
from ..collision.report import RunDistances
from ..collision.scene import CollisionScene
from ..controllers.base import Controller
from ..errors import InvalidInput, SolverFailure
from ..kinematics import Snapshot
from ..limits.base import Limit
from ..limits.collision import CollisionLimit
from ..limits.joints import joint_limits as joint_limit_objects
from ..model.arm import Arm
from ..model.limits import JointLimits
from ..sim.limits_report import result_fields
from ..sim.metrics import tracking_metrics
from ..tasks.base import KinematicTask
from ..uncertainty import Uncertainty, bind_all
from ..uncertainty.base import Bound
from . import numerics
from .stack import TaskStack, TickRecord

INTEGRATORS = ("semi-implicit-euler", "rk4")


@dataclass(frozen=True)
class TaskSamples:
    """One task over a run: coordinates, targets and errors, each shape (N, dim), and its
    law's states by name (N, dim); ``metrics`` as :func:`aik_pin.sim.metrics.tracking_metrics`
    in the task's units."""

    name: str
    kind: str
    priority: int
    axes: tuple[str, ...]
    units: tuple[str, ...]
    x: np.ndarray
    x_d: np.ndarray
    error: np.ndarray
    states: dict[str, np.ndarray]
    metrics: dict[str, Any]
    record: dict[str, Any]


@dataclass(frozen=True, repr=False)
class TaskRun:
    """What one multi-task run produced.

    Attributes:
        t: Sample times [s], shape (N,).
        q, qdot, qddot: Joint trajectory, shapes (N, nq), (N, nv), (N, nv).
        tasks: Per task its :class:`TaskSamples`, in the order given.
        damping_factor: Largest damping factor of any level per step, shape (N,).
        limited: True where a limit bound the command, shape (N,).
        law: The loop's law name; integrator, dt, success, message as ``TrackingResult``.
        limit_report, at_bound: The joint-limit report (``TrackingResult``'s).
        collision: The distances over the run, measured when first read
            (:attr:`collision_report`, :attr:`collision_distance`).
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    tasks: tuple[TaskSamples, ...]
    damping_factor: np.ndarray
    limited: np.ndarray
    law: str
    integrator: str
    dt: float
    success: bool
    message: str
    arm: str
    joint_names: tuple[str, ...]
    label: str = ""
    limit_report: Any = field(default_factory=dict)
    at_bound: np.ndarray | None = None
    collision: RunDistances | None = None

    def task(self, name: str) -> TaskSamples:
        """The samples of the task called ``name``."""
        for t in self.tasks:
            if t.name == name:
                return t
        raise InvalidInput(f"no task {name!r}; tasks: {', '.join(t.name for t in self.tasks)}")

    @property
    def within_limits(self) -> bool:
        """Whether every joint stayed within its limits (the report's verdict)."""
        return bool(self.limit_report.get("within", True))

    @property
    def collision_report(self) -> dict[str, Any]:
        """The distances over the run (:func:`aik_pin.collision.report.collision_report`),
        measured on first read."""
        return self.collision.report() if self.collision is not None else {}

    @property
    def collision_distance(self) -> np.ndarray | None:
        """Per sample the smallest distance of a pair [m] (``inf``: none within 0.1 m),
        shape (N,); measured on first read."""
        return self.collision.distance() if self.collision is not None else None

    @property
    def collision_free(self) -> bool:
        """False when a pair came within the collision margin or penetrated."""
        return bool(self.collision_report.get("free", True))

    def __repr__(self) -> str:
        errs = ", ".join(
            f"{s.name} max|e| {float(np.max(np.abs(s.error))) if s.error.size else 0.0:.3g}"
            for s in self.tasks
        )
        outcome = "ok" if self.success else f"stopped: {self.message}"
        return f"TaskRun({self.label or self.law}, {len(self.tasks)} tasks, {outcome}; {errs})"

    __str__ = __repr__


def track_tasks(
    arm: Arm,
    tasks: Sequence[KinematicTask],
    controller: Controller,
    *,
    q0: Sequence[float] | np.ndarray,
    duration: float,
    dt: float,
    qdot0: Sequence[float] | np.ndarray | None = None,
    uncertainty: Sequence[Uncertainty] | Uncertainty | None = None,
    joint_limits: JointLimits | bool | None = None,
    limits: Sequence[Limit] = (),
    integrator: str = "semi-implicit-euler",
    max_joint_speed: float = 1e3,
    max_error: float | None = None,
    label: str = "",
    compiled: bool | None = None,
    obstacles: Sequence[Obstacle] = (),
) -> TaskRun:
    """Run ``tasks`` on ``arm`` with ``controller`` as the law of every task without its own.

    Args:
        arm: The true arm (its model is not modified).
        tasks: The tasks; their targets are sampled on the time grid once.
        controller: The law (copied per task).
        q0, qdot0, duration, dt, integrator, max_joint_speed, label: As :func:`aik_pin.track`.
        uncertainty: Model edits of the controller's copy or of the plant (a Jacobian offset
            goes on a :class:`~aik_pin.tasks.FrameTask`'s ``jacobian_offset``).
        joint_limits: ``True`` (the URDF's) or a :class:`JointLimits`: adds the
            configuration, velocity and acceleration limits.
        limits: Further :class:`~aik_pin.limits.Limit` objects.
        max_error: The run stops (``success=False``) when any task's error passes this
            bound on one row; by default the arm's reach on rows in metres (the chain above
            a mobile root) and pi on rows in radians: a target the arm cannot come back
            from, an unreachable point or a joint value beyond half a turn.
        compiled: ``True``/``False`` forces the compiled or readable numerics; ``None``
            follows ``AIK_PIN_COMPILED`` (default readable for short runs).
        obstacles: Obstacles only reported on, not avoided (a
            :class:`~aik_pin.limits.CollisionLimit` in ``limits`` avoids its own); the
            distances of the arm's self pairs are reported in any case.

    Returns:
        A :class:`TaskRun`; on divergence it holds the samples up to the stop.
    """
    dt, duration = positive_number(dt, "dt"), positive_number(duration, "duration")
    max_joint_speed = positive_number(max_joint_speed, "max_joint_speed")
    if integrator not in INTEGRATORS:
        raise InvalidInput(
            f"unknown integrator {integrator!r}; expected one of: {', '.join(INTEGRATORS)}"
        )
    if not isinstance(controller, Controller):
        raise InvalidInput(f"expected an aik_pin Controller, got {type(controller).__name__}")
    q = arm.check_configuration(q0, "q0").copy()
    v = np.zeros(arm.nv) if qdot0 is None else arm.check_velocity(qdot0, "qdot0").copy()
    plant_arm, model_arm = arm.copy(), arm.copy()
    bound = bind_all(uncertainty, plant=plant_arm, controller=model_arm)
    _check_bound(bound)
    enforced: JointLimits | None
    if joint_limits is True:
        enforced = JointLimits.from_model(arm.model)
    elif joint_limits in (None, False):
        enforced = None
    elif isinstance(joint_limits, JointLimits):
        enforced = joint_limits
    else:
        raise InvalidInput(f"expected joint_limits as True or JointLimits, got {joint_limits!r}")
    all_limits = list(limits) + ([] if enforced is None else joint_limit_objects(enforced))
    if all_limits and integrator == "rk4":
        raise InvalidInput(
            "limits hold over the step the command is held (semi-implicit Euler); "
            "integrator 'rk4' evaluates the law between samples"
        )
    stack = TaskStack(tasks, controller, model_arm.model, all_limits, controller.inverse)
    avoiding = [lim for lim in all_limits if isinstance(lim, CollisionLimit)]
    report_scene, report_margin = _report_scene(arm, avoiding, obstacles)
    for lim in avoiding:
        lim.relaxed_steps = 0
    reach = max(arm.reach(), 1e-3)
    if max_error is not None:
        bound_rows = np.full(
            sum(t.dim for t in stack.tasks), positive_number(max_error, "max_error")
        )
    else:
        bound_rows = np.array(
            [
                (math.pi if unit == "rad" else reach) if t.bounded_error else math.inf
                for t in stack.tasks
                for unit in t.units
            ]
        )
    from .compiled import numerics_for

    solver = numerics_for(compiled)
    n = int(math.floor(duration / dt + 1e-9)) + 1
    t = np.arange(n) * dt
    measured = Snapshot(plant_arm.model, plant_arm.data)
    model = measured if not bound else Snapshot(model_arm.model, model_arm.data)
    measured.update(q, v)
    stack.start(measured)
    # the targets at every sample (index 2k with RK4, whose mid-steps are 2k + 1)
    rk4 = integrator == "rk4"
    times = np.repeat(t, 2)[:-1] + np.tile([0.0, 0.5 * dt], n)[:-1] if rk4 else t
    grids = [task.targets(times) for task in stack.tasks]
    stack.set_targets(grids)
    if rk4:
        grids = [(g[0][::2], g[1][::2], g[2][::2]) for g in grids]
    stride = 2 if rk4 else 1

    order = stack.order
    z = stack.states()
    qs, vs, qdds = np.zeros((n, arm.nq)), np.zeros((n + 1, arm.nv)), np.zeros((n, arm.nv))
    lams, limited = np.zeros(n), np.zeros(n, dtype=bool)
    total = sum(task.dim for task in stack.tasks)
    all_units = [unit for task in stack.tasks for unit in task.units]
    x_rec, e_rec = np.zeros((n, total)), np.zeros((n, total))
    zs = np.zeros((n, z.size))
    vs[0] = v
    success, message, k_end = True, "ok", n

    def evaluate(tk: float, desired: Any, qk: np.ndarray, vk: np.ndarray, zk: np.ndarray):
        for b in bound:
            b.update(tk)
        measured.update(qk, vk, check=False)
        if model is not measured:
            model.update(qk, vk, check=False)
        if isinstance(desired, int):
            return stack.step_at(desired, tk, measured, model, zk, dt, solver)
        return stack.step(tk, desired, measured, model, zk, dt, solver)

    def rates_of(result: Any) -> np.ndarray:
        return np.array(result.state_rates)  # a copy: the stack reuses its buffer

    record = TickRecord(
        n=n,
        bound_rows=bound_rows,
        max_speed=max_joint_speed,
        y=np.zeros(arm.nv),
        level_lams=np.zeros(stack.starts.size - 1),
        a=np.zeros((total, arm.nv)),
        b=np.zeros(total),
        lo=np.zeros(arm.nv),
        hi=np.zeros(arm.nv),
        arrays=(qs, vs, qdds, zs, lams, limited, x_rec, e_rec),
    )
    stopped = {
        numerics.TICK_NONFINITE: "non-finite command",
        numerics.TICK_SPEED: f"joint speed beyond {max_joint_speed:g}",
    }
    for k in range(n):
        if k == 1 and solver is not numerics:
            stack.use_entry(solver)
        if rk4:
            try:
                res = evaluate(float(t[k]), stride * k, q, v, z)
            except SolverFailure as exc:
                success, message, k_end = False, f"{exc} at t = {t[k]:.4g} s", k
                break
            status = numerics.finish_tick(
                k, n, res.command, res.damping_factor, res.limited, q, v, z, res.state_rates,
                res.x, res.error, order, dt, bound_rows,
                max_joint_speed if k + 1 == n else math.inf, *record.arrays,
            )  # fmt: skip
            if status == numerics.TICK_OK and k + 1 < n:
                z = zs[k].copy()  # finish_tick advanced z by Euler: RK4 restarts from the sample
                q, v, z, w = _rk4(
                    evaluate, rates_of, 2 * k + 1, 2 * k + 2, t[k], dt, q, v, z, res, order, arm
                )
                qdds[k] = res.command if order == 2 else (w - vs[k]) / dt
                vs[k + 1] = w
                if not max(abs(float(w.max())), abs(float(w.min()))) < max_joint_speed:
                    status = numerics.TICK_SPEED
        else:
            for b in bound:
                b.update(float(t[k]))
            measured.update(q, v, check=False)
            if model is not measured:
                model.update(q, v, check=False)
            try:
                status = stack.tick(k, float(t[k]), measured, model, z, dt, solver, record)
            except SolverFailure as exc:
                success, message, k_end = False, f"{exc} at t = {t[k]:.4g} s", k
                break
            if status == numerics.TICK_OK and k + 1 < n:
                v = vs[k + 1]
                q = np.asarray(pin.integrate(arm.model, q, dt * v))
        if status == numerics.TICK_BOUND:
            row = int(np.argmax(np.abs(e_rec[k]) > bound_rows))
            name = next(
                t.name
                for i, t in enumerate(stack.tasks)
                if stack.rows_of(i).start <= row < stack.rows_of(i).stop
            )
            success, message, k_end = (
                False,
                f"the {name!r} task's error passed {bound_rows[row]:.3g} "
                f"{all_units[row]} at t = {t[k]:.4g} s (an unreachable target, or a diverging law)",
                k + 1,
            )
            break
        if status != numerics.TICK_OK:
            success, message, k_end = False, f"{stopped[status]} at t = {t[k]:.4g} s", k + 1
            break
    sl = slice(0, k_end)
    distances = RunDistances(
        report_scene,
        t[sl],
        qs[sl],
        report_margin,
        avoiding[0].relaxed_steps if avoiding else 0,
    )
    samples = []
    offset = 0
    for i, task in enumerate(stack.tasks):
        ctrl, size = stack.laws[i], stack.state_sizes[i]
        block = zs[sl, offset : offset + size]
        offset += size
        states = {
            name: block[:, j * task.dim : (j + 1) * task.dim]
            for j, name in enumerate(ctrl.state_names)
        }
        x_d = _shown_targets(task, grids[i][0][sl])
        rows = stack.rows_of(i)
        metrics = tracking_metrics(t[sl], e_rec[sl, rows], qdds[sl])
        samples.append(
            TaskSamples(
                name=task.name,
                kind=task.record()["kind"],
                priority=task.priority,
                axes=task.axes,
                units=task.units,
                x=x_rec[sl, rows],
                x_d=x_d,
                error=e_rec[sl, rows],
                states=states,
                metrics=dict(metrics),
                record=task.record(),
            )
        )
    return TaskRun(
        t=t[sl],
        q=qs[sl],
        qdot=vs[:-1][sl],
        qddot=qdds[sl],
        tasks=tuple(samples),
        damping_factor=lams[sl],
        limited=limited[sl],
        law=controller.law,
        integrator=integrator,
        dt=dt,
        success=success,
        message=message,
        arm=arm.name,
        joint_names=arm.joint_names,
        label=label or controller.law,
        **result_fields(
            enforced or JointLimits.from_model(arm.model),
            qs[sl],
            vs[:-1][sl],
            enforced=enforced is not None,
        ),
        collision=distances,
    )


def _report_scene(
    arm: Arm, avoiding: list[CollisionLimit], obstacles: Sequence[Obstacle]
) -> tuple[Callable[[], CollisionScene | None], float]:
    """What makes the scene the run's report measures (built when the report is first
    read), and its margin [m]: the collision limit's scene (with ``obstacles`` added when
    given), else the arm's self pairs and ``obstacles`` with margin 0."""
    obstacles = [obstacles] if isinstance(obstacles, Obstacle) else list(obstacles)
    for obs in obstacles:  # checked now, though the scene is built when first read
        if not isinstance(obs, Obstacle):
            raise InvalidInput(f"expected aik_pin Obstacle objects, got {type(obs).__name__}")
    if len(avoiding) > 1:
        raise InvalidInput("expected at most one CollisionLimit in limits")
    if avoiding:
        limit = avoiding[0]
        if not obstacles:
            return (lambda: limit.scene), limit.margin
        return (lambda: CollisionScene(arm, [*limit.scene.obstacles, *obstacles])), limit.margin
    if arm.collision_model is None and not obstacles:
        return (lambda: None), 0.0
    return (lambda: CollisionScene(arm, obstacles)), 0.0


def _shown_targets(task: KinematicTask, x_d_full: np.ndarray) -> np.ndarray:
    """The targets on the task's rows (the full coordinates are kept for the error)."""
    rows = getattr(task, "rows", None)
    if rows is not None and x_d_full.shape[1] != task.dim:
        return x_d_full[:, rows]
    return x_d_full


def _check_bound(bound: list[Bound]) -> None:
    """Refuse uncertainties that edit one task's rows (they belong on a task)."""
    for b in bound:
        kind = b.record.get("kind", "")
        if (
            type(b).jacobian is not Bound.jacobian
            or type(b).plant_velocity is not Bound.plant_velocity
        ):
            raise InvalidInput(
                f"uncertainty {kind!r} edits one task's rows; with several tasks give it to a "
                "FrameTask (jacobian_offset=...)"
            )


def _rk4(evaluate, rates_of, mid, end, tk, dt, q, v, z, first, order, arm):  # noqa: ANN001, ANN202
    """One RK4 step of ``(q, v, z)`` from the first stage's result ``first``."""
    integ = arm.model

    def deriv(res: Any, vk: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if order == 2:
            return vk, res.command, rates_of(res)
        return res.command, np.zeros_like(vk), rates_of(res)

    k1 = deriv(first, v)
    states = []
    for h, des, kprev in ((0.5 * dt, mid, k1), (0.5 * dt, mid, None), (dt, end, None)):
        base = kprev if kprev is not None else states[-1]
        qk = np.asarray(pin.integrate(integ, q, h * base[0]))
        vk = v + h * base[1] if order == 2 else base[0]
        zk = z + h * base[2]
        res = evaluate(tk + h, des, qk, vk, zk)
        states.append(deriv(res, vk))
    k2, k3, k4 = states
    dq = (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]) / 6.0
    dv = (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]) / 6.0
    dz = (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]) / 6.0
    q_next = np.asarray(pin.integrate(integ, q, dt * dq))
    v_next = v + dt * dv if order == 2 else k4[0]
    return q_next, v_next, z + dt * dz, v_next

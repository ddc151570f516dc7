"""``track()``: a simulated robot driving a :class:`~aik_pin.sim.tracker.Tracker`.

The plant is the true arm; the controller sees the plant's measured task pose and velocity,
and its own Jacobian from its *copy* of the arm, which the uncertainty may perturb. By
default the plant is a kinematic double integrator on the joints, integrated at a fixed
step over the closed loop's rate function (:mod:`aik_pin.sim.integrators`: semi-implicit
Euler, or RK4). ``plant=`` puts another plant under the same tracker (e.g. MuJoCo).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

from ..checks import available_memory, gib, positive_number
from ..controllers.base import Controller
from ..errors import InvalidInput, SolverFailure
from ..model.arm import Arm
from ..model.limits import JointLimits
from ..renames import renamed_keywords
from ..trajectories import Trajectory
from ..uncertainty import Uncertainty
from ..uncertainty.signals import SignalChain, split_signals
from . import compiled as compiled_path
from .closed_loop import ClosedLoop, stack_desired
from .desired import sample_trajectory
from .integrators import Divergence, Recorder, euler, rk4
from .limits_report import result_fields
from .metrics import tracking_metrics
from .plant import Plant, drive
from .results import TrackingResult
from .signal_loop import signal_tick
from .tracker import Tracker, enforced_limits

INTEGRATOR = "semi-implicit-euler"
#: Fixed-step integrators of :func:`track` (also the values of ``[simulation] integrator``).
INTEGRATORS = (INTEGRATOR, "rk4")


#: Most steps a run may have: beyond it ``t`` alone would not fit any machine (8 bytes a
#: step), and ``k * dt`` no longer resolves one step (2**53 is float64's last exact integer).
MAX_STEPS = 10**12


def step_count(duration: float, dt: float) -> int:
    """Steps of a run of ``duration`` at ``dt`` [s], rounded to whole steps.

    Raises:
        InvalidInput: Fewer than one step, or more than :data:`MAX_STEPS` (``dt = 1e-320``
            overflows the ratio), with the figure.
    """
    ratio = duration / dt
    if not math.isfinite(ratio) or ratio > MAX_STEPS:
        raise InvalidInput(
            f"duration {duration:g} s at dt = {dt:g} s asks for {ratio:.3g} steps; at most "
            f"{MAX_STEPS:.0e} are possible: raise dt or shorten duration"
        )
    steps = int(round(ratio))
    if steps < 1:
        raise InvalidInput(f"duration {duration} s is shorter than one step dt = {dt} s")
    return steps


def time_grid(duration: float, dt: float) -> np.ndarray:
    """Sample times ``0, dt, ..., duration`` [s]; ``duration`` is rounded to whole steps."""
    return np.arange(step_count(duration, dt) + 1) * dt


def run_memory(samples: int, arm: Arm, n_states: int, *, rk4: bool = False) -> int:
    """Memory a run's recorded samples take [bytes], estimated before any is allocated.

    Per sample, in float64 columns: the time; the desired samples and their stacked copy
    (6 m, 12 m with RK4's midpoints); the recorder's table (nq + 2 nv + 1 + 3 m + S m); the
    result's read-only copies of those (the same again, with x, x_d, xdot, xdot_d and the
    error: 5 m); and the joint-limit report's per-joint temporaries (3 nv).
    """
    m, nq, nv = arm.task.dim, arm.nq, arm.nv
    recorded = 1 + nq + 2 * nv + 1 + 3 * m + n_states * m
    columns = 2 * recorded + (12 if rk4 else 6) * m + 5 * m + 3 * nv + 2
    return samples * columns * 8


def check_run_memory(samples: int, arm: Arm, n_states: int, *, rk4: bool, dt: float) -> None:
    """Refuse a run whose samples (:func:`run_memory`) exceed the memory available now.

    Raises:
        InvalidInput: The estimate and what the machine has, in the message.
    """
    need = run_memory(samples, arm, n_states, rk4=rk4)
    have = available_memory()
    if need > have:
        raise InvalidInput(
            f"a run of {samples - 1:,} steps (dt = {dt:g} s) needs about {gib(need)} for its "
            f"samples; this machine has {gib(have)} available: raise dt or shorten duration"
        )


def unreachable_mask(arm: Arm, x_d: np.ndarray) -> np.ndarray:
    """True where the desired position lies beyond the arm's reach from its first joint.

    A free-flyer root reaches everywhere: never. A planar root moves in the world's
    ``(x, y)`` plane without bound, so only the height counts: ``|z_d - z_root|`` beyond
    the reach of the chain above the root (:meth:`~aik_pin.model.arm.Arm.reach`).
    """
    if arm.root == "free-flyer":
        return np.zeros(x_d.shape[0], dtype=bool)
    if arm.root == "planar":
        if 2 not in arm.task.rows:
            return np.zeros(x_d.shape[0], dtype=bool)
        height = float(arm.model.jointPlacements[1].translation[2])
        return np.abs(x_d[:, arm.task.rows.index(2)] - height) > arm.reach() + 1e-9
    rows = [i for i, r in enumerate(arm.task.rows) if r < 3]
    base = np.asarray(arm.model.jointPlacements[1].translation)[[arm.task.rows[i] for i in rows]]
    dist = np.linalg.norm(x_d[:, rows] - base, axis=1)
    return dist > arm.reach() + 1e-9


@renamed_keywords(limits="joint_limits")
def track(
    arm: Arm,
    trajectory: Trajectory,
    controller: Controller,
    *,
    q0: Sequence[float] | np.ndarray,
    duration: float,
    dt: float,
    qdot0: Sequence[float] | np.ndarray | None = None,
    uncertainty: Sequence[Uncertainty] | Uncertainty | None = None,
    initial_states: dict[str, np.ndarray] | None = None,
    q_rest: Sequence[float] | np.ndarray | None = None,
    max_error: float | None = None,
    max_joint_speed: float = 1e3,
    integrator: str = INTEGRATOR,
    plant: Plant | None = None,
    label: str = "",
    joint_limits: JointLimits | bool | None = None,
    anti_windup: bool = True,
    compiled: bool | None = None,
) -> TrackingResult:
    """Track ``trajectory`` with ``controller`` on ``arm``.

    Args:
        arm: The true arm (plant). Neither it nor its model is modified.
        trajectory: Desired task trajectory; its ``dim`` must equal the task's.
        controller: An unbound or bound law; it is bound to the task and reset here.
        q0: Initial joint positions, shape (nq,).
        duration: Length of the run [s].
        dt: Fixed control step [s].
        qdot0: Initial joint velocities, shape (nv,); zero by default.
        uncertainty: Perturbations of the controller's model copy or of the plant, and
            errors of the loop's signals (:mod:`aik_pin.uncertainty.signals`: noise,
            quantization, delay, servo lag; semi-implicit Euler on the kinematic plant
            only, on the readable path).
        initial_states: Initial controller states by name; zero otherwise.
        q_rest: Rest posture for the null-space term of redundant tasks; ``q0`` by default.
        max_error: The run stops (``success=False``) when any ``|e_i|`` exceeds this. By
            default the bound is the arm's reach [m] on position axes and pi on angles: an
            end effector farther off than the arm is long, or turned more than half a turn
            away, has left the task (see :func:`error_bounds`).
        max_joint_speed: The run stops when ``|qdot|`` exceeds this [rad/s or m/s].
        integrator: ``"semi-implicit-euler"`` (default: a controller that holds its command
            over each step, first order in ``dt``) or ``"rk4"`` (the continuous closed loop,
            fourth order, four evaluations per step); for the built-in kinematic plant.
        plant: Another :class:`~aik_pin.sim.plant.Plant` to move the joints (it integrates
            itself between ticks); ``None`` is the kinematic plant.
        label: Label stored in the result.
        joint_limits: Joint limits to enforce (a :class:`~aik_pin.model.limits.JointLimits`,
            or ``True`` for the URDF's), with the semi-implicit Euler integrator or a plant.
            Every result reports the limits either way (``result.limit_report``), against
            these or, when none are enforced, the arm's URDF limits.
        anti_windup: With ``joint_limits``, freeze the law's states on the task axes a limit
            holds back (see :func:`aik_pin.controllers.antiwindup.freeze_windup`).
        compiled: The compiled step (``True``) or the readable one (``False``) where the
            compiled one covers the loop; ``None`` chooses by the run's length
            (:func:`aik_pin.sim.compiled.wanted`). Both give the same numbers.

    Returns:
        The :class:`TrackingResult`; on divergence it holds the samples up to the stop.
    """
    if _is_tasks(trajectory):
        raise InvalidInput(
            "track() follows one trajectory; run a list of tasks with "
            "aik_pin.track_tasks(arm, tasks, law, ...)"
        )
    dt = positive_number(dt, "dt")
    duration = positive_number(duration, "duration")
    error_bound = error_bounds(arm, max_error)
    max_joint_speed = positive_number(max_joint_speed, "max_joint_speed")
    if integrator not in INTEGRATORS:
        raise InvalidInput(
            f"unknown integrator {integrator!r}; expected one of: {', '.join(INTEGRATORS)}"
        )
    if plant is not None and not isinstance(plant, Plant):
        raise InvalidInput(f"expected a Plant (reset, advance, record), got {type(plant).__name__}")
    if plant is not None and integrator != INTEGRATOR:
        raise InvalidInput(
            f"integrator {integrator!r} is for the kinematic plant; "
            f"a {plant.engine} plant integrates itself"
        )
    if not isinstance(controller, Controller):
        raise InvalidInput(f"expected an aik_pin Controller, got {type(controller).__name__}")
    uncertainty, signal_errors = split_signals(uncertainty)
    if signal_errors and (plant is not None or integrator != INTEGRATOR):
        kinds = ", ".join(dict.fromkeys(e.kind for e in signal_errors))
        where = f"a {plant.engine} plant" if plant is not None else f"integrator {integrator!r}"
        raise InvalidInput(
            f"uncertainty {kinds} runs on the kinematic plant with semi-implicit Euler, "
            f"not with {where}"
        )
    q = arm.check_configuration(q0, "q0").copy()
    v = np.zeros(arm.nv) if qdot0 is None else arm.check_velocity(qdot0, "qdot0").copy()
    if q_rest is not None:
        arm.check_configuration(q_rest, "q_rest")

    task, m = arm.task, arm.task.dim
    task.check_trajectory(trajectory)  # its dimension, and its axes when it declares them
    rk4_mid = integrator == "rk4" and plant is None
    samples = step_count(duration, dt) + 1
    check_run_memory(samples, arm, len(controller.state_names), rk4=rk4_mid, dt=dt)
    t = time_grid(duration, dt)
    x_d, xdot_d, xddot_d = sample_trajectory(trajectory, t, m)
    enforced = enforced_limits(arm, joint_limits)
    if enforced is not None and plant is None and integrator != INTEGRATOR:
        raise InvalidInput(
            "joint limits are enforced over the step the command is held (semi-implicit "
            f"Euler); integrator {integrator!r} evaluates the law between samples"
        )
    tracker = Tracker(
        arm,
        trajectory,
        controller,
        uncertainty=uncertainty,
        q_rest=q_rest,
        period=dt,
        joint_limits=enforced,
        anti_windup=anti_windup,
        compiled=False,  # the run's own choice below, by its length
    )
    desired = stack_desired(controller.order, x_d, xdot_d, xddot_d)
    tracker.desired.use_grid(t, desired)
    tracker.reset(q, v, 0.0, states=initial_states)
    loop = tracker.loop
    assert loop is not None
    if not signal_errors:  # the compiled step does not apply signal errors
        if compiled is None:
            loop.use_compiled(t.size * (4 if integrator == "rk4" and plant is None else 1))
        else:
            loop.take_compiled(compiled_path.tracker_wants(bool(compiled)))
    unreachable = unreachable_mask(tracker.measured_arm, x_d)
    notes: list[str] = []
    if unreachable.any():
        first = float(t[np.argmax(unreachable)])
        notes.append(
            f"{int(unreachable.sum())} of {t.size} desired samples lie beyond the arm's reach "
            f"({tracker.measured_arm.reach():.3g} m), the first at t = {first:.4g} s"
        )
        warnings.warn(notes[-1], RuntimeWarning, stacklevel=2)

    rec = Recorder(t.size, loop, q, v)
    stops = (error_bound, max_joint_speed, divergence_test(task.axes, task.units))
    try:
        if signal_errors:
            chain = SignalChain(signal_errors, arm.nq, arm.nv, m, q, v, controller.order)
            tick = signal_tick(loop, rec, desired, dt, chain)
            success, message, k_end = euler(
                loop, rec, t, desired, tracker.z, dt, *stops, signals=tick
            )
        elif plant is not None:
            success, message, k_end = drive(tracker, plant, rec, t, dt, *stops)
        elif integrator == "rk4":
            mid = sample_trajectory(trajectory, t[:-1] + 0.5 * dt, m)
            desired_mid = stack_desired(controller.order, *mid)
            success, message, k_end = rk4(loop, rec, t, desired, desired_mid, tracker.z, dt, *stops)
        else:
            success, message, k_end = euler(loop, rec, t, desired, tracker.z, dt, *stops)
    except SolverFailure as exc:  # the limited solve's QP: the run diverged there
        success, message, k_end = _solver_stop(exc, loop, rec, t)
    message = unreachable_message(success, message, unreachable[: max(k_end, 1)], notes)
    for name, value in rec.states_by_name(k_end).items():  # where the run left them
        controller.states[name][:] = value[-1]

    sl = slice(0, k_end)
    out_e = rec.e[sl]
    return TrackingResult(
        t=t[sl],
        q=rec.q[sl],
        qdot=rec.v[:-1][sl],
        qddot=rec.qdd[sl],
        x=rec.x_xdot[sl, :m],
        x_d=x_d[sl],
        xdot=rec.x_xdot[sl, m:],
        xdot_d=xdot_d[sl],
        error=out_e,
        damping_factor=rec.lam[sl],
        unreachable=unreachable[sl],
        states={k: v[sl] for k, v in rec.states_by_name(k_end).items()},
        axes=task.axes,
        units=task.units,
        joint_names=arm.joint_names,
        law=controller.law,
        options=controller.options(),
        uncertainty=tuple(b.record for b in tracker.bound)
        + tuple(e.record() for e in signal_errors),
        integrator=integrator if plant is None else plant.engine,
        dt=dt,
        success=success,
        message=message,
        metrics=tracking_metrics(t[sl], out_e, rec.qdd[sl], unreachable[sl]),
        arm=arm.name,
        frame=arm.frame,
        task=task.name,
        label=label or controller.law,
        warnings=tuple(notes),
        plant={"engine": "kinematic"} if plant is None else plant.record(),
        **result_fields(
            enforced or JointLimits.from_model(arm.model),
            rec.q[sl],
            rec.v[:-1][sl],
            enforced=enforced is not None,
        ),
    )


def _is_tasks(value: object) -> bool:
    """True for a task of :mod:`aik_pin.tasks` or a list of them."""
    from ..tasks.base import KinematicTask

    if isinstance(value, KinematicTask):
        return True
    return isinstance(value, (list, tuple)) and any(isinstance(v, KinematicTask) for v in value)


def unreachable_message(
    success: bool, message: str, unreachable: np.ndarray, notes: Sequence[str]
) -> str:
    """The stop message, led by ``unreachable: ...`` when the run failed after samples
    flagged beyond reach before the run (``unreachable`` up to the stop, ``notes[0]`` the
    reach warning)."""
    if success or not unreachable.any() or not notes:
        return message
    return f"unreachable: {notes[0]}; {message}"


def error_bounds(arm: Arm, max_error: float | None) -> np.ndarray:
    """Per-axis error bound of the divergence check, shape (m,).

    ``max_error`` for every axis when given; otherwise the arm's reach on position axes
    [m] and pi on angles [rad]. On a planar or free-flyer root the reach is that of the
    chain above the root (:meth:`~aik_pin.model.arm.Arm.reach`): an error that large means
    the frame is farther from the desired point than the arm alone could fold back.
    """
    if max_error is not None:
        return np.full(arm.task.dim, positive_number(max_error, "max_error"))
    reach = max(arm.reach(), 1e-3)
    return np.array([math.pi if unit == "rad" else reach for unit in arm.task.units])


def _solver_stop(
    exc: SolverFailure, loop: ClosedLoop, rec: Recorder, t: np.ndarray
) -> tuple[bool, str, int]:
    """Stop a run whose limited solve failed at ``exc.t``: that sample keeps its measured
    pose, error and states, with a zero command (as a diverged step does)."""
    k = min(int(np.searchsorted(t, exc.t)), t.size - 1) if exc.t is not None else 0
    rec.x_xdot[k], rec.e[k], rec.qdd[k], rec.lam[k] = loop.measured_state, loop.error, 0.0, 0.0
    rec.states[k] = loop.z_view.reshape(loop.n_states, loop.m)
    return False, f"diverged at t = {float(t[k]):.6g} s: {exc}", k + 1


def divergence_test(axes: Sequence[str], units: Sequence[str]) -> Divergence:
    """The divergence test of a task with these axes and units: why the run must stop, or
    ``""`` (the messages name the axis and give the values with their unit)."""

    def divergence(
        e: np.ndarray, v_next: np.ndarray, max_error: np.ndarray, max_speed: float
    ) -> str:
        if not np.all(np.isfinite(v_next)):
            return "non-finite joint command"
        over = np.abs(e) > max_error
        if np.any(over):
            i = int(np.argmax(np.abs(e) - max_error))
            u = units[i]
            return (
                f"task error {abs(float(e[i])):.4g} {u} on axis {axes[i]} exceeds its bound "
                f"{max_error[i]:.4g} {u}"
            )
        speed = float(np.max(np.abs(v_next)))
        if speed > max_speed:
            return f"joint speed {speed:.3g} rad/s or m/s exceeds max_joint_speed {max_speed:g}"
        return ""

    return divergence

"""``track()``: run one inverse-kinematics law on an arm along a trajectory.

The loop (see ``DESIGN.md``): the plant is the true arm; the controller sees the plant's
measured task pose and velocity, and its own Jacobian from its *copy* of the arm, which the
uncertainty may perturb. The plant is a kinematic double integrator on the joints,
integrated at a fixed step by semi-implicit Euler::

    qdot[k+1] = qdot[k] + dt * qddot[k]
    q[k+1]    = q[k] (+) dt * qdot[k+1]        (pin.integrate)

Controller states (surface, integral, adaptive estimate) are integrated by explicit Euler
with the same step. A velocity-level law sets ``qdot[k+1]`` to its command directly.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

from ..controllers.base import Controller
from ..errors import InvalidInput
from ..model.arm import Arm
from ..trajectories import Trajectory, positive_number
from ..uncertainty import Uncertainty, bind_all
from .loop import StepLoop, stack_desired
from .loop_rk4 import RK4Loop
from .metrics import tracking_metrics
from .results import TrackingResult

INTEGRATOR = "semi-implicit-euler"
#: Fixed-step integrators of :func:`track` (also the values of ``[simulation] integrator``).
INTEGRATORS = (INTEGRATOR, "rk4")


def time_grid(duration: float, dt: float) -> np.ndarray:
    """Sample times ``0, dt, ..., duration`` [s]; ``duration`` is rounded to whole steps."""
    steps = int(round(duration / dt))
    if steps < 1:
        raise InvalidInput(f"duration {duration} s is shorter than one step dt = {dt} s")
    return np.arange(steps + 1) * dt


def sample_trajectory(trajectory: Trajectory, t: np.ndarray, dim: int) -> tuple[np.ndarray, ...]:
    """Sample a trajectory on a time grid and check its shape and values."""
    if getattr(trajectory, "dim", None) != dim:
        raise InvalidInput(
            f"expected a trajectory of dimension {dim} for this task, "
            f"got {getattr(trajectory, 'dim', None)}"
        )
    samples = trajectory.sample(t)
    for name, arr in zip(("x_d", "xdot_d", "xddot_d"), samples, strict=True):
        if np.shape(arr) != (t.size, dim):
            raise InvalidInput(
                f"trajectory {name} has shape {np.shape(arr)}, expected {(t.size, dim)}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(f"trajectory {name} is not finite")
    return tuple(np.ascontiguousarray(a, dtype=float) for a in samples)


def unreachable_mask(arm: Arm, x_d: np.ndarray) -> np.ndarray:
    """True where the desired position lies beyond the arm's reach from its first joint."""
    rows = [i for i, r in enumerate(arm.task.rows) if r < 3]
    base = np.asarray(arm.model.jointPlacements[1].translation)[[arm.task.rows[i] for i in rows]]
    dist = np.linalg.norm(x_d[:, rows] - base, axis=1)
    return dist > arm.reach() + 1e-9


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
    label: str = "",
) -> TrackingResult:
    """Track ``trajectory`` with ``controller`` on ``arm``.

    Args:
        arm: The true arm (plant). Neither it nor its model is modified.
        trajectory: Desired task trajectory; its ``dim`` must equal the task's.
        controller: An unbound or bound law; it is bound to the task and reset here.
        q0: Initial joint positions, shape (nq,).
        duration: Length of the run [s].
        dt: Fixed step [s].
        qdot0: Initial joint velocities, shape (nv,); zero by default.
        uncertainty: Perturbations of the controller's model copy or of the plant.
        initial_states: Initial controller states by name; zero otherwise.
        q_rest: Rest posture for the null-space term of redundant tasks; ``q0`` by default.
        max_error: The run stops (``success=False``) when any ``|e_i|`` exceeds this. By
            default the bound is the arm's reach [m] on position axes and pi on angles: an
            end effector farther off than the arm is long, or turned more than half a turn
            away, has left the task (see :func:`error_bounds`).
        max_joint_speed: The run stops when ``|qdot|`` exceeds this [rad/s or m/s].
        integrator: ``"semi-implicit-euler"`` (default: a controller that holds its command
            over each step, first order in ``dt``) or ``"rk4"`` (the continuous closed loop,
            fourth order, four evaluations per step; see :mod:`aik_pin.sim.loop_rk4`).
        label: Label stored in the result.

    Returns:
        The :class:`TrackingResult`; on divergence it holds the samples up to the stop.
    """
    dt = positive_number(dt, "dt")
    duration = positive_number(duration, "duration")
    error_bound = error_bounds(arm, max_error)
    max_joint_speed = positive_number(max_joint_speed, "max_joint_speed")
    if integrator not in INTEGRATORS:
        raise InvalidInput(
            f"unknown integrator {integrator!r}; expected one of: {', '.join(INTEGRATORS)}"
        )
    if not isinstance(controller, Controller):
        raise InvalidInput(f"expected an aik_pin Controller, got {type(controller).__name__}")
    q = arm.check_configuration(q0, "q0").copy()
    v = np.zeros(arm.nv) if qdot0 is None else arm.check_velocity(qdot0, "qdot0").copy()
    rest = q.copy() if q_rest is None else arm.check_configuration(q_rest, "q_rest")

    task, m = arm.task, arm.task.dim
    t = time_grid(duration, dt)
    x_d, xdot_d, xddot_d = sample_trajectory(trajectory, t, m)
    controller.bind(m)
    controller.reset(**(initial_states or {}))

    plant, model_copy = arm.copy(), arm.copy()
    bound = bind_all(uncertainty, plant=plant, controller=model_copy)
    unreachable = unreachable_mask(plant, x_d)
    notes: list[str] = []
    if unreachable.any():
        first = float(t[np.argmax(unreachable)])
        notes.append(
            f"{int(unreachable.sum())} of {t.size} desired samples lie beyond the arm's reach "
            f"({plant.reach():.3g} m), the first at t = {first:.4g} s"
        )
        warnings.warn(notes[-1], RuntimeWarning, stacklevel=2)

    run: StepLoop | RK4Loop
    if integrator == "rk4":
        mid = sample_trajectory(trajectory, t[:-1] + 0.5 * dt, m)
        run = RK4Loop(
            plant,
            model_copy,
            bound,
            controller,
            stack_desired(controller.order, x_d, xdot_d, xddot_d),
            stack_desired(controller.order, *mid),
            q,
            v,
            rest,
            dt,
        )
    else:
        run = StepLoop(plant, model_copy, bound, controller, x_d, xdot_d, xddot_d, q, v, rest, dt)
    success, message, k_end = run.loop(t, error_bound, max_joint_speed, _divergence)
    message = unreachable_message(success, message, unreachable[: max(k_end, 1)], notes)
    out_x, out_xd, out_e = run.x_xdot_e(x_d, k_end)
    out_q, out_v, out_qdd, out_lam = run.q, run.v[:-1], run.qdd, run.lam
    out_states = run.states_by_name(k_end)

    sl = slice(0, k_end)
    return TrackingResult(
        t=t[sl],
        q=out_q[sl],
        qdot=out_v[sl],
        qddot=out_qdd[sl],
        x=out_x[sl],
        x_d=x_d[sl],
        xdot=out_xd[sl],
        xdot_d=xdot_d[sl],
        error=out_e[sl],
        damping=out_lam[sl],
        unreachable=unreachable[sl],
        states={k: v[sl] for k, v in out_states.items()},
        axes=task.axes,
        units=task.units,
        joint_names=arm.joint_names,
        law=controller.law,
        options=controller.options(),
        uncertainty=tuple(b.record for b in bound),
        integrator=integrator,
        dt=dt,
        success=success,
        message=message,
        metrics=tracking_metrics(t[sl], out_e[sl], out_qdd[sl]),
        arm=arm.name,
        frame=arm.frame,
        task=task.name,
        label=label or controller.law,
        warnings=tuple(notes),
    )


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
    [m] and pi on angles [rad].
    """
    if max_error is not None:
        return np.full(arm.task.dim, positive_number(max_error, "max_error"))
    reach = max(arm.reach(), 1e-3)
    return np.array([math.pi if unit == "rad" else reach for unit in arm.task.units])


def _divergence(e: np.ndarray, v_next: np.ndarray, max_error: np.ndarray, max_speed: float) -> str:
    """Why the run must stop, or ``""``."""
    if not np.all(np.isfinite(v_next)):
        return "non-finite joint command"
    over = np.abs(e) > max_error
    if np.any(over):
        i = int(np.argmax(np.abs(e) - max_error))
        return f"task error {abs(float(e[i])):.4g} on axis {i} exceeds its bound {max_error[i]:.4g}"
    speed = float(np.max(np.abs(v_next)))
    if speed > max_speed:
        return f"joint speed {speed:.3g} exceeds max_joint_speed {max_speed:g}"
    return ""

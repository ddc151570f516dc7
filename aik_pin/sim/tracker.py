"""``Tracker``: one control tick of an inverse-kinematics law, for the user's own loop.

The user's loop (a robot's 1 kHz tick, a simulator, :func:`aik_pin.track`) measures ``q``
and ``qdot`` and calls :meth:`Tracker.step`, which returns a :class:`Command`. Between
calls the law's states (integral, sliding surface, adaptive estimate) advance by the time
since the previous call, with the rates of the previous tick (explicit Euler), so a
variable tick is allowed. Each tick makes one kinematics pass per model
(:class:`~aik_pin.sim.closed_loop.ClosedLoop`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..checks import positive_number, real_number
from ..controllers.base import Controller
from ..controllers.limited import LimitedInverse
from ..errors import InvalidInput, NonFiniteCommand
from ..model.arm import Arm
from ..model.limits import JointLimits
from ..renames import RenamedAttribute, renamed_keywords, warn_deprecated, warn_renamed
from ..trajectories import Trajectory
from ..uncertainty import Uncertainty, bind_all
from . import compiled
from .closed_loop import ClosedLoop
from .compiled_loops import compiled_tick
from .desired import DesiredSignals
from .integrators import euler_states_into

_INF = math.inf
#: A command or state beyond this is refused as not finite: its square overflows.
_HUGE = compiled.HUGE


class Command(NamedTuple):
    """What one tick asks of the joints: a named tuple (cheap to make per tick) whose arrays
    are fresh copies that the tracker does not keep.

    Attributes:
        t: Tick time [s].
        qddot: Joint acceleration, shape (nv,) [rad/s^2 or m/s^2]; for a velocity-level
            law, ``(qdot_ref - qdot) / h`` (0 when ``h = 0``).
        qdot_ref: Reference joint velocity ``qdot + h qddot`` (a velocity-level law: its
            command), shape (nv,).
        q_ref: Reference configuration ``q (+) h qdot_ref``, shape (nq,): what a joint
            position controller should reach by the next tick.
        x_d: Desired task pose, shape (m,).
        x: Measured task pose, shape (m,).
        error: Task error ``x_d - x`` (the log map for orientations), shape (m,).
        damping_factor: Damping factor ``lambda`` of the inverse (0 away from singular
            configurations).
        horizon: ``h`` [s]: the tracker's ``period``, else the time since the previous tick.
        order: What the law commands: 2 the acceleration ``qddot``, 1 the velocity
            ``qdot_ref`` (a plant's servo follows each differently).
    """

    t: float
    qddot: np.ndarray
    qdot_ref: np.ndarray
    q_ref: np.ndarray
    x_d: np.ndarray
    x: np.ndarray
    error: np.ndarray
    damping_factor: float
    horizon: float
    order: int = 2

    @property
    def damping(self) -> float:
        """Deprecated name of :attr:`damping_factor`."""
        warn_renamed("Command.damping", "Command.damping_factor")
        return self.damping_factor

    def __repr__(self) -> str:
        """One line: the time, what the law commands and the error's size."""
        name, value = ("qddot", self.qddot) if self.order == 2 else ("qdot_ref", self.qdot_ref)
        size = float(np.max(np.abs(value), initial=0.0))
        return (
            f"Command(t={self.t:.6g} s, max |{name}| = {size:.3g}, "
            f"|error| = {float(np.linalg.norm(self.error)):.3g}, "
            f"damping_factor={self.damping_factor:.3g}, horizon={self.horizon:.3g} s)"
        )


@renamed_keywords(limits="joint_limits")
class Tracker:
    """A law on an arm, along a trajectory, one control tick at a time.

    ``Tracker(arm, trajectory, controller)`` takes them in the order of
    :func:`~aik_pin.sim.simulate.track`. The older order ``Tracker(arm, controller,
    trajectory)`` still works, with a :class:`DeprecationWarning`.

    Args:
        arm: The nominal arm (its URDF). Neither it nor its model is modified: the tracker
            measures the task pose on one copy and gives the controller another, which
            ``uncertainty`` may perturb (``target="plant"`` edits the measured copy).
        trajectory: Desired task trajectory; its ``dim`` must equal the task's.
        controller: A law; the tracker binds it to the task and resets it in :meth:`reset`.
        uncertainty: Perturbations of the controller's copy or of the measured arm.
        q_rest: Rest posture of the null-space term of redundant tasks; the ``q`` of
            :meth:`reset` by default.
        period: Tick period [s] of a fixed-rate loop: the horizon of the reference in
            :class:`Command`, and the grid on which the trajectory is sampled in blocks.
            ``None``: the horizon is the time since the previous tick.
        joint_limits: Joint limits to enforce: a :class:`~aik_pin.model.limits.JointLimits`,
            or ``True`` for the arm's URDF limits (``JointLimits.from_model``). The command
            is then the limited solve's (:mod:`aik_pin.controllers.limited`) over the
            horizon ``h``; without a ``period`` that is the time since the previous tick,
            and the first tick bounds only the acceleration.
        anti_windup: With ``joint_limits``, the law's states stop on the task axes a limit holds
            back (:func:`~aik_pin.controllers.antiwindup.freeze_windup`).
        compiled: The path of every tick, chosen at :meth:`reset` and fixed until the next
            one: ``True`` the compiled step (:mod:`aik_pin.sim.compiled`) where it covers
            the loop, compiled or loaded from numba's cache and run once by
            :meth:`reset`, so no tick compiles; ``False`` the readable one; ``None`` from
            ``AIK_PIN_COMPILED`` (``0`` readable, else compiled). Without numba, readable.

    Raises (from :meth:`step`):
        InvalidInput: Bad arguments (shapes, non-finite ``q``/``qdot``, time backwards).
        NonFiniteCommand: A tick whose ``qddot``, ``h qdot_ref`` or states are not finite,
            or so large that their squares overflow (beyond about 1e154; e.g. after a gap
            of 1e300 s without a ``period``): such a command is never returned; reset the
            tracker before the next tick.

    Attributes:
        z: The law's states now, stacked in the order of ``controller.state_names``,
            shape (S m,); :meth:`states` gives them by name. An integrator of the user's own
            passes such a vector to :meth:`rates`.
        measured_arm, model_arm: The tracker's two copies of ``arm`` (measured pose; the
            controller's model).
        joint_limits: The enforced :class:`~aik_pin.model.limits.JointLimits`, or ``None``.
    """

    #: Deprecated name of :attr:`joint_limits`.
    limits = RenamedAttribute("limits", "joint_limits")

    def __init__(
        self,
        arm: Arm,
        trajectory: Trajectory,
        controller: Controller,
        *,
        uncertainty: Sequence[Uncertainty] | Uncertainty | None = None,
        q_rest: ArrayLike | None = None,
        period: float | None = None,
        joint_limits: JointLimits | bool | None = None,
        anti_windup: bool = True,
        compiled: bool | None = None,
    ):
        if not isinstance(arm, Arm):
            raise InvalidInput(f"expected an aik_pin Arm, got {type(arm).__name__}")
        if isinstance(trajectory, Controller) and not isinstance(controller, Controller):
            warn_deprecated(
                "Tracker(arm, controller, trajectory) is deprecated; "
                "use Tracker(arm, trajectory, controller)"
            )
            trajectory, controller = controller, trajectory
        if not isinstance(controller, Controller):
            raise InvalidInput(f"expected an aik_pin Controller, got {type(controller).__name__}")
        self.arm, self.controller, self.trajectory = arm, controller, trajectory
        if compiled is not None and not isinstance(compiled, bool):
            raise InvalidInput(f"expected compiled = True, False or None, got {compiled!r}")
        self.compiled_choice = compiled
        self.period = None if period is None else positive_number(period, "period [s]")
        self.joint_limits = enforced_limits(arm, joint_limits)
        self.anti_windup = bool(anti_windup)
        self.q_rest = None if q_rest is None else arm.check_configuration(q_rest, "q_rest")
        m = arm.task.dim
        if getattr(trajectory, "dim", None) != m:
            raise InvalidInput(
                f"expected a trajectory of dimension {m} for this task, "
                f"got {getattr(trajectory, 'dim', None)}"
            )
        arm.task.check_trajectory(trajectory)  # declared axes and units against the task's
        controller.gains_for(m)  # gain shapes are checked now, not at the first tick
        self.measured_arm, self.model_arm = arm.copy(), arm.copy()
        self.bound = bind_all(uncertainty, plant=self.measured_arm, controller=self.model_arm)
        self.desired: DesiredSignals | StreamedSignals = (
            StreamedSignals(trajectory, m, controller.order)
            if getattr(trajectory, "streamed", False)
            else DesiredSignals(trajectory, m, controller.order, self.period)
        )
        self._shapes = ((arm.nq,), (arm.nv,))
        self.loop: ClosedLoop | None = None
        self.z = np.zeros(0)
        self._zdot = self._z_step = np.zeros(0)
        self._t: float | None = None

    # ------------------------------------------------------------------ set-up
    def reset(
        self,
        q: ArrayLike,
        qdot: ArrayLike | None = None,
        t: float = 0.0,
        *,
        states: dict[str, np.ndarray] | None = None,
    ) -> None:
        """Start (or restart) at ``q``, ``qdot`` and time ``t`` [s].

        Binds the law to the task and sets its states (zero, or ``states`` by name).

        Raises:
            InvalidInput: Wrong shape or non-finite ``q``, ``qdot``, ``t`` or states.
        """
        arm, ctrl = self.arm, self.controller
        q = arm.check_configuration(q, "q")
        if qdot is not None:
            arm.check_velocity(qdot, "qdot")
        t = real_number(t, "t [s]")
        ctrl.bind(arm.task.dim)
        ctrl.reset(**(states or {}))
        rest = q.copy() if self.q_rest is None else self.q_rest
        limited = None
        if self.joint_limits is not None:
            limited = LimitedInverse(self.joint_limits, ctrl.order, ctrl.inverse)
        self.loop = ClosedLoop(
            self.measured_arm, self.model_arm, self.bound, ctrl, rest, limited, self.anti_windup
        )
        self.loop.horizon = self.period or 0.0
        self.z = self.loop.z_view
        for i, name in enumerate(ctrl.state_names):
            self.z[i * ctrl.dim : (i + 1) * ctrl.dim] = ctrl.states[name]
        self._zdot, self._z_step = self.loop.zdot_previous, np.zeros_like(self.z)
        self.desired.reset(t)
        first = self.desired.at(t)
        self.loop.start(first[: arm.task.dim])
        # the path of every tick until the next reset, warmed now: no tick compiles
        if self.loop.take_compiled(compiled.tracker_wants(self.compiled_choice)):
            assert self.loop.compiled is not None
            v = np.zeros(arm.nv) if qdot is None else arm.check_velocity(qdot, "qdot")
            self.loop.compiled.warm_tick(q, v, first, self.period or 0.0)
        self._t = None
        self._t_reset = t

    def set_target(self, target: ArrayLike | tuple, velocity: ArrayLike | None = None) -> None:
        """Send a new target to a tracker made on a :class:`~aik_pin.trajectories.Stream`.

        The stream's filter plans from its state at the last tick (or the reset time) to
        ``target``; the next :meth:`step` already follows it.

        Args:
            target: A position (3,) [m] or a pose (a 6-vector ``[p, log3 R]`` or ``(p, R)``).
            velocity: The target's velocity [m/s; rad/s], or ``None`` (0).

        Raises:
            InvalidInput: Not a streamed tracker, called before :meth:`reset`, or a bad
                target.
        """
        desired = self.desired
        if not isinstance(desired, StreamedSignals):
            raise InvalidInput(
                "set_target needs a tracker made on a trajectories.Stream (its task-space "
                f"limits), got a {type(self.trajectory).__name__}"
            )
        self._ready()
        desired.stream.set_target(self._t_reset if self._t is None else self._t, target, velocity)

    @property
    def path(self) -> str:
        """``"compiled"`` or ``"readable"``: the path of the ticks since :meth:`reset`."""
        return "compiled" if self._ready().compiled is not None else "readable"

    def states(self) -> dict[str, np.ndarray]:
        """The law's states now, by name (copies), each shape (m,)."""
        loop = self._ready()
        m = loop.m
        names = self.controller.state_names
        return {name: self.z[i * m : (i + 1) * m].copy() for i, name in enumerate(names)}

    def _ready(self) -> ClosedLoop:
        if self.loop is None:
            raise InvalidInput("call Tracker.reset(q) before step()")
        return self.loop

    # ------------------------------------------------------------------ one tick
    def step(self, t: float, q: np.ndarray, qdot: np.ndarray) -> Command:
        """One control tick at time ``t`` [s] with the measured ``q`` (nq,) and ``qdot`` (nv,).

        Raises:
            InvalidInput: Called before :meth:`reset`, ``t`` earlier than the previous tick,
                or ``q``/``qdot`` of the wrong shape or not finite.
            NonFiniteCommand: The command or the states came out non-finite (see the class).
            SolverFailure: The limited solve's QP could not be solved.
        """
        loop = self.loop
        if loop is None:
            raise InvalidInput("call Tracker.reset(q) before step()")
        if not (type(t) is float and -_INF < t < _INF):
            t = real_number(t, "t [s]")
        if loop.compiled is not None:
            return compiled_tick(self, loop.compiled, t, q, qdot)
        q, qdot = self._measured(q, qdot)
        since = self._since(t)
        z = self.z
        if since > 0.0:
            euler_states_into(z, self._zdot, since, self._z_step)
        desired = self.desired.at(t)
        h = self.period if self.period is not None else since
        loop.horizon = h
        cmd, damping_factor = loop.rates(t, desired, q, qdot, z)
        np.copyto(self._zdot, loop.zdot)
        self._t = t
        qddot, qdot_ref = np.empty_like(cmd), np.empty_like(cmd)
        tick_command_into(loop.order, h, qdot, cmd, qddot, qdot_ref)
        step = h * qdot_ref
        if not command_finite(qddot, qdot_ref, h, z, _HUGE):
            raise self.not_finite(t, since)
        m = loop.m
        return Command(
            t=t,
            qddot=qddot,
            qdot_ref=qdot_ref,
            q_ref=pin.integrate(loop.measured.model, q, step),
            x_d=desired[:m].copy(),
            x=loop.x.copy(),
            error=loop.error.copy(),
            damping_factor=damping_factor,
            horizon=h,
            order=loop.order,
        )

    def rates(
        self, t: float, q: np.ndarray, qdot: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The closed loop's rates at ``(t, q, qdot, z)``, changing nothing the next
        :meth:`step` reads (for an integrator of the user's own, e.g. RK4).

        Returns:
            ``(command, zdot)``: ``qddot`` (order 2) or ``qdot`` (order 1), shape (nv,), and
            the states' rates, shape (S m,).
        """
        loop = self._ready()
        t = real_number(t, "t [s]")
        q, qdot = self._measured(q, qdot)
        try:
            z = np.asarray(z, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(f"expected finite states z of shape {self.z.shape}") from None
        if z.shape != self.z.shape or not np.all(np.isfinite(z)):
            raise InvalidInput(f"expected finite states z of shape {self.z.shape}")
        saved = self.z.copy()
        cmd, _ = loop.rates(t, self.desired.at(t), q, qdot, z, False)
        result = cmd.copy(), loop.zdot.copy()
        np.copyto(self.z, saved)
        if not math.isfinite(float(result[0] @ result[0]) + float(result[1] @ result[1])):
            raise InvalidInput(f"the closed loop's rates at t = {t!r} s are not finite")
        return result

    def not_finite(self, t: float, since: float) -> NonFiniteCommand:
        """The error of a tick whose command or states came out non-finite (or whose squares
        overflow, beyond 1e154)."""
        gap = f" {since:.6g} s after the previous tick" if self._t is not None else ""
        error = NonFiniteCommand(
            f"the command or the law's states at t = {t!r} s{gap} are not finite "
            "(a gap too long for the states' explicit Euler update, or diverged gains); "
            "call reset() before the next tick"
        )
        error.t = t
        return error

    def _since(self, t: float) -> float:
        """Time since the previous tick [s] (0 at the first), checked."""
        previous = self._t
        since = 0.0 if previous is None else t - previous
        if not since >= 0.0 or (previous is None and t < self._t_reset):
            earliest = (
                f"{previous} s (the previous tick)"
                if previous is not None
                else f"{self._t_reset} s (the reset time)"
            )
            raise InvalidInput(f"expected t >= {earliest}, got {t!r}")
        return since

    def _plain(self, q: object, qdot: object) -> bool:
        """True for float64 arrays of the arm's shapes (no conversion needed)."""
        return (
            type(q) is np.ndarray
            and type(qdot) is np.ndarray
            and q.dtype == np.float64
            and qdot.dtype == np.float64
            and (q.shape, qdot.shape) == self._shapes
        )

    def _measured(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self._plain(q, qdot):
            arm = self.arm
            q, qdot = arm.check_configuration(q, "q"), arm.check_velocity(qdot, "qdot")
        if not math.isfinite(float(q @ q + qdot @ qdot)):
            raise InvalidInput(f"expected finite q and qdot, got {q.tolist()}, {qdot.tolist()}")
        return q, qdot


class StreamedSignals:
    """``[x_d, xdot_d, ff]`` of a :class:`~aik_pin.trajectories.Stream`, computed at each
    tick (never in blocks, so a new target is seen at the next tick)."""

    def __init__(self, stream: Trajectory, dim: int, order: int):
        self.stream: Any = stream
        self.dim, self.order = dim, order
        self._row = np.empty(3 * dim)

    def use_grid(self, t: np.ndarray, rows: np.ndarray) -> None:
        """Ignored: a stream's future is not known ahead."""

    def reset(self, t0: float) -> None:
        """The stream rests at its last target from ``t0`` [s] on."""
        self.stream.restart(t0)

    def at(self, t: float) -> np.ndarray:
        """``[x_d, xdot_d, ff]`` at ``t`` [s], shape (3m,)."""
        self.stream.row_into(t, self._row, self.order)
        return self._row


def tick_command_into(
    order: int, h: float, v: np.ndarray, cmd: np.ndarray, qddot: np.ndarray, qdot_ref: np.ndarray
) -> None:
    """A tick's ``qddot`` and ``qdot_ref`` from the command, held ``h`` [s]: order 2
    ``qddot = cmd``, ``qdot_ref = v + h cmd``; order 1 ``qdot_ref = cmd``,
    ``qddot = (cmd - v) / h`` (0 when ``h = 0``). Shared with the compiled tick."""
    if order == 2:
        qddot[:] = cmd
        np.add(v, np.multiply(cmd, h, qdot_ref), qdot_ref)
    else:
        qdot_ref[:] = cmd
        if h > 0.0:
            np.subtract(cmd, v, qddot)
            qddot /= h
        else:
            qddot[:] = 0.0


def command_finite(
    qddot: np.ndarray, qdot_ref: np.ndarray, h: float, z: np.ndarray, huge: float
) -> bool:
    """Whether every entry of ``qddot``, ``h qdot_ref`` and the states ``z`` is below
    ``huge`` in magnitude (NaN is not). Shared with the compiled tick."""
    for j in range(qddot.size):
        if not (abs(qddot[j]) < huge and abs(h * qdot_ref[j]) < huge):
            return False
    for i in range(z.size):
        if not abs(z[i]) < huge:
            return False
    return True


def enforced_limits(arm: Arm, limits: JointLimits | bool | None) -> JointLimits | None:
    """The joint limits to enforce (a ``joint_limits`` argument): ``None``/``False`` none,
    ``True`` the arm's URDF limits.

    Raises:
        InvalidInput: Not a :class:`JointLimits` or a bool, or limits for another arm.
    """
    if limits is None or limits is False:
        return None
    if limits is True:
        return JointLimits.from_model(arm.model)
    if not isinstance(limits, JointLimits):
        raise InvalidInput(
            f"expected joint_limits = JointLimits or True, got {type(limits).__name__}"
        )
    if limits.nv != arm.nv:
        raise InvalidInput(f"expected JointLimits for {arm.nv} joints, got {limits.nv}")
    return limits

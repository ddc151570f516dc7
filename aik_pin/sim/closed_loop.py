"""The closed loop's rates at ``(t, q, qdot, z)``: the one function every loop calls.

:class:`ClosedLoop` measures the task pose and velocity on the measured arm, reads the
controller's ``J`` and ``Jdot qdot`` from its own (possibly perturbed) model copy, runs the
law as one matrix-vector product (:class:`~aik_pin.controllers.base.LawKernel`, built
from the law's description) and inverts it. It returns the joint command (``qddot`` for
order 2, ``qdot`` for order 1) and leaves the controller states' rates ``zdot`` in a buffer.
:class:`~aik_pin.sim.tracker.Tracker` calls it once per control tick, the semi-implicit
Euler integrator once per step and RK4 four times per step
(:mod:`aik_pin.sim.integrators`).

One Pinocchio pass per model per call: ``forwardKinematics`` (q, v) on the measured arm,
``computeJointJacobiansTimeVariation`` on the controller's copy. Without uncertainty the two
models are equal copies, and ``computeJointJacobiansTimeVariation`` computes the joint
placements and velocities with the same operations as ``forwardKinematics`` (Pinocchio's
``jacobian.hxx`` and ``kinematics.hxx``), so one pass serves both. There, for a built-in task
map (:func:`~aik_pin.model.tasks.builtin_measurement`), the measurement is
:func:`~aik_pin.model.tasks.measurement_into` on the placement, ``J`` and ``Jdot``, and the
posture offset ``q (-) q_rest`` is :func:`~aik_pin.controllers.posture.offset_into` on a
vector space (``nq == nv``): the functions the compiled step runs compiled. Otherwise the
task map's :meth:`~aik_pin.model.tasks.Task.pose_into`, the frame velocity, the
uncertainties' edits and ``pin.difference`` measure.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..controllers.antiwindup import freeze_windup
from ..controllers.base import Controller, LawKernel
from ..controllers.limited import LimitedInverse
from ..controllers.linalg import solve_workspace
from ..controllers.posture import offset_into
from ..errors import InvalidInput, SolverFailure
from ..model.arm import Arm
from ..model.tasks import builtin_measurement, measurement_into
from ..uncertainty import Bound
from . import compiled
from .compiled import CompiledStep

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: ``rates(t, desired, q, v, z, commit=True) -> (command, damping_factor)``.
RatesFn = Callable[..., tuple[np.ndarray, float]]


def _as_columns(getter: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
    """Wrap a Pinocchio Jacobian getter so that a one-joint arm gets shape (6, 1)."""
    return lambda *args: getter(*args).reshape(6, -1)


def stack_desired(
    order: int, x_d: np.ndarray, xdot_d: np.ndarray, xddot_d: np.ndarray
) -> np.ndarray:
    """``[x_d, xdot_d, ff]`` per sample, shape (N, 3m): the feedforward ``ff`` is ``xddot_d``
    for an acceleration-level law (order 2) and ``xdot_d`` for a velocity-level one."""
    return np.hstack([x_d, xdot_d, xddot_d if order == 2 else xdot_d])


def task_signals_into(desired: np.ndarray, measured: np.ndarray, z: np.ndarray) -> None:
    """The law's first signals ``z[:3m] = [x_d, xdot_d, ff] - [x, xdot, Jdot v]``, i.e.
    ``[e, edot, ff - Jdot v]`` (order 1: ``Jdot v`` is 0). Shared with the compiled step."""
    np.subtract(desired, measured, z[: desired.size])


def law_into(
    matrix: np.ndarray,
    z: np.ndarray,
    robust_gain: np.ndarray,
    robust_start: int,
    y: np.ndarray,
) -> None:
    """The law ``y = L z`` (:class:`~aik_pin.controllers.base.LawKernel`) and its robust
    term ``y[:m] += robust_gain sign(y[robust_start:][:m])`` (none when ``robust_start < 0``).
    Shared with the compiled step, which compiles it as it is."""
    np.dot(matrix, z, y)
    if robust_start >= 0:
        m = robust_gain.size
        y[:m] += robust_gain * np.sign(y[robust_start : robust_start + m])


class ClosedLoop:
    """Buffers and the rate function of one law on one arm.

    Args:
        measured: The arm whose pose and velocity are measured (the true arm of a
            simulation; the nominal URDF on a robot). Edited only by its uncertainties.
        model: The controller's own copy of the arm (edited by its uncertainties).
        bound: Uncertainties bound to either arm (:func:`aik_pin.uncertainty.bind_all`).
        controller: A law bound to the task; its states are read from ``z``, not from it.
        rest: Rest posture ``q_rest`` of the null-space term, shape (nq,).
        limited_inverse: The limited solve that replaces the damped inverse when the joint
            limits are enforced (:class:`~aik_pin.controllers.limited.LimitedInverse`), or
            ``None``.
        anti_windup: With ``limited_inverse``, stop the law's states on the task axes a limit holds
            back (:func:`~aik_pin.controllers.antiwindup.freeze_windup`).

    Attributes:
        rates: ``rates(t, desired, q, v, z, commit=True) -> (command, damping_factor)``, with
            ``desired = [x_d, xdot_d, ff]`` of shape (3m,) and ``z`` the stacked states of
            shape (S m,). ``commit=False`` (RK4's inner stages) leaves the unwrapping
            reference of angles where it was.
        x, xdot, error: The last call's measured pose, velocity and task error, shape (m,).
        measured_state: ``[x, xdot]`` of the last call, shape (2m,).
        zdot: The last call's state rates, shape (S m,).
        z_view: The law's state block of the kernel's signal vector; a caller that keeps
            its states there saves a copy per call.
        horizon: ``h`` [s] of the limited solve: how long the command is held (the caller
            sets it; :class:`~aik_pin.sim.tracker.Tracker` does at each tick).
        active: The last call's joints held at a bound, shape (nv,) (all False without
            ``limited_inverse``).
    """

    def __init__(
        self,
        measured: Arm,
        model: Arm,
        bound: list[Bound],
        controller: Controller,
        rest: np.ndarray,
        limited_inverse: LimitedInverse | None = None,
        anti_windup: bool = True,
    ):
        self.limited_inverse, self.anti_windup = limited_inverse, anti_windup
        self.horizon = 0.0
        self.active = np.zeros(measured.nv, dtype=bool)
        self.measured, self.model, self.bound, self.controller = measured, model, bound, controller
        self.m, self.nv, self.order = measured.task.dim, measured.nv, controller.order
        self.nq = measured.nq
        self.n_states = len(controller.state_names)
        #: ``pin.difference`` is ``q1 - q0`` (``nq == nv``: revolute, prismatic joints).
        self.vector_space = model.model.nq == model.model.nv
        #: The measurement is :func:`~aik_pin.model.tasks.measurement_into` (no uncertainty,
        #: a built-in task map), the one the compiled step can run itself.
        self.builtin_measurement = not bound and builtin_measurement(measured.task)
        m, nv, s = self.m, self.nv, self.n_states
        # one working vector for both paths: the compiled step reads and writes these views
        sizes = {
            "z": (3 + s) * m,  # the kernel's signals [e, edot, ff, states]
            "y": (1 + s) * m,  # its output [rhs, state rates]
            "meas": 3 * m,  # [x, xdot, Jdot v]
            "prev": m,  # unwrapping reference of angles (planar phi)
            "rest": self.nq,  # q_rest
            "jac": m * nv,  # the task's rows of J, then of Jdot
            "jac_dot": m * nv,
            "cmd": nv,
            "post": nv,  # q (-) q_rest, then the posture term
            "lam": 1,
            "zdot": s * m,  # a tracker's rates of the previous tick
            "work": m * (m + 1),  # the compiled solve's [b | I]
            "tmp": nv + s * m,  # scratch of the compiled posture and state updates
        }
        offsets, end = {}, 0
        for name, size in sizes.items():
            offsets[name], end = end, end + size
        self.buffer = np.zeros(end)
        buf = self.buffer

        def view(name: str) -> np.ndarray:
            return buf[offsets[name] : offsets[name] + sizes[name]]

        kern = controller.kernel(1.0)  # y[m:] are the state rates themselves
        z, y = view("z"), view("y")
        z[:] = kern.signals
        self.kernel = LawKernel(kern.matrix, z, y, kern.robust_gain, kern.robust)
        self.measured_vector = view("meas")  # [x, xdot, Jdot v]
        self.measured_state = self.measured_vector[: 2 * m]
        self.x, self.xdot = self.measured_vector[:m], self.measured_vector[m : 2 * m]
        self.error = z[:m]  # e = x_d - x, or the task's own error (the pose log map)
        self.z_view, self.zdot = z[3 * m :], y[m:]
        self.previous_x = view("prev")
        self.rest = view("rest")
        self.rest[:] = rest
        #: The task's rows of the controller's ``J`` and ``Jdot``, shape (m, nv).
        self.jacobian = view("jac").reshape(m, nv)
        self.jacobian_dot = view("jac_dot").reshape(m, nv)
        #: The task's rows as an integer array (what :func:`measurement_into` reads).
        self.rows = np.array(measured.task.rows, dtype=np.int64)
        self.last_model = [np.zeros((m, self.nv)), np.zeros(m)]  # the last (J, Jdot v)
        self.posture_offset = view("post")  # q (-) q_rest, then the posture term
        self.measure = self._build_measure()
        self.rates: RatesFn = self._build()
        self.zdot_previous = view("zdot")  # a tracker's state rates of the previous tick
        #: The compiled path (:mod:`aik_pin.sim.compiled`), or ``None`` for the readable one.
        self.compiled: CompiledStep | None = None
        self._offsets = offsets

    def use_compiled(self, evaluations: float) -> bool:
        """Take the compiled path for (about) ``evaluations`` more rate evaluations when
        :func:`aik_pin.sim.compiled.wanted` says so and it covers this loop; True if taken.
        Both paths keep their state in the same buffer, so a loop may switch between calls.
        """
        return self.take_compiled(compiled.wanted(evaluations))

    def take_compiled(self, wanted: bool) -> bool:
        """Take the compiled path if ``wanted`` and it covers this loop
        (:func:`aik_pin.sim.compiled.unsupported`); True if taken."""
        if wanted and self.compiled is None and not compiled.unsupported(self):
            self.compiled = CompiledStep(self, self._offsets)
            self.rates = self.compiled.rates
        return self.compiled is not None

    def start(self, x_d: np.ndarray) -> None:
        """Set the unwrapping reference of angles to the desired pose at the start."""
        self.previous_x[:] = x_d

    def model_finite(self) -> bool:
        """True when the last call's controller ``J`` and ``Jdot v`` were finite."""
        jac, drift = self.last_model
        return bool(np.isfinite(jac).all() and np.isfinite(drift).all())

    def _build_measure(self) -> Callable[..., np.ndarray]:
        """``measure(t, q, v, commit) -> J``: the measured pose, velocity and drift into
        :attr:`measured_vector` and, for a redundant task, ``q (-) q_rest`` into
        :attr:`posture_offset`; returns the controller's task Jacobian, shape (m, nv).
        The compiled step runs the same functions (:attr:`builtin_measurement`) or calls it."""
        if self.builtin_measurement:
            return self._builtin_measure()
        plant, bound, task = self.measured, self.bound, self.measured.task
        m = self.m
        pmodel, fid = plant.model, plant.frame_id
        cmodel, cdata = self.model.model, self.model.data
        shared = not bound
        pdata = cdata if shared else plant.data
        rows = task.row_index
        pose_into, unwrapped = task.pose_into, task.unwrapped
        meas_x, meas_xd = self.x, self.xdot
        meas_drift, previous_x, last_model = (
            self.measured_vector[2 * m :],
            self.previous_x,
            self.last_model,
        )
        order, rest, offset = self.order, self.rest, self.posture_offset
        redundant, vector_space = m < plant.nv, self.vector_space
        fk, jtv, ufp, gfv = (
            pin.forwardKinematics,
            pin.computeJointJacobiansTimeVariation,
            pin.updateFramePlacement,
            pin.getFrameVelocity,
        )
        gfj, gfjtv, difference = (
            pin.getFrameJacobian,
            pin.getFrameJacobianTimeVariation,
            pin.difference,
        )
        if plant.nv == 1:  # Pinocchio returns a 6x1 Jacobian as a 6-vector
            gfj, gfjtv = _as_columns(gfj), _as_columns(gfjtv)
        dot, copyto = np.dot, np.copyto

        def measure(t: float, q: np.ndarray, v: np.ndarray, commit: bool = True) -> np.ndarray:
            # measurement: task pose and velocity of the measured arm
            for b in bound:
                b.update(t)
            if shared:
                jtv(cmodel, cdata, q, v)
            else:
                fk(pmodel, pdata, q, v)
            pose_into(ufp(pmodel, pdata, fid), meas_x, previous_x)
            if unwrapped and commit:
                copyto(previous_x, meas_x)
            xdot = gfv(pmodel, pdata, fid, _LWA).vector[rows]
            for b in bound:
                xdot = b.plant_velocity(q, xdot)
            copyto(meas_xd, xdot)
            # controller: its own Jacobian and drift
            if not shared:
                jtv(cmodel, cdata, q, v)
            jac = gfj(cmodel, cdata, fid, _LWA)[rows]
            if bound:
                drift = gfjtv(cmodel, cdata, fid, _LWA)[rows] @ v
                for b in bound:
                    jac, drift = b.jacobian(q, v, jac, drift)
                last_model[0], last_model[1] = jac, drift
                if order == 2:
                    copyto(meas_drift, drift)
            elif order == 2:
                dot(gfjtv(cmodel, cdata, fid, _LWA)[rows], v, out=meas_drift)
            if redundant:
                if vector_space:
                    offset_into(q, rest, offset)
                else:
                    copyto(offset, difference(cmodel, rest, q))
            return jac  # type: ignore[no-any-return]

        return measure

    def _builtin_measure(self) -> Callable[..., np.ndarray]:
        """:meth:`_build_measure`'s function for a built-in task map without uncertainty:
        one Pinocchio pass, then :func:`measurement_into` (the compiled step's own)."""
        cmodel, cdata, fid = self.model.model, self.model.data, self.measured.frame_id
        rows, drift, unwrapped = self.rows, self.order == 2, self.measured.task.unwrapped
        meas, previous, jac, jac_dot = (
            self.measured_vector,
            self.previous_x,
            self.jacobian,
            self.jacobian_dot,
        )
        rest, offset = self.rest, self.posture_offset
        redundant, vector_space = self.m < self.nv, self.vector_space
        jtv, ufp = pin.computeJointJacobiansTimeVariation, pin.updateFramePlacement
        gfj, gfjtv, difference = (
            pin.getFrameJacobian,
            pin.getFrameJacobianTimeVariation,
            pin.difference,
        )
        if self.nv == 1:  # Pinocchio returns a 6x1 Jacobian as a 6-vector
            gfj, gfjtv = _as_columns(gfj), _as_columns(gfjtv)
        copyto = np.copyto

        def measure(t: float, q: np.ndarray, v: np.ndarray, commit: bool = True) -> np.ndarray:
            jtv(cmodel, cdata, q, v)
            full = gfj(cmodel, cdata, fid, _LWA)
            full_dot = gfjtv(cmodel, cdata, fid, _LWA) if drift else full
            placement = ufp(cmodel, cdata, fid).homogeneous
            measurement_into(
                placement, full, full_dot, v, rows, drift, previous, unwrapped and commit,
                meas, jac, jac_dot,
            )  # fmt: skip
            if redundant:
                if vector_space:
                    offset_into(q, rest, offset)
                else:
                    copyto(offset, difference(cmodel, rest, q))
            return jac

        return measure

    def _build(self) -> RatesFn:
        """The readable rate function, with everything it touches bound to local names (a
        step loop pays for every attribute lookup)."""
        ctrl, task = self.controller, self.measured.task
        m = self.m
        measure = self.measure
        linear, task_error = task.linear_error, task.error
        kern = self.kernel
        z, y, gain_matrix = kern.signals, kern.out, kern.matrix
        meas, meas_x, e, rhs, z_states = (
            self.measured_vector,
            self.x,
            self.error,
            y[:m],
            self.z_view,
        )
        robust_gain = np.zeros(m) if kern.robust_gain is None else kern.robust_gain
        robust_start = -1 if kern.robust_gain is None else kern.robust.start
        solve = ctrl.inverse.solve_fast
        redundant, posture_of, offset = m < self.nv, ctrl.posture, self.posture_offset
        tmp_nv, work = np.empty(self.nv), solve_workspace(m)
        copyto = np.copyto
        # joint limits: the limited solve, and the anti-windup on the state rates
        limiter = self.limited_inverse
        limited = None if limiter is None else limiter.solve
        none_active = None if limiter is None else limiter.none_active
        hold_back, zdot_block = self.anti_windup and self.n_states > 0, self.zdot.reshape(-1, m)
        this = self
        # a peer law (aik_pin.peers) solves the joint velocity on its own
        peer = getattr(ctrl, "velocity", None) if getattr(ctrl, "peer", False) else None
        if peer is not None:
            if limiter is not None:
                raise InvalidInput(
                    f"the {ctrl.law} law enforces its own default limits; drop joint_limits"
                )
            ctrl.attach(self.model)  # type: ignore[attr-defined]
        edited_jacobian = bool(self.bound)

        def rates(
            t: float,
            desired: np.ndarray,
            q: np.ndarray,
            v: np.ndarray,
            zs: np.ndarray,
            commit: bool = True,
        ) -> tuple[np.ndarray, float]:
            jac = measure(t, q, v, commit)
            # the law: z = [e, edot, ff, states], y = L z = [rhs, zdot]
            task_signals_into(desired, meas, z)
            if not linear:
                e[:] = task_error(desired[:m], meas_x)
            if zs is not z_states:
                copyto(z_states, zs)
            law_into(gain_matrix, z, robust_gain, robust_start, y)
            if peer is not None:
                xdot_d = desired[m : 2 * m]
                jacobian = jac if edited_jacobian else None
                return peer(q, e, xdot_d, this.horizon, jacobian), 0.0
            posture = None
            if redundant:
                posture = posture_of(offset, v, out=offset, work=tmp_nv)
            if limited is None:
                return solve(jac, rhs, posture, work)
            try:
                cmd, lam, active = limited(jac, rhs, posture, q, v, this.horizon, work, commit)
            except SolverFailure as exc:  # the loops stop the run at this tick's time
                exc.t = t
                raise
            this.active = active
            if hold_back and active is not none_active and active.any():
                copyto(zdot_block, freeze_windup(zdot_block, rhs, jac @ cmd))
            return cmd, lam

        return rates

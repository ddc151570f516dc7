"""The step loop of :func:`aik_pin.track`: preallocated buffers, one pass per model per step.

``simulate.py`` checks the inputs and builds the result; this module runs the steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..controllers.base import Controller
from ..model.arm import Arm
from ..model.tasks import unwrap_angle
from ..uncertainty import Bound

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _row_index(rows: tuple[int, ...]) -> slice | np.ndarray:
    """Rows of a 6-row array as a slice when contiguous (a cheap view), else an index array."""
    if rows == tuple(range(rows[0], rows[0] + len(rows))):
        return slice(rows[0], rows[0] + len(rows))
    return np.array(rows)


def _as_columns(getter: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
    """Wrap a Pinocchio Jacobian getter so that a one-joint arm gets shape (6, 1)."""
    return lambda *args: getter(*args).reshape(6, -1)


#: Stop reason when the controller's Jacobian or drift (perturbed by an uncertainty) is not
#: finite; replaces the plainer "non-finite joint command" it causes.
NONFINITE_MODEL = "non-finite controller Jacobian or drift (check the uncertainty's offset)"


class LoopOutputs:
    """Recorded buffers shared by :class:`StepLoop` and :class:`~aik_pin.sim.loop_rk4.RK4Loop`.

    Attributes:
        q, v: Joint positions (N, nq) and velocities (N + 1, nv); ``v[k + 1]`` is written
            by step k.
        qdd, lam: Joint accelerations (N, nv) and damping (N,).
        x_xdot: Measured ``[x, xdot]`` (N, 2m).
        states: Controller states (N, S, m).
        e: Task errors (N, m), or ``None`` when they are ``x_d - x`` (formed at the end).
    """

    controller: Controller
    m: int
    e: np.ndarray | None

    def _allocate(self, n: int, plant: Arm, q0: np.ndarray, v0: np.ndarray) -> None:
        m, nv = self.m, plant.nv
        self.q, self.v = np.empty((n, plant.nq)), np.empty((n + 1, nv))
        self.qdd, self.lam = np.empty((n, nv)), np.zeros(n)
        self.x_xdot = np.empty((n, 2 * m))
        self.states = np.empty((n, len(self.controller.state_names), m))
        self.q[0], self.v[0] = q0, v0

    def _finish(self, z_states: np.ndarray) -> None:
        """Leave the controller's states where the run left them (as its ``advance`` would)."""
        for i, name in enumerate(self.controller.state_names):
            self.controller.states[name][:] = z_states[i]

    def x_xdot_e(self, x_d: np.ndarray, k_end: int) -> tuple[np.ndarray, ...]:
        """Measured pose, velocity and error of the first ``k_end`` samples."""
        x, xdot = self.x_xdot[:k_end, : self.m], self.x_xdot[:k_end, self.m :]
        e = x_d[:k_end] - x if self.e is None else self.e[:k_end]  # same subtraction as the loop
        return x, xdot, e

    def states_by_name(self, k_end: int) -> dict[str, np.ndarray]:
        """Recorded controller states of the first ``k_end`` samples, by name."""
        return {name: self.states[:k_end, i] for i, name in enumerate(self.controller.state_names)}


def stack_desired(
    order: int, x_d: np.ndarray, xdot_d: np.ndarray, xddot_d: np.ndarray
) -> np.ndarray:
    """``[x_d, xdot_d, ff]`` per sample, shape (N, 3m): the feedforward ``ff`` is ``xddot_d``
    for an acceleration-level law (order 2) and ``xdot_d`` for a velocity-level one."""
    return np.hstack([x_d, xdot_d, xddot_d if order == 2 else xdot_d])


class StepLoop(LoopOutputs):
    """Preallocated buffers and the step loop of one :func:`track` run.

    One Pinocchio pass per model per step: ``forwardKinematics`` (q, v) on the plant,
    ``computeJointJacobiansTimeVariation`` on the controller's copy. Without uncertainty
    the two models are equal copies and ``computeJointJacobiansTimeVariation`` computes
    the joint placements and velocities with the same operations as
    ``forwardKinematics`` (Pinocchio's ``jacobian.hxx`` and ``kinematics.hxx``), so one
    pass serves both and the plant's pose and twist are read from it; the tests check
    that the two are bit-identical.

    The law runs as its :class:`~aik_pin.controllers.base.LawKernel`: the loop writes
    ``[x, xdot, Jdot v]`` into one buffer, forms ``z = [e, edot, ff]`` with one
    subtraction from the stacked desired signals, and the law is ``y = L z``.
    """

    def __init__(
        self,
        plant: Arm,
        model_copy: Arm,
        bound: list[Bound],
        controller: Controller,
        x_d: np.ndarray,
        xdot_d: np.ndarray,
        xddot_d: np.ndarray,
        q0: np.ndarray,
        v0: np.ndarray,
        rest: np.ndarray,
        dt: float,
    ):
        n, m = x_d.shape[0], x_d.shape[1]
        self.plant, self.model_copy, self.bound, self.controller = (
            plant,
            model_copy,
            bound,
            controller,
        )
        self.rest, self.dt, self.m = rest, dt, m
        self.kernel = controller.kernel(dt)
        # minus [x, xdot, drift] gives [e, edot, ff]
        self.desired = stack_desired(controller.order, x_d, xdot_d, xddot_d)
        self.measured = np.zeros(3 * m)
        self._allocate(n, plant, q0, v0)
        self.e = np.empty((n, m)) if plant.task.has_log_orientation else None

    def loop(
        self,
        t: np.ndarray,
        max_error: np.ndarray,
        max_speed: float,
        divergence: Callable[[np.ndarray, np.ndarray, np.ndarray, float], str],
    ) -> tuple[bool, str, int]:
        """Run the steps; returns ``(success, message, number of recorded samples)``.

        ``divergence(e, v_next, max_error, max_speed)`` gives the reason to stop, or
        ``""``; it is called only when a cheap bound on ``|e|`` or ``|v_next|`` is exceeded.
        """
        plant, bound, ctrl, task = self.plant, self.bound, self.controller, self.plant.task
        m, dt, n = self.m, self.dt, t.size
        pmodel, fid = plant.model, plant.frame_id
        cmodel, cdata = self.model_copy.model, self.model_copy.data
        shared = not bound
        pdata = cdata if shared else plant.data
        rows = _row_index(task.rows)
        translational, planar = max(task.rows) < 3, task.name == "planar"
        phi_prev = float(self.desired[0, task.axes.index("phi")]) if planar else 0.0
        kern = self.kernel
        z, y, gain_matrix = kern.signals, kern.out, kern.matrix
        z_meas, e, rhs = z[: 3 * m], z[:m], y[:m]
        n_states = len(ctrl.state_names)
        z_states, state_steps = z[3 * m :].reshape(n_states, m), y[m:].reshape(n_states, m)
        robust, robust_rate = kern.robust_gain, y[kern.robust]
        sign_buf = np.empty(m)
        meas, meas_x, meas_xd, meas_drift = (
            self.measured,
            self.measured[:m],
            self.measured[m : 2 * m],
            self.measured[2 * m :],
        )
        inverse, order, rest = ctrl.damping, ctrl.order, self.rest
        redundant, posture_of = m < plant.nv, ctrl.posture
        tmp_nv = np.empty(plant.nv)
        # cheap test: |e|^2 below the smallest per-axis bound squared clears every axis
        err_lim = float(np.min(max_error)) ** 2 * (1 - 1e-9)
        speed_lim = (max_speed**2) * (1 - 1e-9)
        out_q, out_v, out_qdd, out_lam = self.q, self.v, self.qdd, self.lam
        out_xm, out_states, out_e, desired = self.x_xdot, self.states, self.e, self.desired
        fk, jtv, ufp, gfv = (
            pin.forwardKinematics,
            pin.computeJointJacobiansTimeVariation,
            pin.updateFramePlacement,
            pin.getFrameVelocity,
        )
        gfj, gfjtv, integrate, difference = (
            pin.getFrameJacobian,
            pin.getFrameJacobianTimeVariation,
            pin.integrate,
            pin.difference,
        )
        if plant.nv == 1:  # Pinocchio returns a 6x1 Jacobian as a 6-vector
            gfj, gfjtv = _as_columns(gfj), _as_columns(gfjtv)
        dot, subtract, multiply, add, copyto = np.dot, np.subtract, np.multiply, np.add, np.copyto

        for k in range(n):
            q, v = out_q[k], out_v[k]
            # plant: measured task pose and velocity
            for b in bound:
                b.update(float(t[k]))
            if shared:
                jtv(cmodel, cdata, q, v)
            else:
                fk(pmodel, pdata, q, v)
            oMf = ufp(pmodel, pdata, fid)
            if translational:
                copyto(meas_x, oMf.translation[rows])
            elif planar:  # (x, y, phi) with phi unwrapped, as Task.pose computes it
                p, rot = oMf.translation, oMf.rotation
                phi_prev = unwrap_angle(math.atan2(rot[1, 0], rot[0, 0]), phi_prev)
                meas_x[0], meas_x[1], meas_x[2] = p[0], p[1], phi_prev
            else:
                x = task.pose(oMf)
                copyto(meas_x, x)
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
                if order == 2:
                    copyto(meas_drift, drift)
            elif order == 2:
                dot(gfjtv(cmodel, cdata, fid, _LWA)[rows], v, out=meas_drift)
            # the law: z = [e, edot, ff, states], y = L z
            subtract(desired[k], meas, out=z_meas)
            if out_e is not None:
                e[:] = out_e[k] = task.error(desired[k, :m], x)
            out_xm[k] = meas[: 2 * m]
            out_states[k] = z_states
            dot(gain_matrix, z, out=y)
            if robust is not None:
                multiply(np.sign(robust_rate, out=sign_buf), robust, out=sign_buf)
                add(rhs, sign_buf, out=rhs)
            posture = None
            if redundant:
                offset = difference(cmodel, rest, q)
                posture = posture_of(offset, v, out=offset, work=tmp_nv)
            cmd, out_lam[k] = inverse.solve_fast(jac, rhs, posture)
            # semi-implicit Euler
            v_next = out_v[k + 1]
            if order == 2:
                out_qdd[k] = cmd
                add(v, multiply(cmd, dt, out=v_next), out=v_next)
            else:
                out_qdd[k] = (cmd - v) / dt
                v_next[:] = cmd
            if not (dot(e, e) < err_lim and dot(v_next, v_next) < speed_lim):
                reason = divergence(e, v_next, max_error, max_speed)
                if reason and bound and not (np.isfinite(jac).all() and np.isfinite(drift).all()):
                    reason = NONFINITE_MODEL
                if reason:
                    out_qdd[k] = np.where(np.isfinite(out_qdd[k]), out_qdd[k], 0.0)
                    self._finish(z_states)
                    return False, f"diverged at t = {float(t[k]):.6g} s: {reason}", k + 1
            if k + 1 < n:
                z_states += state_steps
                out_q[k + 1] = integrate(pmodel, q, multiply(v_next, dt, out=tmp_nv))
        self._finish(z_states)
        return True, "ok", n

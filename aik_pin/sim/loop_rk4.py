"""Classic fourth-order Runge-Kutta steps of the closed loop, for ``track(integrator="rk4")``.

The semi-implicit Euler loop (:mod:`aik_pin.sim.loop`) models a digital controller that holds
its command over each step: its metrics converge only at first order in ``dt``, and a law
with a fast pole ``p`` needs ``|p| dt`` well below 1 % to be step-independent. This loop
integrates the *continuous* closed loop instead (the reading of a MATLAB ``ode`` run):
the state ``X = (q, qdot, controller states)`` advances by RK4, evaluating the plant, the
controller's kinematics and the law four times per step (at ``t``, twice at ``t + dt/2``,
and at ``t + dt``). Velocity-level laws (CLIK) integrate ``q`` alone.

The recorded command of sample k is the one of the first stage, at ``t_k``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..controllers.base import Controller
from ..model.arm import Arm
from ..uncertainty import Bound
from .loop import NONFINITE_MODEL, LoopOutputs


class RK4Loop(LoopOutputs):
    """Buffers and steps of one RK4 run; the same outputs as :class:`aik_pin.sim.loop.StepLoop`.

    Args:
        desired: ``[x_d, xdot_d, ff]`` at the sample times, shape (N, 3m), with
            ``ff = xddot_d`` (order 2) or ``xdot_d`` (order 1).
        desired_mid: The same at the midpoints ``t_k + dt/2``, shape (N - 1, 3m).
    """

    def __init__(
        self,
        plant: Arm,
        model_copy: Arm,
        bound: list[Bound],
        controller: Controller,
        desired: np.ndarray,
        desired_mid: np.ndarray,
        q0: np.ndarray,
        v0: np.ndarray,
        rest: np.ndarray,
        dt: float,
    ):
        n, m = desired.shape[0], plant.task.dim
        self.plant, self.model_copy, self.bound, self.controller = (
            plant,
            model_copy,
            bound,
            controller,
        )
        self.desired, self.desired_mid, self.rest, self.dt, self.m = (
            desired,
            desired_mid,
            rest,
            dt,
            m,
        )
        self.kernel = controller.kernel(1.0)  # y[m:] are the state rates themselves
        self._allocate(n, plant, q0, v0)
        self.errors = self.e = np.empty((n, m))
        self.model_finite = True  # False once the perturbed Jacobian or drift was not finite
        self.phi_row = plant.task.axes.index("phi") if "phi" in plant.task.axes else None
        self.phi = float(desired[0, self.phi_row]) if self.phi_row is not None else None

    # ------------------------------------------------------------------ one evaluation
    def derivative(
        self, t: float, desired: np.ndarray, q: np.ndarray, v: np.ndarray, zs: np.ndarray
    ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The closed loop's right-hand side at ``(t, q, v, states)``.

        Returns:
            ``(command, damping, state rates, x, xdot, e)``; the command is ``qddot``
            (order 2) or ``qdot`` (order 1), the state rates have shape (S, m).
        """
        plant, ctrl, m = self.plant, self.controller, self.m
        for b in self.bound:
            b.update(t)
        x, xdot = plant.task_state(q, v, self.phi)
        for b in self.bound:
            xdot = b.plant_velocity(q, xdot)
        jac, drift = self.model_copy.jacobian_and_drift(q, v)
        if self.bound:
            for b in self.bound:
                jac, drift = b.jacobian(q, v, jac, drift)
            if not (math.isfinite(float(jac.sum())) and math.isfinite(float(drift.sum()))):
                self.model_finite = False
        kern = self.kernel
        z = kern.signals
        e = plant.task.error(desired[:m], x)
        z[:m] = e
        z[m : 2 * m] = desired[m : 2 * m] - xdot
        z[2 * m : 3 * m] = desired[2 * m :] - drift if ctrl.order == 2 else desired[2 * m :]
        z[3 * m :] = zs.ravel()
        y = kern.matrix @ z
        rhs = y[:m]
        if kern.robust_gain is not None:
            rhs = rhs + kern.robust_gain * np.sign(y[kern.robust])
        posture = None
        if m < plant.nv:
            posture = ctrl.posture(self.model_copy.difference(self.rest, q), v)
        cmd, lam = ctrl.damping.solve_fast(jac, rhs, posture)
        return cmd, lam, y[m:].reshape(zs.shape), x, xdot, e

    # ------------------------------------------------------------------ the steps
    def _stages(
        self,
        k: int,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        zs: np.ndarray,
        c1: np.ndarray,
        r1: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stages 2-4 of step k; returns ``(q, v, states)`` at ``t + dt``.

        Order 2 integrates ``(q, qdot, states)`` with ``qddot`` from the law; order 1
        integrates ``q`` with the commanded ``qdot`` (its measured velocity is that command).
        """
        dt, half, integrate = self.dt, 0.5 * self.dt, self.plant.integrate
        mid, end = self.desired_mid[k], self.desired[k + 1]
        f = self.derivative
        if self.controller.order == 2:
            q2, v2, z2 = integrate(q, half * v), v + half * c1, zs + half * r1
            c2, _, r2, *_ = f(t + half, mid, q2, v2, z2)
            q3, v3, z3 = integrate(q, half * v2), v + half * c2, zs + half * r2
            c3, _, r3, *_ = f(t + half, mid, q3, v3, z3)
            q4, v4, z4 = integrate(q, dt * v3), v + dt * c3, zs + dt * r3
            c4, _, r4, *_ = f(t + dt, end, q4, v4, z4)
            q_next = integrate(q, (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4))
            v_next = v + (dt / 6.0) * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
        else:
            c2, _, r2, *_ = f(t + half, mid, integrate(q, half * c1), c1, zs + half * r1)
            c3, _, r3, *_ = f(t + half, mid, integrate(q, half * c2), c2, zs + half * r2)
            c4, _, r4, *_ = f(t + dt, end, integrate(q, dt * c3), c3, zs + dt * r3)
            q_next = integrate(q, (dt / 6.0) * (c1 + 2.0 * c2 + 2.0 * c3 + c4))
            v_next = c1
        return q_next, v_next, zs + (dt / 6.0) * (r1 + 2.0 * r2 + 2.0 * r3 + r4)

    def loop(
        self,
        t: np.ndarray,
        max_error: np.ndarray,
        max_speed: float,
        divergence: Callable[[np.ndarray, np.ndarray, np.ndarray, float], str],
    ) -> tuple[bool, str, int]:
        """Run the steps; returns ``(success, message, number of recorded samples)``."""
        ctrl, dt, n, m = self.controller, self.dt, t.size, self.m
        zs = np.array([ctrl.states[name] for name in ctrl.state_names]).reshape(-1, m)
        for k in range(n):
            tk, q, v = float(t[k]), self.q[k], self.v[k]
            c1, lam, r1, x, xdot, e = self.derivative(tk, self.desired[k], q, v, zs)
            if self.phi_row is not None:
                self.phi = float(x[self.phi_row])
            self.x_xdot[k, :m], self.x_xdot[k, m:], self.errors[k] = x, xdot, e
            self.states[k], self.lam[k] = zs, lam
            self.qdd[k] = c1 if ctrl.order == 2 else (c1 - v) / dt
            if k + 1 < n:
                q_next, v_next, zs_next = self._stages(k, tk, q, v, zs, c1, r1)
            else:
                q_next, zs_next = q, zs
                v_next = v + dt * c1 if ctrl.order == 2 else c1
            self.v[k + 1] = v_next
            reason = divergence(e, v_next, max_error, max_speed)
            if not reason and not (np.all(np.isfinite(zs_next)) and np.all(np.isfinite(q_next))):
                reason = "non-finite state"
            if reason and not self.model_finite:
                reason = NONFINITE_MODEL
            if reason:
                self.qdd[k] = np.where(np.isfinite(self.qdd[k]), self.qdd[k], 0.0)
                self._finish(zs)
                return False, f"diverged at t = {tk:.6g} s: {reason}", k + 1
            if k + 1 < n:
                self.q[k + 1], zs = q_next, zs_next
        self._finish(zs)
        return True, "ok", n

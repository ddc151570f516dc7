"""Fixed-step integrators of the simulated closed loop, both over :class:`ClosedLoop`'s rates.

- ``semi-implicit-euler`` (default) models a digital controller that holds its command over
  each step::

      qdot[k+1] = qdot[k] + dt * qddot[k]
      q[k+1]    = q[k] (+) dt * qdot[k+1]        (pin.integrate)
      z[k+1]    = z[k] + dt * zdot[k]            (the law's states, explicit Euler)

  A velocity-level law sets ``qdot[k+1]`` to its command. Metrics converge at first order
  in ``dt``.
- ``rk4`` integrates the *continuous* closed loop ``X = (q, qdot, z)`` by classic
  fourth-order Runge-Kutta, evaluating the rates at ``t``, twice at ``t + dt/2`` and at
  ``t + dt``. The recorded command of sample k is the first stage's.

Both record the same buffers (:class:`Recorder`) and stop a run that diverges with the
samples up to the stop.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from .closed_loop import ClosedLoop

#: Stop reason when the controller's Jacobian or drift (perturbed by an uncertainty) is not
#: finite; replaces the plainer "non-finite joint command" it causes.
NONFINITE_MODEL = "non-finite controller Jacobian or drift (check the uncertainty's offset)"

#: ``divergence(e, v_next, max_error, max_speed) -> reason or ""``.
Divergence = Callable[[np.ndarray, np.ndarray, np.ndarray, float], str]


class Recorder:
    """The samples of one run, preallocated.

    Attributes:
        q, v: Joint positions (N, nq) and velocities (N + 1, nv); ``v[k + 1]`` is written
            by step k.
        qdd, lam: Joint accelerations (N, nv) and damping (N,).
        x_xdot: Measured ``[x, xdot]`` (N, 2m).
        e: Task errors (N, m).
        states: Controller states (N, S, m).
    """

    def __init__(self, n: int, loop: ClosedLoop, q0: np.ndarray, v0: np.ndarray):
        m, nv, nq, s = loop.m, loop.nv, q0.size, loop.n_states
        widths = {"q": nq, "v": nv, "qdd": nv, "lam": 1, "x_xdot": 2 * m, "e": m, "st": s * m}
        #: Column where each block starts in :attr:`table` (the compiled step writes it).
        self.columns: dict[str, int] = {}
        end = 0
        for name, width in widths.items():
            self.columns[name], end = end, end + width
        #: Every sample in one array (N + 1, width): row k is sample k (and ``v[k]``).
        self.table = np.zeros((n + 1, end))
        cols = {
            name: slice(self.columns[name], self.columns[name] + w) for name, w in widths.items()
        }
        table = self.table
        self.q, self.v = table[:n, cols["q"]], table[:, cols["v"]]
        self.qdd, self.lam = table[:n, cols["qdd"]], table[:n, self.columns["lam"]]
        self.x_xdot, self.e = table[:n, cols["x_xdot"]], table[:n, cols["e"]]
        self.states = table[:n, cols["st"]].reshape(n, s, m)
        self.q[0], self.v[0] = q0, v0
        self.m, self.state_names = m, loop.controller.state_names

    def states_by_name(self, k_end: int) -> dict[str, np.ndarray]:
        """Recorded controller states of the first ``k_end`` samples, by name."""
        return {name: self.states[:k_end, i] for i, name in enumerate(self.state_names)}


def euler_joint_into(
    order: int, dt: float, v: np.ndarray, cmd: np.ndarray, v_next: np.ndarray, qdd: np.ndarray
) -> None:
    """Semi-implicit Euler's joint velocity ``v_next`` and recorded acceleration ``qdd`` from
    the command (order 2: ``qddot``, ``v_next = v + dt cmd``; order 1: ``qdot``,
    ``qdd = (cmd - v) / dt``), all shape (nv,). Shared with the compiled step."""
    if order == 2:
        qdd[:] = cmd
        np.add(v, np.multiply(cmd, dt, v_next), v_next)
    else:
        np.subtract(cmd, v, qdd)
        qdd /= dt
        v_next[:] = cmd


def euler_states_into(z: np.ndarray, zdot: np.ndarray, dt: float, work: np.ndarray) -> None:
    """The law's states one explicit Euler step on: ``z += dt zdot`` (``work``: scratch of
    ``z``'s shape). Shared with the compiled step and the tracker."""
    np.add(z, np.multiply(zdot, dt, work), z)


def within_bounds(e: np.ndarray, v_next: np.ndarray, err_lim: float, speed_lim: float) -> bool:
    """The cheap divergence test: ``|e|^2 < err_lim`` and ``|v_next|^2 < speed_lim`` (else
    the caller asks the full test). Shared with the compiled step."""
    return bool(np.dot(e, e) < err_lim and np.dot(v_next, v_next) < speed_lim)


def stop_reason(
    loop: ClosedLoop,
    e: np.ndarray,
    v_next: np.ndarray,
    max_error: np.ndarray,
    max_speed: float,
    divergence: Divergence,
    finite: bool = True,
    not_finite: str = "non-finite state",
) -> str:
    """Why a run stops after a step, or ``""``: ``divergence``'s reason, else ``not_finite``
    when the step's state is not ``finite``; either becomes :data:`NONFINITE_MODEL` when the
    controller's perturbed Jacobian or drift is what is not finite. Shared by every loop."""
    reason = divergence(e, v_next, max_error, max_speed)
    if not reason and not finite:
        reason = not_finite
    if reason and loop.bound and not loop.model_finite():
        reason = NONFINITE_MODEL
    return reason


def _stopped(rec: Recorder, k: int, reason: str, t: float) -> tuple[bool, str, int]:
    rec.qdd[k] = np.where(np.isfinite(rec.qdd[k]), rec.qdd[k], 0.0)
    return False, f"diverged at t = {t:.6g} s: {reason}", k + 1


#: ``signals(k, t_k, q, v, z) -> (q_next, e)``: one tick of the loop through a real robot's
#: signals (:func:`aik_pin.sim.signal_loop.signal_tick`), which records sample k's command,
#: pose, velocity and true error, writes ``v[k + 1]`` and returns the joints' next
#: configuration and the true error.
SignalTick = Callable[
    [int, float, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]
]


def euler(
    loop: ClosedLoop,
    rec: Recorder,
    t: np.ndarray,
    desired: np.ndarray,
    z: np.ndarray,
    dt: float,
    max_error: np.ndarray,
    max_speed: float,
    divergence: Divergence,
    signals: SignalTick | None = None,
) -> tuple[bool, str, int]:
    """Semi-implicit Euler steps; returns ``(success, message, recorded samples)``.

    ``z`` (shape (S m,)) holds the states at the start and is advanced in place.
    ``divergence`` is called only when a cheap bound on ``|e|`` or ``|v_next|`` is exceeded.
    ``signals`` puts a real robot's signal errors between the joints and the law (readable
    path only): it makes the command and the joints' step, this loop records the states,
    stops a diverging run and advances the states.
    """
    if loop.compiled is not None:
        assert signals is None, "signal errors run on the readable path"
        from .compiled_loops import euler_compiled

        return euler_compiled(loop, rec, t, desired, dt, max_error, max_speed, divergence)
    rates, pmodel, order, n = loop.rates, loop.measured.model, loop.order, t.size
    e, zdot, meas = loop.error, loop.zdot, loop.measured_state
    out_q, out_v, out_qdd, out_lam = rec.q, rec.v, rec.qdd, rec.lam
    out_xm, out_states, out_e = rec.x_xdot, rec.states.reshape(n, -1), rec.e
    # else formed at the end, as x_d - x (the signal tick records the true error itself)
    record_e = signals is not None or not loop.measured.task.linear_error
    # cheap test: |e|^2 below the smallest per-axis bound squared clears every axis
    err_lim = float(np.min(max_error)) ** 2 * (1 - 1e-9)
    speed_lim = (max_speed**2) * (1 - 1e-9)
    tmp_nv, tmp_z = np.empty(loop.nv), np.empty_like(z)
    integrate, multiply = pin.integrate, np.multiply
    q_next = None
    for k in range(n):
        q, v = out_q[k], out_v[k]
        out_states[k] = z
        v_next = out_v[k + 1]
        if signals is None:
            cmd, out_lam[k] = rates(t[k], desired[k], q, v, z)
            out_xm[k] = meas
            if record_e:
                out_e[k] = e
            euler_joint_into(order, dt, v, cmd, v_next, out_qdd[k])
            error = e
        else:
            q_next, error = signals(k, float(t[k]), q, v, z)
        finite = q_next is None or bool(np.all(np.isfinite(q_next)) and np.all(np.isfinite(zdot)))
        if not (finite and within_bounds(error, v_next, err_lim, speed_lim)):
            reason = stop_reason(loop, error, v_next, max_error, max_speed, divergence, finite)
            if reason:
                _linear_errors(rec, desired, k + 1, record_e)
                return _stopped(rec, k, reason, float(t[k]))
        if k + 1 < n:
            euler_states_into(z, zdot, dt, tmp_z)
            if q_next is None:
                out_q[k + 1] = integrate(pmodel, q, multiply(v_next, dt, out=tmp_nv))
            else:
                out_q[k + 1] = q_next
    _linear_errors(rec, desired, n, record_e)
    return True, "ok", n


def _linear_errors(rec: Recorder, desired: np.ndarray, k_end: int, recorded: bool) -> None:
    """``e = x_d - x`` of the first ``k_end`` samples (the loop's own subtraction)."""
    if not recorded:
        m = rec.m
        np.subtract(desired[:k_end, :m], rec.x_xdot[:k_end, :m], out=rec.e[:k_end])


def rk4(
    loop: ClosedLoop,
    rec: Recorder,
    t: np.ndarray,
    desired: np.ndarray,
    desired_mid: np.ndarray,
    z: np.ndarray,
    dt: float,
    max_error: np.ndarray,
    max_speed: float,
    divergence: Divergence,
) -> tuple[bool, str, int]:
    """Classic RK4 steps of the continuous closed loop; returns as :func:`euler`.

    Order 2 integrates ``(q, qdot, z)`` with ``qddot`` from the law; order 1 integrates
    ``(q, z)`` with the commanded ``qdot`` (its measured velocity is that command).
    ``desired_mid`` holds ``[x_d, xdot_d, ff]`` at the midpoints ``t_k + dt/2``.
    """
    rates, order, n = loop.rates, loop.order, t.size
    pmodel, half = loop.measured.model, 0.5 * dt

    def f(tk: float, d: np.ndarray, q: np.ndarray, v: np.ndarray, zs: np.ndarray):
        cmd, _ = rates(tk, d, q, v, zs, False)
        return cmd.copy(), loop.zdot.copy()

    def integrate(q: np.ndarray, v_dt: np.ndarray) -> np.ndarray:
        return np.asarray(pin.integrate(pmodel, q, v_dt))

    z = z.copy()
    for k in range(n):
        tk, q, v = float(t[k]), rec.q[k], rec.v[k]
        rec.states[k] = z.reshape(loop.n_states, loop.m)
        c1, rec.lam[k] = rates(tk, desired[k], q, v, z)
        c1, r1 = c1.copy(), loop.zdot.copy()
        rec.x_xdot[k], rec.e[k] = loop.measured_state, loop.error
        rec.qdd[k] = c1 if order == 2 else (c1 - v) / dt
        e = rec.e[k]
        if k + 1 < n:
            mid, end = desired_mid[k], desired[k + 1]
            if order == 2:
                q2, v2, z2 = integrate(q, half * v), v + half * c1, z + half * r1
                c2, r2 = f(tk + half, mid, q2, v2, z2)
                q3, v3, z3 = integrate(q, half * v2), v + half * c2, z + half * r2
                c3, r3 = f(tk + half, mid, q3, v3, z3)
                q4, v4, z4 = integrate(q, dt * v3), v + dt * c3, z + dt * r3
                c4, r4 = f(tk + dt, end, q4, v4, z4)
                q_next = integrate(q, (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4))
                v_next = v + (dt / 6.0) * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
            else:
                c2, r2 = f(tk + half, mid, integrate(q, half * c1), c1, z + half * r1)
                c3, r3 = f(tk + half, mid, integrate(q, half * c2), c2, z + half * r2)
                c4, r4 = f(tk + dt, end, integrate(q, dt * c3), c3, z + dt * r3)
                q_next = integrate(q, (dt / 6.0) * (c1 + 2.0 * c2 + 2.0 * c3 + c4))
                v_next = c1
            z_next = z + (dt / 6.0) * (r1 + 2.0 * r2 + 2.0 * r3 + r4)
        else:
            q_next, z_next = q, z
            v_next = v + dt * c1 if order == 2 else c1
        rec.v[k + 1] = v_next
        finite = bool(np.all(np.isfinite(z_next)) and np.all(np.isfinite(q_next)))
        reason = stop_reason(loop, e, v_next, max_error, max_speed, divergence, finite)
        if reason:
            return _stopped(rec, k, reason, tk)
        if k + 1 < n:
            rec.q[k + 1], z = q_next, z_next
    return True, "ok", n

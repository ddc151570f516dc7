"""Semi-implicit Euler steps with the errors of a real robot's signals (readable path only).

:func:`euler_signals` is :func:`aik_pin.sim.integrators.euler` with a
:class:`~aik_pin.uncertainty.signals.SignalChain` between the joints and the law: each tick
the law reads the chain's measurement (noisy, quantized, late) and the joints follow the
chain's command (late, through a servo's lag). The recorded pose, velocity and error are
the true ones, measured on the plant's arm at the true ``(q, qdot)``; the law's states and
command are what it computed from its view.
"""

from __future__ import annotations

import numpy as np

from ..uncertainty.signals import SignalChain
from .closed_loop import ClosedLoop
from .integrators import NONFINITE_MODEL, Divergence, Recorder, euler_joint_into


def euler_signals(
    loop: ClosedLoop,
    rec: Recorder,
    t: np.ndarray,
    desired: np.ndarray,
    z: np.ndarray,
    dt: float,
    max_error: np.ndarray,
    max_speed: float,
    divergence: Divergence,
    chain: SignalChain,
) -> tuple[bool, str, int]:
    """Steps of the run with ``chain``; returns ``(success, message, recorded samples)``.

    Arguments as :func:`aik_pin.sim.integrators.euler`; the loop must be on the readable
    path (``loop.compiled is None``).
    """
    assert loop.compiled is None, "signal errors run on the readable path"
    m, n, order = loop.m, t.size, loop.order
    task = loop.measured.task
    linear = task.linear_error
    qdd_law = np.empty(loop.nv)
    zdot = loop.zdot
    for k in range(n):
        tk = float(t[k])
        q, v = rec.q[k], rec.v[k]
        rec.states[k] = z.reshape(loop.n_states, m)
        qm, vm = chain.measure(tk, q, v)
        seen = desired[k].copy()
        seen[:m] -= chain.pose_noise(tk, m)  # e = x_d - (x + noise)
        cmd, rec.lam[k] = loop.rates(tk, seen, qm, vm, z)
        cmd = cmd.copy()
        rates = zdot.copy()
        loop.measure(tk, q, v, True)  # the true pose and velocity, recorded
        rec.x_xdot[k] = loop.measured_state
        x_true = loop.x
        e = desired[k, :m] - x_true if linear else task.error(desired[k, :m], x_true)
        rec.e[k] = e
        # the law's command, as track() records it (qddot; (qdot_ref - qdot) / dt for order 1)
        euler_joint_into(order, dt, v, cmd, np.empty(loop.nv), qdd_law)
        rec.qdd[k] = qdd_law
        q_next, v_next = chain.advance(q, v, chain.command(cmd), dt)
        rec.v[k + 1] = v_next
        reason = divergence(e, v_next, max_error, max_speed)
        if not reason and not (np.all(np.isfinite(q_next)) and np.all(np.isfinite(rates))):
            reason = "non-finite state"
        if reason and loop.bound and not loop.model_finite():
            reason = NONFINITE_MODEL
        if reason:
            rec.qdd[k] = np.where(np.isfinite(rec.qdd[k]), rec.qdd[k], 0.0)
            return False, f"diverged at t = {tk:.6g} s: {reason}", k + 1
        if k + 1 < n:
            z += dt * rates
            rec.q[k + 1] = q_next
    return True, "ok", n

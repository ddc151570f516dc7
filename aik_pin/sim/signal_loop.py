"""One tick of the semi-implicit Euler loop with the errors of a real robot's signals.

:func:`signal_tick` is the hook of :func:`aik_pin.sim.integrators.euler` that puts a
:class:`~aik_pin.uncertainty.signals.SignalChain` between the joints and the law: each tick
the law reads the chain's measurement (noisy, quantized, late) and the joints follow the
chain's command (late, through a servo's lag). The recorded pose, velocity and error are
the true ones, measured on the plant's arm at the true ``(q, qdot)``; the law's states and
command are what it computed from its view. ``euler`` records the states, stops a
diverging run and advances the states, as without signal errors.
"""

from __future__ import annotations

import numpy as np

from ..uncertainty.signals import SignalChain
from .closed_loop import ClosedLoop
from .integrators import Recorder, SignalTick, euler_joint_into


def signal_tick(
    loop: ClosedLoop, rec: Recorder, desired: np.ndarray, dt: float, chain: SignalChain
) -> SignalTick:
    """The tick ``(k, t_k, q, v, z) -> (q_next, e)`` of :func:`euler`'s ``signals`` hook.

    It records sample k's damping, true ``[x, xdot]``, true error ``e = x_d - x`` and the
    law's command as :func:`aik_pin.track` records it (``qddot``; ``(qdot_ref - qdot) / dt``
    for order 1), writes the joints' velocity ``v[k + 1]`` and returns their configuration
    at ``t_k + dt``. The loop must be on the readable path (``loop.compiled is None``).
    """
    assert loop.compiled is None, "signal errors run on the readable path"
    m = loop.m
    task = loop.measured.task
    linear = task.linear_error
    qdd_law = np.empty(loop.nv)

    def tick(
        k: int, tk: float, q: np.ndarray, v: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        qm, vm = chain.measure(tk, q, v)
        seen = desired[k].copy()
        seen[:m] -= chain.pose_noise(tk, m)  # e = x_d - (x + noise)
        cmd, rec.lam[k] = loop.rates(tk, seen, qm, vm, z)
        cmd = cmd.copy()
        loop.measure(tk, q, v, True)  # the true pose and velocity, recorded
        rec.x_xdot[k] = loop.measured_state
        x_true = loop.x
        e = desired[k, :m] - x_true if linear else task.error(desired[k, :m], x_true)
        rec.e[k] = e
        euler_joint_into(loop.order, dt, v, cmd, np.empty(loop.nv), qdd_law)
        rec.qdd[k] = qdd_law
        q_next, rec.v[k + 1] = chain.advance(q, v, chain.command(cmd), dt)
        return q_next, rec.e[k]

    return tick

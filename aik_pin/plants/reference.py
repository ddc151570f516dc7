"""The joint reference a dynamic plant's servo follows between two IK ticks.

A tick at ``t_k`` measures ``(q_k, qdot_k)`` and commands ``qddot``. The kinematic plant of
``track()`` then moves, by semi-implicit Euler over the period ``T``, to

    qdot_{k+1} = qdot_k + T qddot,    q_{k+1} = q_k (+) T qdot_{k+1}.

The physics engine takes ``n`` semi-implicit Euler steps of ``h = T / n`` in that period,
``v_{j+1} = v_j + h a_j``, ``theta_{j+1} = theta_j + h v_{j+1}``. The servo's reference is
the engine's own discrete trajectory under the feed-forward accelerations

    a_j = qddot (1 + 6 ((n - 1) / 2 - j) / (n + 1)),    j = 0 .. n - 1,

the one linear profile with both ``v_n = qdot_{k+1}`` (the ``a_j`` sum to ``n qddot``) and
``theta_n = q_{k+1}`` (``sum_j (n - j) a_j = n^2 qddot``). So a plant whose dynamics the
servo knows exactly lands on the kinematic plant's state at every tick, whatever ``n``;
as ``n`` grows the profile tends to the cubic Hermite segment between the two states
(acceleration ``4 qddot`` falling linearly to ``-2 qddot``). Angles are unwrapped, one
per degree of freedom (``q_k (+) d`` is ``theta_k + d``).

**Velocity-level laws** (CLIK, ``command.order == 1``) command ``qdot_ref``; their
``qddot = (qdot_ref - qdot_k) / T`` is not a law's acceleration but the velocity error of
the measured state corrected in one period, a deadbeat loop of gain ``1 / T``. Started from
the measured velocity, the reference would carry that correction entirely in its
feed-forward ``a_j``, and only a servo that inverts the plant exactly (computed torque with
the true inertias) makes the plant follow it. An independent-joint servo scales the
feed-forward by ``Mbar`` instead of ``M(q)``: the joint acceleration is ``M^-1 Mbar a``,
whose eigenvalues on a coupled arm reach 9 (the 4-joint chain of ``uniform_chain_urdf``,
the UR5, the Panda), so the velocity error is multiplied by ``1 - 9 = -8`` each tick and the
run diverges in a few ticks, the sooner the lower the servo bandwidth (its PD, which could
damp the error within a tick, is weaker). So under such a servo an order-1 reference starts
from the previous tick's reference velocity ``qdot_ref_{k-1}`` (and the measured angles),
with the feed-forward ``(qdot_ref_k - qdot_ref_{k-1}) / T`` of the commanded velocity: it
still ends at ``(q_ref, qdot_ref)``, an exact plant still lands there, and the plant's own
velocity error is left to the servo's PD at its bandwidth (:func:`start_velocity`).
Computed torque inverts the nominal ``M(q)`` and keeps the measured start: it cancels the
velocity error within the period, which keeps CLIK on the path under a payload (the
report's MuJoCo table: 8 times less IAE on the 4-joint chain than the continued start).
"""

from __future__ import annotations

import numpy as np


def substep_reference(
    theta0: np.ndarray, v0: np.ndarray, qddot: np.ndarray, n: int, h: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference states at the start of each engine step, and its feed-forward.

    Args:
        theta0: Joint angles at the tick [rad or m], shape (nv,).
        v0: Joint velocities at the tick, shape (nv,).
        qddot: The tick's commanded acceleration, shape (nv,).
        n: Engine steps per control period.
        h: Engine step [s].

    Returns:
        ``theta``, ``v`` at the start of steps ``0 .. n - 1`` and the accelerations ``a``
        over them, each of shape (n, nv).
    """
    j = np.arange(n)
    acc = (1.0 + 6.0 * ((n - 1) / 2.0 - j) / (n + 1))[:, None] * qddot
    v_after = v0 + h * np.cumsum(acc, axis=0)
    theta_after = theta0 + h * np.cumsum(v_after, axis=0)
    v = np.vstack([v0, v_after[:-1]])
    theta = np.vstack([theta0, theta_after[:-1]])
    return theta, v, acc


def start_velocity(
    order: int, measured: np.ndarray, previous_reference: np.ndarray, inverts_inertia: bool
) -> np.ndarray:
    """The velocity a period's reference starts from (see the module docstring): the
    measured one for an acceleration-level law (order 2) or a servo that inverts the
    inertia (computed torque), else the previous period's reference velocity, shape (nv,)."""
    return measured if order == 2 or inverts_inertia else previous_reference

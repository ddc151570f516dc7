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

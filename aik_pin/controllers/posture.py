"""The null-space posture term of a redundant task, before projection.

``-K_n (q (-) q_rest) - D_n qdot`` (order 2, [rad/s^2]) or ``-K_n (q (-) q_rest)`` (order 1,
[rad/s]). :meth:`~aik_pin.controllers.base.Controller.posture` and the compiled step
(``aik_pin/sim/kernels.py``, which compiles :func:`posture_into` as it is) both call it, so
it stays numba-compatible (numpy on arrays, no Python objects). The offset ``q (-) q_rest``
is ``pin.difference``'s, computed by the caller, or :func:`offset_into`'s subtraction where
that is the same (a vector space).
"""

from __future__ import annotations

import numpy as np


def posture_into(
    offset: np.ndarray,
    qdot: np.ndarray | None,
    gain: float,
    damping: float,
    damped: bool,
    out: np.ndarray,
    work: np.ndarray | None,
) -> None:
    """``out = -gain offset [- damping qdot]``, all shape (nv,).

    Args:
        offset: ``q (-) q_rest``; ``out`` may be this array.
        qdot: Joint velocity, read only when ``damped``.
        gain: ``K_n`` [1/s^2] (order 2) or [1/s] (order 1).
        damping: ``D_n`` [1/s].
        damped: Whether the damping term is subtracted (order 2 with a velocity).
        work: Scratch of shape (nv,).
    """
    np.multiply(offset, -gain, out)
    if damped:  # qdot and work are arrays then
        np.subtract(out, np.multiply(qdot, damping, work), out)  # type: ignore[arg-type]


def offset_into(q: np.ndarray, q_rest: np.ndarray, out: np.ndarray) -> None:
    """``out = q - q_rest`` [rad or m]: ``pin.difference(q_rest, q)`` on a configuration
    space that is a vector space (``nq == nv``: revolute, prismatic joints). Shared with
    the compiled step."""
    np.subtract(q, q_rest, out)

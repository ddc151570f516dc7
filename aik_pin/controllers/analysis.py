"""Linear analysis of the nominal closed loop, one task axis at a time.

With an exact model, ``xddot = J qddot + Jdot qdot`` turns every law into a linear system
per task axis, read off the law's :class:`~aik_pin.controllers.law.LawDescription`
(:meth:`~aik_pin.controllers.law.LawDescription.axis_matrix`): nothing here knows a law by
name. The state per axis is ``(e, edot, states...)`` for an acceleration-level law and
``(e, states...)`` for a velocity-level one; the robust sign term is left out (SOSMIK is
analysed with ``Kr = 0``).

For the paper's laws (``tests/test_analysis.py`` derives them again by hand):

- TIK: ``eddot = -Kd edot - Kp e`` (eq. 10).
- SOSMIK: ``wdot = e``, ``sdot = -K1 s + Kd edot + Kp e + Ki w`` (eq. 12) and
  ``Kd eddot = -(Kp edot + Ki e) - sigma K1 s``.
- CSOSM-AIK: also ``zeta_hat' = sdot`` (eq. 38) and
  ``Kd eddot = -(Kp edot + Ki e) - sigma (K1 s + c zeta_hat)``, ``c = Kd`` (eq. 26) or 1
  (eq. 40).

``sigma = +1`` is the sign the Lyapunov step (19) needs, ``-1`` the printed one. CSOSM-AIK
always has one zero eigenvalue: ``zeta_hat - s`` is conserved (PAPER_NOTES, defect 3).
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInput
from .base import Controller


def closed_loop_matrix(controller: Controller, axis: int = 0) -> np.ndarray:
    """Nominal per-axis state matrix of a law (exact model, robust sign term off).

    Args:
        controller: A law; its gains are read for ``axis``. It is not modified (an unbound
            law stays unbound, a bound one keeps its states).
        axis: Task axis whose gains are used.

    Returns:
        The state matrix ``A`` with ``d/dt X = A X``; see :func:`closed_loop_states`.

    Raises:
        InvalidInput: ``axis`` is outside the law's task.
        InvalidGain: A gain vector is shorter than ``axis + 1`` (unbound law).
    """
    return _axis(controller, axis)[0]


def closed_loop_states(controller: Controller) -> tuple[str, ...]:
    """Names of the entries of the state of :func:`closed_loop_matrix`."""
    return _axis(controller, 0)[1]


def _axis(controller: Controller, axis: int) -> tuple[np.ndarray, tuple[str, ...]]:
    if not isinstance(controller, Controller):
        raise InvalidInput(f"expected an aik_pin Controller, got {type(controller).__name__}")
    dim = controller.dim or max(axis + 1, controller.gain_dim)
    if isinstance(axis, bool) or not isinstance(axis, int) or not 0 <= axis < dim:
        raise InvalidInput(f"expected axis in 0..{dim - 1}, got {axis!r}")
    law = controller.description if controller.dim else controller.describe_for(dim)
    assert law is not None  # a bound controller always has its description
    return law.axis_matrix(axis)


def closed_loop_poles(controller: Controller, axis: int = 0) -> np.ndarray:
    """Eigenvalues of :func:`closed_loop_matrix`, sorted by real part (largest first) [1/s]."""
    eig = np.linalg.eigvals(closed_loop_matrix(controller, axis))
    return eig[np.argsort(-eig.real)]


def dominant_pole(controller: Controller, axis: int = 0, tol: float = 1e-9) -> complex:
    """The non-zero pole with the largest real part (the slowest, or an unstable one)."""
    poles = closed_loop_poles(controller, axis)
    nonzero = poles[np.abs(poles) > tol]
    return complex(nonzero[0])

"""Linear analysis of the nominal closed loop, one task axis at a time.

With an exact model, ``xddot = J qddot + Jdot qdot`` turns every law into a linear system
per task axis. These matrices are what the reproduction report quotes; the tests derive
them again by hand and also identify them from the controller objects.

State per axis:

- TIK: ``(e, edot)``; ``eddot = -Kd edot - Kp e`` (eq. 10).
- SOSMIK with ``Kr = 0``: ``(w, e, edot, s)`` with ``w = int e``,
  ``sdot = -K1 s + Kd edot + Kp e + Ki w`` (eq. 12) and
  ``Kd eddot = -(Kp edot + Ki e) - sigma K1 s``.
- CSOSM-AIK: ``(w, e, edot, s, zeta_hat)`` with ``zeta_hat' = sdot`` (eq. 38) and
  ``Kd eddot = -(Kp edot + Ki e) - sigma (K1 s + c zeta_hat)``, ``c = Kd`` (eq. 26) or 1
  (eq. 40).

``sigma = +1`` is the sign the Lyapunov step (19) needs, ``-1`` the printed one. CSOSM-AIK
always has one zero eigenvalue: ``zeta_hat - s`` is conserved (PAPER_NOTES, defect 3).
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInput
from .base import Controller
from .clik import CLIK
from .csosm_aik import CSOSMAIK
from .sosmik import SOSMIK
from .tik import TIK


def closed_loop_matrix(controller: Controller, axis: int = 0) -> np.ndarray:
    """Nominal per-axis state matrix of a law (exact model, ``Kr = 0`` for SOSMIK).

    Args:
        controller: A law; its gains are read for ``axis``. It is not modified (an unbound
            law stays unbound, a bound one keeps its states).
        axis: Task axis whose gains are used.

    Returns:
        The state matrix ``A`` with ``d/dt state = A state`` (see the module docstring).

    Raises:
        InvalidInput: ``axis`` is outside the law's task.
        InvalidGain: A gain vector is shorter than ``axis + 1`` (unbound law).
    """
    if not isinstance(controller, Controller):
        raise InvalidInput(f"expected an aik_pin Controller, got {type(controller).__name__}")
    dim = controller.dim or max(axis + 1, controller.gain_dim)
    if not 0 <= axis < dim:
        raise InvalidInput(f"expected axis in 0..{dim - 1}, got {axis!r}")
    gains = controller.gains if controller.dim else controller.gains_for(dim)
    g = {k: float(v[axis]) for k, v in gains.items()}
    if isinstance(controller, TIK):
        return np.array([[0.0, 1.0], [-g["Kp"], -g["Kd"]]])
    if isinstance(controller, CLIK):
        return np.array([[-g["K"]]])
    kp, kd, ki, k1 = g["Kp"], g["Kd"], g["Ki"], g["K1"]
    sign = 1.0 if getattr(controller, "form", "proof") == "proof" else -1.0
    surface = [ki, kp, kd, -k1]  # sdot in terms of (w, e, edot, s)
    if isinstance(controller, SOSMIK):
        return np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 0.0],
                [0.0, -ki / kd, -kp / kd, -sign * k1 / kd],
                surface,
            ]
        )
    if isinstance(controller, CSOSMAIK):
        c = kd if controller.adaptive_gain == "eq26" else 1.0
        return np.array(
            [
                [0.0, 1.0, 0.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 0.0, 0.0],
                [0.0, -ki / kd, -kp / kd, -sign * k1 / kd, -sign * c / kd],
                [*surface, 0.0],
                [*surface, 0.0],
            ]
        )
    raise TypeError(f"no closed-loop model for {type(controller).__name__}")


def closed_loop_poles(controller: Controller, axis: int = 0) -> np.ndarray:
    """Eigenvalues of :func:`closed_loop_matrix`, sorted by real part (largest first) [1/s]."""
    eig = np.linalg.eigvals(closed_loop_matrix(controller, axis))
    return eig[np.argsort(-eig.real)]


def dominant_pole(controller: Controller, axis: int = 0, tol: float = 1e-9) -> complex:
    """The non-zero pole with the largest real part (the slowest, or an unstable one)."""
    poles = closed_loop_poles(controller, axis)
    nonzero = poles[np.abs(poles) > tol]
    return complex(nonzero[0])

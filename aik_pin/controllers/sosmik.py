"""SOSMIK: second-order sliding-mode inverse kinematics, paper eqs. (12), (22), (25)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .base import Terms
from .surface import SlidingSurfaceLaw


class SOSMIK(SlidingSurfaceLaw):
    r"""Sliding-mode law with the discontinuous robust term ``u_r = K_r sign(sdot)``.

    .. math:: \ddot q = (K_d J)^{-1} \{K_d \ddot x_d - K_d \dot J \dot q + K_p \dot e
              + K_i e + K_1 s + K_r \operatorname{sign}(\dot s)\}

    (eq. 25 with the sign of the Lyapunov step (19); ``form="printed"`` flips the last two
    terms as the paper prints them.) The sign term chatters at the step rate, so its
    metrics depend on ``dt``.

    Only the ratios to ``Kd`` enter the nominal closed loop
    ``Kd eddot = -(Kp edot + Ki e) - K1 s`` (see :mod:`aik_pin.controllers.analysis`), so
    ``Kd`` sets the unit of the others.

    Args:
        Kp: Gain on ``edot`` inside the bracket; ``Kp / Kd`` is [1/s].
        Kd: Gain that scales the acceleration terms (the reference unit).
        Ki: Gain on ``e`` inside the bracket; ``Ki / Kd`` is [1/s^2].
        K1: Surface pole [1/s].
        Kr: Robust gain; ``Kr / Kd`` is an acceleration [m/s^2 or rad/s^2]; 0 switches
            the sign term off.
        form: ``"proof"`` (default) or ``"printed"``.
        **kwargs: ``damping`` and ``posture_gain`` of the base class.
    """

    law = "sosmik"
    order = 2

    def __init__(  # noqa: N803
        self,
        Kp: ArrayLike,
        Kd: ArrayLike,
        Ki: ArrayLike,
        K1: ArrayLike,
        Kr: ArrayLike,
        *,
        form: str = "proof",
        **kwargs: Any,
    ):
        super().__init__(**kwargs)
        self._set_form(form)
        self._set_gains(zero_ok=("Kr",), Kp=Kp, Kd=Kd, Ki=Ki, K1=K1, Kr=Kr)

    def robust_term(self, sdot: np.ndarray) -> np.ndarray:
        return self.gains["Kr"] * np.sign(sdot)

    def kernel_terms(self) -> tuple[Terms, dict[str, Terms], tuple[str, np.ndarray] | None]:
        rhs, rates, _ = super().kernel_terms()
        return rhs, rates, ("s", self.sign * self.gains["Kr"] / self.gains["Kd"])  # eq. (25)

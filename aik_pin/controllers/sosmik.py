"""SOSMIK: second-order sliding-mode inverse kinematics, paper eqs. (12), (22), (25)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .law import LawDescription
from .surface import SlidingSurfaceLaw

#: Table 1's ``Kr / Kd`` (600 / 250) [m/s^2], the default robust acceleration of
#: :meth:`SOSMIK.matched_gains`.
TABLE1_ROBUST_ACCELERATION = 2.4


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
        **kwargs: ``inverse`` and ``posture_gain`` of the base class.
    """

    law = "sosmik"
    title = "SOSMIK"
    gain_names = ("Kp", "Kd", "Ki", "K1", "Kr")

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
        super().__init__(form=form, **kwargs)
        self.set_gains(zero_ok=("Kr",), Kp=Kp, Kd=Kd, Ki=Ki, K1=K1, Kr=Kr)

    def describe(self, gains: dict[str, np.ndarray]) -> LawDescription:
        # eq. (25): + Kr sign(sdot) inside the bracket, divided by Kd like the rest
        robust = ("s", self.sign * gains["Kr"] / gains["Kd"])
        return dataclasses.replace(self.surface(gains), robust=robust)

    @classmethod
    def matched_gains(
        cls, bandwidth: float, robust_acceleration: float = TABLE1_ROBUST_ACCELERATION
    ) -> dict[str, float]:
        """The surface gains of CSOSM-AIK, and ``Kr = Kd * robust_acceleration``.

        With ``Kr = 0`` SOSMIK's inner loop is ``s^2 + K1 s + K1``, whose slow root tends to
        -1 1/s for large ``K1`` and cannot be placed; ``K1 = 2 omega`` is its fastest
        choice. The switching term is what removes that slow mode.
        """
        gains = cls.surface_gains(bandwidth)
        gains["Kr"] = robust_acceleration * gains["Kd"]
        return gains

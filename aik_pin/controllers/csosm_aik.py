"""CSOSM-AIK: continuous second-order sliding-mode adaptive IK, paper eqs. (26), (38), (40)."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .law import LawDescription, Term
from .surface import FORMS, SlidingSurfaceLaw

#: ``adaptive_gain`` values: ``Kd zeta_hat`` as in eq. (26), or ``zeta_hat`` as in eq. (40).
ADAPTIVE_GAINS = ("eq26", "eq40")


class CSOSMAIK(SlidingSurfaceLaw):
    r"""Sliding-mode law whose robust term is an adaptive estimate of the lumped uncertainty.

    .. math:: \ddot q = (K_d J)^{-1} \{K_d \ddot x_d - K_d \dot J \dot q + K_p \dot e
              + K_i e + K_1 s + K_d \hat\zeta\}, \qquad \dot{\hat\zeta} = \dot s

    (eqs. 26 and 38, with the sign the Lyapunov steps (34)-(39) need.) Because
    ``zeta_hat' = sdot``, ``zeta_hat(t) = s(t) - s(0) + zeta_hat(0)`` exactly.

    Args:
        Kp, Kd, Ki, K1: Gains as in :class:`~aik_pin.controllers.sosmik.SOSMIK`.
        form: ``"proof"`` (default) or ``"printed"`` (the paper's signs; unstable).
        adaptive_gain: ``"eq26"`` (default, ``Kd zeta_hat``) or ``"eq40"`` (``zeta_hat``).
        **kwargs: ``inverse`` and ``posture_gain`` of the base class.
    """

    law = "csosm-aik"
    title = "CSOSM-AIK"
    gain_names = ("Kp", "Kd", "Ki", "K1")
    option_values: ClassVar[dict[str, tuple[str, ...]]] = {
        "form": FORMS,
        "adaptive_gain": ADAPTIVE_GAINS,
    }

    def __init__(  # noqa: N803
        self,
        Kp: ArrayLike,
        Kd: ArrayLike,
        Ki: ArrayLike,
        K1: ArrayLike,
        *,
        form: str = "proof",
        adaptive_gain: str = "eq26",
        **kwargs: Any,
    ):
        super().__init__(form=form, **kwargs)
        self.adaptive_gain = self.check_option("adaptive_gain", adaptive_gain)
        self.set_gains(Kp=Kp, Kd=Kd, Ki=Ki, K1=K1)

    def describe(self, gains: dict[str, np.ndarray]) -> LawDescription:
        law = self.surface(gains)
        # + Kd zeta_hat (eq. 26) or + zeta_hat (eq. 40) in the bracket, divided by Kd
        c = np.ones_like(gains["Kd"]) if self.adaptive_gain == "eq26" else 1.0 / gains["Kd"]
        return dataclasses.replace(
            law,
            command=(*law.command, Term("zeta_hat", self.sign * c)),
            states=(*law.states, "zeta_hat"),
            rates=(*law.rates, law.rates[1]),  # eq. (38): d/dt zeta_hat = sdot
        )

    @classmethod
    def matched_gains(cls, bandwidth: float) -> dict[str, float]:
        """All four non-zero nominal poles at ``-omega`` (see :meth:`surface_gains`)."""
        return cls.surface_gains(bandwidth)

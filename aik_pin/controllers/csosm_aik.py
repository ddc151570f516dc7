"""CSOSM-AIK: continuous second-order sliding-mode adaptive IK, paper eqs. (26), (38), (40)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidInput
from .base import Terms
from .surface import SlidingSurfaceLaw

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
        **kwargs: ``damping`` and ``posture_gain`` of the base class.
    """

    law = "csosm-aik"
    order = 2
    state_names = ("integral", "s", "zeta_hat")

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
        super().__init__(**kwargs)
        self._set_form(form)
        if adaptive_gain not in ADAPTIVE_GAINS:
            raise InvalidInput(
                f"unknown adaptive_gain {adaptive_gain!r}; expected one of: eq26, eq40"
            )
        self.adaptive_gain = adaptive_gain
        self._set_gains(Kp=Kp, Kd=Kd, Ki=Ki, K1=K1)

    def _extra_options(self) -> dict[str, Any]:
        return {"form": self.form, "adaptive_gain": self.adaptive_gain}

    def robust_term(self, sdot: np.ndarray) -> np.ndarray:
        zeta_hat = self.states["zeta_hat"]
        return self.gains["Kd"] * zeta_hat if self.adaptive_gain == "eq26" else zeta_hat

    def kernel_terms(self) -> tuple[Terms, dict[str, Terms], tuple[str, np.ndarray] | None]:
        rhs, rates, _ = super().kernel_terms()
        kd = self.gains["Kd"]
        rhs["zeta_hat"] = self.sign * (1.0 if self.adaptive_gain == "eq26" else 1.0 / kd)
        rates["zeta_hat"] = rates["s"]  # eq. (38)
        return rhs, rates, None

    def advance(self, e: np.ndarray, edot: np.ndarray, dt: float) -> None:
        self.states["zeta_hat"] += dt * self._sdot  # eq. (38)
        super().advance(e, edot, dt)

"""TIK: the traditional second-order inverse kinematics, paper eq. (9)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .base import Controller
from .law import LawDescription, Term


class TIK(Controller):
    r"""Second-order closed-loop inverse kinematics, eq. (9).

    .. math:: \ddot q = J^{-1} (\ddot x_d + K_d \dot e + K_p e - \dot J \dot q)

    With an exact model the error obeys ``eddot + Kd edot + Kp e = 0`` (eq. 10).

    Args:
        Kp: Proportional gain [1/s^2], scalar or shape (m,).
        Kd: Derivative gain [1/s], scalar or shape (m,).
        **kwargs: ``inverse`` and ``posture_gain`` of :class:`Controller`.
    """

    law = "tik"
    title = "TIK"
    gain_names = ("Kp", "Kd")

    def __init__(self, Kp: ArrayLike, Kd: ArrayLike, **kwargs: Any):  # noqa: N803
        super().__init__(**kwargs)
        self.set_gains(Kp=Kp, Kd=Kd)

    def describe(self, gains: dict[str, np.ndarray]) -> LawDescription:
        # eq. (9): a = xddot_d + Kd edot + Kp e
        return LawDescription(
            order=2,
            dim=gains["Kp"].size,
            command=(Term("e", gains["Kp"]), Term("edot", gains["Kd"])),
        )

    @classmethod
    def matched_gains(cls, bandwidth: float) -> dict[str, float]:
        """``(s + omega)^2``: ``Kp = omega^2``, ``Kd = 2 omega``."""
        return {"Kp": bandwidth**2, "Kd": 2.0 * bandwidth}

"""TIK: the traditional second-order inverse kinematics, paper eq. (9)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .base import Controller, Terms


class TIK(Controller):
    r"""Second-order closed-loop inverse kinematics, eq. (9).

    .. math:: \ddot q = J^{-1} (\ddot x_d + K_d \dot e + K_p e - \dot J \dot q)

    With an exact model the error obeys ``eddot + Kd edot + Kp e = 0`` (eq. 10).

    Args:
        Kp: Proportional gain [1/s^2], scalar or shape (m,).
        Kd: Derivative gain [1/s], scalar or shape (m,).
        **kwargs: ``damping`` and ``posture_gain`` of :class:`Controller`.
    """

    law = "tik"
    order = 2

    def __init__(self, Kp: ArrayLike, Kd: ArrayLike, **kwargs: Any):  # noqa: N803
        super().__init__(**kwargs)
        self._set_gains(Kp=Kp, Kd=Kd)

    def task_command(
        self, e: np.ndarray, edot: np.ndarray, xdot_d: np.ndarray, xddot_d: np.ndarray
    ) -> np.ndarray:
        g = self.gains
        return xddot_d + g["Kd"] * edot + g["Kp"] * e

    def kernel_terms(self) -> tuple[Terms, dict[str, Terms], None]:
        g = self.gains
        return {"e": g["Kp"], "edot": g["Kd"]}, {}, None  # eq. (9)

"""CLIK: first-order closed-loop inverse kinematics, the usual differential-IK baseline."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .base import Controller, Terms


class CLIK(Controller):
    r"""Velocity-level closed-loop inverse kinematics.

    .. math:: \dot q = J^{\#} (\dot x_d + K e)

    This is the law that Pinocchio's inverse-kinematics example and pink's tasks use. With
    an exact model the error obeys ``edot = -K e``. ``track()`` sets the joint velocity to
    the command at each step and records ``qddot`` as its finite difference.

    Args:
        K: Error gain [1/s], scalar or shape (m,).
        **kwargs: ``damping`` and ``posture_gain`` of :class:`Controller`.
    """

    law = "clik"
    order = 1

    def __init__(self, K: ArrayLike, **kwargs: Any):  # noqa: N803
        super().__init__(**kwargs)
        self._set_gains(K=K)

    def task_command(
        self, e: np.ndarray, edot: np.ndarray, xdot_d: np.ndarray, xddot_d: np.ndarray
    ) -> np.ndarray:
        return xdot_d + self.gains["K"] * e

    def kernel_terms(self) -> tuple[Terms, dict[str, Terms], None]:
        return {"e": self.gains["K"]}, {}, None

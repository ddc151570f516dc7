"""CLIK: first-order closed-loop inverse kinematics, the usual differential-IK baseline."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .base import Controller
from .law import LawDescription, Term


class CLIK(Controller):
    r"""Velocity-level closed-loop inverse kinematics.

    .. math:: \dot q = J^{\#} (\dot x_d + K e)

    This is the law that Pinocchio's inverse-kinematics example and pink's tasks use. With
    an exact model the error obeys ``edot = -K e``. ``track()`` sets the joint velocity to
    the command at each step and records ``qddot`` as its finite difference.

    Args:
        K: Error gain [1/s], scalar or shape (m,).
        **kwargs: ``inverse`` and ``posture_gain`` of :class:`Controller`.
    """

    law = "clik"
    title = "CLIK"
    gain_names = ("K",)

    def __init__(self, K: ArrayLike, **kwargs: Any):  # noqa: N803
        super().__init__(**kwargs)
        self.set_gains(K=K)

    def describe(self, gains: dict[str, np.ndarray]) -> LawDescription:
        return LawDescription(order=1, dim=gains["K"].size, command=(Term("e", gains["K"]),))

    @classmethod
    def matched_gains(cls, bandwidth: float) -> dict[str, float]:
        """``edot = -K e``: ``K = omega``."""
        return {"K": bandwidth}

r"""Joint limits as rows of the multi-task solve: configuration, velocity, acceleration.

Each reads a :class:`~aik_pin.model.limits.JointLimits` (per degree of freedom, the
position coordinate of each joint from :meth:`JointLimits.positions`). With ``d`` the
distance to a position bound (margin included), ``a`` the acceleration bound and the
semi-implicit Euler step ``w = qdot + h qddot``, ``q' = q + h w`` of the kinematic plant:

- :class:`ConfigurationLimit`, order 2: the viability bound of A. Del Prete (IEEE RA-L
  3(1), 2018) written for that step, ``|w| <= 2 d / (h + sqrt(h^2 + 2 d / a))``
  (:func:`~aik_pin.controllers.limited.stopping_speed`: the joint can still stop before the
  bound); order 1: ``-g d_low / h <= qdot <= g d_up / h`` with ``g = 0.5``.
- :class:`VelocityLimit`: ``|w| <= velocity`` (order 2), ``|qdot| <= velocity`` (order 1).
- :class:`AccelerationLimit`: ``|qddot| <= a`` (order 2 only).

These are the bounds of :class:`~aik_pin.controllers.limited.LimitedInverse` (the
single-task limited solve), one object each.
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers.limited import CONFIGURATION_GAIN, stopping_speed
from ..errors import InvalidInput
from ..kinematics import Snapshot
from ..model.limits import JointLimits
from .base import Limit, LimitRows


class _JointLimit(Limit):
    def __init__(self, joint_limits: JointLimits):
        if not isinstance(joint_limits, JointLimits):
            raise InvalidInput(f"expected JointLimits, got {type(joint_limits).__name__}")
        self.joint_limits = joint_limits
        lim = joint_limits
        # joints whose coordinate is one entry of q (no continuous joint, no free rotation)
        self._plain = not any(lim.continuous) and not any(getattr(lim, "rotation", ()))
        self._q_index = np.asarray(lim.q_index, dtype=np.intp)
        self._upper, self._lower = lim.enforced_upper, lim.enforced_lower
        self._accel2 = np.concatenate([lim.acceleration, lim.acceleration])
        self._velocity, self._neg_velocity = lim.velocity.copy(), -lim.velocity
        self._accel, self._neg_accel = lim.acceleration.copy(), -lim.acceleration
        self._has_velocity = bool(np.any(np.isfinite(lim.velocity)))
        self._has_accel = bool(np.any(np.isfinite(lim.acceleration)))
        for arr in (self._velocity, self._neg_velocity, self._accel, self._neg_accel):
            arr.setflags(write=False)

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Each joint's coordinate (:meth:`JointLimits.positions`), shape (nv,)."""
        return q[self._q_index] if self._plain else self.joint_limits.positions(q)


class ConfigurationLimit(_JointLimit):
    """Position bounds (viability at order 2); see the module docstring.

    Args:
        joint_limits: The bounds (``enforce_position=False`` makes this limit inactive).
        gain: ``g`` of the order-1 bound, in (0, 1].
    """

    name = "configuration"

    def __init__(self, joint_limits: JointLimits, gain: float = CONFIGURATION_GAIN):
        super().__init__(joint_limits)
        if isinstance(gain, bool) or not isinstance(gain, (int, float)) or not 0.0 < gain <= 1.0:
            raise InvalidInput(f"expected 0 < gain <= 1, got {gain!r}")
        self.gain = float(gain)

    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        lim = self.joint_limits
        if not lim.enforce_position or h <= 0.0:
            return None
        p = self.positions(snap.q)
        nv = p.size
        distance = np.concatenate([self._upper - p, p - self._lower])
        with np.errstate(invalid="ignore", divide="ignore"):
            if order == 1:
                g = self.gain / h
                return LimitRows(None, -g * distance[nv:], g * distance[:nv])
            w = stopping_speed(distance, self._accel2, h)
            return LimitRows(None, (-w[nv:] - snap.v) / h, (w[:nv] - snap.v) / h)


class VelocityLimit(_JointLimit):
    """``|qdot + h qddot| <= velocity`` (order 2) or ``|qdot| <= velocity`` (order 1)."""

    name = "velocity"

    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        if not self.joint_limits.enforce_velocity or not self._has_velocity:
            return None
        if order == 1:
            return LimitRows(None, self._neg_velocity, self._velocity)
        if h <= 0.0:
            return None
        return LimitRows(None, (self._neg_velocity - snap.v) / h, (self._velocity - snap.v) / h)


class AccelerationLimit(_JointLimit):
    """``|qddot| <= acceleration`` (order 2; a velocity-level law has no such bound)."""

    name = "acceleration"

    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        if order == 1 or not self._has_accel:
            return None
        return LimitRows(None, self._neg_accel, self._accel)


def joint_limits(limits: JointLimits) -> list[Limit]:
    """The three joint limits of ``limits``: configuration, velocity, acceleration."""
    return [ConfigurationLimit(limits), VelocityLimit(limits), AccelerationLimit(limits)]


def box_of(rows: list[LimitRows], nv: int) -> tuple[np.ndarray, np.ndarray]:
    """The intersection of the box rows, shapes (nv,), (nv,).

    Where the boxes do not overlap (a state outside its viable set, only from a plant that
    does not follow the command), the joint gets the midpoint of the conflicting bounds.
    """
    if len(rows) == 1:
        lo, hi = rows[0].lower, rows[0].upper
        if not np.any(lo > hi):
            return lo, hi
        lo, hi = lo.copy(), hi.copy()
    else:
        lo, hi = np.full(nv, -math.inf), np.full(nv, math.inf)
    for r in rows[1:] if len(rows) == 1 else rows:
        np.maximum(lo, r.lower, out=lo)
        np.minimum(hi, r.upper, out=hi)
    empty = lo > hi
    if empty.any():
        lo[empty] = hi[empty] = 0.5 * (lo[empty] + hi[empty])
    return lo, hi

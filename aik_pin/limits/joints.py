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
        #: q is the joints' coordinates itself (every joint one entry of q, in order).
        self._q_is_p = self._plain and np.array_equal(self._q_index, np.arange(lim.nv))
        self._upper, self._lower = lim.enforced_upper, lim.enforced_lower
        self._accel2 = np.concatenate([lim.acceleration, lim.acceleration])
        self._velocity, self._neg_velocity = lim.velocity.copy(), -lim.velocity
        self._accel, self._neg_accel = lim.acceleration.copy(), -lim.acceleration
        self._has_velocity = bool(np.any(np.isfinite(lim.velocity)))
        self._has_accel = bool(np.any(np.isfinite(lim.acceleration)))
        for arr in (self._velocity, self._neg_velocity, self._accel, self._neg_accel):
            arr.setflags(write=False)

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Each joint's coordinate (:meth:`JointLimits.positions`), shape (nv,); ``q``
        itself (not a copy) when it is that already."""
        if self._q_is_p and q.shape == self._q_index.shape:
            return q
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
        with np.errstate(invalid="ignore", divide="ignore"):
            lo, hi = configuration_box(
                self.positions(snap.q),
                snap.v,
                self._upper,
                self._lower,
                self._accel2,
                h,
                order,
                self.gain,
            )
        return LimitRows(None, lo, hi)


class VelocityLimit(_JointLimit):
    """``|qdot + h qddot| <= velocity`` (order 2) or ``|qdot| <= velocity`` (order 1)."""

    name = "velocity"

    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        if not self.joint_limits.enforce_velocity or not self._has_velocity:
            return None
        if order == 2 and h <= 0.0:
            return None
        return LimitRows(None, *velocity_box(snap.v, self._velocity, h, order))


class AccelerationLimit(_JointLimit):
    """``|qddot| <= acceleration`` (order 2; a velocity-level law has no such bound)."""

    name = "acceleration"

    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        if order == 1 or not self._has_accel:
            return None
        return LimitRows(None, self._neg_accel, self._accel)


def configuration_box(
    p: np.ndarray,
    v: np.ndarray,
    upper: np.ndarray,
    lower: np.ndarray,
    accel2: np.ndarray,
    h: float,
    order: int,
    gain: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:class:`ConfigurationLimit`'s box at joint coordinates ``p`` (``h > 0``; ``accel2``
    is the acceleration bound twice, for the upper then the lower distances)."""
    nv = p.size
    distance = np.concatenate((upper - p, p - lower))
    if order == 1:
        g = gain / h
        return -g * distance[nv:], g * distance[:nv]
    w = stopping_speed(distance, accel2, h)
    return (-w[nv:] - v) / h, (w[:nv] - v) / h


def velocity_box(
    v: np.ndarray, velocity: np.ndarray, h: float, order: int
) -> tuple[np.ndarray, np.ndarray]:
    """:class:`VelocityLimit`'s box (order 2 needs ``h > 0``)."""
    if order == 1:
        return -velocity, velocity.copy()
    return (-velocity - v) / h, (velocity - v) / h


def intersect_boxes(lo: np.ndarray, hi: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> None:
    """``[lo, hi] &= [lo2, hi2]`` in place."""
    lo[:] = np.maximum(lo, lo2)
    hi[:] = np.minimum(hi, hi2)


def settle_empty(lo: np.ndarray, hi: np.ndarray) -> None:
    """Where ``lo > hi`` (a state outside its viable set, only from a plant that does not
    follow the command) both become their midpoint, in place."""
    for j in range(lo.size):
        if lo[j] > hi[j]:
            mid = 0.5 * (lo[j] + hi[j])
            lo[j], hi[j] = mid, mid


def joint_box(
    p: np.ndarray,
    v: np.ndarray,
    upper: np.ndarray,
    lower: np.ndarray,
    accel2: np.ndarray,
    velocity: np.ndarray,
    accel: np.ndarray,
    h: float,
    order: int,
    gain: float,
    flags: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The box of the configuration, velocity and acceleration limits of one
    :class:`JointLimits` together (``flags``: which of the three apply, as 0/1), as
    :func:`box_of` intersects their rows one by one."""
    nv = p.size
    lo, hi = np.full(nv, -math.inf), np.full(nv, math.inf)
    if flags[0] > 0 and h > 0.0:
        c_lo, c_hi = configuration_box(p, v, upper, lower, accel2, h, order, gain)
        intersect_boxes(lo, hi, c_lo, c_hi)
    if flags[1] > 0 and (order == 1 or h > 0.0):
        v_lo, v_hi = velocity_box(v, velocity, h, order)
        intersect_boxes(lo, hi, v_lo, v_hi)
    if flags[2] > 0 and order == 2:
        intersect_boxes(lo, hi, -accel, accel)
    settle_empty(lo, hi)
    return lo, hi


def joint_limits(limits: JointLimits) -> list[Limit]:
    """The three joint limits of ``limits``: configuration, velocity, acceleration."""
    return [ConfigurationLimit(limits), VelocityLimit(limits), AccelerationLimit(limits)]


def box_of(rows: list[LimitRows], nv: int) -> tuple[np.ndarray, np.ndarray]:
    """The intersection of the box rows, shapes (nv,), (nv,); where the boxes do not overlap
    the joint gets the midpoint (:func:`settle_empty`)."""
    lo, hi = np.full(nv, -math.inf), np.full(nv, math.inf)
    for r in rows:
        intersect_boxes(lo, hi, r.lower, r.upper)
    settle_empty(lo, hi)
    return lo, hi

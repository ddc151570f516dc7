"""Limits of the multi-task solve: inequality rows on the joint command.

- :mod:`aik_pin.limits.base` — :class:`Limit` and :class:`LimitRows` (``lo <= G y <= hi``).
- :mod:`aik_pin.limits.joints` — :class:`ConfigurationLimit` (Del Prete viability),
  :class:`VelocityLimit`, :class:`AccelerationLimit`, built from
  :class:`~aik_pin.model.limits.JointLimits`; :func:`joint_limits` gives all three.
"""

from .base import Limit, LimitRows
from .joints import AccelerationLimit, ConfigurationLimit, VelocityLimit, box_of, joint_limits

__all__ = [
    "AccelerationLimit",
    "ConfigurationLimit",
    "Limit",
    "LimitRows",
    "VelocityLimit",
    "box_of",
    "joint_limits",
]

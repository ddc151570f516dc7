"""Limits of the multi-task solve: inequality rows on the joint command.

- :mod:`aik_pin.limits.base` — :class:`Limit` and :class:`LimitRows` (``lo <= G y <= hi``).
- :mod:`aik_pin.limits.joints` — :class:`ConfigurationLimit` (Del Prete viability),
  :class:`VelocityLimit`, :class:`AccelerationLimit`, built from
  :class:`~aik_pin.model.limits.JointLimits`; :func:`joint_limits` gives all three.
- :mod:`aik_pin.limits.collision` — :class:`CollisionLimit` (pairs of links and obstacles
  kept a margin apart).

:data:`LIMIT_KINDS` maps each ``kind`` of an experiment's ``[[limit]]`` table to its class;
:func:`register_limit` adds a user's (read at call time, like the tasks' registry). The
joint limits come from the ``[limits]`` table instead.
"""

from ..errors import InvalidInput
from .base import Limit, LimitRows
from .collision import CollisionLimit
from .joints import AccelerationLimit, ConfigurationLimit, VelocityLimit, box_of, joint_limits

#: ``[[limit]] kind`` -> class (filled by :func:`register_limit`).
LIMIT_KINDS: dict[str, type[Limit]] = {}


def register_limit(cls: type[Limit]) -> type[Limit]:
    """Make a limit class known to experiment files under its ``kind`` (a class decorator).

    A ``[[limit]]`` table's keys other than ``kind`` are the class's keyword arguments.

    Raises:
        InvalidInput: Not a :class:`Limit` subclass, or no ``kind``.
    """
    if not (isinstance(cls, type) and issubclass(cls, Limit)) or not cls.kind:
        raise InvalidInput(f"expected a Limit subclass with a kind, got {cls!r}")
    LIMIT_KINDS[cls.kind] = cls
    return cls


__all__ = [
    "LIMIT_KINDS",
    "AccelerationLimit",
    "CollisionLimit",
    "ConfigurationLimit",
    "Limit",
    "LimitRows",
    "VelocityLimit",
    "box_of",
    "joint_limits",
    "register_limit",
]

"""The ``[limits]`` table of experiment files: which joint limits the laws keep.

.. code-block:: toml

    [limits]
    position = true        # keep the URDF's position limits (default true)
    velocity = true        # keep the URDF's velocity limits (default true)
    acceleration = 10.0    # [rad/s^2]: one number, or one per joint; default velocity / 0.2 s
    margin = 0.02          # [rad or m] kept from each position limit (default 0)

Without the table no limit is enforced; every result reports its limits either way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..errors import AikPinError, InvalidExperiment
from ..model.arm import Arm
from ..model.limits import JointLimits
from .schema import as_number, as_numbers, as_table, check_keys

LIMITS_KEYS = ("position", "velocity", "acceleration", "margin")


@dataclass(frozen=True)
class LimitsSpec:
    """The ``[limits]`` table.

    Attributes:
        position, velocity: Whether the position and velocity limits are enforced.
        acceleration: One limit for every joint, one per joint [rad/s^2 or m/s^2], or
            ``None`` for the default rule of :mod:`aik_pin.model.limits`.
        margin: Distance kept from each position limit [rad or m].
    """

    position: bool = True
    velocity: bool = True
    acceleration: float | tuple[float, ...] | None = None
    margin: float = 0.0


def parse_limits(table: Any) -> LimitsSpec:
    """Check the ``[limits]`` table."""
    where = "[limits]"
    table = as_table(table, where)
    check_keys(table, LIMITS_KEYS, where)
    flags = {}
    for key in ("position", "velocity"):
        value = table.get(key, True)
        if not isinstance(value, bool):
            raise InvalidExperiment(f"{where}: expected {key} = true or false, got {value!r}")
        flags[key] = value
    acceleration: float | tuple[float, ...] | None = None
    if "acceleration" in table:
        value = table["acceleration"]
        if isinstance(value, list):
            acceleration = as_numbers(value, "acceleration", where)
            if any(a <= 0.0 for a in acceleration):
                raise InvalidExperiment(f"{where}: expected acceleration > 0, got {value!r}")
        else:
            acceleration = as_number(value, "acceleration [rad/s^2]", where, positive=True)
    margin = as_number(table.get("margin", 0.0), "margin [rad or m]", where)
    if margin < 0.0:
        raise InvalidExperiment(f"{where}: expected margin >= 0 [rad or m], got {margin!r}")
    return LimitsSpec(flags["position"], flags["velocity"], acceleration, margin)


def build_limits(spec: LimitsSpec, arm: Arm) -> JointLimits:
    """The :class:`JointLimits` of ``spec`` for ``arm`` (its model's position and velocity).

    Raises:
        InvalidExperiment: A per-joint list of the wrong length, or a margin too wide for
            a joint's range (the message names the joint).
    """
    if isinstance(spec.acceleration, tuple) and len(spec.acceleration) != arm.nv:
        raise InvalidExperiment(
            f"[limits]: expected acceleration as one number or {arm.nv} numbers for arm "
            f"{arm.name!r} (joints {', '.join(arm.joint_names)}), got {len(spec.acceleration)}"
        )
    try:
        return JointLimits.from_model(
            arm.model,
            acceleration=spec.acceleration,
            margin=spec.margin,
            enforce_position=spec.position,
            enforce_velocity=spec.velocity,
        )
    except AikPinError as exc:
        raise InvalidExperiment(f"[limits]: {exc}") from None

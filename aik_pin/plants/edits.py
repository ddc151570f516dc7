"""Plant-side dynamic uncertainty: what the physics plant has that the controller's model lacks.

These edits change the simulated arm only. The joint controller's Pinocchio model keeps the
nominal URDF values, so computed torque is then wrong, as on a real arm:

- ``payload``: a mass [kg] at the end-effector frame (a solid sphere of radius
  ``payload_radius`` [m] centred on the frame), e.g. a carried tool;
- ``mass_scale``: a factor on every link's mass and rotational inertia (the same shapes,
  denser or lighter), applied before the payload is added;
- ``joint_damping``: viscous joint damping [N m s/rad or N s/m], one value or one per joint;
- ``friction``: Coulomb (dry) joint friction [N m or N], one value or one per joint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInput
from ..renames import RenamedAttribute, renamed_keywords


@renamed_keywords(damping="joint_damping")
@dataclass(frozen=True)
class DynamicEdits:
    """Dynamic parameters of the plant that differ from the URDF.

    Attributes:
        payload: End-effector payload mass [kg], ``>= 0``.
        payload_radius: Radius of the payload's solid sphere [m], ``> 0``.
        mass_scale: Factor on link masses and inertias, ``> 0``.
        joint_damping: Viscous joint damping, a number or one per joint, ``>= 0``.
        friction: Joint Coulomb friction, a number or one per joint, ``>= 0``.
    """

    payload: float = 0.0
    payload_radius: float = 0.02
    mass_scale: float = 1.0
    joint_damping: float | tuple[float, ...] = 0.0
    friction: float | tuple[float, ...] = 0.0

    #: Deprecated name of :attr:`joint_damping`.
    damping = RenamedAttribute("damping", "joint_damping")

    def __post_init__(self) -> None:
        object.__setattr__(self, "payload", _number(self.payload, "payload", minimum=0.0))
        object.__setattr__(
            self, "payload_radius", _number(self.payload_radius, "payload_radius", positive=True)
        )
        object.__setattr__(self, "mass_scale", _number(self.mass_scale, "mass_scale", True))
        for name in ("joint_damping", "friction"):
            object.__setattr__(self, name, _per_joint(getattr(self, name), name))

    def per_joint(self, name: str, nv: int) -> np.ndarray:
        """``joint_damping`` or ``friction`` as one value per joint, shape (nv,)."""
        value = getattr(self, name)
        if isinstance(value, tuple):
            if len(value) != nv:
                raise InvalidInput(f"expected {name} of 1 or {nv} numbers, got {len(value)}")
            return np.array(value)
        return np.full(nv, float(value))

    def is_nominal(self) -> bool:
        """True when the plant has exactly the URDF's dynamics."""
        zero = all(
            np.all(np.asarray(getattr(self, k)) == 0.0) for k in ("joint_damping", "friction")
        )
        return self.payload == 0.0 and self.mass_scale == 1.0 and zero

    def record(self) -> dict[str, Any]:
        """JSON-able description (the joint damping under its key in result files,
        ``damping``)."""
        return {
            "payload": self.payload,
            "payload_radius": self.payload_radius,
            "mass_scale": self.mass_scale,
            "damping": _jsonable(self.joint_damping),
            "friction": _jsonable(self.friction),
        }


def _number(value: Any, name: str, positive: bool = False, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidInput(f"expected {name} to be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out) or (positive and out <= 0.0) or (minimum is not None and out < 0):
        bound = "> 0" if positive else ">= 0"
        raise InvalidInput(f"expected {name} {bound} and finite, got {value!r}")
    return out


def _per_joint(value: Any, name: str) -> float | tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        return _number(value, name, minimum=0.0)
    return tuple(_number(v, f"{name}[{i}]", minimum=0.0) for i, v in enumerate(value))


def _jsonable(value: float | tuple[float, ...]) -> float | list[float]:
    return list(value) if isinstance(value, tuple) else value

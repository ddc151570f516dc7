"""``JointLimits``: position, velocity and acceleration bounds of an arm's joints.

Bounds are per degree of freedom (one entry per velocity coordinate, shape (nv,)), in
[rad] or [m], [rad/s] or [m/s], and [rad/s^2] or [m/s^2]. A continuous joint, which
Pinocchio stores as ``(cos, sin)`` in ``q`` (two configuration entries for one velocity),
has no position bound; :meth:`JointLimits.positions` reads each joint's coordinate out of
``q`` so that ``nq != nv`` is handled in one place.

A planar or free-flyer root (:data:`aik_pin.model.arm.ROOT_JOINTS`) gives one entry per
degree of freedom, named ``root_joint.x`` and so on, none with a position bound: the planar
root's ``(x, y, yaw)`` come from ``q``'s ``(x, y, cos, sin)`` (yaw stored like a continuous
joint), the free-flyer's ``(x, y, z, rx, ry, rz)`` from ``(xyz, quaternion xyzw)``, the
rotation as a rotation vector [rad]. Their velocity limits are Pinocchio's where finite and
below :data:`ROOT_SPEED_CEILING`; Pinocchio's default (the largest double) means none.

URDF gives position and velocity limits but no acceleration limits. The default rule is
``acceleration = velocity / ramp_time`` with ``ramp_time = 0.2`` s (:data:`RAMP_TIME`): a
joint may reach its top speed from rest in 0.2 s. For the Panda (velocity limits 2.175
and 2.61 rad/s) the rule gives 10.9 and 13.1 rad/s^2, the range of the manufacturer's
published joint acceleration limits (7.5 to 20 rad/s^2); a joint without a velocity
limit gets no acceleration bound. ``acceleration=`` overrides the rule for every joint
(a number), joint by joint (a sequence of nv numbers), or by name (a mapping).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, names_list
from .arm import ROOT_JOINTS

#: Time a joint takes to reach its velocity limit from rest under the default acceleration
#: rule ``acceleration = velocity / RAMP_TIME`` [s].
RAMP_TIME = 0.2

#: A root joint's velocity limit at or above this [m/s or rad/s] means none (inf).
ROOT_SPEED_CEILING = 1e6

#: Names of each root's degrees of freedom, in velocity order.
ROOT_DOFS = {
    "JointModelPlanar": ("x", "y", "yaw"),
    "JointModelFreeFlyer": ("x", "y", "z", "rx", "ry", "rz"),
}

#: Acceleration overrides: one number for all joints, one per joint, or by joint name.
AccelerationSpec = float | Sequence[float] | Mapping[str, float] | None


def _vector(value: Any, size: int, what: str) -> np.ndarray:
    """``value`` as a float vector of shape (size,) (a number is broadcast); no nan."""
    if isinstance(value, (str, bytes, bool)):
        raise InvalidInput(f"expected {what} as {size} numbers, got {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"expected {what} as {size} numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InvalidInput(f"expected {what} of shape ({size},), got {arr.shape}")
    if np.any(np.isnan(arr)):
        raise InvalidInput(f"{what} must not be nan, got {arr.tolist()}")
    return arr


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class JointLimits:
    """Per-joint bounds; every array has shape (nv,) and is read-only.

    Attributes:
        lower, upper: Position bounds [rad or m]; ``-inf``/``inf`` where a joint has none
            (continuous joints).
        velocity: Speed bound ``|qdot| <= velocity`` [rad/s or m/s]; ``inf`` for none.
        acceleration: ``|qddot| <= acceleration`` [rad/s^2 or m/s^2]; ``inf`` for none.
        margin: Distance kept from each position bound when the limits are enforced
            [rad or m]; reports measure excursions from ``lower`` and ``upper`` themselves.
        names: Joint names, for messages.
        q_index: Index in ``q`` of each joint's first configuration entry.
        continuous: True where a joint is stored as ``(cos, sin)`` (two entries of ``q``).
        rotation: True on a free-flyer root's three rotation entries, read together from
            the quaternion ``q[q_index : q_index + 4]`` of the first (``()``: none).
        enforce_position, enforce_velocity: Whether enforcement keeps the position and the
            velocity bounds (the acceleration bound of order-2 laws always holds). Reports
            measure every bound either way.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    margin: float = 0.0
    names: tuple[str, ...] = ()
    q_index: tuple[int, ...] = ()
    continuous: tuple[bool, ...] = field(default=())
    rotation: tuple[bool, ...] = field(default=())
    enforce_position: bool = True
    enforce_velocity: bool = True

    def __post_init__(self) -> None:
        lower = np.asarray(self.lower, dtype=float)
        n = int(lower.size) if lower.ndim == 1 else -1
        if n < 1:
            raise InvalidInput(f"expected lower as a vector of joint bounds, got {self.lower!r}")
        arrays = {
            name: _vector(getattr(self, name), n, name)
            for name in ("lower", "upper", "velocity", "acceleration")
        }
        names = tuple(self.names) or tuple(f"joint{i + 1}" for i in range(n))
        q_index = tuple(int(i) for i in self.q_index) or tuple(range(n))
        continuous = tuple(bool(c) for c in self.continuous) or (False,) * n
        rotation = tuple(bool(r) for r in self.rotation) or (False,) * n
        checked = (
            ("names", names),
            ("q_index", q_index),
            ("continuous", continuous),
            ("rotation", rotation),
        )
        for what, seq in checked:
            if len(seq) != n:
                raise InvalidInput(f"expected {what} of {n} entries, got {len(seq)}")
        margin = self.margin
        if isinstance(margin, bool) or not isinstance(margin, (int, float)):
            raise InvalidInput(f"expected margin as a number [rad or m], got {margin!r}")
        if not (math.isfinite(margin) and margin >= 0.0):
            raise InvalidInput(f"expected margin >= 0 and finite [rad or m], got {margin!r}")
        lo, hi = arrays["lower"], arrays["upper"]
        for i, name in enumerate(names):
            if continuous[i] and (math.isfinite(lo[i]) or math.isfinite(hi[i])):
                raise InvalidInput(f"joint {name!r} is continuous: it has no position bound")
            if rotation[i] and (math.isfinite(lo[i]) or math.isfinite(hi[i])):
                raise InvalidInput(f"{name!r} is a root rotation: it has no position bound")
            if lo[i] == math.inf or hi[i] == -math.inf:
                raise InvalidInput(f"joint {name!r}: lower must be < inf and upper > -inf")
            if not hi[i] - lo[i] > 2.0 * margin:
                raise InvalidInput(
                    f"joint {name!r}: expected lower + 2 margin < upper, got lower = {lo[i]:g}, "
                    f"upper = {hi[i]:g}, margin = {margin:g}"
                )
        for what in ("velocity", "acceleration"):
            bad = np.flatnonzero(~(arrays[what] > 0.0))
            if bad.size:
                i = int(bad[0])
                raise InvalidInput(
                    f"joint {names[i]!r}: expected {what} limit > 0 (inf for none), "
                    f"got {arrays[what][i]:g}"
                )
        for name, arr in arrays.items():
            object.__setattr__(self, name, _read_only(arr))
        for flag in ("enforce_position", "enforce_velocity"):
            if not isinstance(getattr(self, flag), bool):
                raise InvalidInput(
                    f"expected {flag} to be True or False, got {getattr(self, flag)!r}"
                )
        object.__setattr__(self, "margin", float(margin))
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "q_index", q_index)
        object.__setattr__(self, "continuous", continuous)
        object.__setattr__(self, "rotation", rotation)

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_model(
        cls,
        model: pin.Model,
        *,
        acceleration: AccelerationSpec = None,
        margin: float = 0.0,
        enforce_position: bool = True,
        enforce_velocity: bool = True,
    ) -> JointLimits:
        """Position and velocity limits of a Pinocchio model (from its URDF).

        Args:
            model: The arm's model; 1-DoF joints (revolute, continuous, prismatic) after an
                optional planar or free-flyer root.
            acceleration: ``None`` for the default rule (``velocity / RAMP_TIME``), one
                number for every joint, nv numbers, or ``{joint name: limit}`` overriding
                the rule for some joints [rad/s^2 or m/s^2].
            margin: Distance kept from each position bound when enforced [rad or m].
            enforce_position, enforce_velocity: Which bounds enforcement keeps.

        A velocity limit of 0 or less (a URDF without one) means no bound; so does a root
        joint's limit at or above :data:`ROOT_SPEED_CEILING`, and position limits at the
        largest double (Pinocchio's value for none).

        Raises:
            InvalidInput: A joint with more than one degree of freedom, an unknown joint
                name, or a bound that fails the checks of the constructor.
        """
        lower, upper, velocity, names, q_index, continuous = [], [], [], [], [], []
        rotation: list[bool] = []
        for joint_id in range(1, model.njoints):
            joint, name = model.joints[joint_id], str(model.names[joint_id])
            kind = joint.shortname()
            if kind in ROOT_JOINTS and joint_id == 1:
                for k, dof in enumerate(ROOT_DOFS[kind]):
                    speed = float(model.velocityLimit[joint.idx_v + k])
                    sensible = 0.0 < speed < ROOT_SPEED_CEILING
                    lower.append(-math.inf)
                    upper.append(math.inf)
                    velocity.append(speed if sensible else math.inf)
                    names.append(f"{name}.{dof}")
                    q_index.append(int(joint.idx_q + min(k, 3)))
                    continuous.append(dof == "yaw")
                    rotation.append(dof in ("rx", "ry", "rz"))
                continue
            if joint.nv != 1:
                raise InvalidInput(f"joint {name!r} has {joint.nv} degrees of freedom; expected 1")
            iq, iv = joint.idx_q, joint.idx_v
            lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            # continuous joints (cos, sin), and limits at Pinocchio's none (the largest double)
            unbounded = joint.nq == 2 or (lo <= -sys.float_info.max and hi >= sys.float_info.max)
            lower.append(-math.inf if unbounded else lo)
            upper.append(math.inf if unbounded else hi)
            speed = float(model.velocityLimit[iv])
            velocity.append(speed if speed > 0.0 else math.inf)
            names.append(name)
            q_index.append(int(iq))
            continuous.append(joint.nq == 2)
            rotation.append(False)
        accel = default_acceleration(np.array(velocity))
        accel = _override(accel, acceleration, tuple(names))
        return cls(
            np.array(lower),
            np.array(upper),
            np.array(velocity),
            accel,
            margin=margin,
            names=tuple(names),
            q_index=tuple(q_index),
            continuous=tuple(continuous),
            rotation=tuple(rotation),
            enforce_position=enforce_position,
            enforce_velocity=enforce_velocity,
        )

    def with_margin(self, margin: float) -> JointLimits:
        """The same bounds with another ``margin`` [rad or m]."""
        return JointLimits(
            self.lower,
            self.upper,
            self.velocity,
            self.acceleration,
            margin=margin,
            names=self.names,
            q_index=self.q_index,
            continuous=self.continuous,
            rotation=self.rotation,
            enforce_position=self.enforce_position,
            enforce_velocity=self.enforce_velocity,
        )

    # ----------------------------------------------------------------- use
    @property
    def nv(self) -> int:
        """Number of joints (velocity coordinates)."""
        return int(self.lower.size)

    @property
    def enforced_lower(self) -> np.ndarray:
        """``lower + margin``: the position bound the enforcement keeps, shape (nv,)."""
        return self.lower + self.margin

    @property
    def enforced_upper(self) -> np.ndarray:
        """``upper - margin``, shape (nv,)."""
        return self.upper - self.margin

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Joint coordinates from a configuration, shape (nv,) (or (N, nv) for (N, nq)).

        Bounded joints read ``q[q_index]``; continuous joints (and a planar root's yaw) give
        ``atan2(sin, cos)`` [rad], a free-flyer root's rotation its rotation vector [rad];
        no bound constrains either.
        """
        q = np.asarray(q, dtype=float)
        out = q[..., list(self.q_index)].copy()
        for i, is_continuous in enumerate(self.continuous):
            if is_continuous:
                j = self.q_index[i]
                out[..., i] = np.arctan2(q[..., j + 1], q[..., j])
        first = [
            i for i, r in enumerate(self.rotation) if r and (i == 0 or not self.rotation[i - 1])
        ]
        for i in first:
            j = self.q_index[i]
            out[..., i : i + 3] = rotation_vector(q[..., j : j + 4])
        return out

    def record(self) -> dict[str, Any]:
        """JSON-able description (``inf`` as ``None``), stored in results."""

        def listed(arr: np.ndarray) -> list[float | None]:
            return [float(v) if math.isfinite(v) else None for v in arr]

        return {
            "names": list(self.names),
            "lower": listed(self.lower),
            "upper": listed(self.upper),
            "velocity": listed(self.velocity),
            "acceleration": listed(self.acceleration),
            "margin": self.margin,
            "enforce_position": self.enforce_position,
            "enforce_velocity": self.enforce_velocity,
        }


def rotation_vector(quaternion: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of unit quaternions ``(x, y, z, w)``, shape (..., 3); the angle
    is in ``[0, pi]``."""
    xyz, w = quaternion[..., :3], quaternion[..., 3]
    sign = np.where(w < 0.0, -1.0, 1.0)  # q and -q are the same rotation: take w >= 0
    xyz, w = xyz * sign[..., None], w * sign
    s = np.linalg.norm(xyz, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(
            s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0 / np.maximum(w, 1e-300)
        )
    return xyz * scale[..., None]


def default_acceleration(velocity: np.ndarray) -> np.ndarray:
    """The default rule ``velocity / RAMP_TIME`` [rad/s^2 or m/s^2]; inf stays inf."""
    return np.asarray(velocity, dtype=float) / RAMP_TIME


def _override(accel: np.ndarray, spec: AccelerationSpec, names: tuple[str, ...]) -> np.ndarray:
    """``accel`` with the entries ``spec`` gives replaced (see :meth:`JointLimits.from_model`)."""
    if spec is None:
        return accel
    if isinstance(spec, Mapping):
        out = accel.copy()
        for name, value in spec.items():
            if name not in names:
                raise InvalidInput(
                    f"acceleration given for unknown joint {name!r}; joints: {names_list(names)}"
                )
            out[names.index(name)] = _vector(value, 1, f"acceleration of {name!r}")[0]
        return out
    return _vector(spec, len(names), "acceleration")

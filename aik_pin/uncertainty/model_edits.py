"""Static perturbations of an arm's geometry, switched on by a step at ``at``."""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..checks import float_vector, real_number
from ..errors import InvalidInput
from ..model.arm import Arm
from .base import Bound, Uncertainty, per_link
from .geometry import PlacementEdit, Slot, link_lengths, link_slots

#: Below this length [m] a link has no direction, so it cannot be given a length.
ZERO_LENGTH = 1e-12


class _LengthEdit(PlacementEdit):
    """Scale each link's translation to a length, keeping its direction and rotation."""

    sets_lengths = True

    def __init__(self, record: dict[str, Any], arm: Arm, lengths: np.ndarray, at: float):
        super().__init__(record, arm, link_slots(arm), at)
        for i, slot in enumerate(self.slots):
            norm = float(np.linalg.norm(self.geometry.nominal[slot].translation))
            if norm < ZERO_LENGTH and lengths[i] > ZERO_LENGTH:
                self.geometry.edits.remove(self)
                raise InvalidInput(
                    f"link {i + 1} has zero length, so its direction is undefined; expected "
                    f"length 0 for it, got {lengths[i]:g} m (use 'random' to move it)"
                )
        self.lengths = lengths

    def apply(self, values: dict[Slot, pin.SE3]) -> None:
        for slot, length in zip(self.slots, self.lengths, strict=True):
            value = values[slot]
            norm = float(np.linalg.norm(value.translation))
            scale = length / norm if norm >= ZERO_LENGTH else 0.0
            values[slot] = pin.SE3(value.rotation, value.translation * scale)


@dataclass
class LinkLengths(Uncertainty):
    """Set each moving link's length [m], in chain order (see :func:`.geometry.link_slots`).

    Attributes:
        lengths: One length per link [m], or a single number for every link.
    """

    lengths: float | Sequence[float] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "link-lengths"
        arr = float_vector(self.lengths, "lengths [m]")
        if arr.size == 0 or np.any(arr < 0):
            raise InvalidInput(f"expected lengths >= 0 [m], got {self.lengths!r}")
        broadcast = isinstance(self.lengths, numbers.Number)
        self.lengths = float(arr[0]) if broadcast else arr.tolist()

    def _keys(self) -> dict[str, Any]:
        lengths = self.lengths
        return {"lengths": lengths if isinstance(lengths, float) else list(lengths)}

    def bind(self, arm: Arm) -> Bound:
        n = len(link_slots(arm))
        arr = float_vector(self.lengths, "lengths [m]")
        lengths = per_link(
            arr, n, "lengths [m]", broadcast=isinstance(self.lengths, numbers.Number)
        )
        return _LengthEdit(self.record(), arm, lengths, self.at)


@dataclass
class LinkScale(Uncertainty):
    """Scale every link's length by one factor, or each by its own.

    Attributes:
        factor: A factor > 0 for every link, or one per link.
    """

    factor: float | Sequence[float] = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "link-scale"
        arr = float_vector(self.factor, "factor")
        if arr.size == 0 or np.any(arr <= 0):
            raise InvalidInput(f"expected factor > 0, got {self.factor!r}")
        self.factor = float(arr[0]) if isinstance(self.factor, numbers.Number) else arr.tolist()

    def _keys(self) -> dict[str, Any]:
        factor = self.factor
        return {"factor": factor if isinstance(factor, float) else list(factor)}

    def bind(self, arm: Arm) -> Bound:
        n = len(link_slots(arm))
        factor = per_link(float_vector(self.factor, "factor"), n, "factor", broadcast=True)
        return _LengthEdit(self.record(), arm, link_lengths(arm) * factor, self.at)


class _RightMultiply(PlacementEdit):
    """``placement <- placement * delta`` for each slot."""

    def __init__(
        self, record: dict[str, Any], arm: Arm, slots: list[Slot], deltas: list[pin.SE3], at: float
    ):
        super().__init__(record, arm, slots, at)
        self.deltas = deltas

    def apply(self, values: dict[Slot, pin.SE3]) -> None:
        for slot, delta in zip(self.slots, self.deltas, strict=True):
            values[slot] = values[slot] * delta


@dataclass
class JointOffsets(Uncertainty):
    """Constant joint offsets: the model at ``q`` is the nominal one at ``q (+) offsets``.

    Works for revolute, continuous and prismatic joints, whose motions about (along) one
    axis commute, by right-multiplying each joint placement by the joint's own motion at
    the offset.

    Attributes:
        offsets: One offset per degree of freedom [rad or m], shape (nv,).
    """

    offsets: Sequence[float] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "joint-offsets"
        if isinstance(self.offsets, numbers.Number):
            raise InvalidInput(f"expected offsets as a list, one per joint, got {self.offsets!r}")
        arr = float_vector(self.offsets, "offsets")
        if arr.size == 0:
            raise InvalidInput("expected at least one joint offset, got none")
        self.offsets = arr.tolist()

    def _keys(self) -> dict[str, Any]:
        return {"offsets": list(self.offsets)}

    def bind(self, arm: Arm) -> Bound:
        offsets = per_link(
            np.asarray(self.offsets, dtype=float),
            arm.nv,
            "offsets (one per joint)",
            broadcast=False,
        )
        if arm.root_nv and np.any(offsets[: arm.root_nv] != 0.0):
            raise InvalidInput(
                f"joint-offsets: the motions of a {arm.root} root do not commute, so expected 0 "
                f"for its {arm.root_nv} entries, got {offsets[: arm.root_nv].tolist()} "
                "(use 'random' to misplace the base)"
            )
        model = arm.model
        q_off = arm.integrate(arm.neutral(), offsets)
        slots: list[Slot] = [("joint", j) for j in range(1, model.njoints)]
        deltas = []
        for _, j in slots:
            jdata = model.joints[j].createData()
            model.joints[j].calc(jdata, q_off)
            deltas.append(pin.SE3(jdata.M))
        return _RightMultiply(self.record(), arm, slots, deltas, self.at)


@dataclass
class RandomPlacements(Uncertainty):
    """Seeded Gaussian noise on every joint placement and on the end-effector frame.

    Each placement ``M`` becomes ``M * exp(dr, dp)``: a rotation ``exp3(dr)`` and a
    translation ``dp`` in its own frame, all components drawn from ``N(0, std^2)``, slot
    by slot (joints in order, then the frame; rotation before translation).

    Attributes:
        std_translation: Standard deviation of each translation component [m].
        std_rotation: Standard deviation of each rotation-vector component [rad].
        seed: Seed of ``numpy.random.default_rng``.
    """

    std_translation: float = 0.0
    std_rotation: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "random"
        for name in ("std_translation", "std_rotation"):
            value = real_number(getattr(self, name), name)
            if value < 0:
                raise InvalidInput(f"expected {name} >= 0, got {value!r}")
            setattr(self, name, value)
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
            raise InvalidInput(f"expected an integer seed, got {self.seed!r}")
        self.seed = int(self.seed)

    def _keys(self) -> dict[str, Any]:
        return {
            "std_translation": self.std_translation,
            "std_rotation": self.std_rotation,
            "seed": self.seed,
        }

    def bind(self, arm: Arm) -> Bound:
        rng = np.random.default_rng(self.seed)
        slots: list[Slot] = [("joint", j) for j in range(1, arm.model.njoints)]
        slots.append(("frame", arm.frame_id))
        deltas = []
        for _ in slots:
            d_rot = pin.exp3(rng.normal(0.0, self.std_rotation, 3))
            d_trans = rng.normal(0.0, self.std_translation, 3)
            deltas.append(pin.SE3(d_rot, d_trans))
        return _RightMultiply(self.record(), arm, slots, deltas, self.at)

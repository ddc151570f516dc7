"""Static perturbations of an arm's geometry, switched on by a step at ``at``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..arm import Arm
from ..errors import InvalidInput
from .base import Bound, Uncertainty


def link_placements(arm: Arm) -> list[Any]:
    """The placements that carry each moving link, in chain order.

    Link i (0-based) is carried by the placement of joint i+2 in joint i+1's frame, and the
    last link by the end-effector frame's placement in its parent joint's frame. Each entry
    is the live ``pin.SE3`` inside ``arm.model``.
    """
    model = arm.model
    out = [model.jointPlacements[j] for j in range(2, model.njoints)]
    out.append(model.frames[arm.frame_id].placement)
    return out


def link_lengths(arm: Arm) -> np.ndarray:
    """Length of each moving link [m], shape (njoints - 1,)."""
    return np.array([float(np.linalg.norm(p.translation)) for p in link_placements(arm)])


def _lengths(values: Any, count: int, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(count, float(arr[0]))
    if arr.shape != (count,) or not np.all(np.isfinite(arr)):
        raise InvalidInput(
            f"expected {what} with {count} finite values (one per link), got {values!r}"
        )
    return arr


class _PlacementEdit(Bound):
    """Switch live placements of a model between nominal and perturbed values on a step."""

    def __init__(
        self, record: dict[str, Any], live: list[Any], perturbed: list[pin.SE3], at: float
    ):
        super().__init__(record)
        self._live = live
        self._nominal = [pin.SE3(p) for p in live]
        self._perturbed = perturbed
        self._at, self._on = at, False

    def update(self, t: float) -> None:
        on = t >= self._at
        if on == self._on:
            return
        self._on = on
        values = self._perturbed if on else self._nominal
        for live, value in zip(self._live, values, strict=True):
            live.rotation, live.translation = value.rotation, value.translation


def _with_lengths(arm: Arm, lengths: np.ndarray) -> list[pin.SE3]:
    out = []
    for i, p in enumerate(link_placements(arm)):
        norm = float(np.linalg.norm(p.translation))
        if norm < 1e-12 and abs(lengths[i]) > 1e-12:
            raise InvalidInput(
                f"link {i + 1} has zero length, so its direction is undefined; "
                "give it length 0 or use a 'random' perturbation"
            )
        scale = lengths[i] / norm if norm >= 1e-12 else 0.0
        out.append(pin.SE3(p.rotation, p.translation * scale))
    return out


@dataclass
class LinkLengths(Uncertainty):
    """Set each moving link's length [m], in chain order."""

    lengths: Sequence[float] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "link-lengths"
        arr = np.asarray(self.lengths, dtype=float).reshape(-1)
        if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise InvalidInput(f"expected lengths >= 0 [m], got {self.lengths!r}")
        self.lengths = arr.tolist()

    def _keys(self) -> dict[str, Any]:
        return {"lengths": list(self.lengths)}

    def bind(self, arm: Arm) -> Bound:
        n = len(link_placements(arm))
        lengths = _lengths(self.lengths, n, "lengths")
        return _PlacementEdit(
            self.record(), link_placements(arm), _with_lengths(arm, lengths), self.at
        )


@dataclass
class LinkScale(Uncertainty):
    """Scale every link by one factor, or each by its own."""

    factor: float | Sequence[float] = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "link-scale"
        arr = np.asarray(self.factor, dtype=float).reshape(-1)
        if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise InvalidInput(f"expected factor > 0, got {self.factor!r}")

    def _keys(self) -> dict[str, Any]:
        return {"factor": np.asarray(self.factor, dtype=float).tolist()}

    def bind(self, arm: Arm) -> Bound:
        n = len(link_placements(arm))
        lengths = link_lengths(arm) * _lengths(self.factor, n, "factor")
        return _PlacementEdit(
            self.record(), link_placements(arm), _with_lengths(arm, lengths), self.at
        )


@dataclass
class JointOffsets(Uncertainty):
    """Constant joint offsets ``q_model = q + offset`` [rad or m], one per joint."""

    offsets: Sequence[float] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "joint-offsets"
        arr = np.asarray(self.offsets, dtype=float).reshape(-1)
        if arr.size == 0 or not np.all(np.isfinite(arr)):
            raise InvalidInput(f"expected finite offsets, got {self.offsets!r}")
        self.offsets = arr.tolist()

    def _keys(self) -> dict[str, Any]:
        return {"offsets": list(self.offsets)}

    def bind(self, arm: Arm) -> Bound:
        offsets = _lengths(self.offsets, arm.nv, "offsets")
        model = arm.model
        live = [model.jointPlacements[j] for j in range(1, model.njoints)]
        q_off = arm.integrate(arm.neutral(), offsets)
        perturbed = []
        for j, placement in zip(range(1, model.njoints), live, strict=True):
            joint = model.joints[j]
            jdata = joint.createData()
            joint.calc(jdata, q_off)
            perturbed.append(pin.SE3(placement) * jdata.M)
        return _PlacementEdit(self.record(), live, perturbed, self.at)


@dataclass
class RandomPlacements(Uncertainty):
    """Seeded Gaussian noise on every joint placement and on the end-effector frame.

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
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InvalidInput(f"expected {name} >= 0 and finite, got {value!r}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise InvalidInput(f"expected an integer seed, got {self.seed!r}")

    def _keys(self) -> dict[str, Any]:
        return {
            "std_translation": self.std_translation,
            "std_rotation": self.std_rotation,
            "seed": self.seed,
        }

    def bind(self, arm: Arm) -> Bound:
        rng = np.random.default_rng(self.seed)
        model = arm.model
        live = [model.jointPlacements[j] for j in range(1, model.njoints)]
        live.append(model.frames[arm.frame_id].placement)
        perturbed = []
        for placement in live:
            d_rot = pin.exp3(rng.normal(0.0, self.std_rotation, 3))
            d_trans = rng.normal(0.0, self.std_translation, 3)
            perturbed.append(pin.SE3(placement) * pin.SE3(d_rot, d_trans))
        return _PlacementEdit(self.record(), live, perturbed, self.at)

"""Link lengths that vary with time: ``base + amplitude sin(2 pi frequency t + phase)``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arm import Arm
from ..errors import InvalidInput
from .base import Bound, Uncertainty
from .model_edits import _lengths, link_lengths, link_placements


@dataclass
class SinusoidLinks(Uncertainty):
    """Sinusoidal link lengths, as in the paper's section 4.3.

    Attributes:
        base: Mean length of each link [m]; the arm's own lengths when empty.
        amplitude: Amplitude of each link's variation [m] (a scalar applies to all).
        frequency: Frequency [Hz].
        phase: Phase at t = 0 [rad].
    """

    base: Sequence[float] = ()
    amplitude: float | Sequence[float] = 0.0
    frequency: float = 1.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "sinusoid"
        for name in ("frequency", "phase"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidInput(f"expected a finite {name}, got {value!r}")
        for name in ("base", "amplitude"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(arr)):
                raise InvalidInput(f"expected finite {name}, got {getattr(self, name)!r}")

    def _keys(self) -> dict[str, Any]:
        return {
            "base": np.asarray(self.base, dtype=float).tolist(),
            "amplitude": np.asarray(self.amplitude, dtype=float).tolist(),
            "frequency": self.frequency,
            "phase": self.phase,
        }

    def bind(self, arm: Arm) -> Bound:
        nominal = link_lengths(arm)
        n = nominal.size
        base = nominal if np.size(self.base) == 0 else _lengths(self.base, n, "base")
        amp = _lengths(self.amplitude, n, "amplitude")
        if np.any(base - np.abs(amp) < 0):
            raise InvalidInput("sinusoid makes a link length negative: need base >= |amplitude|")
        if np.any((nominal < 1e-12) & ((base > 1e-12) | (np.abs(amp) > 1e-12))):
            raise InvalidInput("sinusoid on a zero-length link: its direction is undefined")
        return _SinusoidBound(self.record(), arm, self, base, amp)


class _SinusoidBound(Bound):
    """Rewrites the link translations every step; adds their rate to the plant velocity."""

    def __init__(
        self,
        record: dict[str, Any],
        arm: Arm,
        spec: SinusoidLinks,
        base: np.ndarray,
        amp: np.ndarray,
    ):
        super().__init__(record)
        self._arm = arm
        self._live = link_placements(arm)
        norms = np.array([np.linalg.norm(p.translation) for p in self._live])
        self._unit = [
            p.translation / n if n > 1e-12 else np.zeros(3)
            for p, n in zip(self._live, norms, strict=True)
        ]
        self._nominal = norms
        self._base, self._amp = base, amp
        self._omega = 2.0 * math.pi * spec.frequency
        self._phase, self._at = spec.phase, spec.at
        self._rate = np.zeros(len(self._live))
        # the parent joint of each link: joints 1..n-1 carry links 0..n-2, the frame's parent
        # joint carries the last link
        model = arm.model
        frame_parent = int(model.frames[arm.frame_id].parentJoint)
        self._parents = [*range(1, model.njoints - 1), frame_parent]
        self._rows = [r for r in arm.task.rows if r < 3]

    def update(self, t: float) -> None:
        if t < self._at:
            lengths, self._rate = self._nominal, np.zeros_like(self._rate)
        else:
            theta = self._omega * t + self._phase
            lengths = self._base + self._amp * math.sin(theta)
            self._rate = self._amp * self._omega * math.cos(theta)
        for live, unit, length in zip(self._live, self._unit, lengths, strict=True):
            live.translation = unit * length

    def plant_velocity(self, q: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """Add ``sum_i R_parent(i) u_i ldot_i``, the end-effector velocity from growing links.

        Uses the placements of the last kinematics pass on this arm (``task_state``).
        """
        if not np.any(self._rate):
            return xdot
        data = self._arm.data
        extra = np.zeros(3)
        for parent, unit, rate in zip(self._parents, self._unit, self._rate, strict=True):
            extra += data.oMi[parent].rotation @ (unit * rate)
        out = xdot.copy()
        out[: len(self._rows)] += extra[self._rows]
        return out

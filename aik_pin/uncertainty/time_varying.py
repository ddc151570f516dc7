"""Link lengths that vary with time: ``base + amplitude sin(2 pi frequency t + phase)``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..checks import float_vector, real_number
from ..errors import InvalidInput
from ..model.arm import Arm
from .base import Bound, Uncertainty, per_link
from .geometry import PlacementEdit, Slot, link_lengths, link_slots, slot_parent
from .model_edits import ZERO_LENGTH

#: Largest frequency of a sinusoid [Hz]: far above any control rate, and small enough that
#: the phase ``2 pi f t`` stays finite over any run.
MAX_FREQUENCY = 1e9


@dataclass
class SinusoidLinks(Uncertainty):
    """Sinusoidal link lengths, as in the paper's section 4.3.

    From ``t >= at`` link i has length ``base_i + amplitude_i sin(2 pi frequency t + phase)``
    [m] along its nominal direction; before ``at`` the arm is nominal.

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
        self.frequency = real_number(self.frequency, "frequency [Hz]")
        if abs(self.frequency) > MAX_FREQUENCY:  # 2 pi f t would overflow to inf
            raise InvalidInput(
                f"expected |frequency| <= {MAX_FREQUENCY:g} Hz, got {self.frequency!r}"
            )
        self.phase = real_number(self.phase, "phase [rad]")
        base = float_vector(self.base, "base [m]")
        if np.any(base < 0):
            raise InvalidInput(f"expected base lengths >= 0 [m], got {self.base!r}")
        self.base = base.tolist()
        amp = float_vector(self.amplitude, "amplitude [m]")
        if amp.size == 0:
            raise InvalidInput("expected an amplitude [m], got an empty list")
        self.amplitude = float(amp[0]) if np.ndim(self.amplitude) == 0 else amp.tolist()

    def _keys(self) -> dict[str, Any]:
        amp = self.amplitude
        return {
            "base": list(self.base),
            "amplitude": amp if isinstance(amp, float) else list(amp),
            "frequency": self.frequency,
            "phase": self.phase,
        }

    def bind(self, arm: Arm) -> Bound:
        nominal = link_lengths(arm)
        n = nominal.size
        base_given = np.asarray(self.base, dtype=float)
        base = nominal if base_given.size == 0 else per_link(base_given, n, "base", broadcast=False)
        amp = per_link(float_vector(self.amplitude, "amplitude"), n, "amplitude", broadcast=True)
        zero = (nominal < ZERO_LENGTH) & ((base > ZERO_LENGTH) | (np.abs(amp) > ZERO_LENGTH))
        if np.any(zero):
            raise InvalidInput(
                f"link {int(np.argmax(zero)) + 1} has zero length, so its direction is "
                "undefined; expected base 0 and amplitude 0 for it"
            )
        if np.any(base - np.abs(amp) < 0):
            raise InvalidInput(
                f"expected base >= |amplitude| so no link length turns negative, got base "
                f"{base.tolist()} and amplitude {amp.tolist()}"
            )
        return _SinusoidEdit(self.record(), arm, self, base, amp)


class _SinusoidEdit(PlacementEdit):
    """Rewrites the link translations every step; adds their rate to the plant velocity."""

    sets_lengths = True
    time_varying = True

    def __init__(
        self,
        record: dict[str, Any],
        arm: Arm,
        spec: SinusoidLinks,
        base: np.ndarray,
        amp: np.ndarray,
    ):
        super().__init__(record, arm, link_slots(arm), spec.at)
        self._plant = spec.target == "plant" and bool(np.any(amp))
        self._base, self._amp = base.tolist(), amp.tolist()
        self._omega = 2.0 * math.pi * spec.frequency
        self._phase = spec.phase
        self._sin = self._cos = 0.0
        # direction of each link in its parent joint's frame, from the placements that the
        # earlier edits leave (set in apply)
        self._unit = [np.zeros(3) for _ in self.slots]
        # the parent joints' world placements inside arm.data (live references, refreshed by
        # every kinematics pass on this arm)
        self._parent_oMi = [arm.data.oMi[slot_parent(arm, s)] for s in self.slots]
        self._rows = [(i, r) for i, r in enumerate(arm.task.rows) if r < 3]
        self._live = [self.geometry.live[s] for s in self.slots]

    def apply(self, values: dict[Slot, pin.SE3]) -> None:
        for i, slot in enumerate(self.slots):
            value = values[slot]
            norm = float(np.linalg.norm(value.translation))
            self._unit[i] = value.translation / norm if norm >= ZERO_LENGTH else np.zeros(3)
            length = self._base[i] + self._amp[i] * self._sin
            values[slot] = pin.SE3(value.rotation, self._unit[i] * length)

    def update(self, t: float) -> None:
        on = t >= self.at
        if on:
            theta = self._omega * t + self._phase
            self._sin, self._cos = math.sin(theta), math.cos(theta)
        if on != self.on or (on and self.shadowed):
            self.on = on
            self.geometry.refresh()
        elif on:  # the usual case: only the link translations move
            for live, unit, b, a in zip(self._live, self._unit, self._base, self._amp, strict=True):
                live.translation = unit * (b + a * self._sin)

    def plant_velocity(self, q: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """Add ``sum_i R_parent(i) u_i ldot_i``, the end-effector velocity from growing links.

        Only for ``target = "plant"``: a time-varying plant moves the measured end effector,
        a time-varying controller model does not. Uses the joint placements of the last
        kinematics pass on this arm (``track()`` calls ``task_state(q, v)`` just before).
        """
        if not (self._plant and self.on):
            return xdot
        extra = np.zeros(3)
        speed = self._omega * self._cos  # ldot_i = amplitude_i * speed
        for oMi, unit, a in zip(self._parent_oMi, self._unit, self._amp, strict=True):
            if a:
                extra += oMi.rotation @ unit * (a * speed)
        out = np.array(xdot, dtype=float)
        for i, r in self._rows:
            out[i] += extra[r]
        return out

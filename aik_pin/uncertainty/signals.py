"""The errors of a real robot's signals: noise, encoder quantization, delays, a servo's lag.

These kinds act on the loop, not on a model: what the law is told (the measurement) and
how the joints follow its command. :func:`aik_pin.track` (and so ``aik-pin run`` and
``aik-pin sweep``) applies them in its readable semi-implicit Euler loop
(:mod:`aik_pin.sim.signal_loop`), each tick ``k`` at ``t_k``:

- ``measurement-noise`` (:class:`MeasurementNoise`): Gaussian noise of standard deviation
  ``std``, drawn fresh every tick from a generator seeded by ``seed``, on the joint
  positions the law reads (``on = "joints"`` [rad or m]; the task pose and Jacobian follow
  from them) or on the task pose it reads (``on = "task"``, in each axis's unit);
- ``quantization`` (:class:`Quantization`): the joint positions the law reads rounded to a
  multiple of ``resolution`` [rad or m], as an encoder's counts;
- ``delay`` (:class:`Delay`): the law at tick k reads the measurement of tick
  ``k - measure_ticks`` (the first one before that), and the joints follow at tick k the
  command of tick ``k - command_ticks`` (before the first: hold, zero acceleration for an
  acceleration law, the starting velocity for a velocity law);
- ``servo-lag`` (:class:`ServoLag`): the joints follow the commanded path (the integral of
  the commanded joint velocity) through a lag of ``bandwidth`` [rad/s] per joint, first
  order ``1 / (s / bandwidth + 1)`` or second order ``w^2 / (s^2 + 2 damping w s + w^2)``
  with ``w = bandwidth``, integrated exactly over each tick.

The metrics are those of the true pose; the law's view (noisy, late) is what it acts on.
:class:`~aik_pin.sim.tracker.Tracker` and the compiled step do not apply these kinds and
refuse them (:meth:`SignalError.bind`); in a loop of one's own, perturb the ``q`` passed to
:meth:`Tracker.step` instead.
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from ..checks import real_number
from ..errors import InvalidInput
from ..model.arm import Arm
from .base import Bound, Uncertainty

#: The sides a noise may act on.
NOISE_SIDES = ("task", "joints")


@dataclass
class SignalError(Uncertainty):
    """Base of the kinds that act on the loop's signals rather than on an arm's model.

    They take no ``target``; ``at`` only where a kind says so.
    """

    def __post_init__(self) -> None:
        if self.target != "controller":
            raise InvalidInput(
                f"{self.kind} acts on the loop's signals, not on an arm: it takes no target "
                f"(got target = {self.target!r})"
            )
        super().__post_init__()

    def record(self) -> dict[str, Any]:
        out = super().record()
        out.pop("target")
        return out

    def bind(self, arm: Arm) -> Bound:
        """Refused: these kinds are applied by :func:`aik_pin.track`'s loop, not on an arm."""
        raise InvalidInput(
            f"uncertainty kind {self.kind!r} is applied by aik_pin.track (aik-pin run, "
            "aik-pin sweep), not by a Tracker or a multi-task run; in a loop of your own, "
            "apply it to the q you pass to Tracker.step"
        )


def _nonnegative_int(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 0:
        raise InvalidInput(f"expected {what} as an integer >= 0, got {value!r}")
    return int(value)


def _positive_values(value: object, what: str) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise InvalidInput(f"expected {what} as a number > 0 or a list of them") from None
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise InvalidInput(f"expected {what} as a finite number > 0 or a list of them")
    return arr


@dataclass
class MeasurementNoise(SignalError):
    """Gaussian measurement noise, seeded (see the module docstring).

    Attributes:
        std: Standard deviation: one number, or one per joint (``on = "joints"``) or per
            task axis (``on = "task"``) [rad or m].
        on: ``"task"`` (the task pose the law reads) or ``"joints"`` (the joint positions).
        seed: Seed of the noise's generator; the same seed gives the same noise.
    """

    std: float | Sequence[float] = 0.0
    on: str = "task"
    seed: int = 0

    def __post_init__(self) -> None:
        self.kind = "measurement-noise"
        super().__post_init__()
        if self.on not in NOISE_SIDES:
            raise InvalidInput(f"expected on = 'task' or 'joints', got {self.on!r}")
        std = np.atleast_1d(np.asarray(self.std, dtype=float)) if _is_numbers(self.std) else None
        if std is None or std.ndim != 1 or std.size == 0 or not np.all(np.isfinite(std)):
            raise InvalidInput(f"expected std as a finite number >= 0 or a list, got {self.std!r}")
        if np.any(std < 0.0):
            raise InvalidInput(f"expected std >= 0, got {self.std!r}")
        self.seed = _nonnegative_int(self.seed, "seed")
        self._std = std

    def _keys(self) -> dict[str, Any]:
        std = self._std.tolist()
        return {"std": std[0] if len(std) == 1 else std, "on": self.on, "seed": self.seed}

    def scale(self, size: int, what: str) -> np.ndarray:
        """``std`` for ``size`` values (a single one broadcast)."""
        if self._std.size == 1:
            return np.full(size, float(self._std[0]))
        if self._std.size != size:
            raise InvalidInput(
                f"expected std with 1 or {size} values ({what}), got {self._std.size}"
            )
        return self._std.copy()


def _is_numbers(value: object) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, numbers.Real):
        return True
    return isinstance(value, Sequence) and all(
        isinstance(v, numbers.Real) and not isinstance(v, bool) for v in value
    )


@dataclass
class Quantization(SignalError):
    """Encoder quantization: the joint positions the law reads, rounded to ``resolution``.

    Attributes:
        resolution: One count [rad or m]: one number, or one per joint.
    """

    resolution: float | Sequence[float] = 0.0

    def __post_init__(self) -> None:
        self.kind = "quantization"
        super().__post_init__()
        self._resolution = _positive_values(self.resolution, "resolution [rad or m]")

    def _keys(self) -> dict[str, Any]:
        values = self._resolution.tolist()
        return {"resolution": values[0] if len(values) == 1 else values}

    def counts(self, size: int) -> np.ndarray:
        """``resolution`` for ``size`` joints (a single one broadcast)."""
        if self._resolution.size == 1:
            return np.full(size, float(self._resolution[0]))
        if self._resolution.size != size:
            raise InvalidInput(
                f"expected resolution with 1 or {size} values (one per joint), "
                f"got {self._resolution.size}"
            )
        return self._resolution.copy()


@dataclass
class Delay(SignalError):
    """Delays of whole ticks: the measurement ``measure_ticks`` late, the command
    ``command_ticks`` late. Acts from the start (no ``at``)."""

    measure_ticks: int = 0
    command_ticks: int = 0

    def __post_init__(self) -> None:
        self.kind = "delay"
        super().__post_init__()
        if self.at != 0.0:
            raise InvalidInput(f"delay acts from the start; expected no at, got at = {self.at}")
        self.measure_ticks = _nonnegative_int(self.measure_ticks, "measure_ticks")
        self.command_ticks = _nonnegative_int(self.command_ticks, "command_ticks")

    def record(self) -> dict[str, Any]:
        out = super().record()
        out.pop("at")
        return out

    def _keys(self) -> dict[str, Any]:
        return {"measure_ticks": self.measure_ticks, "command_ticks": self.command_ticks}


@dataclass
class ServoLag(SignalError):
    """Joint servos of finite bandwidth under the kinematic plant (module docstring).

    Attributes:
        bandwidth: ``w`` [rad/s] > 0.
        order: 1 (first-order lag) or 2 (second order).
        damping: Damping ratio of the second order, > 0 (1: critically damped).
    """

    bandwidth: float = 0.0
    order: int = 1
    damping: float = 1.0

    def __post_init__(self) -> None:
        self.kind = "servo-lag"
        super().__post_init__()
        if self.at != 0.0:
            raise InvalidInput(f"servo-lag acts from the start; expected no at, got at = {self.at}")
        self.bandwidth = real_number(self.bandwidth, "bandwidth [rad/s]")
        if not self.bandwidth > 0.0:
            raise InvalidInput(f"expected bandwidth > 0 [rad/s], got {self.bandwidth!r}")
        if isinstance(self.order, bool) or self.order not in (1, 2):
            raise InvalidInput(f"expected order = 1 or 2, got {self.order!r}")
        self.damping = real_number(self.damping, "damping")
        if not self.damping > 0.0:
            raise InvalidInput(f"expected damping > 0, got {self.damping!r}")

    def record(self) -> dict[str, Any]:
        out = super().record()
        out.pop("at")
        return out

    def _keys(self) -> dict[str, Any]:
        keys: dict[str, Any] = {"bandwidth": self.bandwidth, "order": self.order}
        if self.order == 2:
            keys["damping"] = self.damping
        return keys

    def transition(self, dt: float) -> np.ndarray:
        """The exact map over ``dt`` [s] of ``(q - r, qdot)`` for a constant reference r:
        shape (1, 1) (first order, ``qdot`` follows) or (2, 2)."""
        w = self.bandwidth
        if self.order == 1:
            return np.array([[math.exp(-w * dt)]])
        a = np.array([[0.0, 1.0], [-w * w, -2.0 * self.damping * w]])
        return np.asarray(expm(a * dt))


def step_response(servo: ServoLag, t: np.ndarray | float) -> np.ndarray:
    """Closed-form response of ``servo`` to a unit step of its reference at t = 0, from rest.

    First order ``1 - exp(-w t)``; second order ``1 - (1 + w t) exp(-w t)`` when
    critically damped, else the under- or over-damped forms.
    """
    t = np.asarray(t, dtype=float)
    w, zeta = servo.bandwidth, servo.damping
    if servo.order == 1:
        return 1.0 - np.exp(-w * t)
    if math.isclose(zeta, 1.0):
        return 1.0 - (1.0 + w * t) * np.exp(-w * t)
    if zeta < 1.0:
        wd = w * math.sqrt(1.0 - zeta * zeta)
        phase = math.acos(zeta)
        return 1.0 - np.exp(-zeta * w * t) * np.sin(wd * t + phase) / math.sqrt(1 - zeta**2)
    root = math.sqrt(zeta * zeta - 1.0)
    p1, p2 = w * (zeta - root), w * (zeta + root)
    return 1.0 - (p2 * np.exp(-p1 * t) - p1 * np.exp(-p2 * t)) / (p2 - p1)


#: The kinds of this module, by name.
SIGNAL_KINDS: dict[str, type[SignalError]] = {
    "measurement-noise": MeasurementNoise,
    "quantization": Quantization,
    "delay": Delay,
    "servo-lag": ServoLag,
}


def split_signals(
    uncertainty: Sequence[Uncertainty] | Uncertainty | None,
) -> tuple[list[Uncertainty], list[SignalError]]:
    """``uncertainty`` as (model edits, in order; signal errors, in order)."""
    if uncertainty is None:
        return [], []
    items = [uncertainty] if isinstance(uncertainty, Uncertainty) else list(uncertainty)
    edits = [u for u in items if not isinstance(u, SignalError)]
    return edits, [u for u in items if isinstance(u, SignalError)]


class SignalChain:
    """The signal errors of one run, with their state: noise generators, delay lines and
    the servos' references. Made by :func:`aik_pin.track` for the run.

    Args:
        errors: The signal errors, in order (at most one delay and one servo-lag).
        nq, nv: Sizes of the arm's configuration and velocity.
        m: Task dimension.
        q0, v0: The starting state (the delay lines' first entries).
        order: The law's order (2: acceleration, 1: velocity), for the held command.
    """

    def __init__(
        self,
        errors: Sequence[SignalError],
        nq: int,
        nv: int,
        m: int,
        q0: np.ndarray,
        v0: np.ndarray,
        order: int,
    ):
        for kind in ("delay", "servo-lag"):
            if sum(e.kind == kind for e in errors) > 1:
                raise InvalidInput(f"expected at most one {kind!r} uncertainty, got several")
        self.joint_noise: list[tuple[MeasurementNoise, np.random.Generator, np.ndarray]] = []
        self.task_noise: list[tuple[MeasurementNoise, np.random.Generator, np.ndarray]] = []
        self.quantization: list[tuple[Quantization, np.ndarray]] = []
        self.delay = next((e for e in errors if isinstance(e, Delay)), Delay())
        self.servo = next((e for e in errors if isinstance(e, ServoLag)), None)
        for e in errors:
            if isinstance(e, MeasurementNoise):
                size, what = (nq, "one per joint") if e.on == "joints" else (m, "one per axis")
                side = self.joint_noise if e.on == "joints" else self.task_noise
                side.append((e, np.random.default_rng(e.seed), e.scale(size, what)))
            elif isinstance(e, Quantization):
                self.quantization.append((e, e.counts(nq)))
        if (self.joint_noise or self.quantization) and nq != nv:
            raise InvalidInput(
                "joint noise and quantization need one coordinate per joint; this arm has "
                "continuous or root joints (nq != nv)"
            )
        if self.servo is not None and nq != nv:
            raise InvalidInput("servo-lag needs one coordinate per joint (nq == nv)")
        self.measurements: deque[tuple[np.ndarray, np.ndarray]] = deque(
            maxlen=self.delay.measure_ticks + 1
        )
        self.commands: deque[np.ndarray] = deque(maxlen=self.delay.command_ticks + 1)
        self.order = order
        self.hold = np.zeros(nv) if order == 2 else np.asarray(v0, dtype=float).copy()
        self.reference = np.asarray(q0, dtype=float).copy()  # the servo's commanded path
        self.path_velocity = np.asarray(v0, dtype=float).copy()
        self._phi: dict[float, np.ndarray] = {}  # the servo's transition, by dt

    def measure(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joint measurement the law reads at ``t`` from the true ``(q, v)``: noise and
        quantization at this tick, then the delay line."""
        qm = np.array(q, dtype=float)
        for noise, rng, std in self.joint_noise:
            draw = rng.standard_normal(qm.size)  # drawn every tick, active or not
            if noise.active(t):
                qm += std * draw
        for quant, counts in self.quantization:
            if quant.active(t):
                qm = counts * np.round(qm / counts)
        self.measurements.append((qm, np.array(v, dtype=float)))
        return self.measurements[0]

    def pose_noise(self, t: float, m: int) -> np.ndarray:
        """The task-pose noise of this tick, shape (m,) (zero without task noise)."""
        out = np.zeros(m)
        for noise, rng, std in self.task_noise:
            draw = rng.standard_normal(m)
            if noise.active(t):
                out += std * draw
        return out

    def command(self, cmd: np.ndarray) -> np.ndarray:
        """The command the joints follow this tick: ``command_ticks`` ticks old."""
        self.commands.append(np.array(cmd, dtype=float))
        if len(self.commands) <= self.delay.command_ticks:
            return self.hold
        return self.commands[0]

    def advance(
        self, q: np.ndarray, v: np.ndarray, cmd: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The joints one tick on under the command ``cmd`` (already delayed), as vectors
        (nq == nv): the ideal path ``qdot <- qdot + dt qddot`` (or ``<- qdot_ref``), ``q <- q
        + dt qdot``; through the servo's lag when there is one."""
        if self.order == 2:
            path_v = (v if self.servo is None else self.path_velocity) + dt * cmd
        else:
            path_v = cmd
        if self.servo is None:
            return q + dt * path_v, path_v
        self.path_velocity = path_v
        self.reference = self.reference + dt * path_v
        phi = self._phi.get(dt)
        if phi is None:
            phi = self._phi[dt] = self.servo.transition(dt)
        r = self.reference
        if phi.shape == (1, 1):
            q_next = r + phi[0, 0] * (q - r)
            return q_next, self.servo.bandwidth * (r - q_next)
        q_next = r + phi[0, 0] * (q - r) + phi[0, 1] * v
        v_next = phi[1, 0] * (q - r) + phi[1, 1] * v
        return q_next, v_next

"""Desired task-space trajectories with analytic derivatives.

A trajectory is anything with a ``dim`` and a vectorised ``sample(t)`` that returns the
desired pose, velocity and acceleration ``(x_d, xdot_d, xddot_d)``, each of shape (N, m) for
N sample times. ``track()`` samples the whole time grid once, before the loop.

Circles live in any plane: ``p(t) = c + r (cos(w t + phase) u + sin(w t + phase) v)`` with
orthonormal ``u, v`` and ``w = 2 pi / period``.

A trajectory may declare what its coordinates are: ``axes`` and ``units``, one entry per
coordinate (``None`` where it does not say), e.g. ``("x", "y", "phi")`` and
``("m", "m", "rad")``. :meth:`aik_pin.model.tasks.Task.check_trajectory` refuses a
trajectory whose declared axes are not the task's; one that declares nothing is accepted
on its dimension alone. Circles are positions (``x, y[, z]`` in [m]); a :class:`Sinusoid`
declares its ``axis`` and ``unit`` when given them; :class:`Stacked` joins its parts'; the
paper's presets declare every coordinate.

Motions of the user's own, with consistent derivatives: :class:`Waypoints` (a jerk-limited
profile through positions or poses, :mod:`.waypoints`), :class:`Recorded` (a path read
from a file and smoothed, :mod:`.recorded`) and :class:`Stream` (targets sent to a
:class:`~aik_pin.Tracker` with ``set_target``, filtered online, :mod:`.stream`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from ..checks import finite_vector, number_array, positive_number
from ..errors import InvalidInput, UnknownName, names_list
from .recorded import Recorded
from .stream import Stream
from .waypoints import Waypoints

__all__ = [
    "PRESETS",
    "Axes",
    "Circle",
    "PoseTrajectory",
    "Recorded",
    "Samples",
    "Sinusoid",
    "Stacked",
    "Stream",
    "Trajectory",
    "Waypoints",
    "declared_axes",
    "evaluate",
    "paper_anthropomorphic",
    "paper_three_link",
    "paper_two_link",
    "preset",
]

Samples = tuple[np.ndarray, np.ndarray, np.ndarray]


@runtime_checkable
class Trajectory(Protocol):
    """Desired task trajectory ``t -> (x_d, xdot_d, xddot_d)``.

    Optional attributes ``axes`` and ``units`` (tuples of ``dim`` names or ``None``) say
    what each coordinate is (see the module docstring); without them only ``dim`` is checked.
    """

    @property
    def dim(self) -> int:
        """Task dimension m."""
        ...

    def sample(self, t: np.ndarray) -> Samples:
        """Desired pose, velocity, acceleration at times ``t`` [s]; each shape (N, dim)."""
        ...


Axes = tuple[str | None, ...]


def declared_axes(trajectory: Trajectory) -> tuple[Axes, Axes]:
    """The axis names and units a trajectory declares, one per coordinate (``None``: not
    declared); shapes (dim,), (dim,).

    Raises:
        InvalidInput: ``axes`` or ``units`` is not a tuple of ``dim`` strings or ``None``.
    """
    dim = int(trajectory.dim)
    out = []
    for what in ("axes", "units"):
        value = getattr(trajectory, what, None)
        entries = (None,) * dim if value is None else value
        if (
            not isinstance(entries, (tuple, list))
            or len(entries) != dim
            or not all(e is None or (isinstance(e, str) and e) for e in entries)
        ):
            raise InvalidInput(
                f"expected trajectory {what} as {dim} names (or None), got {value!r}"
            )
        out.append(tuple(entries))
    return out[0], out[1]


def evaluate(trajectory: Trajectory, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate a trajectory at one time [s]; each returned array has shape (dim,)."""
    x, xd, xdd = trajectory.sample(np.array([float(t)]))
    return x[0], xd[0], xdd[0]


@dataclass(frozen=True)
class Circle:
    """Circle in a plane of 2-D or 3-D space.

    Attributes:
        center: Centre, shape (2,) or (3,) [m].
        radius: Radius [m].
        period: Time for one turn [s].
        u: First in-plane unit vector (the point at phase 0 is ``c + r u``); ``x`` by
            default, of the center's size.
        v: Second in-plane unit vector, orthogonal to ``u``; sets the direction of travel;
            ``y`` by default.
        phase: Angle at t = 0 [rad].
    """

    center: tuple[float, ...]
    radius: float
    period: float
    u: tuple[float, ...] | None = None
    v: tuple[float, ...] | None = None
    phase: float = 0.0

    def __post_init__(self) -> None:
        c = finite_vector(self.center, "circle center")
        if c.size not in (2, 3):
            raise InvalidInput(f"expected a circle center of 2 or 3 coordinates, got {c.size}")
        plane = np.eye(c.size)
        u, v = (
            plane[k] if given is None else finite_vector(given, f"circle {name}")
            for k, (name, given) in enumerate((("u", self.u), ("v", self.v)))
        )
        for name, vec in (("u", u), ("v", v)):
            if vec.size != c.size:
                raise InvalidInput(
                    f"expected circle {name} of {c.size} coordinates like its center "
                    f"{tuple(c.tolist())}, got {vec.size}"
                )
        if abs(np.linalg.norm(u) - 1) > 1e-9 or abs(np.linalg.norm(v) - 1) > 1e-9:
            raise InvalidInput(
                "circle u and v must be unit vectors, "
                f"got |u| = {np.linalg.norm(u):.6g}, |v| = {np.linalg.norm(v):.6g}"
            )
        if abs(float(u @ v)) > 1e-9:
            raise InvalidInput(f"circle u and v must be orthogonal, got u.v={float(u @ v)}")
        radius = positive_number(self.radius, "circle radius")
        period = positive_number(self.period, "circle period")
        (phase,) = finite_vector(self.phase, "circle phase", 1).tolist()
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "center", tuple(c.tolist()))
        object.__setattr__(self, "u", tuple(u.tolist()))
        object.__setattr__(self, "v", tuple(v.tolist()))

    @property
    def dim(self) -> int:
        return len(self.center)

    @property
    def axes(self) -> tuple[str, ...]:
        """``("x", "y")`` or ``("x", "y", "z")``: a circle is a position."""
        return ("x", "y", "z")[: self.dim]

    @property
    def units(self) -> tuple[str, ...]:
        return ("m",) * self.dim

    def sample(self, t: np.ndarray) -> Samples:
        w = 2.0 * math.pi / self.period
        theta = w * np.asarray(t, dtype=float).reshape(-1, 1) + self.phase
        cos, sin = np.cos(theta), np.sin(theta)
        c, u, v = np.array(self.center), np.array(self.u), np.array(self.v)
        x = c + self.radius * (cos * u + sin * v)
        xd = self.radius * w * (-sin * u + cos * v)
        xdd = -(w * w) * (x - c)
        return x, xd, xdd


@dataclass(frozen=True)
class Sinusoid:
    """Scalar profile ``offset + amplitude sin(2 pi frequency t + phase)``.

    Attributes:
        amplitude: Amplitude (task units, e.g. [rad]).
        frequency: Frequency [Hz].
        offset: Constant offset.
        phase: Phase at t = 0 [rad].
        axis: Name of the task coordinate it drives (e.g. ``"phi"``), or ``None``.
        unit: Its unit (e.g. ``"rad"``), or ``None``.
    """

    amplitude: float = 0.0
    frequency: float = 0.0
    offset: float = 0.0
    phase: float = 0.0
    axis: str | None = None
    unit: str | None = None

    def __post_init__(self) -> None:
        for name in ("amplitude", "frequency", "offset", "phase"):
            (value,) = finite_vector(getattr(self, name), f"sinusoid {name}", 1).tolist()
            object.__setattr__(self, name, value)
        for name in ("axis", "unit"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, str) and value):
                raise InvalidInput(f"expected sinusoid {name} as a name or None, got {value!r}")

    dim = 1

    @property
    def axes(self) -> tuple[str | None]:
        return (self.axis,)

    @property
    def units(self) -> tuple[str | None]:
        return (self.unit,)

    def sample(self, t: np.ndarray) -> Samples:
        w = 2.0 * math.pi * self.frequency
        theta = w * np.asarray(t, dtype=float).reshape(-1, 1) + self.phase
        x = self.offset + self.amplitude * np.sin(theta)
        xd = self.amplitude * w * np.cos(theta)
        xdd = -(w * w) * (x - self.offset)
        return x, xd, xdd


@dataclass(frozen=True)
class Stacked:
    """Several trajectories side by side, e.g. a planar circle and an angle profile."""

    parts: tuple[Trajectory, ...]

    def __post_init__(self) -> None:
        parts = tuple(self.parts) if isinstance(self.parts, (list, tuple)) else None
        if not parts or not all(isinstance(p, Trajectory) for p in parts):
            raise InvalidInput(
                "expected Stacked parts as a non-empty sequence of trajectories, "
                f"got {self.parts!r}"
            )
        object.__setattr__(self, "parts", parts)

    @property
    def dim(self) -> int:
        return sum(p.dim for p in self.parts)

    @property
    def axes(self) -> Axes:
        """The parts' axes side by side (``None`` where a part declares none)."""
        return tuple(a for p in self.parts for a in declared_axes(p)[0])

    @property
    def units(self) -> Axes:
        return tuple(u for p in self.parts for u in declared_axes(p)[1])

    def sample(self, t: np.ndarray) -> Samples:
        pieces = [p.sample(t) for p in self.parts]
        return tuple(np.hstack([s[k] for s in pieces]) for k in range(3))  # type: ignore[return-value]


@dataclass(frozen=True)
class PoseTrajectory:
    """Position trajectory plus an orientation turning about a fixed world axis.

    ``R_d(t) = exp3(axis * angle(t)) R0``. The orientation coordinates of the samples are the
    rotation vector ``log3(R_d)``; their velocity and acceleration entries are the world
    angular velocity and acceleration [rad/s, rad/s^2] (see :mod:`aik_pin.model.tasks`).
    """

    position: Trajectory
    rotation0: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    angle: Sinusoid = Sinusoid()

    def __post_init__(self) -> None:
        if not isinstance(self.position, Trajectory) or self.position.dim != 3:
            raise InvalidInput(
                "expected a 3-D position trajectory, got "
                f"{getattr(self.position, 'dim', type(self.position).__name__)!r}"
            )
        if not isinstance(self.angle, Sinusoid):
            raise InvalidInput(f"expected angle to be a Sinusoid, got {self.angle!r}")
        rot = number_array(self.rotation0, "rotation0")
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-8):
            raise InvalidInput("rotation0 must be a 3x3 rotation matrix")
        axis = finite_vector(self.axis, "rotation axis", 3)
        if np.linalg.norm(axis) < 1e-12:
            raise InvalidInput("rotation axis must be non-zero")
        object.__setattr__(self, "axis", tuple((axis / np.linalg.norm(axis)).tolist()))

    dim = 6
    axes = ("x", "y", "z", "rx", "ry", "rz")
    units = ("m", "m", "m", "rad", "rad", "rad")

    def sample(self, t: np.ndarray) -> Samples:
        p, pd, pdd = self.position.sample(t)
        a, ad, add = self.angle.sample(t)
        axis, rot0 = np.array(self.axis), np.asarray(self.rotation0, dtype=float)
        rvec = np.array([pin.log3(pin.exp3(axis * ai) @ rot0) for ai in a[:, 0]])
        return np.hstack([p, rvec]), np.hstack([pd, ad * axis]), np.hstack([pdd, add * axis])


# ----------------------------------------------------------------------- paper presets
def paper_three_link() -> Stacked:
    """Eqs. (43)-(44): ``x = 0.25 (1 - cos pi t)``, ``y = 0.25 (2 + sin pi t)``,
    ``phi = sin(pi t / 24)``. A 0.25 m circle about (0.25, 0.5), period 2 s, from (0, 0.5).
    """
    circle = Circle(center=(0.25, 0.5), radius=0.25, period=2.0, u=(-1.0, 0.0), v=(0.0, 1.0))
    return Stacked((circle, Sinusoid(amplitude=1.0, frequency=1.0 / 48.0, axis="phi", unit="rad")))


def paper_anthropomorphic() -> Circle:
    """Eq. (49): a 0.25 m circle about (6.2621, 3.8342, 4.2041) m with an 8 s period."""
    s = math.sqrt(2.0 / 3.0)
    sin_coeff = np.array([0.25 * s, -0.125 * s, -0.125 * s]) / 0.25
    cos_coeff = np.array([0.0, -0.125 * math.sqrt(2.0), 0.125 * math.sqrt(2.0)]) / 0.25
    return Circle(
        center=(6.2621, 3.8342, 4.2041),
        radius=0.25,
        period=8.0,
        u=tuple(cos_coeff.tolist()),
        v=tuple(sin_coeff.tolist()),
    )


def paper_two_link() -> Circle:
    """Eq. (51): ``x = 1 + 0.6 cos(pi t / 5)``, ``y = 1 + 0.6 sin(pi t / 5)``."""
    return Circle(center=(1.0, 1.0), radius=0.6, period=10.0)


PRESETS = {
    "paper-three-link": paper_three_link,
    "paper-anthropomorphic": paper_anthropomorphic,
    "paper-two-link": paper_two_link,
}


def preset(name: str) -> Trajectory:
    """A paper trajectory by name (see :data:`PRESETS`)."""
    try:
        return PRESETS[name]()  # type: ignore[return-value]
    except KeyError:
        raise UnknownName(
            f"unknown trajectory preset {name!r}; expected one of: {names_list(list(PRESETS))}"
        ) from None

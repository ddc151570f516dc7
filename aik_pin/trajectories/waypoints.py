"""``Waypoints``: a jerk-limited motion through positions or poses, planned by Ruckig.

Each section between two points is one Ruckig profile (:mod:`.motion` says why Ruckig):
the coordinates start and end together, no velocity, acceleration or jerk limit is
exceeded, and the section is time-optimal for its end states. Without ``blend`` the motion
stops at every point; with ``blend = b`` (0 < b <= 1) the position passes through the
inner points with a velocity of ``b`` times the fastest allowed along the bisector of the
two sections (scaled by the cosine of half the turn, so a reversal stops).

An orientation turns, in each section, about the fixed world axis ``a`` of
``log3(R_{i+1} R_i^T) = theta a``: ``R(t) = exp3(s(t) a) R_i`` with ``s`` a fourth
Ruckig coordinate from 0 to ``theta``, so ``w = s' a`` and ``alpha = s'' a`` exactly and
the angular limits hold per component. The orientation stops at every point (its axis
changes there), also with ``blend``.

With ``times`` (one per point, increasing), section ``i`` lasts exactly ``times[i + 1] -
times[i]`` (Ruckig's minimum duration); a section too short for the limits is refused.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pinocchio import exp3, log3

from ..checks import finite_vector, real_number
from ..errors import InvalidInput
from .motion import (
    POSE_AXES,
    POSE_UNITS,
    POSITION_AXES,
    PositionPart,
    as_pose,
    limits_of,
    ruckig_module,
)


@dataclass
class Section:
    """One Ruckig profile from point ``i`` to ``i + 1``, starting at ``t0`` [s]."""

    t0: float
    duration: float
    profile: Any
    rotation: np.ndarray | None
    axis: np.ndarray | None


class Waypoints:
    """A motion through ``points`` (see the module docstring).

    Args:
        points: At least two positions (3 numbers [m]) or poses (``[x, y, z, rx, ry, rz]``
            with a rotation vector [rad], or pairs ``(position, 3x3 rotation)``), all alike.
        times: Time of each point [s] (increasing); ``None``: time-optimal from t = 0.
        max_velocity, max_acceleration, max_jerk: Limits [m/s, m/s^2, m/s^3; rad/s, ...]:
            one number, one per coordinate, or for poses ``(linear, angular)``.
        blend: 0 stops at every point; up to 1 passes the inner points with a velocity.

    Raises:
        InvalidInput: Bad points, limits, times or blend; a section too short for ``times``.
        MissingExtra: Ruckig (the ``motion`` extra) is not installed.
    """

    def __init__(
        self,
        points: Sequence[Any],
        *,
        times: Sequence[float] | None = None,
        max_velocity: Any,
        max_acceleration: Any,
        max_jerk: Any,
        blend: float = 0.0,
    ):
        if isinstance(points, np.ndarray):
            points = list(points)
        if not isinstance(points, (list, tuple)) or len(points) < 2:
            raise InvalidInput(f"expected at least two waypoints, got {points!r:.200}")
        poses = [as_pose(p, f"waypoint {i}") for i, p in enumerate(points)]
        self.pose = poses[0][1] is not None
        if any((r is not None) != self.pose for _, r in poses):
            raise InvalidInput("expected waypoints all positions or all poses, got a mix")
        self.positions = np.array([p for p, _ in poses])
        self.rotations = [r for _, r in poses if r is not None]
        self.max_velocity = limits_of(max_velocity, "max_velocity", self.pose)
        self.max_acceleration = limits_of(max_acceleration, "max_acceleration", self.pose)
        self.max_jerk = limits_of(max_jerk, "max_jerk", self.pose)
        blend = real_number(blend, "blend")
        if not 0.0 <= blend <= 1.0:
            raise InvalidInput(f"expected blend between 0 and 1, got {blend}")
        self.blend = blend
        self.times = None if times is None else self._checked_times(times, len(points))
        self.dim = 6 if self.pose else 3
        self.axes = POSE_AXES if self.pose else POSITION_AXES
        self.units = POSE_UNITS if self.pose else ("m", "m", "m")
        self.sections = self._plan(ruckig_module())
        self.start_time = self.sections[0].t0
        self.duration = self.sections[-1].t0 + self.sections[-1].duration - self.start_time

    @staticmethod
    def _checked_times(times: Sequence[float], n: int) -> np.ndarray:
        arr = finite_vector(times, "waypoint times")
        if arr.size != n:
            raise InvalidInput(f"expected {n} waypoint times (one per point), got {arr.size}")
        steps = np.diff(arr)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            raise InvalidInput(
                f"expected increasing waypoint times, got {arr[i]} s at point {i} after "
                f"{arr[i - 1]} s"
            )
        return arr

    # ----------------------------------------------------------------- planning
    def _via_velocities(self) -> np.ndarray:
        """Position velocity at each point [m/s], shape (N, 3): 0 at the ends."""
        p, n = self.positions, len(self.positions)
        vel = np.zeros((n, 3))
        if self.blend == 0.0:
            return vel
        vmax = self.max_velocity[:3]
        for i in range(1, n - 1):
            d_in, d_out = p[i] - p[i - 1], p[i + 1] - p[i]
            if np.linalg.norm(d_in) < 1e-12 or np.linalg.norm(d_out) < 1e-12:
                continue
            bisector = 0.5 * (d_in / np.linalg.norm(d_in) + d_out / np.linalg.norm(d_out))
            size = float(np.linalg.norm(bisector))
            if size < 1e-9:
                continue
            unit = bisector / size
            moving = np.abs(unit) > 1e-12
            fastest = float(np.min(vmax[moving] / np.abs(unit[moving])))
            vel[i] = self.blend * size * fastest * unit
        return vel

    def _plan(self, ruckig: Any) -> list[Section]:
        n_dof = 4 if self.pose else 3
        vel = self._via_velocities()
        planner = ruckig.Ruckig(n_dof)
        sections: list[Section] = []
        t0 = 0.0 if self.times is None else float(self.times[0])
        for i in range(len(self.positions) - 1):
            inp = ruckig.InputParameter(n_dof)
            start, end = self.positions[i].tolist(), self.positions[i + 1].tolist()
            v0, v1 = vel[i].tolist(), vel[i + 1].tolist()
            vmax, amax, jmax = (
                lim[:3].tolist()
                for lim in (self.max_velocity, self.max_acceleration, self.max_jerk)
            )
            rotation = axis = None
            if self.pose:
                rotation = self.rotations[i]
                turn = log3(self.rotations[i + 1] @ rotation.T)
                angle = float(np.linalg.norm(turn))
                axis = turn / angle if angle > 1e-12 else np.array([0.0, 0.0, 1.0])
                start, end, v0, v1 = start + [0.0], end + [angle], v0 + [0.0], v1 + [0.0]
                for out, lim in zip(
                    (vmax, amax, jmax),
                    (self.max_velocity, self.max_acceleration, self.max_jerk),
                    strict=True,
                ):
                    moving = np.abs(axis) > 1e-12
                    out.append(float(np.min(lim[3:][moving] / np.abs(axis[moving]))))
            inp.current_position, inp.target_position = start, end
            inp.current_velocity, inp.target_velocity = v0, v1
            inp.current_acceleration = inp.target_acceleration = [0.0] * n_dof
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax, amax, jmax
            blended = np.any(vel[i] != 0.0) or np.any(vel[i + 1] != 0.0)
            inp.synchronization = (
                ruckig.Synchronization.Time if blended else ruckig.Synchronization.Phase
            )
            wanted = None
            if self.times is not None:
                wanted = float(self.times[i + 1] - self.times[i])
                inp.minimum_duration = wanted
            profile = ruckig.Trajectory(n_dof)
            result = planner.calculate(inp, profile)
            if result not in (ruckig.Result.Working, ruckig.Result.Finished):
                raise InvalidInput(f"Ruckig found no profile from waypoint {i} to {i + 1}")
            duration = float(profile.duration)
            if wanted is not None and duration > wanted * (1 + 1e-9) + 1e-12:
                raise InvalidInput(
                    f"the section from waypoint {i} to {i + 1} needs at least {duration:.6g} s "
                    f"under the limits; its times give {wanted:.6g} s"
                )
            sections.append(Section(t0, duration, profile, rotation, axis))
            t0 += duration if wanted is None else wanted
        return sections

    # ----------------------------------------------------------------- samples
    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, velocity, acceleration at times ``t`` [s], each (N, dim); the first point
        before the start and the last one after the end."""
        t = np.asarray(t, dtype=float).reshape(-1)
        n = t.size
        x, v, a = np.empty((n, self.dim)), np.zeros((n, self.dim)), np.zeros((n, self.dim))
        starts = np.array([s.t0 for s in self.sections])
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        for k in range(n):
            section = self.sections[which[k]]
            local = min(max(t[k] - section.t0, 0.0), section.duration)
            pos, vel, acc = section.profile.at_time(local)
            x[k, :3], v[k, :3], a[k, :3] = pos[:3], vel[:3], acc[:3]
            if section.rotation is not None and section.axis is not None:
                axis = section.axis
                x[k, 3:] = log3(exp3(pos[3] * axis) @ section.rotation)
                v[k, 3:], a[k, 3:] = vel[3] * axis, acc[3] * axis
        return x, v, a

    def sample_orientation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rotation vectors, angular velocities and accelerations (each (N, 3)), for
        ``FrameTask(..., orientation=...)``."""
        if not self.pose:
            raise InvalidInput("these waypoints are positions: they have no orientation")
        x, v, a = self.sample(t)
        return x[:, 3:], v[:, 3:], a[:, 3:]

    @property
    def position(self) -> PositionPart:
        """The position rows (dim 3), for ``FrameTask(..., position=...)``."""
        return PositionPart(self)

    @property
    def end_time(self) -> float:
        """When the last point is reached [s]."""
        return self.start_time + self.duration

    def record(self) -> dict[str, Any]:
        """What was planned, for a result's JSON record."""
        out: dict[str, Any] = {
            "type": "waypoints",
            "points": len(self.positions),
            "kind": "pose" if self.pose else "position",
            "planner": "ruckig",
            "blend": self.blend,
            "max_velocity": self.max_velocity.tolist(),
            "max_acceleration": self.max_acceleration.tolist(),
            "max_jerk": self.max_jerk.tolist(),
            "section_durations": [s.duration for s in self.sections],
            "duration": self.duration,
        }
        if self.times is not None:
            out["times"] = self.times.tolist()
        return out

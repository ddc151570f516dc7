"""``Stream``: a target sent at its own rate, filtered online into a consistent motion.

A device or a planner sends targets at 30-500 Hz, with noise, jumps and dropouts. Fed
directly to a second-order law, each jump is an impulse in the command. ``Stream`` keeps
a jerk-limited Ruckig profile (:mod:`.motion` says why Ruckig) from its state at the time a
target arrives to that target, as Ruckig's online mode does on each new input: ``x_d``,
``xdot_d`` and ``xddot_d`` are its samples, continuous and within the limits, and a target
set at time ``t_k`` changes the motion right after ``t_k``.

A target with a ``velocity`` (a device's hint, or estimated from the recent targets with
``velocity_window``) is a point moving at that velocity: the profile ends where the point
is at its end and then moves on with it (the profile's duration ``T`` and its end ``p + v
T`` found together by bisection on ``T``, about a dozen Ruckig calculations). Aiming at the
sample itself would arrive ``T`` late, ``|v| T`` behind. Without a velocity (0 by default)
the profile stops at the target. Orientations move through the rotation vector ``phi`` from
the orientation at the time of the target (:mod:`.rotations`), and the angular limits hold
per component of ``phidot`` and ``phiddot``, not for the world angular velocity ``w =
J_l(phi) phidot`` and acceleration ``wdot = J_l(phi) phiddot + Jdot_l phidot``. Exactly:
the singular values of ``J_l`` are at most 1, so ``|w| <= |phidot| <= sqrt(3) w_max``
(reached when all three components run at the limit, a turn about a diagonal), and
``|Jdot_l phidot| <= |phi| |phidot|^2 / 6``, so ``|wdot| <= sqrt(3) a_max + |phi| (3
w_max^2) / 6``, where ``|phi|`` is the turn since the last target (0 when a profile
starts). For a norm bound on ``w``, pass ``w_max / sqrt(3)``.

With a ``horizon`` ``T`` [s] each new target's profile lasts ``T`` instead of the least
time: it reaches the target (or the moving point, then at ``p + v T``) at ``T`` under the
least limits that make it, the acceleration and jerk limits scaled by a common factor
``2**s`` (``s`` in ``[-LIMIT_OCTAVES, 0]`` by bisection, the acceleration limit kept at least
at the current acceleration); if even the full limits arrive later, ``2 T``, then ``4 T``,
then the time-optimal profile. Why: a time-optimal re-plan is bang-bang in jerk and runs at
the acceleration limit, so each noisy sample and each catch-up after a lost one is a burst
at the limit; spread over ``T`` a correction ``dx`` needs about ``4 dx / T^2``. Ruckig's
``minimum_duration`` alone does not do it: it stretches the profile but keeps its jerk at
the limit (a horizon of up to 0.1 s at the full limits left the example's peak as it was).
The cost is about ten Ruckig calculations per target instead of one.

Without limits (``Stream(start)``) there is no filter: ``x_d`` jumps to each target with
``xdot_d = xddot_d = 0`` (the raw target, for comparison; Ruckig is then not needed).
"""

from __future__ import annotations

from collections import deque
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
from .rotations import chart_rates, world_rates

#: Halvings of the bisection that finds where a moving target is met (1/256 of the bracket).
CATCH_HALVINGS = 8
#: Longest lead [s] a moving target is aimed ahead by (a point the limits cannot catch).
CATCH_HORIZON = 2.0
#: Octaves below the acceleration and jerk limits a horizon's profile may go down to, and the
#: halvings that find the least limits that arrive within the horizon.
LIMIT_OCTAVES = 8
LIMIT_HALVINGS = 6
#: Doublings of the horizon tried before a profile falls back to the time-optimal one.
HORIZON_DOUBLINGS = 2
#: How far a target is moved when Ruckig fails on its exact value [m or rad].
NUDGE = 1e-9


class Stream:
    """A streamed target and its jerk-limited filter.

    Args:
        start: Where the motion rests at first: a position (3,) [m] or a pose (a 6-vector
            ``[p, log3 R]`` or a pair ``(p, R)``).
        max_velocity, max_acceleration, max_jerk: Task-space limits (one number, per
            coordinate, or for a pose ``(linear, angular)``) [m/s, m/s^2, m/s^3; rad/s...],
            each per component (the angular ones of the rotation vector's rates: the world
            angular speed may reach ``sqrt(3)`` times the limit, see the module docstring);
            all three ``None``: the raw target.
        velocity_window: A target sent without a velocity gets the slope of the
            least-squares line through the targets of the last ``velocity_window`` seconds
            [s] (rotations as ``log3(R_i R^T)`` about the newest); 0: none (velocity 0).
        horizon: How long each new target's profile takes [s], at the least limits that
            make it (see the module docstring); 0: the time-optimal profile.
        t0: Time of the start [s].

    Raises:
        InvalidInput: Bad start, limits or horizon. MissingExtra: no Ruckig (the ``motion`` extra).
    """

    streamed = True

    def __init__(
        self,
        start: Any,
        *,
        max_velocity: Any = None,
        max_acceleration: Any = None,
        max_jerk: Any = None,
        velocity_window: float = 0.0,
        horizon: float = 0.0,
        t0: float = 0.0,
    ):
        given = [lim is not None for lim in (max_velocity, max_acceleration, max_jerk)]
        if any(given) and not all(given):
            raise InvalidInput(
                "expected all of max_velocity, max_acceleration and max_jerk, or none "
                "(the raw target)"
            )
        self.filtered = all(given)
        position, rotation = as_pose(start, "stream start")
        self.pose = rotation is not None
        self.dim = 6 if self.pose else 3
        self.axes = POSE_AXES if self.pose else POSITION_AXES
        self.units = POSE_UNITS if self.pose else ("m", "m", "m")
        self.targets_set = 0
        window = float(real_number(velocity_window, "velocity_window [s]"))
        if window < 0.0:
            raise InvalidInput(f"expected a velocity_window >= 0 s, got {window}")
        self.velocity_window = window
        span = float(real_number(horizon, "horizon [s]"))
        if span < 0.0:
            raise InvalidInput(f"expected a horizon >= 0 s, got {span}")
        if span > 0.0 and not all(given):
            raise InvalidInput("a horizon needs the filter's limits (the raw target has none)")
        self.horizon = span
        self._history: deque[tuple[float, np.ndarray, np.ndarray | None]] = deque()
        if not self.filtered:
            self.max_velocity = self.max_acceleration = self.max_jerk = np.full(self.dim, np.inf)
            self.hold(float(real_number(t0, "t0 [s]")), position, rotation)
            return
        self._ruckig = ruckig_module()
        self.max_velocity = limits_of(max_velocity, "max_velocity", self.pose)
        self.max_acceleration = limits_of(max_acceleration, "max_acceleration", self.pose)
        self.max_jerk = limits_of(max_jerk, "max_jerk", self.pose)
        self._planner = self._ruckig.Ruckig(self.dim)
        self._input = self._ruckig.InputParameter(self.dim)
        self._profile = self._ruckig.Trajectory(self.dim)
        self._input.max_velocity = self.max_velocity.tolist()
        self._input.max_acceleration = self.max_acceleration.tolist()
        self._input.max_jerk = self.max_jerk.tolist()
        self._zeros = [0.0] * self.dim
        self.hold(float(real_number(t0, "t0 [s]")), position, rotation)

    def hold(self, t: float, position: np.ndarray, rotation: np.ndarray | None) -> None:
        """Rest at ``position`` (and ``rotation``) from time ``t`` [s]."""
        self._t0, self._duration = t, 0.0
        self._start = np.concatenate([position, np.zeros(3)]) if self.pose else position.copy()
        self._rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
        self._end = self._start.copy()
        self._end_velocity = np.zeros(self.dim)
        self._moving = False

    def restart(self, t: float) -> None:
        """Rest at the last target from time ``t`` [s] (what a tracker's reset does)."""
        end = self._end
        self._history.clear()
        rotation = exp3(end[3:]) @ self._rotation if self.pose else None
        self.hold(float(t), end[:3].copy(), rotation)

    def set_target(self, t: float, target: Any, velocity: Any = None) -> None:
        """A new target from time ``t`` [s] on (the motion so far is kept up to ``t``).

        Args:
            t: When the target takes over [s] (the time of the last tick).
            target: A position (3,) or a pose (6-vector or ``(p, R)``), like the start.
            velocity: The target's velocity [m/s; rad/s, world axes], or ``None`` (0);
                clipped to ``max_velocity``.

        Raises:
            InvalidInput: Bad target or velocity, or a time before the current motion.
        """
        t = float(real_number(t, "t [s]"))
        if t < self._t0:
            raise InvalidInput(f"expected a target time >= {self._t0} s, got {t}")
        position, rotation = as_pose(target, "streamed target")
        if (rotation is not None) != self.pose:
            kind = "pose" if self.pose else "position"
            raise InvalidInput(f"this stream moves a {kind}: expected a {kind} target")
        if velocity is None:
            vel = self._estimate(t, position, rotation)
        else:
            vel = finite_vector(velocity, "target velocity", self.dim)
        vel = np.minimum(np.maximum(vel, -self.max_velocity), self.max_velocity)
        self.targets_set += 1
        if not self.filtered:
            self.hold(t, position, rotation)
            return
        x, v, a = self._state(t)
        inp = self._input
        if self.pose:
            ref = exp3(x[3:])
            goal = log3(rotation @ ref.T)
            start_rates = chart_rates(np.zeros(3), v[3:], a[3:])
            end_rate = chart_rates(goal, vel[3:], np.zeros(3))[0]
            current = np.concatenate([x[:3], np.zeros(3)])
            cur_v = np.concatenate([v[:3], start_rates[0]])
            cur_a = np.concatenate([a[:3], start_rates[1]])
            goal_x = np.concatenate([position, goal])
            goal_v = np.concatenate([vel[:3], end_rate])
            self._rotation = ref
        else:
            current, cur_v, cur_a, goal_x, goal_v = x, v, a, position, vel
        lim_v, lim_a = self.max_velocity, self.max_acceleration
        inp.current_position = current.tolist()
        inp.current_velocity = np.minimum(np.maximum(cur_v, -lim_v), lim_v).tolist()
        inp.current_acceleration = np.minimum(np.maximum(cur_a, -lim_a), lim_a).tolist()
        goal_v = np.minimum(np.maximum(goal_v, -lim_v), lim_v)
        inp.target_velocity = goal_v.tolist()
        inp.target_acceleration = self._zeros
        if not any(self._gentle(goal_x + span * goal_v, span) for span in self._spans()):
            inp.minimum_duration = None  # the time-optimal profile, as without a horizon
            self._catch(goal_x, goal_v)
        self._t0, self._duration, self._moving = t, float(self._profile.duration), True
        self._end = np.array(inp.target_position)
        self._end_velocity = goal_v

    def _plan(self, end: np.ndarray) -> float:
        """Plan the profile to ``end`` (the input's other fields set); its duration [s].

        Ruckig 0.19 raises ``RuckigError`` ("error in step 1") for a few exact inputs (the
        UR5's start plus 2 cm along z, from rest): the target is then moved by
        :data:`NUDGE` [m or rad] per axis, up to three times, which leaves the motion
        unchanged to that size.
        """
        result = None
        for k in range(4):
            self._input.target_position = (end + k * NUDGE).tolist()
            try:
                result = self._planner.calculate(self._input, self._profile)
            except self._ruckig.RuckigError:
                continue
            break
        if result not in (self._ruckig.Result.Working, self._ruckig.Result.Finished):
            raise InvalidInput(f"the stream filter found no profile to the target ({result})")
        return float(self._profile.duration)

    def _spans(self) -> list[float]:
        """The durations a profile is tried over: the horizon, doubled up to
        ``HORIZON_DOUBLINGS`` times (none without a horizon)."""
        if self.horizon <= 0.0:
            return []
        return [self.horizon * 2.0**k for k in range(HORIZON_DOUBLINGS + 1)]

    def _gentle(self, end: np.ndarray, span: float) -> bool:
        """Plan to ``end`` in exactly ``span`` [s] with the least limits that get there in
        time: the acceleration and jerk limits scaled by ``2**s``, ``s`` from
        ``-LIMIT_OCTAVES`` to 0 found by bisection (``LIMIT_HALVINGS`` steps), the acceleration
        limit never below the current acceleration. ``False`` when even the full limits
        arrive later (the profile is then to be planned again)."""
        on_time = span * (1.0 + 1e-9)
        self._input.minimum_duration = span
        self._input.target_position = end.tolist()
        if self._duration_or_inf() > on_time:
            return False
        lo, hi = -float(LIMIT_OCTAVES), 0.0
        for k in range(LIMIT_HALVINGS + 1):
            mid = lo if k == 0 else 0.5 * (lo + hi)
            self._scale(2.0**mid)
            if self._duration_or_inf() <= on_time:
                hi = mid
                if k == 0:
                    break
            else:
                lo = mid
        if hi != mid:
            self._scale(2.0**hi)
            self._duration_or_inf()
        self._scale(1.0)
        return True

    def _scale(self, factor: float) -> None:
        """Set the input's acceleration and jerk limits to ``factor`` (<= 1) times the
        stream's, the acceleration limit never below the current acceleration (which the
        profile starts from)."""
        inp = self._input
        floor = np.minimum(np.abs(np.array(inp.current_acceleration)), self.max_acceleration)
        inp.max_acceleration = np.maximum(self.max_acceleration * factor, floor).tolist()
        inp.max_jerk = (self.max_jerk * factor).tolist()

    def _duration_or_inf(self) -> float:
        """The profile's duration for the input as set [s]; ``inf`` when Ruckig finds none
        (a jerk so low that the duration overflows its range, for one)."""
        try:
            result = self._planner.calculate(self._input, self._profile)
        except (self._ruckig.RuckigError, ValueError):  # ValueError: a code Result lacks
            return float("inf")
        if result not in (self._ruckig.Result.Working, self._ruckig.Result.Finished):
            return float("inf")
        return float(self._profile.duration)

    def _catch(self, goal: np.ndarray, velocity: np.ndarray) -> None:
        """Plan to the point ``goal + s velocity`` moving at ``velocity``, where it is when
        the profile ends (``s`` = the duration): bisection on ``s``, to 1/256 of the first
        bracket; a point the limits cannot catch (as fast as ``max_velocity``) is aimed at
        ``CATCH_HORIZON`` s on."""
        first = self._plan(goal)
        if not np.any(velocity) or first <= 0.0:
            return
        lo, hi = 0.0, first
        while self._plan(goal + hi * velocity) > hi:
            lo, hi = hi, 2.0 * hi
            if hi > CATCH_HORIZON:
                self._plan(goal + CATCH_HORIZON * velocity)
                return
        for _ in range(CATCH_HALVINGS):
            mid = 0.5 * (lo + hi)
            if self._plan(goal + mid * velocity) > mid:
                lo = mid
            else:
                hi = mid
        self._plan(goal + hi * velocity)

    def _estimate(self, t: float, position: np.ndarray, rotation: np.ndarray | None) -> np.ndarray:
        """The velocity of a target sent without one: the slope of the least-squares line
        through the targets of the last ``velocity_window`` s; 0 without a window or with
        one target in it."""
        if self.velocity_window <= 0.0:
            return np.zeros(self.dim)
        history = self._history
        history.append((t, position, rotation))
        while history[0][0] < t - self.velocity_window - 1e-12:
            history.popleft()
        times = np.array([item[0] for item in history])
        dt = times - times.mean()
        spread = float(dt @ dt)
        if spread <= 0.0:
            return np.zeros(self.dim)
        coords = np.array([item[1] for item in history])
        if rotation is not None:
            turns = np.array([log3(item[2] @ rotation.T) for item in history])
            coords = np.hstack([coords, turns])
        return np.asarray(dt @ (coords - coords.mean(axis=0)) / spread)

    def _chart(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Coordinates (position and ``phi``), rates and accelerations at ``t``."""
        local = t - self._t0
        if not self._moving or local <= 0.0:
            if self._moving:
                p, v, a = self._profile.at_time(0.0)
                return np.array(p), np.array(v), np.array(a)
            return self._start.copy(), np.zeros(self.dim), np.zeros(self.dim)
        if local < self._duration:
            p, v, a = self._profile.at_time(local)
            return np.array(p), np.array(v), np.array(a)
        after = local - self._duration
        return self._end + after * self._end_velocity, self._end_velocity.copy(), np.zeros(self.dim)

    def _state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Task coordinates, velocity and acceleration at ``t`` [s], each (dim,)."""
        x, v, a = self._chart(t)
        if self.pose:
            phi = x[3:].copy()
            v[3:], a[3:] = world_rates(phi, v[3:], a[3:])
            x[3:] = log3(exp3(phi) @ self._rotation)
        return x, v, a

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, velocity, acceleration at ``t`` [s], each (N, dim), of the current motion."""
        t = np.asarray(t, dtype=float).reshape(-1)
        out = [np.empty((t.size, self.dim)) for _ in range(3)]
        for k in range(t.size):
            x, v, a = self._state(float(t[k]))
            out[0][k], out[1][k], out[2][k] = x, v, a
        return out[0], out[1], out[2]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sample at one time [s], each (dim,)."""
        return self._state(float(t))

    def row_into(self, t: float, row: np.ndarray, order: int) -> None:
        """Write ``[x_d, xdot_d, ff]`` at ``t`` [s] into ``row`` (3 dim,): ``ff`` is the
        acceleration for ``order`` 2, the velocity for 1 (what a tracker's tick reads)."""
        m = self.dim
        local = t - self._t0
        if not self.pose and self._moving and 0.0 < local < self._duration:
            p, v, a = self._profile.at_time(local)  # the common tick: no arrays made
        else:
            p, v, a = self._state(t)
        row[:m], row[m : 2 * m], row[2 * m :] = p, v, a if order == 2 else v

    def sample_orientation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rotation vectors, angular velocities and accelerations (each (N, 3))."""
        if not self.pose:
            raise InvalidInput("this stream moves a position: it has no orientation")
        x, v, a = self.sample(t)
        return x[:, 3:], v[:, 3:], a[:, 3:]

    @property
    def position(self) -> PositionPart:
        """The position rows (dim 3), for ``FrameTask(..., position=...)``."""
        return PositionPart(self)

    def record(self) -> dict[str, Any]:
        """The filter's settings, for a result's JSON record."""
        return {
            "type": "stream",
            "filter": "ruckig" if self.filtered else "none (raw target)",
            "max_velocity": self.max_velocity.tolist(),
            "max_acceleration": self.max_acceleration.tolist(),
            "max_jerk": self.max_jerk.tolist(),
            "velocity_window": self.velocity_window,
            "horizon": self.horizon,
            "targets_set": self.targets_set,
        }

r"""The limited solve: the damped inverse with box bounds on the joint command.

:class:`LimitedInverse` is a drop-in for :class:`~aik_pin.controllers.linalg.DampedInverse`
that also takes the joint state and the control period ``h``. It first forms the damped
inverse's command ``y*`` (the law's own solution, posture term included). When ``y*`` lies
inside the bounds below it is returned as it is, so a run whose limits are never touched
is the unconstrained run. Otherwise the command is the solution of the QP

.. math:: \min_y \tfrac12 (y - y^*)^T (J^T J + \mu^2 I) (y - y^*)
          \quad \text{s.t.} \quad lo \le y \le hi

solved by DAQP (a dual active-set solver for small dense QPs). Expanded, the cost is
``||J y - rhs||^2 + mu^2 ||y - y*||^2`` up to a constant, whose unconstrained minimiser is
``y*`` itself: the task comes first, and among commands with the same task residual the one
nearest the law's posture-carrying solution wins (the lower-priority posture objective).
``mu`` is the damping factor ``lambda`` when the inverse damps (the cost is then exactly
the damped least-squares one), else ``sqrt(regularization * |J|_F^2 / nv)``, small enough
that the task residual moves by a relative ``~regularization`` at most. The bounds are never
applied by clipping ``y*``: clipping would throw away the redundancy that can keep the task.

**Acceleration-level laws** (order 2, ``y = qddot``). The plant is the semi-implicit Euler
double integrator of ``track()``: ``w = qdot + h qddot``, ``q' = q + h w``. With
``d = upper - q`` (margin included) and ``a`` the acceleration bound, the next velocity
``w`` must satisfy

- velocity: ``|w| <= velocity``;
- acceleration: ``|qddot| <= a``;
- viability (A. Del Prete, IEEE RA-L 3(1), 2018, Sec. III): from ``(q', w)`` the joint can
  still stop before the bound decelerating at ``a``, ``w^2 <= 2 a (upper - q')``. With
  ``q' = q + h w`` this is the quadratic ``w^2 + 2 a h w - 2 a d <= 0``, whose root gives
  ``w <= 2 d / (h + sqrt(h^2 + 2 d / a))`` (written so that ``a = inf`` gives the plain
  position bound ``w <= d / h``, which the viability bound always implies).

Del Prete derives the same bound for ``q' = q + h qdot + h^2 qddot / 2``; here it is
written for the integrator that actually runs. Recursive feasibility holds: if the state
satisfies ``qdot^2 <= 2 a d``, ``|qdot| <= velocity`` and ``lower <= q <= upper``, then
braking at ``a`` satisfies every upper bound and pairwise the intervals overlap, so the box
is never empty (and the discrete stopping distance ``w^2 / (2 a) - h w / 2`` is shorter
than the continuous one used). The lower bounds are the mirror image. A state outside its
viable set (only from a plant that does not follow the command) gets the midpoint of the
conflicting bounds, clipped to ``+-a``.

**Velocity-level laws** (order 1, ``y = qdot``) use the configuration and velocity
limits of differential IK: ``-g (q - lower) / h <= qdot <= g (upper - q) / h`` with the
configuration gain ``g = 0.5`` (each step covers at most half the remaining distance), and
``|qdot| <= velocity``; where they conflict (a state already beyond a bound) the velocity
bound wins. A velocity-level law commands the joint velocity directly, so it has no
acceleration bound.

With ``h <= 0`` (the first tick of an online tracker, before any period is known) only the
acceleration bound (order 2) or the velocity bound (order 1) applies.
"""

from __future__ import annotations

import math

import daqp
import numpy as np

from ..errors import InvalidInput, SolverFailure
from ..model.limits import JointLimits
from ..renames import RenamedAttribute, renamed_keywords
from .linalg import DampedInverse

#: Configuration-limit gain of velocity-level laws: each step covers at most this fraction
#: of the distance to a bound.
CONFIGURATION_GAIN = 0.5

#: Most steps a full check may clear ahead (see :meth:`LimitedInverse.solve`); the check
#: tries this, then a quarter of it, then a sixteenth.
LOOKAHEAD = 256

#: A measured state is the predicted one when each coordinate is within this many ulps of
#: the prediction's scale (``|q| + h |qdot|``, ``|qdot| + h |y|``): rounding of the plant's
#: own integration step, never a motion.
FOLLOW_TOLERANCE = 16.0 * np.finfo(float).eps

#: A command more than this many times the largest finite bound of the box (and than 1) is
#: a runaway law (a gain of 1e308, a state after a 1e300 s gap, a 1e20 m circle): DAQP's
#: active set cannot be trusted at such scales (its exit flag is -1 from about 1e19), so
#: the limited solve refuses it (:class:`~aik_pin.errors.SolverFailure`) before DAQP.
RUNAWAY = 1e10

#: DAQP's stand-in for an infinite bound.
_INF = 1e30

#: DAQP's exit flags that are not success, for messages.
_DAQP_FLAGS = {
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "overdetermined initial active set",
}


@renamed_keywords(limits="joint_limits", damping="inverse")
class LimitedInverse:
    """The damped inverse with the joint limits as box bounds (see the module docstring).

    Args:
        joint_limits: The joint limits to keep.
        order: 2 for acceleration-level laws (``y = qddot``), 1 for velocity-level ones.
        inverse: The damped inverse whose solution is kept when no bound is active.
        regularization: Weight of ``||y - y*||^2`` relative to the mean squared column norm
            of ``J`` when the inverse does not damp.
        configuration_gain: ``g`` of the velocity-level configuration limit, in (0, 1].
        lookahead: Steps a full check may clear ahead (0: form the box every step).

    The steps cleared ahead hold only while the joint state evolves under the commands this
    object returned, at the same period ``h`` (the closed loops of ``track()`` and
    ``Tracker`` on the kinematic plant). Each cleared step therefore predicts the next
    state (the semi-implicit Euler step of the command) and the next call keeps the
    clearance only if its ``(q, qdot)`` is that prediction to rounding
    (:data:`FOLLOW_TOLERANCE`); a state that jumped (a robot jogged between ticks, a plant
    that does not follow) gets the full check. :meth:`reset` forgets the cleared steps.
    """

    #: Deprecated names of :attr:`joint_limits` and :attr:`inverse`.
    limits = RenamedAttribute("limits", "joint_limits")
    damping = RenamedAttribute("damping", "inverse")

    def __init__(
        self,
        joint_limits: JointLimits,
        order: int,
        inverse: DampedInverse | None = None,
        *,
        regularization: float = 1e-6,
        configuration_gain: float = CONFIGURATION_GAIN,
        lookahead: int = LOOKAHEAD,
    ):
        limits = joint_limits
        if not isinstance(limits, JointLimits):
            raise InvalidInput(f"expected JointLimits, got {type(limits).__name__}")
        if order not in (1, 2):
            raise InvalidInput(f"expected order 1 or 2, got {order!r}")
        if not (isinstance(regularization, (int, float)) and 0.0 < regularization < 1.0):
            raise InvalidInput(f"expected 0 < regularization < 1, got {regularization!r}")
        if not (isinstance(configuration_gain, (int, float)) and 0.0 < configuration_gain <= 1):
            raise InvalidInput(f"expected 0 < configuration_gain <= 1, got {configuration_gain!r}")
        if isinstance(lookahead, bool) or not isinstance(lookahead, int) or lookahead < 0:
            raise InvalidInput(f"expected lookahead as an integer >= 0, got {lookahead!r}")
        self.joint_limits, self.order, self.lookahead = limits, int(order), lookahead
        self.inverse = inverse if inverse is not None else DampedInverse()
        self.regularization = float(regularization)
        self.configuration_gain = float(configuration_gain)
        keep_position = limits.enforce_position
        self._lower = limits.enforced_lower if keep_position else np.full(limits.nv, -math.inf)
        self._upper = limits.enforced_upper if keep_position else np.full(limits.nv, math.inf)
        self._velocity = (
            limits.velocity if limits.enforce_velocity else np.full(limits.nv, math.inf)
        )
        # the command's own bound: |qddot| <= acceleration (order 2), |qdot| <= velocity
        self._cap = limits.acceleration if order == 2 else self._velocity
        self._cap2 = float(np.min(self._cap)) ** 2
        self._half_inv_accel = 0.5 / limits.acceleration
        # joints whose position the clearance depends on: q index and velocity index
        bounded = np.flatnonzero(np.isfinite(self._lower) | np.isfinite(self._upper))
        self._bounded_v = bounded
        self._bounded_q = np.asarray(limits.q_index, dtype=np.intp)[bounded]
        self._next_p = np.zeros(bounded.size)  # the state the cleared steps predict
        self._next_v = np.zeros(limits.nv)
        self._scale_p, self._scale_v = np.zeros(bounded.size), np.zeros(limits.nv)
        #: The ``active`` of every command no bound holds (read-only; compare by identity).
        self.none_active = np.zeros(limits.nv, dtype=bool)
        self.none_active.setflags(write=False)
        self.reset()

    def reset(self) -> None:
        """Forget the steps cleared ahead: the next :meth:`solve` forms the box."""
        self._cleared, self._cleared_h = 0, 0.0

    def _predict(self, q: np.ndarray, qdot: np.ndarray, y: np.ndarray, h: float) -> None:
        """Store the state after holding ``y`` for ``h`` from ``(q, qdot)``: ``w = qdot +
        h y`` (order 2) or ``w = y`` (order 1), ``q' = q + h w`` on the bounded joints."""
        w = qdot + h * y if self.order == 2 else np.array(y, dtype=float)
        step = h * w[self._bounded_v]
        here = q[self._bounded_q]
        np.add(here, step, out=self._next_p)
        np.add(np.abs(here), np.abs(step), out=self._scale_p)
        np.copyto(self._next_v, w)
        if self.order == 2:
            np.add(np.abs(qdot), h * np.abs(y), out=self._scale_v)

    def _follows(self, q: np.ndarray, qdot: np.ndarray) -> bool:
        """True when ``(q, qdot)`` is the state :meth:`_predict` stored, to rounding (an
        order-1 clearance does not depend on ``qdot``). False for a non-finite state."""
        tol = FOLLOW_TOLERANCE
        gap = np.abs(q[self._bounded_q] - self._next_p)
        if not bool(np.all(gap <= tol * self._scale_p)):
            return False
        if self.order == 1:
            return True
        return bool(np.all(np.abs(qdot - self._next_v) <= tol * self._scale_v))

    def _clear_ahead(self, q: np.ndarray, qdot: np.ndarray, h: float) -> int:
        """Steps from this state over which the box cannot be narrower than ``+-cap``.

        Order 2: after j < N steps at most ``a`` each, ``|qdot_j| <= s = |qdot| + N h a``
        and the joint has moved at most ``N h s``. The velocity bound cannot bind when
        ``s <= velocity``, nor the viability bound when each distance to a bound exceeds
        ``(N + 1) h s + s^2 / (2 a)`` (the stopping condition of the module docstring at
        the farthest such state). Order 1: ``|qdot| <= velocity``, so the configuration
        limit cannot bind while each distance exceeds ``(N + 1 / g) h velocity``.
        """
        if h <= 0.0 or self.lookahead == 0:
            return 0
        p, speed0 = self.joint_limits.positions(q), np.abs(qdot)
        n = self.lookahead
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.order == 2:  # the most steps the velocity bound allows, to start with
                accel = self.joint_limits.acceleration
                room = float(np.min((self._velocity - speed0) / (h * accel)))
                n = int(min(room, n)) if room >= 1.0 else 0
            while n > 0:
                if self.order == 2:
                    speed = speed0 + (n * h) * self.joint_limits.acceleration
                    need = speed * ((n + 1) * h + speed * self._half_inv_accel)
                    fits = bool(np.all(speed <= self._velocity))
                else:
                    need = (n + 1.0 / self.configuration_gain) * h * self._velocity
                    fits = True
                if fits and np.all(p + need <= self._upper) and np.all(p - need >= self._lower):
                    return n
                n //= 4
        return 0

    def bounds(self, q: np.ndarray, qdot: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Box ``lo <= y <= hi`` on the command, shapes (nv,), (nv,) (``+-inf``: none).

        Args:
            q: Configuration, shape (nq,).
            qdot: Joint velocity, shape (nv,).
            h: Control period over which the command is held [s].
        """
        lim, p = self.joint_limits, self.joint_limits.positions(q)
        d_up, d_low = self._upper - p, p - self._lower
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.order == 1:
                lo, hi = -self._velocity, self._velocity.copy()
                if h > 0.0:
                    g = self.configuration_gain / h
                    lo = np.clip(-g * d_low, lo, hi)
                    hi = np.clip(g * d_up, lo, hi)
                return lo, hi
            amax = lim.acceleration
            if h <= 0.0:
                return -amax, amax.copy()
            w_hi = np.minimum(stopping_speed(d_up, amax, h), self._velocity)
            w_lo = np.maximum(-stopping_speed(d_low, amax, h), -self._velocity)
            lo, hi = (w_lo - qdot) / h, (w_hi - qdot) / h
            empty = lo > hi
            if empty.any():
                lo[empty] = hi[empty] = 0.5 * (lo[empty] + hi[empty])
            return np.clip(lo, -amax, amax), np.clip(hi, -amax, amax)

    def solve(
        self,
        jac: np.ndarray,
        rhs: np.ndarray,
        posture: np.ndarray | None,
        q: np.ndarray,
        qdot: np.ndarray,
        h: float,
        work: np.ndarray | None = None,
        ahead: bool = True,
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """The command nearest the law's within the bounds.

        Args:
            jac: Task Jacobian ``J``, shape (m, nv).
            rhs: Right-hand side of ``J y = rhs``, shape (m,).
            posture: Null-space posture term before projection, shape (nv,), or ``None``.
            q: Configuration, shape (nq,).
            qdot: Joint velocity, shape (nv,).
            h: Control period [s].
            work: Scratch buffer of :meth:`DampedInverse.solve_fast`, or ``None``.
            ahead: Whether this call may use and set the steps cleared ahead; ``False``
                for an evaluation off the loop's path (an RK4 stage).

        Returns:
            ``(y, damping_factor, active)``: the command (``qddot`` or ``qdot``) of shape
            (nv,), the damping factor ``lambda`` of the inverse, and a bool array (nv,) true
            where a joint's command sits on its bound. A non-finite ``jac`` or ``rhs`` gives
            a non-finite ``y`` (for the caller to stop), as :class:`DampedInverse` does.

        Raises:
            SolverFailure: A bound holds and the QP cannot be solved: its cost overflows,
                the law's command is a runaway (:data:`RUNAWAY`), or DAQP fails.
        """
        y, lam = self.inverse.solve_fast(jac, rhs, posture, work)
        return self.limit(y, lam, jac, q, qdot, h, ahead)

    def limit(
        self,
        y: np.ndarray,
        lam: float,
        jac: np.ndarray,
        q: np.ndarray,
        qdot: np.ndarray,
        h: float,
        ahead: bool = True,
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """:meth:`solve` from the damped inverse's command ``y`` (damping factor ``lam``) on: the
        box test and, when a bound holds, the QP. ``y`` is returned itself when it fits."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        if ahead and self._cleared > 0:
            if h == self._cleared_h and self._follows(q, qdot):  # only the cap can bind
                self._cleared -= 1
                if float(y @ y) <= self._cap2 or bool(np.all(np.abs(y) <= self._cap)):
                    if self._cleared:
                        self._predict(q, qdot, y, h)
                    return y, lam, self.none_active
            else:  # the state is not the one cleared ahead
                self._cleared = 0
        n = y.size
        if ahead:
            cleared = self._clear_ahead(q, qdot, h)
            self._cleared, self._cleared_h = max(cleared - 1, 0), h
            if cleared and bool(np.all(np.abs(y) <= self._cap)):  # the box is +-cap now
                if self._cleared:
                    self._predict(q, qdot, y, h)
                return y, lam, self.none_active
        lo, hi = self.bounds(q, qdot, h)
        if not np.all(np.isfinite(y)) or (np.all(y >= lo) and np.all(y <= hi)):
            if ahead and self._cleared:
                self._predict(q, qdot, y, h)
            return y, lam, self.none_active
        mu2 = lam * lam if lam > 0.0 else self.regularization * (np.vdot(jac, jac) / n + 1e-12)
        with np.errstate(over="ignore", invalid="ignore"):
            hessian = jac.T @ jac
            hessian.flat[:: n + 1] += mu2
            linear = -(hessian @ y)
        _check_qp(y, jac, hessian, linear, lo, hi, h)
        x, _, flag, _ = daqp.solve(
            hessian,
            linear,
            np.zeros((0, n)),
            np.minimum(hi, _INF),
            np.maximum(lo, -_INF),
            np.zeros(n, dtype=np.intc),
            primal_tol=1e-12,
        )
        if flag != 1:  # not expected for a strictly convex, checked QP with a non-empty box
            raise SolverFailure(
                f"DAQP failed on the limited solve (exit flag {flag}: "
                f"{_DAQP_FLAGS.get(flag, 'unknown')}) with max |y*| = {np.max(np.abs(y)):.3g}, "
                f"box [{np.min(lo):.3g}, {np.max(hi):.3g}], h = {h:g} s"
            )
        tol = 1e-9 * (1.0 + np.abs(x))
        active = (x >= hi - tol) | (x <= lo + tol)
        x = np.asarray(x, dtype=float)
        if ahead and self._cleared:
            self._predict(q, qdot, x, h)
        return x, lam, active


def _check_qp(
    y: np.ndarray,
    jac: np.ndarray,
    hessian: np.ndarray,
    linear: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    h: float,
) -> None:
    """Refuse a QP that DAQP cannot solve reliably, with what is wrong.

    Raises:
        SolverFailure: ``J``, the cost or the bounds are not finite (nan bounds; an
            overflow of ``J^T J`` or ``H y*``), or the law's finite command ``y*`` is beyond
            :data:`RUNAWAY` times the box.
    """
    big = float(np.max(np.abs(y)))
    if not (np.all(np.isfinite(hessian)) and np.all(np.isfinite(linear))):
        raise SolverFailure(
            f"limited solve: non-finite QP cost (max |y*| = {big:.3g}, max |J| = "
            f"{float(np.max(np.abs(jac))):.3g}): the law's command or the Jacobian overflowed"
        )
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise SolverFailure(f"limited solve: nan joint bounds at h = {h:g} s (a non-finite state)")
    finite = np.concatenate([lo[np.isfinite(lo)], hi[np.isfinite(hi)]])
    box = float(np.max(np.abs(finite))) if finite.size else math.inf
    if big > RUNAWAY * max(1.0, box if math.isfinite(box) else 1.0):
        raise SolverFailure(
            f"limited solve: the law's command (max |y*| = {big:.3g}) is more than {RUNAWAY:g} "
            f"times the joint box or 1 (max |bound| = {box:.3g}, h = {h:g} s): its gains or "
            "states ran away"
        )


def stopping_speed(distance: np.ndarray, accel: np.ndarray, h: float) -> np.ndarray:
    """Largest next velocity from which a joint stops within ``distance`` [rad/s or m/s].

    The positive root of ``w^2 + 2 a h w - 2 a d = 0`` (see the module docstring), as
    ``2 d / (h + sqrt(h^2 + 2 d / a))``; ``d / h`` (back inside in one step) when ``d < 0``,
    ``inf`` for an unbounded joint. A plain function on arrays: the compiled multi-task
    step runs it compiled by numba.
    """
    inside = np.maximum(distance, 0.0)
    root = 2.0 * inside / (h + np.sqrt(h * h + 2.0 * inside / accel))
    out = np.where(distance >= 0.0, root, distance / h)
    return np.where(distance == math.inf, math.inf, out)

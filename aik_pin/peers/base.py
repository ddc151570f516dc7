"""What a peer law is given each tick, and how it turns into a target pose.

A peer is another library's differential IK run as a first-order law of aik_pin: every
tick the loop hands it the measured joint configuration ``q``, the measured task error
``e = x_d - x`` [m, rad], the desired task velocity ``xdot_d`` [m/s, rad/s], the period
``dt`` [s] and, under a Jacobian uncertainty, the controller's task Jacobian; the peer
returns the joint velocity ``v`` [rad/s] that the loop integrates.

The peer's own kinematics run on the controller's model copy (the same wrong model as the
other laws). Its target is that model's frame pose at ``q`` shifted by the measured error,
so that the peer's own error equals aik_pin's: what a user with an external measurement of
the tool would set. With ``feedforward = "target-lead"`` (the default) the target is also
led by ``xdot_d / K``, so that the peer's step ``alpha e / dt`` with task gain
``alpha = K dt`` is ``K e + xdot_d``, CLIK's command, where no limit binds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..controllers.base import Controller
from ..controllers.law import LawDescription, Term
from ..errors import InvalidGain, InvalidInput, SolverFailure
from ..model.arm import Arm

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def shifted_target(
    placement: pin.SE3, rows: tuple[int, ...], shift: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The target pose ``(R, p)``: ``placement`` moved by ``shift`` on the task's rows.

    Rows 0-2 move the position by ``shift`` [m]; rows 3-5 turn the orientation by the
    world-frame rotation vector of those rows [rad], ``R = exp(w) R_model``.
    """
    lin, ang = np.zeros(3), np.zeros(3)
    for value, row in zip(shift, rows, strict=True):
        (lin if row < 3 else ang)[row % 3] = value
    rotation = pin.exp3(ang) @ placement.rotation
    return rotation, placement.translation + lin


def axis_costs(rows: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Position and orientation costs [1/m, 1/rad]: 1 on the task's rows, 0 elsewhere."""
    cost = np.zeros(6)
    cost[list(rows)] = 1.0
    return cost[:3], cost[3:]


def local_offset(rotation: np.ndarray, rows: tuple[int, ...], offset: np.ndarray) -> np.ndarray:
    """A Jacobian offset on the task's rows (world-aligned, shape (m, nv)) in the frame's
    local coordinates, shape (6, nv): what a peer adds to its own body Jacobian."""
    full = np.zeros((6, offset.shape[1]))
    full[list(rows)] = offset
    full[:3] = rotation.T @ full[:3]
    full[3:] = rotation.T @ full[3:]
    return full


class PeerLaw(Controller):
    """Base of the peer laws: a first-order law whose joint velocity another library solves.

    Its description is CLIK's (``qdot = J^# (xdot_d + K e)``), so that tuning, analysis and
    the sweep treat it as a velocity law of bandwidth ``K``; the command the loop
    integrates is the peer's own (:meth:`velocity`).

    Args:
        K: Task gain [1/s] (one value: the peer's task gain is a scalar ``alpha = K dt``).
        feedforward: ``"target-lead"`` leads the target by ``xdot_d / K``; ``"none"`` gives
            the peer the error only.
        qp_damping: The peer's Tikhonov damping of its QP (its ``solve_ik`` default, 1e-12).
        solver: The QP solver the peer asks qpsolvers for.
        **kwargs: ``inverse`` and ``posture_gain`` of :class:`Controller` (unused: the peer
            solves on its own).
    """

    #: The loop hands the joint command to :meth:`velocity` (read by ``ClosedLoop``).
    peer = True
    gain_names = ("K",)
    option_values = {"feedforward": ("target-lead", "none")}
    #: The extra that installs the peer.
    extra = "peers"
    #: Set by each peer's :meth:`_open`: its module (with ``solve_ik``), that module's
    #: error class and the peer's frame task.
    _peer: Any
    _peer_error: type[Exception]
    _task: Any

    def __init__(
        self,
        K: ArrayLike,  # noqa: N803
        *,
        feedforward: str = "target-lead",
        qp_damping: float = 1e-12,
        solver: str = "daqp",
        **kwargs: Any,
    ):
        super().__init__(**kwargs)
        try:
            gain = np.asarray(K, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InvalidGain(f"{self.law}: expected one task gain K [1/s], got {K!r}") from None
        if gain.size < 1 or not np.all(gain == gain[0]):
            raise InvalidGain(f"{self.law}: expected one task gain K [1/s], got {K!r}")
        self.set_gains(K=float(gain[0]))
        self.task_rate = float(gain[0])  # K [1/s]
        self.feedforward = self.check_option("feedforward", feedforward)
        if not (isinstance(qp_damping, (int, float)) and qp_damping >= 0.0):
            raise InvalidGain(f"{self.law}: expected qp_damping >= 0, got {qp_damping!r}")
        self.qp_damping = float(qp_damping)
        self.solver = str(solver)
        self.arm: Arm | None = None

    def describe(self, gains: dict[str, np.ndarray]) -> LawDescription:
        return LawDescription(order=1, dim=gains["K"].size, command=(Term("e", gains["K"]),))

    @classmethod
    def matched_gains(cls, bandwidth: float) -> dict[str, float]:
        """``edot = -K e`` where no limit binds: ``K = omega`` [1/s]."""
        return {"K": bandwidth}

    def options(self) -> dict[str, Any]:
        return {**super().options(), "qp_damping": self.qp_damping, "solver": self.solver}

    # ------------------------------------------------------------------ the peer
    def attach(self, model_arm: Arm) -> None:
        """Build the peer on the controller's model copy (called when a loop is built)."""
        self.arm = model_arm
        self._data = model_arm.model.createData()
        self._open(model_arm)

    def _open(self, model_arm: Arm) -> None:
        """The peer's own set-up on ``model_arm`` (its configuration, task, limits)."""
        raise NotImplementedError

    def task_gain(self, dt: float) -> float:
        """The peer's task gain ``alpha = K dt`` [-] for a period ``dt`` [s].

        Raises:
            InvalidInput: No period (``dt = 0``: a Tracker without ``period`` at its first
                tick), or ``K dt > 1`` (the peer's gain must lie in [0, 1]).
        """
        if not dt > 0.0:
            raise InvalidInput(
                f"the {self.law} law needs a fixed period: use track() or Tracker(period=...)"
            )
        alpha = self.task_rate * dt
        if alpha > 1.0:
            raise InvalidGain(f"{self.law}: K dt = {alpha:g} > 1; lower K or the period dt")
        return alpha

    def target(self, q: np.ndarray, error: np.ndarray, xdot_d: np.ndarray) -> pin.SE3:
        """The target pose: the model copy's frame at ``q`` moved by the measured error
        (and the lead ``xdot_d / K`` with ``feedforward = "target-lead"``)."""
        arm = self._ready()
        shift = np.array(error, dtype=float)
        if self.feedforward == "target-lead":
            shift += np.asarray(xdot_d) / self.task_rate
        pin.framesForwardKinematics(arm.model, self._data, q)
        placement = self._data.oMf[arm.frame_id]
        rotation, translation = shifted_target(placement, arm.task.rows, shift)
        return pin.SE3(rotation, translation)

    def jacobian_offset(self, q: np.ndarray, jacobian: np.ndarray | None) -> np.ndarray | None:
        """The controller's task Jacobian minus the model copy's own, in the frame's local
        coordinates (shape (6, nv)), or ``None`` when the two agree exactly."""
        if jacobian is None:
            return None
        arm = self._ready()
        pin.computeJointJacobians(arm.model, self._data, q)
        pin.updateFramePlacements(arm.model, self._data)
        own = pin.getFrameJacobian(arm.model, self._data, arm.frame_id, _LWA).reshape(6, -1)
        offset = np.asarray(jacobian) - own[list(arm.task.rows)]
        if not np.any(offset):
            return None
        rotation = self._data.oMf[arm.frame_id].rotation
        return local_offset(rotation, arm.task.rows, offset)

    def velocity(
        self,
        q: np.ndarray,
        error: np.ndarray,
        xdot_d: np.ndarray,
        dt: float,
        jacobian: np.ndarray | None = None,
    ) -> np.ndarray:
        """The peer's joint velocity [rad/s or m/s], shape (nv,): its ``solve_ik`` on one
        frame task of gain ``alpha = K dt`` towards :meth:`target`.

        Args:
            q: Measured configuration, shape (nq,).
            error: Measured task error ``x_d - x``, shape (m,).
            xdot_d: Desired task velocity, shape (m,).
            dt: Period [s] the velocity is held.
            jacobian: The controller's task Jacobian (world-aligned, shape (m, nv)) under
                an uncertainty; the peer adds its difference from the model's own.

        Raises:
            SolverFailure: The peer's QP has no solution.
        """
        peer, task = self._peer, self._task
        task.gain = self.task_gain(dt)
        task.set_target(self._peer_target(self.target(q, error, xdot_d)))
        configuration = self._configuration(q, self.jacobian_offset(q, jacobian))
        try:
            v = peer.solve_ik(
                configuration, [task], dt, solver=self.solver, damping=self.qp_damping
            )
        except (self._peer_error, ValueError) as exc:
            message = f"{self.law} could not solve its step: {exc}".splitlines()[0]
            raise SolverFailure(message) from None
        return self._joint_velocity(np.asarray(v))

    def _peer_target(self, target: pin.SE3) -> Any:
        """The target pose as the peer's frame task takes it (pink: a ``pin.SE3``)."""
        return target

    def _configuration(self, q: np.ndarray, offset: np.ndarray | None) -> Any:
        """The peer's configuration of the model copy at ``q``, whose frame Jacobian
        carries ``offset`` (local, shape (6, nv)) when there is one."""
        raise NotImplementedError

    def _joint_velocity(self, v: np.ndarray) -> np.ndarray:
        """aik_pin's joint velocity, shape (nv,), of the peer's velocity ``v``."""
        return v

    def _ready(self) -> Arm:
        if self.arm is None:
            raise InvalidInput(f"the {self.law} law is not attached to an arm yet")
        return self.arm


def offset_configuration(base: type) -> type:
    """A subclass of a peer's configuration class ``base`` whose frame Jacobian carries an
    offset (attribute ``offset``, local coordinates, shape (6, nv))."""

    class OffsetConfiguration(base):  # type: ignore[misc, valid-type]
        offset: np.ndarray

        def get_frame_jacobian(self, *frame: Any) -> np.ndarray:
            return super().get_frame_jacobian(*frame) + self.offset  # type: ignore[no-any-return]

    return OffsetConfiguration

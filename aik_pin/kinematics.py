"""``Snapshot``: the kinematics of one ``(q, v)``, from one Pinocchio pass per model.

Tasks (:mod:`aik_pin.tasks`) and limits (:mod:`aik_pin.limits`) read everything they need
from a snapshot: the configuration ``q`` [nq], the velocity ``v`` [nv], and per frame its
placement, ``LOCAL_WORLD_ALIGNED`` Jacobian ``J`` (origin at the frame, world axes) and
drift ``Jdot v``, so that the frame's classical acceleration is ``J qddot + Jdot v``
[m/s^2, rad/s^2]. :meth:`Snapshot.update` runs ``computeJointJacobiansTimeVariation`` once;
each frame's quantities are then read from ``data`` without recomputation, once per update
(cached by frame id), and the centre of mass on first request.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .checks import joint_vector
from .errors import UnknownName, names_list

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class FrameState:
    """One frame at one ``(q, v)``.

    Attributes:
        placement: World placement ``oMf``.
        jacobian: ``J`` in ``LOCAL_WORLD_ALIGNED``, rows ``[v_x, v_y, v_z, w_x, w_y, w_z]``,
            shape (6, nv).
        drift: ``Jdot v`` [m/s^2, rad/s^2], shape (6,).
        twist: ``J v`` [m/s, rad/s], shape (6,).
        jdot: ``Jdot`` in ``LOCAL_WORLD_ALIGNED``, shape (6, nv).
    """

    placement: pin.SE3
    jacobian: np.ndarray
    drift: np.ndarray
    twist: np.ndarray
    jdot: np.ndarray


@dataclass(frozen=True)
class ComState:
    """The centre of mass at one ``(q, v)``: position [m], ``J_com`` (3, nv), ``Jdot v``
    [m/s^2] and velocity [m/s]."""

    position: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    velocity: np.ndarray


class Snapshot:
    """The kinematics of a model at one ``(q, v)``.

    Args:
        model: The Pinocchio model (the plant's, or the controller's own copy).
        data: Its data; a new one by default.

    Attributes:
        q: Configuration of the last :meth:`update`, shape (nq,).
        v: Velocity of the last :meth:`update`, shape (nv,).
    """

    def __init__(self, model: pin.Model, data: pin.Data | None = None):
        self.model = model
        self.data = data if data is not None else model.createData()
        self.q = np.asarray(pin.neutral(model), dtype=float)
        self.v = np.zeros(model.nv)
        self._frames: dict[int, FrameState] = {}
        self._com: ComState | None = None
        self._com_data: pin.Data | None = None
        #: True once :meth:`update` has run.
        self.updated = False

    @property
    def nq(self) -> int:
        """Size of ``q``."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of ``v`` (degrees of freedom)."""
        return int(self.model.nv)

    def update(self, q: np.ndarray, v: np.ndarray, *, check: bool = True) -> Snapshot:
        """One kinematics pass at ``(q, v)``; forgets the frames read before. Returns self.

        Args:
            q, v: Configuration (nq,) and velocity (nv,); kept as given (not copied).
            check: Refuse a wrong shape or a non-finite value (the loops, which check
                their states themselves, pass False).

        Raises:
            InvalidInput: ``q`` or ``v`` of the wrong shape or not finite.
        """
        if check:
            q = joint_vector(q, self.nq, "q")
            v = joint_vector(v, self.nv, "v")
        self.q, self.v = q, v
        self.updated = True
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, v)
        self._frames.clear()
        self._com = None
        return self

    def frame_id(self, name: str) -> int:
        """The id of frame ``name``.

        Raises:
            UnknownName: The model has no such frame (the message lists some that exist).
        """
        if not isinstance(name, str) or not self.model.existFrame(name):
            frames = [f.name for f in self.model.frames]
            raise UnknownName(f"frame {name!r} not in model; frames: {names_list(frames)}")
        return int(self.model.getFrameId(name))

    def frame(self, frame_id: int | str) -> FrameState:
        """Placement, ``J``, ``Jdot v`` and twist of a frame (by id or name) at the last
        update.

        Raises:
            UnknownName: No such frame.
        """
        if isinstance(frame_id, str):
            frame_id = self.frame_id(frame_id)
        elif (
            isinstance(frame_id, bool)
            or not isinstance(frame_id, (int, np.integer))
            or not (0 <= frame_id < self.model.nframes)
        ):
            raise UnknownName(
                f"expected a frame name or an id below {self.model.nframes}, got {frame_id!r}"
            )
        found = self._frames.get(frame_id)
        if found is not None:
            return found
        model, data, nv = self.model, self.data, self.nv
        placement = pin.updateFramePlacement(model, data, frame_id).copy()
        jac = pin.getFrameJacobian(model, data, frame_id, _LWA).reshape(6, nv)
        jdot = pin.getFrameJacobianTimeVariation(model, data, frame_id, _LWA).reshape(6, nv)
        state = FrameState(placement, jac, jdot @ self.v, jac @ self.v, jdot)
        self._frames[frame_id] = state
        return state

    def frame_arrays(self, frame_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The frame's placement as a 4x4 matrix, ``J`` and ``Jdot`` (6, nv), straight from
        Pinocchio (no copies, not cached): what the compiled step reads."""
        model, data = self.model, self.data
        placement = pin.updateFramePlacement(model, data, frame_id).homogeneous
        jac = pin.getFrameJacobian(model, data, frame_id, _LWA)
        jdot = pin.getFrameJacobianTimeVariation(model, data, frame_id, _LWA)
        return placement, jac, jdot

    def com(self) -> ComState:
        """Centre of mass, its Jacobian, drift and velocity at the last update.

        ``centerOfMass(q, v, 0)`` gives the acceleration at ``qddot = 0``, which is the drift.
        It runs on a second ``Data``, so that the frames' quantities stay those of the pass.
        """
        if self._com is None:
            if self._com_data is None:
                self._com_data = self.model.createData()
            model, data, q, v = self.model, self._com_data, self.q, self.v
            pin.centerOfMass(model, data, q, v, np.zeros(self.nv))
            position, velocity = data.com[0].copy(), data.vcom[0].copy()
            drift = data.acom[0].copy()
            jac = pin.jacobianCenterOfMass(model, data, q).reshape(3, self.nv).copy()
            self._com = ComState(position, jac, drift, velocity)
        return self._com

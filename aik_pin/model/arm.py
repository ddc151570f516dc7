"""``Arm``: a Pinocchio model, its end-effector frame and a task map.

An arm is the unit the rest of aik_pin works on. The plant and the controller each hold
their own :class:`Arm`; the controller's copy is the one uncertainty perturbs, so copies
share nothing mutable with the original.

All Jacobians here are frame Jacobians in ``pin.LOCAL_WORLD_ALIGNED`` (origin at the
end-effector frame, axes of the world), restricted to the task's rows.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..checks import joint_vector
from ..errors import InvalidURDF, UnknownName, names_list
from .tasks import Task, get_task

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Pinocchio joint models aik_pin accepts in a chain (1-DoF joints only).
SUPPORTED_JOINTS = (
    "JointModelRX",
    "JointModelRY",
    "JointModelRZ",
    "JointModelRevoluteUnaligned",
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
    "JointModelPX",
    "JointModelPY",
    "JointModelPZ",
    "JointModelPrismaticUnaligned",
)

#: Pinocchio joint models of a prismatic joint (their travel adds to the reach).
PRISMATIC_JOINTS = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")

#: Root joints an arm may have as its first joint only: Pinocchio model -> ``Arm.root``.
#: A planar root stores ``(x, y, cos, sin)`` for 3 velocities ``(vx, vy, wz)`` in its own
#: frame; a free-flyer stores ``(xyz, quaternion xyzw)`` for 6 (linear, then angular).
ROOT_JOINTS = {"JointModelPlanar": "planar", "JointModelFreeFlyer": "free-flyer"}


@dataclass
class Arm:
    """A serial arm: model, data, end-effector frame and task.

    Attributes:
        model: Pinocchio kinematic model.
        frame: Name of the end-effector frame.
        task: Task-space map (see :mod:`aik_pin.model.tasks`).
        name: Human-readable name of the arm.
        visual_model: Visual geometry, or ``None`` when the URDF has none.
        collision_model: Collision geometry, or ``None``.
        source: Where the arm came from (a path, ``"<xml>"``, ``"builtin:three-link"``...).
        root: (property) ``"fixed"``, ``"planar"`` or ``"free-flyer"``: the joint that
            carries the arm's base, read from the model (see :data:`ROOT_JOINTS`).
        urdf: The URDF text the model was built from, or ``""`` (a physics plant such as
            :class:`aik_pin.plants.MuJoCoPlant` builds its own model from it).
    """

    model: pin.Model
    frame: str
    task: Task
    name: str = "arm"
    visual_model: pin.GeometryModel | None = None
    collision_model: pin.GeometryModel | None = None
    source: str = ""
    urdf: str = field(default="", repr=False)
    data: pin.Data = field(init=False, repr=False)
    frame_id: int = field(init=False)

    def __post_init__(self) -> None:
        self.task = get_task(self.task)
        if not self.model.existFrame(self.frame):
            frames = [f.name for f in self.model.frames]
            raise UnknownName(f"frame {self.frame!r} not in model; frames: {names_list(frames)}")
        self.frame_id = int(self.model.getFrameId(self.frame))
        for joint_id in range(1, self.model.njoints):
            kind = self.model.joints[joint_id].shortname()
            if kind in ROOT_JOINTS:
                if joint_id == 1:
                    continue
                raise InvalidURDF(
                    f"joint {self.model.names[joint_id]!r} is a {kind}; aik_pin accepts a "
                    "planar or free-flyer joint only as the root (the first joint)"
                )
            if kind not in SUPPORTED_JOINTS:
                raise InvalidURDF(
                    f"joint {self.model.names[joint_id]!r} is a {kind}; aik_pin arms are chains "
                    "of 1-DoF revolute, continuous or prismatic joints"
                )
        self.data = self.model.createData()

    def __repr__(self) -> str:
        """One line: name, joints, root, frame, task and reach."""
        root = "" if self.root == "fixed" else f", {self.root} root"
        return (
            f"Arm({self.name!r}, {self.nv} joints{root}, frame {self.frame!r}, "
            f"task {self.task.name!r} ({', '.join(self.task.axes)}), reach {self.reach():.3g} m)"
        )

    # ----------------------------------------------------------------- sizes and names
    @property
    def nq(self) -> int:
        """Size of the configuration vector (continuous joints use 2 entries)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of joint velocities (degrees of freedom)."""
        return int(self.model.nv)

    @property
    def root(self) -> str:
        """``"fixed"``, ``"planar"`` or ``"free-flyer"``: the base's joint to the world."""
        if self.model.njoints < 2:
            return "fixed"
        return ROOT_JOINTS.get(self.model.joints[1].shortname(), "fixed")

    @property
    def root_nv(self) -> int:
        """Degrees of freedom of the root joint: 0 (fixed), 3 (planar) or 6 (free-flyer)."""
        return 0 if self.root == "fixed" else int(self.model.joints[1].nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints, in chain order."""
        return tuple(self.model.names[1:])

    def neutral(self) -> np.ndarray:
        """Neutral configuration, shape (nq,)."""
        return np.asarray(pin.neutral(self.model))

    def copy(self) -> Arm:
        """Deep copy: model, data and geometry are new objects."""
        return Arm(
            model=self.model.copy(),
            frame=self.frame,
            task=self.task,
            name=self.name,
            visual_model=None if self.visual_model is None else self.visual_model.copy(),
            collision_model=None if self.collision_model is None else self.collision_model.copy(),
            source=self.source,
            urdf=self.urdf,
        )

    def check_configuration(self, q: ArrayLike, what: str = "q") -> np.ndarray:
        """Return ``q`` as a float array of shape (nq,), or raise :class:`InvalidInput`."""
        return joint_vector(q, self.nq, what)

    def check_velocity(self, v: ArrayLike, what: str = "qdot") -> np.ndarray:
        """Return ``v`` as a float array of shape (nv,), or raise :class:`InvalidInput`."""
        return joint_vector(v, self.nv, what)

    # ----------------------------------------------------------------- kinematics
    def kinematics(
        self, q: np.ndarray, v: np.ndarray, phi_previous: float | None = None
    ) -> FrameKinematics:
        """Everything a law reads about the frame, from one Pinocchio pass.

        ``computeJointJacobiansTimeVariation`` computes the joint placements, velocities,
        Jacobians and their time variation together; the frame's pose, twist, ``J`` and
        ``Jdot v`` are then read from ``data`` without recomputation.
        """
        q, v = self.check_configuration(q), self.check_velocity(v)
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, v)
        oMf = pin.updateFramePlacement(self.model, self.data, self.frame_id)
        rows, nv = list(self.task.rows), self.nv
        twist = pin.getFrameVelocity(self.model, self.data, self.frame_id, _LWA).vector
        jac = pin.getFrameJacobian(self.model, self.data, self.frame_id, _LWA).reshape(6, nv)
        jdot = pin.getFrameJacobianTimeVariation(self.model, self.data, self.frame_id, _LWA)
        return FrameKinematics(
            x=self.task.pose(oMf, phi_previous),
            xdot=twist[rows],
            jacobian=jac[rows],
            drift=jdot.reshape(6, nv)[rows] @ v,
            placement=oMf.copy(),
        )

    def placement(self, q: np.ndarray) -> pin.SE3:
        """World placement ``oMf`` of the end-effector frame at ``q``."""
        pin.forwardKinematics(self.model, self.data, self.check_configuration(q))
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).copy()

    def task_pose(self, q: np.ndarray, phi_previous: float | None = None) -> np.ndarray:
        """Task coordinates ``x_e = h(q)`` (paper eq. 2), shape (m,)."""
        return self.task.pose(self.placement(q), phi_previous)

    def task_state(
        self, q: np.ndarray, v: np.ndarray, phi_previous: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Task pose and velocity ``(x_e, xdot_e = J v)`` in one kinematics pass.

        The velocity is the frame twist in ``LOCAL_WORLD_ALIGNED`` restricted to the task
        rows [m/s, rad/s]. Shapes (m,), (m,).
        """
        q, v = self.check_configuration(q), self.check_velocity(v)
        pin.forwardKinematics(self.model, self.data, q, v)
        oMf = pin.updateFramePlacement(self.model, self.data, self.frame_id)
        twist = pin.getFrameVelocity(self.model, self.data, self.frame_id, _LWA).vector
        return self.task.pose(oMf, phi_previous), twist[list(self.task.rows)]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian ``J(q)`` (rows of the ``LOCAL_WORLD_ALIGNED`` frame Jacobian).

        Returns:
            Shape (m, nv).
        """
        q = self.check_configuration(q)
        full = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)
        full = full.reshape(6, self.nv)  # a one-joint arm's 6x1 comes back as a 6-vector
        return full[list(self.task.rows)]

    def jacobian_and_drift(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task Jacobian and drift ``Jdot(q, v) v`` (paper eq. 5) in one kinematics pass.

        Uses Pinocchio's Jacobian time variation, so ``xddot = J qddot + Jdot v``.

        Returns:
            ``J`` of shape (m, nv) and ``Jdot v`` of shape (m,) [m/s^2, rad/s^2].
        """
        kin = self.kinematics(q, v)
        return kin.jacobian, kin.drift

    def integrate(self, q: np.ndarray, v_dt: np.ndarray) -> np.ndarray:
        """``q (+) v_dt`` on the configuration manifold (``pin.integrate``)."""
        return np.asarray(pin.integrate(self.model, q, v_dt))

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """Tangent vector ``q1 (-) q0``, shape (nv,)."""
        return np.asarray(pin.difference(self.model, q0, q1))

    def reach(self) -> float:
        """Upper bound on the distance from the first joint to the frame [m].

        The sum of the joint-to-joint and joint-to-frame distances along the chain,
        plus the travel of prismatic joints at their upper limits. For an arm on a planar
        or free-flyer root the first joint is the root, so this is the reach of the chain
        above the root (from the root's origin); the root's own travel is unbounded and
        not counted.
        """
        total = 0.0
        for joint_id in range(2, self.model.njoints):
            total += float(np.linalg.norm(self.model.jointPlacements[joint_id].translation))
        total += float(np.linalg.norm(self.model.frames[self.frame_id].placement.translation))
        for joint_id in range(1, self.model.njoints):
            if self.model.joints[joint_id].shortname() in PRISMATIC_JOINTS:
                idx = self.model.joints[joint_id].idx_q
                total += float(
                    max(
                        abs(self.model.upperPositionLimit[idx]),
                        abs(self.model.lowerPositionLimit[idx]),
                    )
                )
        return total


@dataclass(frozen=True)
class FrameKinematics:
    """The end-effector frame at one ``(q, v)``: :meth:`Arm.kinematics`.

    Attributes:
        x: Task coordinates ``h(q)`` (eq. 2), shape (m,).
        xdot: Task velocity ``J v`` [m/s, rad/s], shape (m,).
        jacobian: Task Jacobian ``J`` (``LOCAL_WORLD_ALIGNED`` rows), shape (m, nv).
        drift: ``Jdot v`` (eq. 5) [m/s^2, rad/s^2], shape (m,).
        placement: World placement ``oMf`` of the frame.
    """

    x: np.ndarray
    xdot: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    placement: pin.SE3

"""``MuJoCoPlant``: the arm as a rigid-body system in MuJoCo, driven by joint torques.

The IK law runs at the control period ``dt`` (one :meth:`MuJoCoPlant.advance` per tick).
Inside a tick MuJoCo integrates at its own ``timestep`` (semi-implicit Euler, ``n =
ceil(dt / timestep)`` steps of ``dt / n``), and the joint controller
(:mod:`aik_pin.plants.joint_control`) computes new torques at every one of them. Its
reference (:mod:`aik_pin.plants.reference`) runs, in MuJoCo's own steps, from the state
measured at the tick to the state the kinematic plant would reach under ``command.qddot``
at the next tick, so with exact dynamics the two plants agree at every tick. Under a servo
that does not invert the inertia, a velocity-level law's reference starts from the
previous reference velocity instead, so that the servo is not asked to cancel a velocity
error within one period (:mod:`aik_pin.plants.reference`).

MuJoCo's model comes from the arm's own URDF (:mod:`aik_pin.plants.mujoco_urdf`: meshes
dropped, inertias kept), with contacts and joint limits off (the kinematic plant has
neither), gravity from the Pinocchio model, and the URDF's joint damping and friction
replaced by the plant's (``0`` by default; the nominal controller knows none).

Obstacles (``obstacles=``, :class:`aik_pin.Obstacle`) are put in MuJoCo's world
(:mod:`aik_pin.plants.mujoco_world`: static geoms, or mocap bodies moved along their
trajectories); they never push the arm (contacts stay off in the dynamics), but at the reset
and after every tick MuJoCo's collision detection counts the arm's contacts with them, the
independent check of aik_pin's collision report (:meth:`MuJoCoPlant.record`:
``obstacle_contacts``; under :func:`aik_pin.track` one count per sample of the run).

A tracker's plant-side kinematic uncertainty (``target="plant"``, e.g. longer links) edits
the copy of the arm through which the tracker measures the end effector; MuJoCo's links
and inertias keep the URDF's geometry. The plant's own edits (payload, masses, joint
damping, friction) are its dynamic uncertainty.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from ..collision.obstacle import Obstacle
from ..errors import InvalidInput
from ..model.arm import Arm
from ..model.robots import random_configurations
from ..renames import renamed_keywords
from .edits import DynamicEdits
from .joint_control import JointController
from .joint_control import joint_controller as make_joint_controller
from .joint_map import JointMap
from .mujoco_urdf import import_mujoco, load_model, mujoco_urdf
from .mujoco_world import ObstacleContacts, world_model
from .reference import start_velocity, substep_reference

#: Default MuJoCo timestep [s] (the joint servo's rate, 4 kHz).
TIMESTEP = 2.5e-4
#: A joint torque beyond this [N m] means the closed loop has blown up.
_HUGE = 1e9
#: MuJoCo's bound on joint positions, velocities and accelerations (``mjMAXVAL``).
_MAXVAL = 1e10


class JointCommand(Protocol):
    """What the plant reads from a tick's command (:class:`aik_pin.Command`): ``qddot``,
    and ``order`` when present (2 if absent); ``qdot_ref`` is read for ``order == 1``."""

    @property
    def qddot(self) -> np.ndarray: ...

    @property
    def qdot_ref(self) -> np.ndarray: ...


@renamed_keywords(damping="joint_damping")
class MuJoCoPlant:
    """A MuJoCo arm under a joint-level controller, following the IK's commands.

    Args:
        joint_controller: ``"computed-torque"`` (default), ``"pd-feedforward"``, or a
            :class:`~aik_pin.plants.joint_control.JointController`.
        timestep: MuJoCo's integration step [s], at most the control period.
        joint_bandwidth: Joint servo bandwidth ``omega`` [rad/s] of a controller given by
            name.
        payload: End-effector payload [kg] (plant only; see :mod:`aik_pin.plants.edits`).
        mass_scale: Factor on the plant's link masses and inertias.
        joint_damping: Plant viscous joint damping [N m s/rad], one value or one per joint.
        friction: Plant Coulomb joint friction [N m], one value or one per joint.
        urdf: URDF text to build from; the arm's own (``Arm.urdf``) by default.
        obstacles: Obstacles in MuJoCo's world (spheres, boxes, capsules, cylinders),
            counted against, never pushing the arm.

    Raises:
        MissingExtra: The ``mujoco`` package is not installed.
        InvalidInput: An entry of ``obstacles`` is not an :class:`aik_pin.Obstacle`, or is
            a mesh.
    """

    engine = "mujoco"

    def __init__(
        self,
        joint_controller: str | JointController = "computed-torque",
        *,
        timestep: float = TIMESTEP,
        joint_bandwidth: float = 100.0,
        payload: float = 0.0,
        mass_scale: float = 1.0,
        joint_damping: float | tuple[float, ...] = 0.0,
        friction: float | tuple[float, ...] = 0.0,
        urdf: str | None = None,
        obstacles: Sequence[Obstacle] = (),
    ):
        self._mujoco = import_mujoco()
        self.obstacles = tuple(obstacles)
        for obs in self.obstacles:
            if not isinstance(obs, Obstacle):
                raise InvalidInput(f"expected aik_pin.Obstacle entries in obstacles=, got {obs!r}")
            if obs.shape == "mesh":
                raise InvalidInput("MuJoCo's world takes no mesh obstacle; use a primitive shape")
        if isinstance(timestep, bool) or not (
            isinstance(timestep, (int, float)) and math.isfinite(timestep) and timestep > 0
        ):
            raise InvalidInput(f"expected a MuJoCo timestep > 0 [s], got {timestep!r}")
        self.timestep = float(timestep)
        self.controller = make_joint_controller(joint_controller, joint_bandwidth)
        self.edits = DynamicEdits(
            payload=payload,
            mass_scale=mass_scale,
            joint_damping=joint_damping,
            friction=friction,
        )
        self.urdf = urdf
        self.model: Any = None
        self.data: Any = None
        self.meshes_dropped = 0
        self.control_period: float | None = None
        self.substeps = 0
        self._blown = False
        self._reference_velocity = np.zeros(0)
        self.warning: str | None = None
        self.contacts: ObstacleContacts | None = None
        self.time = 0.0
        #: Per tick (at the reset, then at the end of each period), MuJoCo's contacts between
        #: the arm's moving links and the obstacles.
        self.obstacle_contacts: list[int] = []

    # ----------------------------------------------------------------- the protocol
    def reset(self, arm: Arm, q: np.ndarray, qdot: np.ndarray) -> None:
        """Build MuJoCo's model for ``arm`` and start it at ``(q, qdot)``.

        Raises:
            InvalidDynamics: The URDF has a moving link without mass, or MuJoCo refuses it.
            InvalidInput: MuJoCo's kinematics differ from the arm's (``urdf=`` describes
                another arm), or the arm is on a planar or free-flyer root.
        """
        mj = self._mujoco
        if arm.root != "fixed":
            raise InvalidInput(
                f"the MuJoCo plant supports fixed-base arms only; arm {arm.name!r} is on a "
                f"{arm.root} root (use the kinematic plant)"
            )
        q = arm.check_configuration(q, "q")
        qdot = arm.check_velocity(qdot, "qdot")
        for what, values in (("q", q), ("qdot", qdot)):
            if np.any(np.abs(values) >= _MAXVAL):
                raise InvalidInput(
                    f"{what} = {values.tolist()}: MuJoCo simulates joint values below {_MAXVAL:g}"
                )
        text, self.meshes_dropped = mujoco_urdf(arm, self.edits, self.urdf)
        if self.obstacles:
            model = world_model(text, self.obstacles, arm.name)
        else:
            model = load_model(text, arm.name)
        model.opt.disableflags |= int(
            mj.mjtDisableBit.mjDSBL_CONTACT
            | mj.mjtDisableBit.mjDSBL_LIMIT
            | mj.mjtDisableBit.mjDSBL_AUTORESET
        )
        model.opt.gravity[:] = np.asarray(arm.model.gravity.linear)
        model.opt.integrator = int(mj.mjtIntegrator.mjINT_EULER)
        self.joints = joints = JointMap(arm, model, mj)
        model.dof_damping[joints.dofs] = self.edits.per_joint("joint_damping", arm.nv)
        model.dof_frictionloss[joints.dofs] = self.edits.per_joint("friction", arm.nv)
        self.model, self.data = model, mj.MjData(model)
        self.arm = arm
        self._check_kinematics(arm, q)
        self.data.qpos[joints.qpos] = joints.angles(q)
        self.data.qvel[joints.dofs] = qdot
        self.time, self.obstacle_contacts = 0.0, []
        self.contacts = ObstacleContacts(model, self.obstacles) if self.obstacles else None
        if self.contacts is not None:
            self.contacts.place(self.data, 0.0)
            self.obstacle_contacts.append(self.contacts.count(self.data.qpos, 0.0))
        mj.mj_forward(self.model, self.data)
        self.controller.bind(arm, q)
        self._reference_velocity = qdot.copy()  # where the last period's reference ended
        self.control_period = None
        self._blown, self.warning = False, None

    def advance(self, command: JointCommand, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Follow ``command`` for one control period ``dt`` [s]; return the measured state.

        Returns:
            ``(q, qdot)`` after the period, shapes (nq,), (nv,); non-finite once the state
            has blown up (MuJoCo's warning is then in :meth:`record`).
        """
        if self.model is None:
            raise InvalidInput("MuJoCoPlant.advance() before reset()")
        if not (math.isfinite(dt) and dt > 0.0):
            raise InvalidInput(f"expected a control period dt > 0 [s], got {dt!r}")
        mj, model, data, joints = self._mujoco, self.model, self.data, self.joints
        n = max(1, math.ceil(dt / self.timestep - 1e-9))
        h = dt / n
        model.opt.timestep = h
        self.control_period, self.substeps = float(dt), n
        order = getattr(command, "order", 2)
        measured = data.qvel[joints.dofs].copy()
        inverts = self.controller.inverts_inertia
        v0 = start_velocity(order, measured, self._reference_velocity, inverts)
        if order == 2:
            a = np.asarray(command.qddot, dtype=float)
            self._reference_velocity = v0 + dt * a
        else:  # the commanded velocity's own change, not the measured error's (reference.py)
            self._reference_velocity = np.array(command.qdot_ref, dtype=float)
            a = (self._reference_velocity - v0) / dt
        ref_theta, ref_v, ref_a = substep_reference(data.qpos[joints.qpos].copy(), v0, a, n, h)
        previous = mj.get_mju_user_warning()
        warnings: list[str] = []
        mj.set_mju_user_warning(warnings.append)  # MuJoCo's own blow-up check, for this call
        try:
            for i in range(n):
                theta, v = data.qpos[joints.qpos], data.qvel[joints.dofs]
                tau = self.controller.torque(
                    joints.configuration(theta),
                    v,
                    joints.configuration(ref_theta[i]),
                    ref_v[i],
                    ref_a[i],
                    ref_theta[i] - theta,
                )
                if not np.all(np.abs(tau) < _HUGE) or warnings:
                    self._blown = True  # stop before MuJoCo resets or logs
                    break
                data.qfrc_applied[joints.dofs] = tau
                mj.mj_step(model, data)
        finally:
            mj.set_mju_user_warning(previous)
        if warnings:
            self._blown, self.warning = True, warnings[0]
        self.time += float(dt)
        if self.contacts is not None:
            self.contacts.place(data, self.time)
            if not self._blown:
                self.obstacle_contacts.append(self.contacts.count(data.qpos, self.time))
        return self.state()

    def record(self) -> dict[str, Any]:
        """Engine, rates, joint controller and plant-side edits (JSON-able)."""
        mj = self._mujoco
        rate = None if self.control_period is None else self.control_period / self.substeps
        return {
            "engine": self.engine,
            "mujoco_version": str(mj.__version__),
            "integrator": "semi-implicit-euler",
            "timestep": self.timestep,
            "mujoco_timestep": rate,
            "control_period": self.control_period,
            "substeps": self.substeps,
            "joint_controller": self.controller.record(),
            "uncertainty": self.edits.record(),
            "meshes_dropped": self.meshes_dropped,
            "contacts": False,
            "joint_limits": False,
            "warning": self.warning,
            **self._obstacle_record(),
        }

    def _obstacle_record(self) -> dict[str, Any]:
        if not self.obstacles:
            return {}
        counts = self.obstacle_contacts
        return {
            "obstacles": len(self.obstacles),
            "obstacle_contacts": int(sum(counts)),
            "obstacle_contact_ticks": int(sum(1 for c in counts if c > 0)),
        }

    # ----------------------------------------------------------------- state
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(q, qdot)`` in Pinocchio's coordinates, shapes (nq,), (nv,)."""
        joints = self.joints
        if self._blown:
            return np.full(joints.nq, np.nan), np.full(joints.qpos.size, np.nan)
        theta = self.data.qpos[joints.qpos]
        return joints.configuration(theta), self.data.qvel[joints.dofs].copy()

    def mass_matrix(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's joint-space inertia ``M(q)`` and bias forces ``C(q, qdot) qdot + g(q)``.

        Computed by ``mj_fullM`` and ``qfrc_bias`` on a scratch state, in the arm's joint
        order: shapes (nv, nv), (nv,) [kg m^2, N m]. Used to check MuJoCo against Pinocchio.
        """
        mj, joints = self._mujoco, self.joints
        data = mj.MjData(self.model)
        data.qpos[joints.qpos] = joints.angles(q)
        data.qvel[joints.dofs] = qdot
        mj.mj_forward(self.model, data)
        full = np.zeros((self.model.nv, self.model.nv))
        mj.mj_fullM(self.model, data, full)
        return full[np.ix_(joints.dofs, joints.dofs)], data.qfrc_bias[joints.dofs].copy()

    def frame_position(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's position of the end-effector frame at ``q`` [m], shape (3,)."""
        mj, joints = self._mujoco, self.joints
        data = mj.MjData(self.model)
        data.qpos[joints.qpos] = joints.angles(q)
        mj.mj_kinematics(self.model, data)
        rotation = data.xmat[joints.ee_body].reshape(3, 3)
        return np.asarray(data.xpos[joints.ee_body] + rotation @ joints.ee_offset)

    def _check_kinematics(self, arm: Arm, q: np.ndarray) -> None:
        """MuJoCo and the arm must put the end effector at the same place."""
        tolerance = 1e-6 * max(1.0, arm.reach())
        for config in (q, *random_configurations(arm, 2, seed=7)):
            gap = float(
                np.linalg.norm(self.frame_position(config) - arm.placement(config).translation)
            )
            if gap > tolerance:
                raise InvalidInput(
                    f"MuJoCo's model of {arm.name!r} puts frame {arm.frame!r} {gap:.3g} m away "
                    "from the arm's: the URDF describes another arm"
                )

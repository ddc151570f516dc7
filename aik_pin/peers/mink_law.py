"""mink as a law of aik_pin: ``law = "mink"``.

mink works on MuJoCo models. :class:`MinkLaw` builds one from the arm's URDF
(:func:`~aik_pin.plants.mujoco_urdf.mujoco_urdf`, no plant edits) with a site
``aik_pin_frame`` at the end-effector frame; each tick it writes the controller's model copy
(every joint placement, and the frame's placement on its joint) into that MuJoCo model, so
mink sees the same wrong model as the other laws, and maps the joints by name.

What mink is given each tick: a ``mink.Configuration`` of that model at the measured ``q``;
one ``mink.FrameTask`` on the site with cost 1 on the task's axes and 0 on the others, task
gain ``alpha = K dt`` and no Levenberg-Marquardt damping, whose target is the model's frame
pose moved by the measured error (and the lead ``xdot_d / K``, :mod:`aik_pin.peers.base`);
``mink.solve_ik`` with its defaults: a ``ConfigurationLimit`` on the model's joint ranges,
damping 1e-12, ``safety_break=False``, the DAQP solver. Under a Jacobian offset the
configuration reports the offset Jacobian.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ..extras import require
from ..model.arm import Arm
from ..plants.edits import DynamicEdits
from ..plants.mujoco_urdf import load_model, mujoco_urdf
from .base import PeerLaw, axis_costs, offset_configuration

#: The site mink's frame task follows: the arm's end-effector frame.
SITE = "aik_pin_frame"


def import_mink() -> Any:
    """The ``mink`` module (which brings ``mujoco``), or :class:`~aik_pin.errors.MissingExtra`."""
    return require("mink", "peers", "the mink law")


def quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    """MuJoCo's ``(w, x, y, z)`` quaternion of a rotation matrix."""
    x, y, z, w = pin.Quaternion(rotation).coeffs()
    return np.array([w, x, y, z])


#: Compiled models with the site, by (URDF text, frame): each copy starts from one of them.
_COMPILED: dict[tuple[str, str], Any] = {}


def _compiled(arm: Arm) -> Any:
    """The MuJoCo model of ``arm``'s URDF with the site :data:`SITE` on the frame's body
    (compiled once per URDF text and frame in a process; callers copy it)."""
    import_mink()
    import mujoco  # installed with mink

    text, _ = mujoco_urdf(arm, DynamicEdits())
    frame = arm.model.frames[arm.frame_id]
    key = (text, frame.name)
    if key not in _COMPILED:
        base = load_model(text, arm.name)
        host = base.body(int(base.joint(arm.model.names[frame.parentJoint]).bodyid[0])).name
        spec = mujoco.MjSpec.from_string(text)
        spec.body(host).add_site(name=SITE)
        _COMPILED[key] = spec.compile()
    return _COMPILED[key]


class MuJoCoCopy:
    """A MuJoCo model of an arm that follows its Pinocchio model's placements.

    Attributes:
        model: The ``mujoco.MjModel`` (with the site :data:`SITE`).
        qpos: ``qpos`` index of each Pinocchio joint's coordinate, in the order of ``q``.
        dofs: Velocity index of each Pinocchio joint, in the order of ``v``.
    """

    def __init__(self, arm: Arm):
        pmodel = arm.model
        self.model = model = copy.deepcopy(_compiled(arm))
        self.bodies: list[int] = []
        qpos: list[int] = []
        dofs: list[int] = []
        for j in range(1, pmodel.njoints):
            name = pmodel.names[j]
            if pmodel.nqs[j] != 1 or pmodel.nvs[j] != 1:
                raise InvalidInput(f"the mink law maps 1-DoF joints only; {name!r} is not one")
            joint = model.joint(name)
            body = int(joint.bodyid[0])
            parent = int(pmodel.parents[j])
            above = int(model.body_parentid[body])
            if (parent and above != self.bodies[parent - 1]) or (not parent and above != 0):
                raise InvalidInput(
                    f"the MuJoCo model of {arm.name!r} nests joint {name!r} differently"
                )
            self.bodies.append(body)
            qpos.append(int(joint.qposadr[0]))
            dofs.append(int(joint.dofadr[0]))
        self.qpos, self.dofs = np.array(qpos), np.array(dofs)
        self.site = model.site(SITE).id
        model.site_sameframe[self.site] = 0  # its placement is written by follow()
        self.q = np.zeros(self.model.nq)

    def follow(self, pmodel: pin.Model, frame_id: int) -> None:
        """Write ``pmodel``'s joint placements and the frame's placement into the model."""
        model = self.model
        for j, body in enumerate(self.bodies, start=1):
            placement = pmodel.jointPlacements[j]
            model.body_pos[body] = placement.translation
            model.body_quat[body] = quaternion_wxyz(placement.rotation)
        frame = pmodel.frames[frame_id].placement
        model.site_pos[self.site] = frame.translation
        model.site_quat[self.site] = quaternion_wxyz(frame.rotation)

    def qpos_of(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's ``qpos`` of a Pinocchio configuration."""
        self.q[self.qpos] = q
        return self.q


class MinkLaw(PeerLaw):
    """mink's differential IK as a first-order law (see the module for what it is given)."""

    law = "mink"
    title = "mink"

    def _open(self, model_arm: Arm) -> None:
        mink = import_mink()
        self._peer, self._peer_error = mink, mink.exceptions.MinkError
        self.copy = MuJoCoCopy(model_arm)
        self.copy.follow(model_arm.model, model_arm.frame_id)
        position_cost, orientation_cost = axis_costs(model_arm.task.rows)
        self._task = mink.FrameTask(
            SITE, "site", position_cost=position_cost, orientation_cost=orientation_cost
        )
        self._configuration_plain = mink.Configuration(self.copy.model)
        self._offset_configuration = offset_configuration(mink.Configuration)(self.copy.model)

    def _peer_target(self, target: pin.SE3) -> Any:
        mink = self._peer
        return mink.SE3.from_rotation_and_translation(
            mink.SO3.from_matrix(target.rotation), target.translation
        )

    def _configuration(self, q: np.ndarray, offset: np.ndarray | None) -> Any:
        arm = self._ready()
        self.copy.follow(arm.model, arm.frame_id)
        configuration = self._configuration_plain if offset is None else self._offset_configuration
        if offset is not None:
            configuration.offset = offset
        configuration.update(self.copy.qpos_of(q))
        return configuration

    def _joint_velocity(self, v: np.ndarray) -> np.ndarray:
        return v[self.copy.dofs]

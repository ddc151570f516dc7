"""Where the arm's joints live in MuJoCo's model, and the two ways of writing a configuration.

MuJoCo orders its joints as it reads the URDF and writes one angle per hinge; Pinocchio
writes a continuous (unbounded) joint as ``(cos, sin)``. :class:`JointMap` matches the two
models joint by joint, by name, and converts configurations both ways; velocities are the
same numbers in both (one per degree of freedom), reordered.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidDynamics
from ..model.arm import Arm


class JointMap:
    """The arm's joints in a MuJoCo model.

    Attributes:
        qpos: MuJoCo ``qpos`` address of each of the arm's degrees of freedom, shape (nv,).
        dofs: MuJoCo ``qvel`` (dof) address of each, shape (nv,).
        ee_body: MuJoCo body that carries the end-effector frame.
        ee_offset: The frame's position in that body [m], shape (3,).

    Raises:
        InvalidDynamics: A joint of the arm is not in MuJoCo's model, or MuJoCo has others.
    """

    def __init__(self, arm: Arm, model: Any, mujoco: Any):
        if model.nv != arm.nv:
            raise InvalidDynamics(
                f"MuJoCo's model of {arm.name!r} has {model.nv} degrees of "
                f"freedom, the arm {arm.nv}"
            )
        qpos: list[int] = []
        dofs: list[int] = []
        simple: list[tuple[int, int]] = []
        cont: list[tuple[int, int]] = []
        for j in range(1, arm.model.njoints):
            name = arm.model.names[j]
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise InvalidDynamics(f"joint {name!r} of {arm.name!r} is not in MuJoCo's model")
            qpos.append(int(model.jnt_qposadr[jid]))
            dofs.append(int(model.jnt_dofadr[jid]))
            joint = arm.model.joints[j]
            (cont if joint.nq == 2 else simple).append((joint.idx_q, joint.idx_v))
        self.qpos, self.dofs = np.array(qpos, dtype=np.intp), np.array(dofs, dtype=np.intp)
        self._simple = np.array(simple, dtype=np.intp).reshape(-1, 2).T
        self._cont = np.array(cont, dtype=np.intp).reshape(-1, 2).T
        self.nq = arm.nq
        frame = arm.model.frames[arm.frame_id]
        parent = arm.model.names[frame.parentJoint]
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, parent)
        self.ee_body = int(model.jnt_bodyid[jid])
        self.ee_offset = np.asarray(frame.placement.translation).copy()

    def configuration(self, theta: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) from one angle per degree of freedom (nv,)."""
        q = np.empty(self.nq)
        q[self._simple[0]] = theta[self._simple[1]]
        q[self._cont[0]] = np.cos(theta[self._cont[1]])
        q[self._cont[0] + 1] = np.sin(theta[self._cont[1]])
        return q

    def angles(self, q: np.ndarray) -> np.ndarray:
        """One angle per degree of freedom (nv,) from a Pinocchio configuration (nq,)."""
        theta = np.empty(self.qpos.size)
        theta[self._simple[1]] = q[self._simple[0]]
        theta[self._cont[1]] = np.arctan2(q[self._cont[0] + 1], q[self._cont[0]])
        return theta

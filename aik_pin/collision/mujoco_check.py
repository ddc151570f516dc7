"""MuJoCo's own contact count along a run: the independent check of the collision report.

:func:`mujoco_contacts` builds MuJoCo's model of the arm from its URDF (as the MuJoCo
plant does, :func:`aik_pin.plants.mujoco_urdf.mujoco_urdf`: primitive collision shapes
only, meshes dropped) with every fixed obstacle added as a link on the root, puts each
sample's configuration in it and lets MuJoCo's collision detection count the contacts
between the arm and the obstacles (``mj_kinematics`` and ``mj_collision``, margin 0: a
contact is a penetration). The parent filter is off, so that the first link counts against
an obstacle fused into the base's body. Needs the ``[mujoco]`` extra.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ..model.arm import Arm
from ..plants.edits import DynamicEdits
from ..plants.joint_map import JointMap
from ..plants.mujoco_urdf import import_mujoco, load_model, mujoco_urdf
from .obstacle import Obstacle

_PREFIX = "aik_pin_obstacle_"


def _geometry(obs: Obstacle) -> ET.Element:
    geometry = ET.Element("geometry")
    s = obs.size
    if obs.shape == "sphere":
        ET.SubElement(geometry, "sphere", radius=repr(float(s[0])))
    elif obs.shape == "box":
        ET.SubElement(geometry, "box", size=" ".join(repr(float(x)) for x in s))
    elif obs.shape == "cylinder":
        ET.SubElement(geometry, "cylinder", radius=repr(float(s[0])), length=repr(float(s[1])))
    else:
        raise InvalidInput(f"the MuJoCo check takes spheres, boxes and cylinders, not {obs.shape}")
    return geometry


def with_obstacles(text: str, obstacles: Sequence[Obstacle]) -> str:
    """The URDF ``text`` with each obstacle a link fixed to the root link at its place."""
    root = ET.fromstring(text)
    children = {j.find("child").get("link") for j in root.findall("joint")}  # type: ignore[union-attr]
    base = next(
        link.get("name") for link in root.findall("link") if link.get("name") not in children
    )
    for k, obs in enumerate(obstacles):
        if obs.moving:
            raise InvalidInput("the MuJoCo check takes fixed obstacles only")
        name = f"{_PREFIX}{k}"
        link = ET.SubElement(root, "link", name=name)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "mass", value="1.0")
        ET.SubElement(
            inertial, "inertia", ixx="1e-3", iyy="1e-3", izz="1e-3", ixy="0", ixz="0", iyz="0"
        )
        collision = ET.SubElement(link, "collision")
        collision.append(_geometry(obs))
        rpy = pin.rpy.matrixToRpy(obs.rotation)
        joint = ET.SubElement(root, "joint", name=f"{name}_joint", type="fixed")
        ET.SubElement(joint, "parent", link=str(base))
        ET.SubElement(joint, "child", link=name)
        ET.SubElement(
            joint,
            "origin",
            xyz=" ".join(repr(float(x)) for x in obs.position),
            rpy=" ".join(repr(float(x)) for x in rpy),
        )
    return ET.tostring(root, encoding="unicode")


def mujoco_model(arm: Arm, obstacles: Sequence[Obstacle]) -> tuple[Any, np.ndarray, np.ndarray]:
    """MuJoCo's model of the arm with the obstacles (each a body of its own, the parent
    filter off), and per geom whether it is an obstacle's and whether it moves.

    Raises:
        MissingExtra: MuJoCo is not installed.
        InvalidInput: A moving obstacle, a capsule or a mesh.
    """
    mujoco = import_mujoco()
    text, _ = mujoco_urdf(arm, DynamicEdits())
    root = ET.fromstring(with_obstacles(text, obstacles))
    for compiler in root.iter("compiler"):
        compiler.set("fusestatic", "false")  # each obstacle stays a body of its own
    model = load_model(ET.tostring(root, encoding="unicode"), arm.name)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    body_name = [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g])) or ""
        for g in range(model.ngeom)
    ]
    is_obstacle = np.array([name.startswith(_PREFIX) for name in body_name], dtype=bool)
    # links that do not move (on the world's body, or fixed to it) are left out, as in the
    # collision scene
    moving = np.array(
        [model.body_weldid[model.geom_bodyid[g]] != 0 for g in range(model.ngeom)], dtype=bool
    )
    return model, is_obstacle, moving


def mujoco_contacts(arm: Arm, obstacles: Sequence[Obstacle], q: np.ndarray) -> np.ndarray:
    """Per sample of ``q`` (N, nq) the number of MuJoCo contacts between the arm's moving
    links and the obstacles, shape (N,).

    Raises:
        MissingExtra: MuJoCo is not installed.
        InvalidInput: A moving obstacle, a capsule or a mesh.
    """
    mujoco = import_mujoco()
    model, is_obstacle, moving = mujoco_model(arm, obstacles)
    data = mujoco.MjData(model)
    joints = JointMap(arm, model, mujoco)
    counts = np.zeros(len(q), dtype=int)
    for k in range(len(q)):
        data.qpos[joints.qpos] = joints.angles(np.asarray(q[k], dtype=float))
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        for c in data.contact[: data.ncon]:
            a, b = int(c.geom1), int(c.geom2)
            if (is_obstacle[a] and moving[b]) or (is_obstacle[b] and moving[a]):
                counts[k] += 1
    return counts

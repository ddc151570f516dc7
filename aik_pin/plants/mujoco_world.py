"""Obstacles in MuJoCo's world, and MuJoCo's own count of the arm's contacts with them.

:func:`world_model` compiles the prepared URDF (:func:`aik_pin.plants.mujoco_urdf.mujoco_urdf`)
through ``mujoco.MjSpec`` with every :class:`aik_pin.Obstacle` added under the world body:
a fixed obstacle as a static body (fused into the world's), a moving one as a mocap body
that :func:`place_obstacles` moves to the obstacle's centre at a time. Each obstacle is one
geom named ``aik_pin_obstacle_<k>``. Shapes map one to one (a sphere, a box by its half
edges, a capsule or cylinder by its radius and half length); a mesh obstacle is refused.

:func:`count_contacts` runs MuJoCo's collision detection (``mj_kinematics`` then
``mj_collision``, geom margins 0, so a contact is a penetration or a touch) on a state and
counts the contacts between an obstacle's geom and a geom of a moving link. The parent
filter is off for the count, so that the first link counts against the world's obstacles;
the model's own contact flag is lifted for the count only, so a plant's dynamics stay
contact-free.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..collision.obstacle import Obstacle
from ..errors import InvalidDynamics, InvalidInput
from .mujoco_urdf import import_mujoco

OBSTACLE_PREFIX = "aik_pin_obstacle_"


def _quaternion(mujoco: Any, rotation: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(9))
    return quat


def _geom_of(mujoco: Any, obs: Obstacle) -> tuple[Any, list[float]]:
    """MuJoCo's geom type and size for an obstacle."""
    s = [float(x) for x in obs.size]
    kinds = mujoco.mjtGeom
    if obs.shape == "sphere":
        return kinds.mjGEOM_SPHERE, [s[0], 0.0, 0.0]
    if obs.shape == "box":
        return kinds.mjGEOM_BOX, [0.5 * x for x in s]
    if obs.shape == "capsule":
        return kinds.mjGEOM_CAPSULE, [s[0], 0.5 * s[1], 0.0]
    if obs.shape == "cylinder":
        return kinds.mjGEOM_CYLINDER, [s[0], 0.5 * s[1], 0.0]
    raise InvalidInput(
        f"MuJoCo's world takes sphere, box, capsule and cylinder obstacles, not {obs.shape!r}"
    )


def world_model(
    text: str, obstacles: Sequence[Obstacle], arm_name: str, *, fuse_static: bool = True
) -> Any:
    """``mujoco.MjModel`` of the prepared URDF ``text`` with the obstacles in its world;
    ``fuse_static=False`` keeps every link on a fixed joint a body of its own (a tool frame
    that a body-level solver addresses by name), the geoms where they are.

    Raises:
        MissingExtra: MuJoCo is not installed.
        InvalidInput: A mesh obstacle.
        InvalidDynamics: MuJoCo refuses the model.
    """
    mujoco = import_mujoco()
    if not fuse_static:
        root = ET.fromstring(text)
        for compiler in root.iter("compiler"):
            compiler.set("fusestatic", "false")
        text = ET.tostring(root, encoding="unicode")
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as exc:
        first = (str(exc).strip().splitlines() or ["unknown error"])[0]
        raise InvalidDynamics(f"MuJoCo cannot load the URDF of {arm_name!r}: {first}") from None
    for k, obs in enumerate(obstacles):
        kind, size = _geom_of(mujoco, obs)
        centre = obs.state(0.0)[0] if obs.moving else obs.position
        body = spec.worldbody.add_body(
            name=f"{OBSTACLE_PREFIX}{k}_body",
            pos=[float(x) for x in centre],
            quat=_quaternion(mujoco, obs.rotation).tolist(),
            mocap=bool(obs.moving),
        )
        body.add_geom(name=f"{OBSTACLE_PREFIX}{k}", type=kind, size=size, margin=0.0, gap=0.0)
    try:
        return spec.compile()
    except ValueError as exc:
        first = (str(exc).strip().splitlines() or ["unknown error"])[0]
        raise InvalidDynamics(f"MuJoCo cannot build the world of {arm_name!r}: {first}") from None


class ObstacleContacts:
    """Which geoms of ``model`` are obstacles' and which move, and the contact count.

    Args:
        model: A model from :func:`world_model`.
        obstacles: The obstacles it was built with, in the same order.
    """

    def __init__(self, model: Any, obstacles: Sequence[Obstacle]):
        mujoco = self._mujoco = import_mujoco()
        self.model = model
        self.obstacles = tuple(obstacles)
        names = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(model.ngeom)
        ]
        self.is_obstacle = np.array([n.startswith(OBSTACLE_PREFIX) for n in names], dtype=bool)
        # links that do not move (on the world's body, or welded to it) are left out, as in
        # aik_pin's collision scene
        self.moving = np.array(
            [model.body_weldid[model.geom_bodyid[g]] != 0 for g in range(model.ngeom)],
            dtype=bool,
        )
        self._mocap = {
            k: int(model.body_mocapid[model.geom_bodyid[names.index(f"{OBSTACLE_PREFIX}{k}")]])
            for k, obs in enumerate(self.obstacles)
            if obs.moving
        }
        self._scratch = mujoco.MjData(model)

    def place(self, data: Any, t: float) -> None:
        """Move the moving obstacles' mocap bodies in ``data`` to their centres at ``t`` [s]."""
        for k, mocap in self._mocap.items():
            data.mocap_pos[mocap] = self.obstacles[k].state(float(t))[0]

    def count(self, qpos: np.ndarray, t: float) -> int:
        """MuJoCo's number of contacts between the obstacles and the moving links, with the
        joints at MuJoCo's ``qpos`` and the obstacles where they are at ``t`` [s]."""
        mujoco, model, data = self._mujoco, self.model, self._scratch
        data.qpos[:] = qpos
        self.place(data, t)
        flags = int(model.opt.disableflags)
        bits = mujoco.mjtDisableBit
        model.opt.disableflags = (
            flags & ~int(bits.mjDSBL_CONTACT) & ~int(bits.mjDSBL_CONSTRAINT)
        ) | int(bits.mjDSBL_FILTERPARENT)
        try:
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
        finally:
            model.opt.disableflags = flags
        count = 0
        for c in data.contact[: data.ncon]:
            a, b = int(c.geom1), int(c.geom2)
            if (self.is_obstacle[a] and self.moving[b]) or (self.is_obstacle[b] and self.moving[a]):
                count += 1
        return count

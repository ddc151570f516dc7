"""MuJoCo's own contact count along a run: the independent check of the collision report.

:func:`mujoco_contacts` replays a run's configurations in the MuJoCo world the MuJoCo plant
builds (:func:`aik_pin.plants.mujoco_world.world_model`: the arm from its URDF, primitive
collision shapes only, meshes dropped, every obstacle a geom under the world body, a moving
one a mocap body at its centre at each sample's time). Per sample, MuJoCo's collision
detection counts the contacts between an obstacle and a moving link (margin 0: a contact is
a penetration or a touch; :class:`aik_pin.plants.mujoco_world.ObstacleContacts`). What is
checked is the obstacle report only, on MuJoCo's copy of the collision shapes and MuJoCo's
narrow phase: the arm's self-contacts are not counted. Needs the ``[mujoco]`` extra.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InvalidInput
from ..model.arm import Arm
from ..plants.edits import DynamicEdits
from ..plants.joint_map import JointMap
from ..plants.mujoco_urdf import import_mujoco, mujoco_urdf
from ..plants.mujoco_world import ObstacleContacts, world_model
from .obstacle import Obstacle


def mujoco_model(
    arm: Arm, obstacles: Sequence[Obstacle], *, fuse_static: bool = True
) -> tuple[Any, ObstacleContacts]:
    """MuJoCo's model of the arm with the obstacles in its world, and its contact counter
    (``fuse_static``: :func:`~aik_pin.plants.mujoco_world.world_model`'s).

    Raises:
        MissingExtra: MuJoCo is not installed.
        InvalidInput: A mesh obstacle.
    """
    text, _ = mujoco_urdf(arm, DynamicEdits())
    model = world_model(text, obstacles, arm.name, fuse_static=fuse_static)
    return model, ObstacleContacts(model, obstacles)


def mujoco_contacts(
    arm: Arm,
    obstacles: Sequence[Obstacle],
    q: np.ndarray,
    t: np.ndarray | None = None,
) -> np.ndarray:
    """Per sample of ``q`` (N, nq) the number of MuJoCo contacts between the arm's moving
    links and the obstacles, shape (N,); ``t`` (N,) [s] places moving obstacles.

    Raises:
        MissingExtra: MuJoCo is not installed.
        InvalidInput: A mesh obstacle, or a moving obstacle without ``t``.
    """
    q = np.asarray(q, dtype=float)
    if t is None and any(obs.moving for obs in obstacles):
        raise InvalidInput("the MuJoCo check of a moving obstacle needs the samples' times t")
    times = np.zeros(len(q)) if t is None else np.asarray(t, dtype=float).reshape(-1)
    if times.size != len(q):
        raise InvalidInput(f"expected {len(q)} sample times, got {times.size}")
    model, contacts = mujoco_model(arm, obstacles)
    joints = JointMap(arm, model, import_mujoco())
    qpos = np.array(model.qpos0, dtype=float)
    counts = np.zeros(len(q), dtype=int)
    for k in range(len(q)):
        qpos[joints.qpos] = joints.angles(q[k])
        counts[k] = contacts.count(qpos, float(times[k]))
    return counts

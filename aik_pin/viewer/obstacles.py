"""Obstacles in the playback scene, and the arm's pairs near contact with them.

Scene tree (under ``/meshcat``)::

    aik/obstacles/<name>/shape/<k>    the obstacle, grey and translucent
    aik/obstacles/<name>/near/<k>     the same shape in red, shown while a link is near it
    aik/contacts/<slug>               red rod between a result's nearest pair's witness
                                      points, shown while that pair is near contact

A moving obstacle's node follows its trajectory in the animation. "Near contact" means an
arm's link within ``near`` [m] of the obstacle (aik_pin's distance,
:class:`aik_pin.collision.CollisionScene`, self pairs left out); hidden nodes are shrunk
to a point, as the joint-limit markers are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from ..collision.obstacle import Obstacle
from ..collision.scene import CollisionScene
from ..errors import InvalidInput
from ..model.arm import Arm
from . import shapes

#: Default distance [m] under which a link and an obstacle are drawn as near contact.
NEAR = 0.02
_HIDDEN = 1e-6


@dataclass(frozen=True)
class Closest:
    """Per displayed frame a result's nearest arm-obstacle pair.

    Attributes:
        distance: Signed distance [m], ``inf`` where no pair is within reach, shape (F,).
        obstacle: Index of the pair's obstacle (-1: none), shape (F,).
        point_a, point_b: The arm's and the obstacle's witness points [m], shape (F, 3).
    """

    distance: np.ndarray
    obstacle: np.ndarray
    point_a: np.ndarray
    point_b: np.ndarray


def check_obstacles(obstacles: Sequence[Obstacle] | Obstacle | None) -> list[Obstacle]:
    """The obstacles as a list, every one an :class:`aik_pin.Obstacle` with its own name.

    Raises:
        InvalidInput: An entry that is not an obstacle, or two with the same name.
    """
    if obstacles is None:
        return []
    items = [obstacles] if isinstance(obstacles, Obstacle) else list(obstacles)
    for k, obs in enumerate(items):
        if not isinstance(obs, Obstacle):
            raise InvalidInput(f"expected aik_pin.Obstacle objects, got {type(obs).__name__}")
        if not obs.name:
            obs.name = f"obstacle{k}"
    names = [obs.name for obs in items]
    if len(set(names)) != len(names):
        raise InvalidInput(f"expected obstacles with distinct names, got {names}")
    return items


def closest(
    arm: Arm,
    obstacles: list[Obstacle],
    q: np.ndarray,
    t: np.ndarray,
    reach: float,
) -> Closest:
    """The nearest arm-obstacle pair at each configuration ``q`` (F, nq) and time ``t``
    (F,) [s], among the pairs within ``reach`` [m]."""
    scene = CollisionScene(arm, obstacles, self_collision=False)
    data = scene.model.createData()
    n = len(q)
    out = Closest(np.full(n, np.inf), np.full(n, -1), np.zeros((n, 3)), np.zeros((n, 3)))
    for k in range(n):
        pin.forwardKinematics(scene.model, data, q[k])
        scene.place(data, float(t[k]))
        near = scene.near(reach)
        if not near:
            continue
        best = min(near, key=lambda p: p.distance)
        out.distance[k] = best.distance
        out.obstacle[k] = int(scene.pairs[best.pair][1]) - scene.n_arm
        out.point_a[k], out.point_b[k] = best.point_a, best.point_b
    return out


def draw(vis: meshcat.Visualizer, obstacles: list[Obstacle]) -> None:
    """Put every obstacle in the scene at its start, with its hidden red copy."""
    for obs in obstacles:
        node = vis[f"aik/obstacles/{obs.name}"]
        for k, (geometry, placement) in enumerate(shapes.obstacle_parts(obs)):
            node[f"shape/{k}"].set_object(
                geometry, mg.MeshLambertMaterial(color=shapes.OBSTACLE_COLOR, opacity=0.45)
            )
            node[f"shape/{k}"].set_transform(placement)
            node[f"near/{k}"].set_object(
                geometry, mg.MeshLambertMaterial(color=shapes.NEAR_COLOR, opacity=0.7)
            )
            node[f"near/{k}"].set_transform(placement)
        put(node["near"], hidden(), animated=False)
        node.set_transform(placement_at(obs, 0.0))


def draw_contact(vis: meshcat.Visualizer, slug: str, radius: float) -> None:
    """The red rod of one result's nearest pair (a unit cylinder along y, hidden)."""
    rod = vis[f"aik/contacts/{slug}"]
    rod.set_object(mg.Cylinder(1.0, radius), mg.MeshBasicMaterial(color=shapes.NEAR_COLOR))
    put(rod, hidden(), animated=False)


def placement_at(obs: Obstacle, t: float) -> np.ndarray:
    """The obstacle's 4 x 4 placement in the world at time ``t`` [s]."""
    T = np.eye(4)
    T[:3, :3] = obs.rotation
    T[:3, 3] = obs.state(float(t))[0]
    return T


def rod(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigid placement (4 x 4) and scale (3,) of a unit cylinder along y stretched from
    ``a`` to ``b`` [m]."""
    axis = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    length = float(np.linalg.norm(axis))
    T = np.eye(4)
    T[:3, 3] = 0.5 * (np.asarray(a) + np.asarray(b))
    if length < 1e-9:
        return T, np.full(3, _HIDDEN)
    y = axis / length
    ref = np.eye(3)[int(np.argmin(np.abs(y)))]
    x = np.cross(y, ref)
    x /= np.linalg.norm(x)
    T[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    return T, np.array([1.0, length, 1.0])


def hidden() -> tuple[np.ndarray, np.ndarray]:
    """Placement and scale that shrink a node to a point."""
    return np.eye(4), np.full(3, _HIDDEN)


def shown() -> tuple[np.ndarray, np.ndarray]:
    """Placement and scale of a node drawn as it is."""
    return np.eye(4), np.ones(3)


def put(node: Any, placement: tuple[np.ndarray, np.ndarray], animated: bool) -> None:
    """Set a node's rigid placement and scale, in an animation frame (meshcat animates the
    position and rotation of ``set_transform``, the scale only as its own property) or in
    the static scene."""
    T, scale = placement
    if animated:
        node.set_transform(T)
        node.set_property("scale", "vector3", [float(x) for x in scale])
    else:
        node.set_transform(T @ np.diag([*scale, 1.0]))

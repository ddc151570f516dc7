"""``CollisionScene``: the arm's collision objects, the obstacles, the pairs to check, and
their distances at one configuration.

The arm's objects are its URDF's ``<collision>`` elements (the arm's ``collision_model``,
a Pinocchio ``GeometryModel``); a mesh is replaced by its convex hull, so that coal's
GJK/EPA gives a signed distance (negative: penetration depth) and witness points. Pairs
are the self pairs of :mod:`aik_pin.collision.pairs` and every moving arm object against
every obstacle.

**Broad phase.** Every object has a bounding sphere (coal's local AABB centre and radius).
:meth:`CollisionScene.near` computes, for all pairs at once in numpy, the gap between the
spheres, a lower bound of the distance; only the pairs whose gap is below the cut-off go to
coal's narrow phase (about 10 us a pair), so the step's cost grows with the pairs that are
near, not with all pairs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ..model.arm import Arm
from .obstacle import Obstacle
from .pairs import TOUCH, default_srdf, disabled_pairs

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Proximity:
    """One pair at one configuration.

    Attributes:
        pair: Index of the pair in :attr:`CollisionScene.pairs`.
        distance: Signed distance [m] (negative: penetration).
        point_a, point_b: Witness points in the world [m], shape (3,).
        normal: Unit vector from ``a`` towards ``b`` (``d = n . (p_b - p_a)``), shape (3,).
    """

    pair: int
    distance: float
    point_a: np.ndarray
    point_b: np.ndarray
    normal: np.ndarray


class CollisionScene:
    """The arm's collision geometry with obstacles, and the pairs to check.

    Args:
        arm: The arm (its ``collision_model``; none: only its obstacles... and no pair).
        obstacles: :class:`~aik_pin.collision.Obstacle` objects.
        self_collision: Check the arm's links against each other.
        srdf: An SRDF whose ``disable_collisions`` pairs are left out; ``None`` reads
            example-robot-data's own for its arms, ``False`` none.

    Raises:
        InvalidInput: An obstacle that is not an :class:`Obstacle`, or an unreadable SRDF.
    """

    def __init__(
        self,
        arm: Arm,
        obstacles: Sequence[Obstacle] = (),
        *,
        self_collision: bool = True,
        srdf: str | os.PathLike[str] | bool | None = None,
    ):
        if not isinstance(arm, Arm):
            raise InvalidInput(f"expected an aik_pin Arm, got {type(arm).__name__}")
        obstacles = [obstacles] if isinstance(obstacles, Obstacle) else list(obstacles)
        for i, obs in enumerate(obstacles):
            if not isinstance(obs, Obstacle):
                raise InvalidInput(f"expected aik_pin Obstacle objects, got {type(obs).__name__}")
            if not obs.name:
                obs.name = f"obstacle{i}"
        self.model = arm.model
        self.obstacles = obstacles
        names, links, joints, geoms, placements = [], [], [], [], []
        gmodel = arm.collision_model
        for obj in [] if gmodel is None else gmodel.geometryObjects:
            geom = obj.geometry
            if isinstance(geom, coal.BVHModelBase):
                geom.buildConvexRepresentation(False)
                geom = geom.convex
            geom.computeLocalAABB()
            names.append(obj.name)
            links.append(arm.model.frames[obj.parentFrame].name)
            joints.append(int(obj.parentJoint))
            geoms.append(geom)
            placements.append(obj.placement.copy())
        self.n_arm = len(names)
        for obs in obstacles:
            names.append(obs.name)
            links.append(obs.name)
            joints.append(-1)
            geoms.append(obs.geometry)
            placements.append(pin.SE3(obs.rotation, np.zeros(3)))
        self.names, self.links, self.joints = names, links, np.array(joints, dtype=np.intp)
        self.geometries, self.placements = geoms, placements
        self.centers = np.array([np.asarray(g.aabb_center, dtype=float) for g in geoms]).reshape(
            -1, 3
        )
        self.radii = np.array([float(g.aabb_radius) for g in geoms])
        for k, obs in enumerate(obstacles):  # the obstacle's own bound (exact for primitives)
            if obs.shape != "mesh":
                self.centers[self.n_arm + k] = 0.0
                self.radii[self.n_arm + k] = obs.bounding_radius()
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        # Pinocchio places every object in C++ (updateGeometryPlacements); an obstacle hangs
        # on the world (joint 0) at its placement, rewritten when it moves
        self.geometry_model = pin.GeometryModel()
        for k in range(len(names)):
            placement = placements[k]
            if joints[k] < 0:
                obs = obstacles[k - self.n_arm]
                placement = pin.SE3(obs.rotation, obs.position)
            self.geometry_model.addGeometryObject(
                pin.GeometryObject(names[k], int(max(joints[k], 0)), placement, geoms[k])
            )
        self._moving_obstacles = [
            k for k in range(self.n_arm, len(names)) if obstacles[k - self.n_arm].moving
        ]
        # the bounding spheres' centres: in their joint's frame for the arm's objects, in
        # the world for the obstacles
        self._joint_of = np.maximum(self.joints[: self.n_arm], 0)
        self._center_in_joint = np.array(
            [placements[k].act(self.centers[k]) for k in range(self.n_arm)]
        ).reshape(-1, 3)
        self._world = np.zeros((len(names), 3))
        for k in range(self.n_arm, len(names)):
            obs = obstacles[k - self.n_arm]
            self._world[k] = obs.rotation @ self.centers[k] + obs.position
        self.geometry_data = pin.GeometryData(self.geometry_model)
        pairs = self._obstacle_pairs()
        self.n_self = 0
        if self_collision and self.n_arm:
            own = self._self_pairs(srdf, arm.source)
            self.n_self = len(own)
            pairs = own + pairs
        self.pairs = np.array(pairs, dtype=np.intp).reshape(-1, 2)
        for i, j in self.pairs:
            self.geometry_model.addCollisionPair(pin.CollisionPair(int(i), int(j)))
        self.geometry_data = pin.GeometryData(self.geometry_model)

    # ------------------------------------------------------------------ pairs
    def _obstacle_pairs(self) -> list[tuple[int, int]]:
        """Every arm object on a moving joint against every obstacle."""
        return [
            (i, self.n_arm + k)
            for k in range(len(self.obstacles))
            for i in range(self.n_arm)
            if self.joints[i] > 0
        ]

    def _self_pairs(self, srdf: Any, source: str) -> list[tuple[int, int]]:
        parents = self.model.parents
        if srdf is None:
            path = default_srdf(source)
            disabled = disabled_pairs(path) if path is not None else set()
        elif srdf is False:
            disabled = set()
        elif srdf is True:
            raise InvalidInput("expected srdf as a file, None (the default) or False")
        else:
            disabled = disabled_pairs(srdf)
        candidates = []
        for i in range(self.n_arm):
            for j in range(i + 1, self.n_arm):
                ji, jj = int(self.joints[i]), int(self.joints[j])
                if ji == jj or parents[ji] == jj or parents[jj] == ji:
                    continue
                if frozenset((self.links[i], self.links[j])) in disabled:
                    continue
                candidates.append((i, j))
        if not candidates:
            return []
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, pin.neutral(self.model))
        self.place(data, 0.0)
        return [(i, j) for i, j in candidates if self._distance(i, j)[0] > TOUCH]

    def pair_names(self, index: int) -> tuple[str, str]:
        """The links (or obstacles) of pair ``index``."""
        i, j = self.pairs[index]
        return self.links[i], self.links[j]

    # ------------------------------------------------------------ placements
    def place(self, data: pin.Data, t: float) -> None:
        """Every object's world placement from ``data.oMi`` (after forward kinematics) and
        the obstacles' at time ``t`` [s]."""
        for k in self._moving_obstacles:
            obs = self.obstacles[k - self.n_arm]
            position, _ = obs.state(t)
            self.geometry_model.geometryObjects[k].placement = pin.SE3(obs.rotation, position)
            self._world[k] = obs.rotation @ self.centers[k] + position
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, self.geometry_data)
        if self.n_arm:
            frames = np.array([m.homogeneous for m in data.oMi])[self._joint_of]
            self._world[: self.n_arm] = (
                np.einsum("nij,nj->ni", frames[:, :3, :3], self._center_in_joint) + frames[:, :3, 3]
            )

    def gaps(self) -> np.ndarray:
        """Per pair the gap between the bounding spheres at the last :meth:`place` [m], a
        lower bound of the distance, shape (P,)."""
        if self.pairs.shape[0] == 0:
            return np.zeros(0)
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        between = np.linalg.norm(self._world[a] - self._world[b], axis=1)
        return between - self.radii[a] - self.radii[b]

    def _distance(self, i: int, j: int) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Distance, witness points and normal of objects ``i`` and ``j`` at the last
        :meth:`place` (any two objects, a pair or not)."""
        res = self._result
        res.clear()
        placed = self.geometry_data.oMg
        d = coal.distance(
            self.geometries[i],
            coal.Transform3s(placed[i].rotation, placed[i].translation),
            self.geometries[j],
            coal.Transform3s(placed[j].rotation, placed[j].translation),
            self._request,
            res,
        )
        return _witnesses(float(d), res)

    def near(self, cutoff: float) -> list[Proximity]:
        """The pairs whose distance is below ``cutoff`` [m] at the last :meth:`place`
        (broad phase by bounding spheres, then coal's distance)."""
        gaps = self.gaps()
        found = []
        for index in np.flatnonzero(gaps < cutoff):
            res = pin.computeDistance(self.geometry_model, self.geometry_data, int(index))
            if res.min_distance < cutoff:
                d, p_a, p_b, normal = _witnesses(float(res.min_distance), res)
                found.append(Proximity(int(index), d, p_a, p_b, normal))
        return found

    def point_jacobian(
        self, data: pin.Data, model: pin.Model, obj: int, point: np.ndarray
    ) -> np.ndarray:
        """``d point / d q`` of a point fixed on arm object ``obj`` (its joint's Jacobian,
        after ``computeJointJacobians``), shape (3, nv); zeros for the world and obstacles."""
        joint = int(self.joints[obj])
        if joint <= 0:
            return np.zeros((3, model.nv))
        jac = pin.getJointJacobian(model, data, joint, _LWA)
        arm_ = point - data.oMi[joint].translation
        return jac[:3] - pin.skew(arm_) @ jac[3:]

    def obstacle_velocity(self, obj: int, t: float) -> np.ndarray:
        """The velocity [m/s] of object ``obj`` when it is an obstacle, else zeros."""
        if self.joints[obj] >= 0:
            return np.zeros(3)
        return self.obstacles[obj - self.n_arm].state(t)[1]

    def __repr__(self) -> str:
        return (
            f"CollisionScene({self.n_arm} arm objects, {len(self.obstacles)} obstacles, "
            f"{self.n_self} self pairs, {self.pairs.shape[0] - self.n_self} obstacle pairs)"
        )


def _witnesses(
    d: float, res: coal.DistanceResult
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """``(d, p_a, p_b, n)`` of a coal result, ``n`` the unit vector from ``a`` towards ``b``
    (from the witness points when they are apart, else coal's normal)."""
    p_a = np.array(res.getNearestPoint1(), dtype=float)
    p_b = np.array(res.getNearestPoint2(), dtype=float)
    normal = np.array(res.normal, dtype=float)
    gap = p_b - p_a
    length = math.sqrt(float(gap @ gap))
    if length > 1e-9:
        normal = gap / length if d > 0.0 else -gap / length
    return d, p_a, p_b, normal

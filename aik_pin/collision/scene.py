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
        self._transforms = [coal.Transform3s() for _ in names]
        self._world = np.zeros((len(names), 3))
        self._place = [pin.SE3.Identity() for _ in names]
        # objects on the world (joint 0) and fixed obstacles never move
        self._static = [
            i
            for i in range(len(names))
            if joints[i] == 0 or (joints[i] < 0 and not obstacles[i - self.n_arm].moving)
        ]
        self._placed_each_time = [i for i in range(len(names)) if i not in set(self._static)]
        self._static_placed = False
        pairs = self._obstacle_pairs()
        self.n_self = 0
        if self_collision and self.n_arm:
            own = self._self_pairs(srdf, arm.source)
            self.n_self = len(own)
            pairs = own + pairs
        self.pairs = np.array(pairs, dtype=np.intp).reshape(-1, 2)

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
        the obstacles' at time ``t`` [s]; objects that never move are placed once."""
        for i in self._placed_each_time:
            joint = int(self.joints[i])
            if joint > 0:
                placement = data.oMi[joint] * self.placements[i]
            else:
                position, _ = self.obstacles[i - self.n_arm].state(t)
                placement = pin.SE3(self.placements[i].rotation, position)
            self._set(i, placement)
        if not self._static_placed:
            for i in self._static:
                joint = int(self.joints[i])
                if joint == 0:
                    placement = self.placements[i]
                else:
                    obs = self.obstacles[i - self.n_arm]
                    placement = pin.SE3(self.placements[i].rotation, obs.position)
                self._set(i, placement)
            self._static_placed = True

    def _set(self, i: int, placement: pin.SE3) -> None:
        self._place[i] = placement
        self._world[i] = placement.act(self.centers[i])
        tf = self._transforms[i]
        tf.setRotation(placement.rotation)
        tf.setTranslation(placement.translation)

    def gaps(self) -> np.ndarray:
        """Per pair the gap between the bounding spheres at the last :meth:`place` [m], a
        lower bound of the distance, shape (P,)."""
        if self.pairs.shape[0] == 0:
            return np.zeros(0)
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        between = np.linalg.norm(self._world[a] - self._world[b], axis=1)
        return between - self.radii[a] - self.radii[b]

    def _distance(self, i: int, j: int) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        res = self._result
        res.clear()
        d = coal.distance(
            self.geometries[i],
            self._transforms[i],
            self.geometries[j],
            self._transforms[j],
            self._request,
            res,
        )
        p_a = np.array(res.getNearestPoint1(), dtype=float)
        p_b = np.array(res.getNearestPoint2(), dtype=float)
        normal = np.array(res.normal, dtype=float)
        gap = p_b - p_a
        length = float(np.linalg.norm(gap))
        if length > 1e-9:
            normal = gap / length if d > 0.0 else -gap / length
        return float(d), p_a, p_b, normal

    def near(self, cutoff: float) -> list[Proximity]:
        """The pairs whose distance is below ``cutoff`` [m] at the last :meth:`place`
        (broad phase by bounding spheres, then coal's distance)."""
        gaps = self.gaps()
        found = []
        for index in np.flatnonzero(gaps < cutoff):
            i, j = self.pairs[index]
            d, p_a, p_b, normal = self._distance(int(i), int(j))
            if d < cutoff:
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

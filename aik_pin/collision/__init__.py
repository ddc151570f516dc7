"""Collision geometry: obstacles, the arm's collision objects and the pairs to check.

- :mod:`aik_pin.collision.obstacle` — :class:`Obstacle` (sphere, box, capsule, cylinder,
  mesh; fixed or moving, e.g. along a :class:`Line`).
- :mod:`aik_pin.collision.pairs` — which of the arm's objects can collide (adjacent links,
  neutral contacts and an SRDF's ``disable_collisions`` left out).
- :mod:`aik_pin.collision.scene` — :class:`CollisionScene`: placements, the broad phase
  and coal's distances with witness points.
- :mod:`aik_pin.collision.report` — the distances over a run (minimum per pair and when).

The limit that keeps the pairs apart is :class:`aik_pin.limits.CollisionLimit`.
"""

from .obstacle import SHAPES, Line, Obstacle
from .scene import CollisionScene, Proximity

__all__ = ["SHAPES", "CollisionScene", "Line", "Obstacle", "Proximity"]

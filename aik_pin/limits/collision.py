r"""``CollisionLimit``: the pairs of a :class:`~aik_pin.collision.CollisionScene` kept at
least ``margin`` apart, as general rows of the multi-task solve.

**The distance's rate.** For a pair ``(a, b)`` at signed distance ``d`` with witness
points ``p_a``, ``p_b`` and the unit normal ``n`` from ``a`` towards ``b``
(``d = n . (p_b - p_a)``), moving the witness points with their bodies gives
``d_dot = n^T (J_b - J_a) v + n^T u_b - n^T u_a = G v + c``: ``J_a``, ``J_b`` (3, nv) are
the Jacobians of the points fixed on the bodies (zero for the world and obstacles),
``u`` an obstacle's own velocity (the term ``c``). The normal turns and the points slide
as the arm moves; both change ``d`` only at second order, which the margin absorbs.

**Order 1 (CLIK, command ``qdot``): the velocity damper** of B. Faverjon and P.
Tournassoud (ICRA 1987). A pair within the influence distance ``d_i`` gets
``G qdot + c >= -xi (d - d_s) / (d_i - d_s)`` with ``d_s`` the margin and ``xi`` [m/s]
the approach speed allowed at ``d_i``: the distance can fall at most exponentially, with
rate ``xi / (d_i - d_s)``, towards ``d_s``, which it reaches only asymptotically. The
discrete step ``d' = d + h d_dot`` keeps this when ``h xi / (d_i - d_s) < 1``, which the
limit checks.

**Order 2 (command ``qddot``): a braking condition.** The kinematic plant steps
``w = v + h qddot``, ``q' = q + h w``, so the distance's rate after the step is
``d_dot' = G w + c`` and the distance ``d' = d + h d_dot'`` (``G`` held over the step).
Write ``D = d - d_s`` for the room left and ``s = -d_dot'`` for the approach speed after
the step. With ``a`` [m/s^2] the deceleration the arm can put on the distance, the pair
can still stop before the margin when the step's travel plus the braking distance fit in
the room: ``h s + s^2 / (2 a) <= D``. The largest such ``s`` is the positive root of
``s^2 + 2 a h s - 2 a D = 0``, ``s_max = 2 D / (h + sqrt(h^2 + 2 D / a))`` (the
joint limits' viability bound, :func:`~aik_pin.controllers.limited.stopping_speed`, here
on the distance), so the row is

    ``G qddot >= (-s_max - c - G v) / h``.

It keeps ``d' >= d_s`` over this step (``h s <= D``), and it is recursive: on the bound,
``D' = D - h s_max(D)`` gives ``s_max(D')^2 + 2 a h s_max(D') = s_max(D)^2``, so the next
step's bound asks a deceleration ``(s_max(D) - s_max(D')) / h = 2 a s_max(D') /
(s_max(D) + s_max(D')) <= a``: an arm that can put ``a`` on the distance keeps the margin
on every later step. Inside the margin (``D < 0``) the bound asks the pair to leave it in
one step (``s_max = D / h``). ``a`` is a constant of the limit, ``deceleration`` (2 m/s^2
by default), which the joint acceleration bounds must leave the arm on the distance; a
pair that enters the influence distance faster than ``s_max(d_i - d_s)`` needs more.

**When the rows cannot all hold.** Under the joint limits' box the rows of several pairs
(or one pair and a joint at its bound) can leave no command. The rows are *soft*: the solve
then lowers each to the nearest the box allows
(:func:`~aik_pin.limits.base.relax_soft_rows`), counts the step
(:attr:`CollisionLimit.relaxed_steps`, in the run's collision report) and goes on; the
report's distances say whether the margin held.

Pairs farther than the influence distance give no row; :attr:`CollisionLimit.last` keeps
the pairs the last step saw.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..checks import positive_number
from ..collision.obstacle import Obstacle
from ..collision.scene import CollisionScene, Proximity
from ..controllers.limited import stopping_speed
from ..errors import InvalidInput
from ..kinematics import Snapshot
from ..model.arm import Arm
from .base import Limit, LimitRows

#: Defaults of the ``[collision]`` table.
MARGIN = 0.02
INFLUENCE = 0.10
#: Approach speed of the velocity damper at the influence distance [m/s].
DAMPER_SPEED = 0.5
#: Deceleration available to a distance at order 2 [m/s^2].
DECELERATION = 2.0


class CollisionLimit(Limit):
    """Keeps every pair of a scene at least ``margin`` apart (module docstring).

    Args:
        scene: A :class:`CollisionScene`, or an :class:`~aik_pin.Arm` (a scene of it with
            ``obstacles``, ``self_collision`` and ``srdf`` is made).
        margin: ``d_s`` [m], the smallest distance allowed.
        influence: ``d_i`` [m] > margin; farther pairs give no row.
        damper_speed: ``xi`` [m/s] of the order-1 damper.
        deceleration: ``a`` [m/s^2] of the order-2 braking condition.
        obstacles, self_collision, srdf: As :class:`CollisionScene`, when ``scene`` is an
            arm.

    Raises:
        InvalidInput: A bad number, ``influence <= margin``, or a bad scene.
    """

    name = "collision"
    holds_windup = True

    def __init__(
        self,
        scene: CollisionScene | Arm,
        margin: float = MARGIN,
        influence: float = INFLUENCE,
        *,
        damper_speed: float = DAMPER_SPEED,
        deceleration: float = DECELERATION,
        obstacles: Sequence[Obstacle] = (),
        self_collision: bool = True,
        srdf: str | os.PathLike[str] | bool | None = None,
    ):
        if isinstance(scene, Arm):
            scene = CollisionScene(scene, obstacles, self_collision=self_collision, srdf=srdf)
        elif not isinstance(scene, CollisionScene):
            raise InvalidInput(f"expected a CollisionScene or an Arm, got {type(scene).__name__}")
        elif obstacles:
            raise InvalidInput("obstacles= goes with an arm; a scene already holds its own")
        if (
            isinstance(margin, bool)
            or not isinstance(margin, (int, float))
            or not (math.isfinite(margin) and margin >= 0.0)
        ):
            raise InvalidInput(f"expected the collision margin >= 0 [m], got {margin!r}")
        influence = positive_number(influence, "the collision influence distance [m]")
        if influence <= margin:
            raise InvalidInput(
                f"expected the influence distance ({influence:g} m) above the margin ({margin:g} m)"
            )
        self.scene = scene
        self.margin, self.influence = float(margin), float(influence)
        self.damper_speed = positive_number(damper_speed, "the damper speed [m/s]")
        self.deceleration = positive_number(deceleration, "the deceleration [m/s^2]")
        self.t = 0.0
        #: The pairs within the influence distance at the last :meth:`rows`.
        self.last: list[Proximity] = []
        #: Steps on which the joint limits did not leave the rows (their soft rows relaxed:
        #: :func:`~aik_pin.limits.base.relax_soft_rows`).
        self.relaxed_steps = 0

    def relaxed(self) -> None:
        self.relaxed_steps += 1

    def update(self, t: float) -> None:
        """The time [s] at which the obstacles are placed in the next :meth:`rows`."""
        self.t = float(t)

    def gradients(self, snap: Snapshot, near: list[Proximity]) -> tuple[np.ndarray, np.ndarray]:
        """``G`` (k, nv) and ``c`` (k,) of ``d_dot = G v + c`` for the pairs ``near``."""
        scene, model, data = self.scene, snap.model, snap.data
        g = np.zeros((len(near), snap.nv))
        c = np.zeros(len(near))
        for r, prox in enumerate(near):
            i, j = scene.pairs[prox.pair]
            jac_a = scene.point_jacobian(data, model, int(i), prox.point_a)
            jac_b = scene.point_jacobian(data, model, int(j), prox.point_b)
            g[r] = prox.normal @ (jac_b - jac_a)
            u = scene.obstacle_velocity(int(j), self.t) - scene.obstacle_velocity(int(i), self.t)
            c[r] = float(prox.normal @ u)
        return g, c

    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        scene = self.scene
        if scene.pairs.shape[0] == 0:
            return None
        scene.place(snap.data, self.t)  # data.oMi of the snapshot's pass
        near = scene.near(self.influence)
        self.last = near
        if not near:
            return None
        g, c = self.gradients(snap, near)
        room = np.array([p.distance for p in near]) - self.margin
        if order == 1:
            if h > 0.0 and h * self.damper_speed >= self.influence - self.margin:
                raise InvalidInput(
                    f"the collision damper needs h * damper_speed < influence - margin; "
                    f"got h = {h:g} s"
                )
            lower = -self.damper_speed * room / (self.influence - self.margin) - c
        else:
            if h <= 0.0:
                return None
            s_max = stopping_speed(room, np.full(room.size, self.deceleration), h)
            lower = (-s_max - c - g @ snap.v) / h
        return LimitRows(g, lower, np.full(room.size, math.inf), soft=True)

    def record(self) -> dict[str, Any]:
        """The limit's settings as plain data."""
        return {
            "kind": "collision",
            "margin": self.margin,
            "influence": self.influence,
            "damper_speed": self.damper_speed,
            "deceleration": self.deceleration,
            "obstacles": [o.record() for o in self.scene.obstacles],
        }

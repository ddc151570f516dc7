"""``Limit``: inequality rows on the joint command of the multi-task solve.

A limit returns ``lo <= G y <= hi`` for the command ``y`` (``qddot`` at order 2, ``qdot``
at order 1) held over the control period ``h``, read from a
:class:`~aik_pin.kinematics.Snapshot`. ``G = None`` means the identity: a box on ``y``,
which the solve intersects with the other boxes; other rows (a collision distance's
gradient) go to DAQP as general constraints.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..kinematics import Snapshot


@dataclass(frozen=True)
class LimitRows:
    """``lo <= G y <= hi``.

    Attributes:
        matrix: ``G`` of shape (r, nv), or ``None`` for a box on ``y`` (r = nv).
        lower, upper: Shapes (r,); ``-inf`` / ``inf`` where a row does not bind.
        soft: General rows the solve may lower to what the other limits allow when not
            all rows can hold (a collision distance's; see
            :func:`aik_pin.limits.collision.relax`).
    """

    matrix: np.ndarray | None
    lower: np.ndarray
    upper: np.ndarray
    soft: bool = False


class Limit(ABC):
    """Base of the limits of :func:`aik_pin.solve`.

    Attributes:
        name: Label in messages and results.
        kind: The ``kind`` of an experiment's ``[[limit]]`` table, for a class registered
            with :func:`aik_pin.limits.register_limit` (empty: not for tables).
    """

    name: str = "limit"
    kind: ClassVar[str] = ""

    def update(self, t: float) -> None:  # noqa: B027 - a hook: most limits do not move
        """Called with the time [s] of each step before :meth:`rows` (obstacles move)."""

    def relaxed(self) -> None:  # noqa: B027 - a hook: only soft rows are relaxed
        """Called when the solve lowered this limit's soft rows on a step."""

    @abstractmethod
    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        """The rows at this state for a command held ``h`` [s] (``h <= 0``: the period is not
        known yet), or ``None`` when nothing binds at this order."""

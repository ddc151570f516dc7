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

import daqp
import numpy as np

from ..errors import SolverFailure
from ..kinematics import Snapshot


@dataclass(frozen=True)
class LimitRows:
    """``lo <= G y <= hi``.

    Attributes:
        matrix: ``G`` of shape (r, nv), or ``None`` for a box on ``y`` (r = nv).
        lower, upper: Shapes (r,); ``-inf`` / ``inf`` where a row does not bind.
        soft: General rows the solve may lower to what the other limits allow when not
            all rows can hold (a collision distance's; see
            :func:`relax_soft_rows`).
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
    #: Whether the laws' states stop on the axes this limit holds back (anti-windup of the
    #: multi-task solve; collision limits).
    holds_windup: ClassVar[bool] = False

    def update(self, t: float) -> None:  # noqa: B027 - a hook: most limits do not move
        """Called with the time [s] of each step before :meth:`rows` (obstacles move)."""

    def relaxed(self) -> None:  # noqa: B027 - a hook: only soft rows are relaxed
        """Called when the solve lowered this limit's soft rows on a step."""

    @abstractmethod
    def rows(self, snap: Snapshot, h: float, order: int) -> LimitRows | None:
        """The rows at this state for a command held ``h`` [s] (``h <= 0``: the period is not
        known yet), or ``None`` when nothing binds at this order."""


def relax_soft_rows(
    rows: list[LimitRows], box: tuple[np.ndarray, np.ndarray], y_star: np.ndarray
) -> list[LimitRows]:
    """The soft rows (of every limit) lowered to what the box lets them reach, when not all
    rows can hold (the solve's fallback; a collision distance's rows are soft).

    One QP over ``(y, s)``: ``min ||s||^2 + eps ||y - y_star||^2`` with ``lo <= y <= hi``,
    ``G y + s >= lower``, ``s >= 0`` (feasible whenever the box is). Each soft row's lower
    bound becomes ``min(lower, G y)`` at its solution: a distance is kept as well as the
    joint limits allow, and the tasks are solved under rows that can all hold. Hard rows
    are returned as they are.

    Raises:
        SolverFailure: DAQP fails on this QP (not expected: it is feasible and convex).
    """
    soft = [r for r in rows if r.soft and r.matrix is not None]
    if not soft:
        return rows
    lo, hi = box
    nv = y_star.size
    g = np.vstack([r.matrix for r in soft if r.matrix is not None])
    lower = np.concatenate([r.lower for r in soft])
    m = lower.size
    eps = 1e-6
    hessian = np.diag(np.concatenate([np.full(nv, eps), np.ones(m)]))
    linear = np.concatenate([-eps * y_star, np.zeros(m)])
    a = np.block(
        [
            [np.eye(nv), np.zeros((nv, m))],
            [g, np.eye(m)],
            [np.zeros((m, nv)), np.eye(m)],
        ]
    )
    big = 1e30
    upper = np.concatenate([np.minimum(hi, big), np.full(2 * m, big)])
    low = np.concatenate([np.maximum(lo, -big), np.maximum(lower, -big), np.zeros(m)])
    sol, _, flag, _ = daqp.solve(
        hessian, linear, a, upper, low, np.zeros(a.shape[0], dtype=np.intc), primal_tol=1e-9
    )
    if flag != 1:
        raise SolverFailure(f"DAQP failed on relaxing the soft rows (exit flag {flag})")
    reach = g @ np.asarray(sol[:nv], dtype=float)
    out = [r for r in rows if not (r.soft and r.matrix is not None)]
    start = 0
    for r in soft:
        k = r.lower.size
        part = reach[start : start + k]
        slack = 1e-9 * (1.0 + np.abs(part))
        out.append(LimitRows(r.matrix, np.minimum(r.lower, part - slack), r.upper, soft=True))
        start += k
    return out

"""Damped inverse of the task Jacobian, shared by every law.

Square tasks away from singular configurations are solved exactly, so the laws are the
paper's. Near a singularity, or for a task with fewer rows than joints, the inverse is the
damped pseudo-inverse ``J^T (J J^T + lambda^2 I)^-1`` with a null-space term.

The damping grows smoothly as the manipulability measure ``w = sqrt(det(J J^T))`` falls
below a threshold (Nakamura and Hanafusa's rule):
``lambda^2 = lambda_max^2 (1 - (w / w_0)^2)`` for ``w < w_0``, else 0. To compare arms and
tasks of different size, ``w_0 = threshold^m``, so ``threshold`` is a typical singular value
of ``J`` [m/rad], not a determinant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgesv

from ..errors import InvalidInput


@dataclass(frozen=True)
class DampedInverse:
    """Damped (pseudo-)inverse with manipulability-based damping.

    Attributes:
        threshold: Geometric mean of the singular values of ``J`` below which damping
            starts [task units per joint unit, e.g. m/rad].
        max_damping: Damping ``lambda_max`` reached at a singular configuration.
    """

    threshold: float = 0.02
    max_damping: float = 0.05

    def __post_init__(self) -> None:
        for name in ("threshold", "max_damping"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise InvalidInput(f"expected {name} >= 0 and finite, got {value!r}")

    def damping(self, jac: np.ndarray) -> float:
        """Damping factor ``lambda`` for a Jacobian of shape (m, n)."""
        if self.max_damping == 0.0 or self.threshold == 0.0:
            return 0.0
        m = jac.shape[0]
        gram_det = float(np.linalg.det(jac @ jac.T))
        w = math.sqrt(max(gram_det, 0.0))
        w0 = self.threshold**m
        if w >= w0:
            return 0.0
        return self.max_damping * math.sqrt(1.0 - (w / w0) ** 2)

    def solve(
        self, jac: np.ndarray, rhs: np.ndarray, posture: np.ndarray | None = None
    ) -> tuple[np.ndarray, float]:
        """Solve ``J y = rhs`` in the damped least-squares sense.

        Args:
            jac: Task Jacobian, shape (m, n).
            rhs: Right-hand side, shape (m,).
            posture: Joint-space vector projected into the null space of ``J`` and added,
                shape (n,). Ignored for square, undamped solves (the null space is empty).

        Returns:
            ``y`` of shape (n,), and the damping ``lambda`` that was used.
        """
        m, n = jac.shape
        lam = self.damping(jac)
        if m == n and lam == 0.0:
            return np.linalg.solve(jac, rhs), 0.0
        gram = jac @ jac.T
        if lam > 0.0:
            gram = gram + (lam * lam) * np.eye(m)
        y = jac.T @ np.linalg.solve(gram, rhs)
        if posture is not None and n > m:
            y = y + posture - jac.T @ np.linalg.solve(gram, jac @ posture)
        return y, lam

    def solve_fast(
        self, jac: np.ndarray, rhs: np.ndarray, posture: np.ndarray | None = None
    ) -> tuple[np.ndarray, float]:
        """:meth:`solve` with one LU factorisation per step, for ``track()``'s loop.

        Equal to :meth:`solve` up to rounding. The undamped case (the usual one) takes one
        LAPACK ``gesv`` call, whose LU factors also give the determinant for the damping
        test, and folds the null-space term into the same solve:
        ``y = p + J^T (J J^T)^-1 (rhs - J p)``. Damped steps call :meth:`solve`.
        """
        m, n = jac.shape
        if n > m:
            gram = jac @ jac.T
            lu, _, w, info = dgesv(gram, rhs if posture is None else rhs - jac @ posture)
            det = abs(math.prod(lu.diagonal().tolist()))  # det(J J^T)
        elif n == m:
            lu, _, w, info = dgesv(jac, rhs)
            det = math.prod(lu.diagonal().tolist()) ** 2  # det(J)^2 = det(J J^T)
        else:
            return self.solve(jac, rhs, posture)
        if info != 0 or (self.max_damping > 0.0 and det < self.threshold ** (2 * m)):
            return self.solve(jac, rhs, posture)
        if n == m:
            return w, 0.0
        y = jac.T @ w
        if posture is not None:
            y += posture
        return y, 0.0

"""Damped inverse of the task Jacobian, shared by every law.

Square tasks away from singular configurations are solved exactly, so the laws are the
paper's. Near a singularity, or for a task with fewer rows than joints, the inverse is the
damped pseudo-inverse ``J^T (J J^T + lambda^2 I)^-1`` with a null-space term.

The damping factor ``lambda`` grows smoothly as the smallest singular value ``sigma_min`` of
``J`` (the distance to the nearest singular configuration, in task units per joint unit)
falls below ``threshold``: ``lambda^2 = lambda_max^2 (1 - (sigma_min / threshold)^2)``,
else 0 (the rule of Nakamura and Hanafusa, with ``sigma_min`` in place of the
manipulability, which barely moves when only one direction is lost). ``solve_fast``
computes the singular values only when a cheap bound cannot rule damping out.

When the (damped) system is still singular, e.g. ``max_damping = 0`` at a singular
configuration or a task with more rows than joints, the solve falls back to the
minimum-norm least-squares solution ``J^+ rhs`` (singular values below ``RCOND`` times
the largest are dropped), so it never raises.

The step loops' solve (:func:`damped_solve_into`, with :func:`rules_out_damping` and
:func:`damping_from_sigma`) is plain numpy that the compiled step compiles as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks import nonnegative_number
from ..renames import renamed_method

#: Relative cut-off of the pseudo-inverse fallback: singular values below it count as 0.
RCOND = 1e-10


@dataclass(frozen=True)
class DampedInverse:
    """Damped (pseudo-)inverse, damped from the smallest singular value of ``J``.

    ``lambda^2 = lambda_max^2 (1 - (sigma_min / threshold)^2)`` below ``threshold``, else 0
    (see the module docstring).

    Attributes:
        threshold: Smallest singular value of ``J`` below which damping starts [task units
            per joint unit, e.g. m/rad].
        max_damping: Damping factor ``lambda_max`` reached at a singular configuration
            [task units per joint unit, as ``J``].
    """

    threshold: float = 0.05
    max_damping: float = 0.05

    def __post_init__(self) -> None:
        for name in ("threshold", "max_damping"):
            object.__setattr__(self, name, nonnegative_number(getattr(self, name), name))

    def damping_factor(self, jac: np.ndarray) -> float:
        """Damping factor ``lambda`` for a Jacobian of shape (m, n) (0: no damping)."""
        if self.max_damping == 0.0 or self.threshold == 0.0:
            return 0.0
        m, n = jac.shape
        if m > n:  # more task rows than joints: J J^T is singular everywhere
            return self.max_damping
        sigma_min = float(np.linalg.svd(jac, compute_uv=False)[-1])
        return damping_from_sigma(sigma_min, self.threshold, self.max_damping)

    damping = renamed_method("damping", "damping_factor")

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
            ``y`` of shape (n,), and the damping factor ``lambda`` used. A singular
            system gives the least-squares solution (see :func:`least_squares`); a
            non-finite ``jac`` or ``rhs`` gives a non-finite ``y``, for the caller to stop.
        """
        m, n = jac.shape
        if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(rhs))):
            return np.full(n, np.nan), 0.0
        lam = self.damping_factor(jac)
        if m > n and lam == 0.0:  # J J^T has rank n < m: least squares
            return least_squares(jac, rhs, posture), 0.0
        try:
            if m == n and lam == 0.0:
                return np.linalg.solve(jac, rhs), 0.0
            gram = jac @ jac.T
            if lam > 0.0:
                gram = gram + (lam * lam) * np.eye(m)
            y = jac.T @ np.linalg.solve(gram, rhs)
            if posture is not None and n > m:
                y = y + posture - jac.T @ np.linalg.solve(gram, jac @ posture)
        except np.linalg.LinAlgError:
            return least_squares(jac, rhs, posture), lam
        return y, lam

    def solve_fast(
        self,
        jac: np.ndarray,
        rhs: np.ndarray,
        posture: np.ndarray | None = None,
        work: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float]:
        """:meth:`solve` with one LU factorisation per step, for ``track()``'s loops.

        Equal to :meth:`solve` up to rounding: :func:`damped_solve_into`, the function the
        compiled step runs too; the systems it hands back (more rows than joints, singular
        or non-finite) go through :meth:`solve`.

        ``work`` is the caller's scratch buffer ``[b | I]`` of shape (m, m + 1), whose last
        m columns hold the identity (:func:`solve_workspace`); the step loops keep one each,
        so no buffer is shared between threads. Without it one is allocated.
        """
        m, n = jac.shape
        rhs_and_eye = solve_workspace(m) if work is None else work
        out = np.empty(n)
        redundant = posture is not None
        lam = damped_solve_into(
            jac, rhs, posture, redundant, self.threshold, self.max_damping, rhs_and_eye, out
        )
        if lam < 0.0:
            return self.solve(jac, rhs, posture)
        return out, lam


def damping_from_sigma(sigma_min: float, threshold: float, max_damping: float) -> float:
    """``lambda = lambda_max sqrt(1 - (sigma_min / threshold)^2)`` below ``threshold``, else 0
    (task units per joint unit, as ``J``). Shared with the compiled step (plain floats)."""
    if max_damping == 0.0 or threshold == 0.0 or sigma_min >= threshold:
        return 0.0
    return max_damping * math.sqrt(1.0 - (sigma_min / threshold) ** 2)


def damped_solve_into(
    jac: np.ndarray,
    rhs: np.ndarray,
    posture: Any,
    redundant: bool,
    threshold: float,
    max_damping: float,
    work: np.ndarray,
    out: np.ndarray,
) -> float:
    """The damped solve of ``J y = rhs`` into ``out`` (shape (n,)); returns ``lambda``, or
    -1 when the caller must use :meth:`DampedInverse.solve` (more rows than joints, a
    singular or non-finite system).

    One LU factorisation (LAPACK ``gesv``) solves ``G w = b`` and, with the identity as
    extra right-hand sides, gives ``G^-1`` (``G = J`` for square tasks, ``J J^T``
    otherwise). Since ``trace((J J^T)^-1) = sum 1/sigma_i^2``,
    ``sigma_min^2 >= 1 / trace((J J^T)^-1)``: when that bound clears ``threshold``
    (:func:`rules_out_damping`) the exact solution stands. Otherwise ``sigma_min`` comes
    from the singular values, and below ``threshold`` the damped system
    ``(J J^T + lambda^2 I) w = b`` is solved (:func:`damping_from_sigma`). With a posture
    ``p`` (``redundant``), ``b = rhs - J p`` and ``y = J^T w + p``.

    Args:
        jac: Task Jacobian, shape (m, n).
        rhs: Right-hand side, shape (m,).
        posture: Null-space posture term, shape (n,); read only when ``redundant``.
        redundant: Whether the posture term is added (a task with fewer rows than joints).
        threshold, max_damping: :attr:`DampedInverse.threshold`, ``max_damping``.
        work: ``[b | I]``, shape (m, m + 1) (:func:`solve_workspace`); column 0 is written.
        out: The solution ``y``, shape (n,).

    The compiled step (``aik_pin/sim/kernels.py``) compiles this function as it is: it
    stays numba-compatible (numpy on arrays, no Python objects).
    """
    m, n = jac.shape
    if n < m:
        return -1.0
    a = np.ascontiguousarray(jac)
    if n > m:
        lhs = a @ a.T
        if redundant:
            work[:, 0] = rhs - a @ posture
        else:
            work[:, 0] = rhs
    else:
        lhs = a.copy()
        work[:, 0] = rhs
    try:
        sol = lu_solve(lhs, work)
    except Exception:  # noqa: BLE001 - a singular or non-finite system, for solve()
        return -1.0
    inverse = np.ascontiguousarray(sol[:, 1:])
    flat = inverse.ravel()
    # trace((J J^T)^-1): ||J^-1||_F^2 for a square J, the trace of the inverse Gram else
    if n == m:
        inv_trace, inv_norm2 = float(np.vdot(flat, flat)), 0.0
    else:
        inv_trace, inv_norm2 = 0.0, float(np.vdot(flat, flat))
        for i in range(m):
            inv_trace += inverse[i, i]
    w, direct = np.ascontiguousarray(sol[:, 0]), n == m
    lam = 0.0
    if max_damping > 0.0 and not rules_out_damping(inv_trace, inv_norm2, threshold):
        try:
            sigma_min = float(np.linalg.svd(a)[1][m - 1])
        except Exception:  # noqa: BLE001 - a non-finite J, for solve()
            return -1.0
        lam = damping_from_sigma(sigma_min, threshold, max_damping)
        if lam > 0.0:  # else the undamped solution stands
            gram = a @ a.T + (lam * lam) * np.eye(m)
            try:
                w = np.ascontiguousarray(lu_solve(gram, work[:, :1])[:, 0])
            except Exception:  # noqa: BLE001
                return -1.0
            direct = False  # the damped solution is J^T w, for a square J too
    if direct:
        out[:] = w
    else:
        out[:] = a.T @ w
        if redundant:
            out += posture
    return lam


def rules_out_damping(inv_trace: float, inv_norm2: float, threshold: float) -> bool:
    r"""Whether the trace bound proves ``sigma_min(J) >= threshold``, so that no damping is
    needed.

    For the exact inverse of a positive definite ``G = J J^T``,
    ``sigma_min^2 >= 1 / trace(G^-1)``. The inverse as computed is exact only when ``G`` is
    far from singular: when ``J`` is rank-deficient to rounding, the computed ``G`` is
    indefinite or singular and its computed inverse is rounding noise of huge norm, whose
    trace can come out small, negative (-7e16 seen) or non-finite. The bound is therefore
    trusted only when the trace is finite and positive, ``threshold^2 trace <= 1``, and the
    computed inverse is plausible as a positive semi-definite matrix:
    ``||G^-1||_F <= trace(G^-1)`` (its eigenvalues are >= 0 and sum to the trace), which
    fails when huge eigenvalues of both signs cancel in the trace. Otherwise the caller
    computes ``sigma_min`` from the singular values. A false "no" costs one SVD, never a
    wrong answer.

    Args:
        inv_trace: ``trace((J J^T)^-1)`` as computed: ``||J^-1||_F^2`` for a square ``J``.
        inv_norm2: ``||(J J^T)^-1||_F^2`` as computed; 0 for a square ``J``, whose trace is
            a sum of squares already.
        threshold: :attr:`DampedInverse.threshold`.

    The compiled step (``aik_pin/sim/kernels.py``) compiles this function as it is, so
    it must stay numba-compatible (floats and comparisons only).
    """
    return (
        0.0 < inv_trace < math.inf
        and inv_trace * threshold * threshold <= 1.0
        and inv_norm2 <= inv_trace * inv_trace
    )


def lu_solve(lhs: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``X`` with ``lhs X = rhs`` (shapes (m, m), (m, k)) by LAPACK ``gesv`` (an LU with
    partial pivoting); raises :class:`numpy.linalg.LinAlgError` on a zero pivot.

    SciPy's binding (a third of ``np.linalg.solve``'s overhead), imported on first use:
    ``scipy.linalg`` costs about as much to import as the rest of aik_pin. The compiled
    step's copy of :func:`damped_solve_into` calls numba's ``np.linalg.solve`` instead,
    the same LAPACK routine.
    """
    global _gesv
    if _gesv is None:
        from scipy.linalg.lapack import dgesv

        _gesv = dgesv
    _, _, sol, info = _gesv(lhs, rhs)  # gesv copies its inputs
    if info != 0:
        raise np.linalg.LinAlgError(f"gesv: info = {info}")
    return sol  # type: ignore[no-any-return]


#: ``scipy.linalg.lapack.dgesv`` once :func:`lu_solve` has run.
_gesv: Any = None


def solve_workspace(m: int) -> np.ndarray:
    """Scratch buffer ``[b | I]`` of shape (m, m + 1) for :meth:`DampedInverse.solve_fast`."""
    return np.hstack([np.zeros((m, 1)), np.eye(m)])


def least_squares(
    jac: np.ndarray, rhs: np.ndarray, posture: np.ndarray | None = None
) -> np.ndarray:
    """Minimum-norm least-squares ``y = J^+ rhs + (I - J^+ J) posture``, shape (n,).

    The fallback of :meth:`DampedInverse.solve` for a singular system: singular values of
    ``J`` below ``RCOND`` times the largest are treated as zero.
    """
    pinv = np.linalg.pinv(jac, rcond=RCOND)
    y = pinv @ rhs
    if posture is not None:
        y = y + posture - pinv @ (jac @ posture)
    return y

r"""The prioritized least-squares solve of the multi-task step.

Every task contributes rows ``sqrt(w) J y = sqrt(w) rhs`` (``y = qddot`` or ``qdot``);
tasks of one priority form a *level*, met together in the least-squares sense, and a
level works only in the null space of the levels above it.

**Without binding limits: null-space projection.** Level by level, with ``N`` the projector
onto what the levels above leave free (``N = I`` at the top) and ``y`` their solution:
``y += (A_k N)^#_lambda (b_k - A_k y)``, then ``N`` loses the row space of ``A_k N``. The
inverse is the damped pseudo-inverse from the SVD of ``A_k N``: singular values below
``RCOND`` times the largest are structural (a direction the levels above use) and are
dropped; the damping factor ``lambda`` follows the smallest kept singular value by the rule
of :class:`~aik_pin.controllers.linalg.DampedInverse` (:func:`damping_for`). A top level
that is met exactly is met to rounding whatever the lower levels ask: their step lies in
the null space of its rows.

**With binding limits: a cascade of QPs** (DAQP). When the projected command leaves the
limit rows, level k solves
``min ||A_k y - b_k||^2 + mu^2 ||y - y*||^2`` over ``y = y_(k-1) + Z u`` subject to the
limit rows, where ``y*`` is the projected (unlimited) command and ``Z`` spans the null space
of the levels above at their limited solution; ``mu`` is the level's damping factor, or a
small regularization (``1e-6`` of the mean squared column norm of ``A_k Z``) that keeps the
QP strictly convex. A limit can therefore cost a lower level its task but never a higher
one more than the limit itself forces. When DAQP fails on a lower level (an ill-conditioned
reduced QP: about 1 in 100 random dense stacks under tight boxes), the levels above keep
their command, which is feasible, and the lower levels get nothing for that step.
Projection is the choice when nothing binds because it is exact and needs no solver; the
cascade is the choice when something binds, because projection cannot respect
inequalities.
"""

from __future__ import annotations

import math

import daqp
import numpy as np

from ..controllers.linalg import rules_out_damping
from ..errors import SolverFailure

#: Relative cut-off: singular values of a level below this times its largest are
#: directions the levels above already use.
RCOND = 1e-9

#: DAQP's stand-in for an infinite bound.
_INF = 1e30


def damping_for(sigma_min: float, threshold: float, max_damping: float) -> float:
    """``lambda = max_damping sqrt(1 - (sigma_min / threshold)^2)`` below ``threshold``,
    else 0 (the rule of :class:`~aik_pin.controllers.linalg.DampedInverse`)."""
    if max_damping <= 0.0 or threshold <= 0.0 or sigma_min >= threshold:
        return 0.0
    return max_damping * math.sqrt(1.0 - (sigma_min / threshold) ** 2)


def prioritized_projection(
    a: np.ndarray,
    b: np.ndarray,
    starts: np.ndarray,
    threshold: np.ndarray,
    max_damping: np.ndarray,
    identity: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The projection solve (module docstring) of the stacked rows ``a y = b``.

    The free space of the levels above is kept as an orthonormal basis ``Z`` (``N = Z
    Z^T``): level k solves ``min ||A_k Z u - r||^2`` by the damped pseudo-inverse from the
    SVD of ``A_k Z`` (m_k x f, smaller than ``A_k N``), ``y += Z u``, and ``Z`` keeps the
    right singular vectors of the dropped and missing singular values. A level whose rows
    are ``c I`` (a posture task of one weight: ``identity[k] = c > 0``) takes the closed
    form ``(c N)^+ r = Z Z^T r / c``. The last level, or the one before a closing identity
    level, first tries the exact solve ``M^T (M M^T)^-1 r`` from one Cholesky factorization
    (``M = A_k Z``), kept when the trace bound of
    :func:`~aik_pin.controllers.linalg.rules_out_damping` proves ``sigma_min`` above the
    threshold: the SVD, which costs most of a step, is then not needed.

    Args:
        a: Weighted rows of every level, top level first, shape (M, nv).
        b: Their right-hand sides, shape (M,).
        starts: Row where each level starts, then M, shape (L + 1,).
        threshold, max_damping: The damping rule's constants, one per level, shapes (L,).
        identity: Per level ``c`` when its rows are ``c I``, else 0, shape (L,).

    Returns:
        ``y`` of shape (nv,), and each level's damping factor, shape (L,).
    """
    nv = a.shape[1]
    y = np.zeros(nv)
    basis = np.eye(nv)
    levels = starts.size - 1
    lams = np.zeros(levels)
    for k in range(levels):
        if basis.shape[1] == 0:
            break
        top = k == 0  # y = 0 and Z = I: their products are skipped
        rows_a = a[starts[k] : starts[k + 1]]
        rows_b = b[starts[k] : starts[k + 1]]
        residual = rows_b.copy() if top else rows_b - rows_a @ y
        if identity[k] > 0.0:
            y = y + lift(basis, basis.T @ residual, top) / identity[k]
            break
        m_rows = np.ascontiguousarray(rows_a) if top else rows_a @ basis
        closing = k + 1 == levels or (k + 2 == levels and identity[k + 1] > 0.0)
        if closing and m_rows.shape[0] <= m_rows.shape[1] and threshold[k] > 0.0:
            # exact when the trace bound proves sigma_min >= threshold (no damping needed)
            inverse = spd_inverse(m_rows @ m_rows.T)
            if inverse.shape[0] > 0 and rules_out_damping(
                float(np.trace(inverse)), float(np.sum(inverse * inverse)), threshold[k]
            ):
                y = y + lift(basis, m_rows.T @ (inverse @ residual), top)
                if k + 1 < levels:  # the identity level: (c N)^+ r with N = Z (I - M^+ M) Z^T
                    r_next = b[starts[k + 1] : starts[k + 2]] - a[starts[k + 1] : starts[k + 2]] @ y
                    local = r_next if top else basis.T @ r_next
                    local = local - m_rows.T @ (inverse @ (m_rows @ local))
                    y = y + lift(basis, local, top) / identity[k + 1]
                break
        u, s, vt = np.linalg.svd(m_rows, full_matrices=k + 1 < levels)
        rank = 0
        if s.size > 0 and s[0] > 0.0:
            rank = int(np.sum(s > RCOND * s[0]))
        if rank > 0:
            lam = damping_for(float(s[rank - 1]), threshold[k], max_damping[k])
            lams[k] = lam
            gain = s[:rank] / (s[:rank] * s[:rank] + lam * lam)
            kept = np.ascontiguousarray(vt[:rank].T)
            step = kept @ (gain * (np.ascontiguousarray(u[:, :rank].T) @ residual))
            y = y + lift(basis, step, top)
        if k + 1 < levels:
            rest = np.ascontiguousarray(vt[rank:].T)
            basis = rest if top else basis @ rest
    return y, lams


def lift(basis: np.ndarray, local: np.ndarray, identity: bool) -> np.ndarray:
    """``basis @ local``: coordinates in the free space as a command; ``local`` itself when
    the basis is the identity."""
    return local if identity else basis @ local


def spd_inverse(gram: np.ndarray) -> np.ndarray:
    """``gram^-1 = L^-T L^-1`` from its Cholesky factor ``L``, or an empty array when
    ``gram`` is not positive definite to rounding (a pivot that is not > 0).

    Written as loops: a level has a handful of rows, where a LAPACK call costs more than its
    arithmetic (compiled, these loops take a tenth of ``np.linalg.cholesky`` plus a solve).
    """
    n = gram.shape[0]
    lower = np.zeros((n, n))
    for j in range(n):
        pivot = gram[j, j]
        for k in range(j):
            pivot -= lower[j, k] * lower[j, k]
        if not pivot > 0.0:
            return np.zeros((0, 0))
        lower[j, j] = math.sqrt(pivot)
        for i in range(j + 1, n):
            acc = gram[i, j]
            for k in range(j):
                acc -= lower[i, k] * lower[j, k]
            lower[i, j] = acc / lower[j, j]
    lower_inv = np.zeros((n, n))  # forward substitution of the identity
    for j in range(n):
        lower_inv[j, j] = 1.0 / lower[j, j]
        for i in range(j + 1, n):
            acc = 0.0
            for k in range(j, i):
                acc += lower[i, k] * lower_inv[k, j]
            lower_inv[i, j] = -acc / lower[i, i]
    return lower_inv.T @ lower_inv


def within(y: np.ndarray, box: tuple[np.ndarray, np.ndarray], rows: list, tol: float) -> bool:
    """True when ``y`` satisfies the box and every general row to ``tol`` (relative)."""
    lo, hi = box
    slack = tol * (1.0 + np.abs(y))
    if np.any(y < lo - slack) or np.any(y > hi + slack):
        return False
    for r in rows:
        g = r.matrix @ y
        pad = tol * (1.0 + np.abs(g))
        if np.any(g < r.lower - pad) or np.any(g > r.upper + pad):
            return False
    return True


def limited_cascade(
    a: np.ndarray,
    b: np.ndarray,
    starts: np.ndarray,
    lams: np.ndarray,
    y_star: np.ndarray,
    box: tuple[np.ndarray, np.ndarray],
    rows: list,
    regularization: float = 1e-6,
) -> np.ndarray:
    """The cascade of QPs (module docstring) under the box ``lo <= y <= hi`` and the general
    ``rows`` (each with ``matrix``, ``lower``, ``upper``).

    Raises:
        SolverFailure: DAQP finds a level's QP infeasible or fails otherwise.
    """
    nv = a.shape[1]
    lo, hi = box
    mats = [np.eye(nv)] + [r.matrix for r in rows]
    lows = np.concatenate([lo] + [r.lower for r in rows])
    highs = np.concatenate([hi] + [r.upper for r in rows])
    g_all = np.vstack(mats)
    y = np.zeros(nv)
    basis = np.eye(nv)
    for k in range(starts.size - 1):
        if basis.shape[1] == 0:
            break
        rows_a = a[starts[k] : starts[k + 1]]
        rows_b = b[starts[k] : starts[k + 1]]
        az = rows_a @ basis
        lam = float(lams[k])
        mu2 = lam * lam if lam > 0.0 else regularization * (np.vdot(az, az) / nv + 1e-12)
        hessian = az.T @ az + mu2 * (basis.T @ basis)
        linear = az.T @ (rows_a @ y - rows_b) + mu2 * (basis.T @ (y - y_star))
        g = g_all @ basis
        gy = g_all @ y
        upper = np.minimum(highs - gy, _INF)
        lower = np.maximum(lows - gy, -_INF)
        sol, _, flag, _ = daqp.solve(
            np.ascontiguousarray(hessian),
            np.ascontiguousarray(linear),
            np.ascontiguousarray(g),
            np.ascontiguousarray(upper),
            np.ascontiguousarray(lower),
            np.zeros(g.shape[0], dtype=np.intc),
            primal_tol=1e-9,
        )
        if flag != 1:
            if k > 0:
                # the levels above left a feasible y (u = 0 is feasible): keep it rather than
                # stop the run over a lower level's ill-conditioned QP
                break
            raise SolverFailure(
                f"DAQP failed on the top priority level of the limited multi-task solve (exit "
                f"flag {flag}): the limits leave no command"
            )
        y = y + basis @ np.asarray(sol, dtype=float)
        if k + 1 < starts.size - 1:
            _, s, vt = np.linalg.svd(az, full_matrices=True)
            rank = int(np.sum(s > RCOND * s[0])) if s.size and s[0] > 0.0 else 0
            basis = basis @ vt[rank:].T
    return y

"""The numbers of one multi-task step between the tasks' readings and the limits: every
task's law, the weighted rows in priority order, the prioritized projection and the box
test. Plain functions on arrays, which the readable path calls as they are and the
compiled path runs compiled by numba (:mod:`aik_pin.ik.compiled`): one implementation.

Layouts (:class:`~aik_pin.ik.stack.TaskStack` builds them once):

- per-row arrays of every task's rows in the order the tasks were given, shape (M,): the
  error ``e``, ``edot``, the feedforward ``ff``, the weight's square root; ``jac`` (M, nv);
- ``z``: the laws' states, task after task;
- ``laws``: every task's step matrix ``L`` stacked (rows) and left-aligned (columns);
- ``table``: one row of integers per task, columns :data:`T_ROW` ... :data:`T_ROBUST`;
- ``perm``: the rows in priority order (the top level first).
"""

from __future__ import annotations

import math

import numpy as np

from ..limits.joints import joint_box
from ..tasks.so3 import frame_measure, frame_model
from .hierarchy import prioritized_projection

#: Columns of ``table``: first row of the task, its dimension m, first row of its law in
#: ``laws``, the law's rows and columns, first state, state size, the robust term's first
#: row in the law's output (-1: none).
T_ROW, T_DIM, T_LAW, T_LAW_ROWS, T_LAW_COLS, T_STATE, T_STATE_SIZE, T_ROBUST = range(8)


def task_laws(
    e: np.ndarray,
    edot: np.ndarray,
    ff: np.ndarray,
    z: np.ndarray,
    laws: np.ndarray,
    table: np.ndarray,
    robust_gain: np.ndarray,
    rhs: np.ndarray,
    rates: np.ndarray,
) -> None:
    """Each task's law ``[rhs, state rates] = L [e, edot, ff, states]`` plus the robust term
    ``gain * sign(rate)``, written into ``rhs`` (M,) and ``rates`` (S,)."""
    for i in range(table.shape[0]):
        r0, m, l0 = table[i, T_ROW], table[i, T_DIM], table[i, T_LAW]
        n_rows, n_cols = table[i, T_LAW_ROWS], table[i, T_LAW_COLS]
        s0, size, robust = table[i, T_STATE], table[i, T_STATE_SIZE], table[i, T_ROBUST]
        signals = np.empty(n_cols)
        signals[:m] = e[r0 : r0 + m]
        signals[m : 2 * m] = edot[r0 : r0 + m]
        signals[2 * m : 3 * m] = ff[r0 : r0 + m]
        signals[3 * m :] = z[s0 : s0 + size]
        out = np.ascontiguousarray(laws[l0 : l0 + n_rows, :n_cols]) @ signals
        if robust >= 0:
            out[:m] += robust_gain[r0 : r0 + m] * np.sign(out[robust : robust + m])
        rhs[r0 : r0 + m] = out[:m]
        rates[s0 : s0 + size] = out[m:]


def step_command(
    e: np.ndarray,
    edot: np.ndarray,
    ff: np.ndarray,
    z: np.ndarray,
    jac: np.ndarray,
    laws: np.ndarray,
    table: np.ndarray,
    robust_gain: np.ndarray,
    sqrt_w: np.ndarray,
    perm: np.ndarray,
    starts: np.ndarray,
    thresholds: np.ndarray,
    max_dampings: np.ndarray,
    identity: np.ndarray,
    rhs: np.ndarray,
    rates: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The laws, the weighted rows by priority and the projection.

    Returns:
        ``(y, lams, a, b, lam)``: the unlimited command (nv,), each level's damping factor
        (L,), the weighted rows in priority order with their right-hand sides (the QP
        cascade's input when a limit binds), and the largest damping factor.
    """
    task_laws(e, edot, ff, z, laws, table, robust_gain, rhs, rates)
    rows, nv = perm.size, jac.shape[1]
    a = np.empty((rows, nv))
    b = np.empty(rows)
    for j in range(rows):
        k = perm[j]
        a[j] = sqrt_w[k] * jac[k]
        b[j] = sqrt_w[k] * rhs[k]
    y, lams = prioritized_projection(a, b, starts, thresholds, max_dampings, identity)
    return y, lams, a, b, float(np.max(lams))


def inside_box(y: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float) -> bool:
    """True when every ``lo - tol (1 + |y|) <= y <= hi + tol (1 + |y|)``."""
    for j in range(y.size):
        slack = tol * (1.0 + abs(y[j]))
        if y[j] < lo[j] - slack or y[j] > hi[j] + slack:
            return False
    return True


def fused_step(
    placements: np.ndarray,
    jacobians: np.ndarray,
    jdots: np.ndarray,
    frames: np.ndarray,
    frame_rows: np.ndarray,
    frame_targets: np.ndarray,
    v: np.ndarray,
    x: np.ndarray,
    xdot: np.ndarray,
    e: np.ndarray,
    jac: np.ndarray,
    drift: np.ndarray,
    xdot_d: np.ndarray,
    xddot_d: np.ndarray,
    order: int,
    z: np.ndarray,
    laws: np.ndarray,
    table: np.ndarray,
    robust_gain: np.ndarray,
    sqrt_w: np.ndarray,
    perm: np.ndarray,
    starts: np.ndarray,
    thresholds: np.ndarray,
    max_dampings: np.ndarray,
    identity: np.ndarray,
    rhs: np.ndarray,
    rates: np.ndarray,
    box: np.ndarray,
    p: np.ndarray,
    h: float,
    gain: float,
    flags: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, np.ndarray, bool]:
    """One step from the frames' arrays to the unlimited command and the joint box.

    The frame tasks (``frames``: per task its first row, dimension and first entry of
    ``frame_rows``, the rows of the 6 it keeps) are read from their placement (4x4),
    ``J`` and ``Jdot`` (6, nv) by :func:`~aik_pin.ik.so3.frame_measure` and
    :func:`~aik_pin.ik.so3.frame_model`; the other tasks' rows of ``x``, ``xdot``, ``e``,
    ``jac`` and ``drift`` are already filled. Then ``edot = xdot_d - xdot``, the
    feedforward, :func:`step_command`, and the joint box of
    :func:`~aik_pin.limits.joints.joint_box` (``box = [upper, lower, accel2 (2 nv),
    velocity, accel]`` stacked, used when ``flags`` has a 1).

    Returns:
        ``(y, lams, a, b, lam, lo, hi, inside)``: ``inside`` tells whether ``y`` is
        finite and within the joint box (:func:`inside_box`).
    """
    for f in range(frames.shape[0]):
        r0, m, k0 = frames[f, 0], frames[f, 1], frames[f, 2]
        rows = frame_rows[k0 : k0 + m]
        place = placements[f]
        pos = np.ascontiguousarray(place[:3, 3])
        rot = np.ascontiguousarray(place[:3, :3])
        twist = jacobians[f] @ v
        frame_measure(
            pos,
            rot,
            twist,
            frame_targets[f],
            rows,
            x[r0 : r0 + m],
            xdot[r0 : r0 + m],
            e[r0 : r0 + m],
        )
        frame_model(jacobians[f], jdots[f], v, rows, jac[r0 : r0 + m], drift[r0 : r0 + m])
    edot = xdot_d - xdot
    ff = xddot_d - drift if order == 2 else xdot_d.copy()
    y, lams, a, b, lam = step_command(
        e,
        edot,
        ff,
        z,
        jac,
        laws,
        table,
        robust_gain,
        sqrt_w,
        perm,
        starts,
        thresholds,
        max_dampings,
        identity,
        rhs,
        rates,
    )
    nv = v.size
    if flags[0] + flags[1] + flags[2] > 0:
        lo, hi = joint_box(
            p,
            v,
            box[:nv],
            box[nv : 2 * nv],
            box[2 * nv : 4 * nv],
            box[4 * nv : 5 * nv],
            box[5 * nv : 6 * nv],
            h,
            order,
            gain,
            flags,
        )
    else:
        lo, hi = np.full(nv, -np.inf), np.full(nv, np.inf)
    finite = True
    for j in range(nv):
        finite = finite and math.isfinite(y[j])
    inside = finite and inside_box(y, lo, hi, 1e-12)
    return y, lams, a, b, lam, lo, hi, inside

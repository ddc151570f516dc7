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
- ``perm``: the rows in priority order (the top level first);
- ``frames``, ``joints``: per frame task and per joint-space task read here, its first
  row, dimension and first entry of its index arrays.

:func:`euler_tick` is one whole tick of the semi-implicit Euler loop of
:func:`aik_pin.track_tasks` from the Pinocchio arrays to the next velocity: the step, the
record of the sample, the checks and the update. Only the Pinocchio calls, tasks without a
fused form, limits other than one set of joint limits, the QP cascade and ``pin.integrate``
stay in Python.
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
    weights = sqrt_w[perm]
    a = jac[perm] * weights.reshape(-1, 1)
    b = rhs[perm] * weights
    y, lams = prioritized_projection(a, b, starts, thresholds, max_dampings, identity)
    return y, lams, a, b, float(np.max(lams))


def inside_box(y: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float) -> bool:
    """True when every ``lo - tol (1 + |y|) <= y <= hi + tol (1 + |y|)``."""
    for j in range(y.size):
        slack = tol * (1.0 + abs(y[j]))
        if y[j] < lo[j] - slack or y[j] > hi[j] + slack:
            return False
    return True


#: :func:`euler_tick` and :func:`finish_tick` results: the sample is recorded and the
#: velocity advanced; a limit binds (the caller solves the QP and calls
#: :func:`finish_tick`); a task's error passed its bound; a non-finite command; a joint
#: speed beyond the bound. The last three end the run after recording the sample.
TICK_OK, TICK_LIMITED, TICK_BOUND, TICK_NONFINITE, TICK_SPEED = range(5)


def joint_measure(
    q: np.ndarray,
    v: np.ndarray,
    q_index: np.ndarray,
    v_index: np.ndarray,
    ref: np.ndarray,
    x_d: np.ndarray,
    x: np.ndarray,
    xdot: np.ndarray,
    e: np.ndarray,
    jac: np.ndarray,
    drift: np.ndarray,
) -> None:
    """A joint-space task's rows on joints whose coordinate is one entry of ``q``:
    ``x = q[q_index] - ref``, ``xdot = v[v_index]``, ``e = x_d - x``, ``J`` the rows of the
    identity at ``v_index``, drift 0; written into ``x``, ``xdot``, ``e``, ``drift`` (m,) and
    ``jac`` (m, nv)."""
    for i in range(q_index.size):
        x[i] = q[q_index[i]] - ref[i]
        xdot[i] = v[v_index[i]]
        e[i] = x_d[i] - x[i]
        drift[i] = 0.0
        jac[i] = 0.0
        jac[i, v_index[i]] = 1.0


def fused_step(
    k: int,
    placements: np.ndarray,
    jacobians: np.ndarray,
    jdots: np.ndarray,
    frames: np.ndarray,
    frame_rows: np.ndarray,
    frame_targets: np.ndarray,
    joints: np.ndarray,
    joint_q: np.ndarray,
    joint_v: np.ndarray,
    joint_ref: np.ndarray,
    x_d: np.ndarray,
    q: np.ndarray,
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
    """Sample ``k``'s step from the frames' arrays to the unlimited command and the joint
    box; ``frame_targets`` (N, frames, 6), ``x_d``, ``xdot_d``, ``xddot_d`` (N, M) are the
    targets on the run's time grid.

    The frame tasks (``frames``: per task its first row, dimension and first entry of
    ``frame_rows``, the rows of the 6 it keeps) are read from their placement (4x4),
    ``J`` and ``Jdot`` (6, nv) by :func:`~aik_pin.ik.so3.frame_measure` and
    :func:`~aik_pin.ik.so3.frame_model`; the joint-space tasks (``joints``, with
    ``joint_q``, ``joint_v``, ``joint_ref`` indexed like ``frame_rows``) by
    :func:`joint_measure` against their rows of ``x_d``; the other tasks' rows of ``x``,
    ``xdot``, ``e``, ``jac`` and ``drift`` are already filled. Then ``edot = xdot_d - xdot``, the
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
            frame_targets[k, f],
            rows,
            x[r0 : r0 + m],
            xdot[r0 : r0 + m],
            e[r0 : r0 + m],
        )
        frame_model(jacobians[f], jdots[f], v, rows, jac[r0 : r0 + m], drift[r0 : r0 + m])
    for j in range(joints.shape[0]):
        r0, m, k0 = joints[j, 0], joints[j, 1], joints[j, 2]
        joint_measure(
            q,
            v,
            joint_q[k0 : k0 + m],
            joint_v[k0 : k0 + m],
            joint_ref[k0 : k0 + m],
            x_d[k, r0 : r0 + m],
            x[r0 : r0 + m],
            xdot[r0 : r0 + m],
            e[r0 : r0 + m],
            jac[r0 : r0 + m],
            drift[r0 : r0 + m],
        )
    edot = xdot_d[k] - xdot
    ff = xddot_d[k] - drift if order == 2 else xdot_d[k].copy()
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


def finish_tick(
    k: int,
    n: int,
    y: np.ndarray,
    lam: float,
    limited: bool,
    q: np.ndarray,
    v: np.ndarray,
    z: np.ndarray,
    rates: np.ndarray,
    x: np.ndarray,
    e: np.ndarray,
    order: int,
    dt: float,
    bound_rows: np.ndarray,
    max_speed: float,
    qs: np.ndarray,
    vs: np.ndarray,
    qdds: np.ndarray,
    zs: np.ndarray,
    lams: np.ndarray,
    limited_rec: np.ndarray,
    x_rec: np.ndarray,
    e_rec: np.ndarray,
) -> int:
    """Record sample ``k`` of ``n`` and take the semi-implicit Euler step of the velocity
    and the law states: ``w = v + dt y`` (order 2) or ``w = y`` (order 1) into ``vs[k +
    1]``, ``z += dt rates`` in place (not after the last sample); ``q`` is advanced by the
    caller (``q (+) dt w`` needs Pinocchio).

    Returns:
        :data:`TICK_OK`, or :data:`TICK_BOUND` (an error row beyond ``bound_rows``),
        :data:`TICK_NONFINITE` (``y``) or :data:`TICK_SPEED` (``|w| >= max_speed``).
    """
    qs[k] = q
    zs[k] = z
    lams[k] = lam
    limited_rec[k] = limited
    x_rec[k] = x
    e_rec[k] = e
    for j in range(e.size):
        if abs(e[j]) > bound_rows[j]:
            return TICK_BOUND
    if not math.isfinite(float(y @ y)):
        return TICK_NONFINITE
    w = vs[k + 1]
    fastest = 0.0
    for j in range(y.size):
        w[j] = v[j] + dt * y[j] if order == 2 else y[j]
        qdds[k, j] = y[j] if order == 2 else (w[j] - v[j]) / dt
        fastest = max(fastest, abs(w[j]))
    if k + 1 < n:
        for j in range(z.size):
            z[j] += dt * rates[j]
    if not fastest < max_speed:
        return TICK_SPEED
    return TICK_OK


def euler_tick(
    k: int,
    n: int,
    decide: bool,
    placements: np.ndarray,
    jacobians: np.ndarray,
    jdots: np.ndarray,
    frames: np.ndarray,
    frame_rows: np.ndarray,
    frame_targets: np.ndarray,
    joints: np.ndarray,
    joint_q: np.ndarray,
    joint_v: np.ndarray,
    joint_ref: np.ndarray,
    x_d: np.ndarray,
    q: np.ndarray,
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
    dt: float,
    gain: float,
    flags: np.ndarray,
    bound_rows: np.ndarray,
    max_speed: float,
    y_out: np.ndarray,
    lams_out: np.ndarray,
    a_out: np.ndarray,
    b_out: np.ndarray,
    lo_out: np.ndarray,
    hi_out: np.ndarray,
    qs: np.ndarray,
    vs: np.ndarray,
    qdds: np.ndarray,
    zs: np.ndarray,
    lams: np.ndarray,
    limited_rec: np.ndarray,
    x_rec: np.ndarray,
    e_rec: np.ndarray,
) -> int:
    """One tick of sample ``k``: :func:`fused_step` (its arguments), then, when ``decide``
    (the joint box is the only limit) and the command is finite and inside the box, or no
    limit binds, :func:`finish_tick`. The step's arrays go to the ``*_out`` buffers.

    Returns:
        :data:`TICK_LIMITED` when a limit binds or ``decide`` is False (nothing recorded:
        the caller settles the limits and calls :func:`finish_tick`), else
        :func:`finish_tick`'s result.
    """
    y, level_lams, a, b, lam, lo, hi, inside = fused_step(
        k,
        placements,
        jacobians,
        jdots,
        frames,
        frame_rows,
        frame_targets,
        joints,
        joint_q,
        joint_v,
        joint_ref,
        x_d,
        q,
        v,
        x,
        xdot,
        e,
        jac,
        drift,
        xdot_d,
        xddot_d,
        order,
        z,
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
        box,
        p,
        dt,
        gain,
        flags,
    )
    y_out[:] = y
    lams_out[:] = level_lams
    a_out[:] = a
    b_out[:] = b
    lo_out[:] = lo
    hi_out[:] = hi
    finite = math.isfinite(float(y @ y))
    if not decide or (finite and not inside):
        return TICK_LIMITED
    return finish_tick(
        k,
        n,
        y_out,
        lam,
        False,
        q,
        v,
        z,
        rates,
        x,
        e,
        order,
        dt,
        bound_rows,
        max_speed,
        qs,
        vs,
        qdds,
        zs,
        lams,
        limited_rec,
        x_rec,
        e_rec,
    )

"""The compiled step: everything between one kinematics pass and the next, in one call.

numba functions (compiled on first use, cached on disk) over the buffers that
:mod:`aik_pin.sim.compiled` lays out. The Pinocchio calls stay in Python; these functions
take their results (the frame placement as a 4x4 matrix, the full 6xN frame Jacobian and
its time variation) and do the rest of a step with the arithmetic of the readable path
(:mod:`aik_pin.sim.closed_loop`, :mod:`aik_pin.sim.integrators`):

- the measured task pose (translation rows; ``planar``'s unwrapped angle about z) and
  velocity ``J v``, and the drift ``Jdot v`` (or both given, when an uncertainty edits them);
- ``z = [e, edot, ff, states]``, the law ``y = L z`` and the robust sign term;
- the posture term and the damped solve with the trace bound of
  :meth:`~aik_pin.controllers.linalg.DampedInverse.solve_fast` (trusted as
  :func:`~aik_pin.controllers.linalg.rules_out_damping` says), damped from the smallest
  singular value as :meth:`~aik_pin.controllers.linalg.DampedInverse.solve` (a return
  code hands a singular or non-finite system, or one with more rows than joints, back
  to Python);
- the semi-implicit Euler update and the recorded sample row, or a tracker tick's command.

Every function reads its sizes, offsets and constants from one parameter array ``par``
whose last four rows are: the integers (indices ``I_*``), the floats (``F_*``), the robust
gain, the rest posture. ``buf`` is the loop's one working vector (offsets ``I_O*``).

No kernel calls itself: numba's on-disk cache of a self-recursive function crashes the
process that loads it. The error model is numpy's (no zero-division checks; every
division here has a nonzero divisor).
"""

from __future__ import annotations

import hashlib
import inspect
import math
import os
from pathlib import Path

import numpy as np

from ..controllers import linalg
from ..extras import require

require("numba", "fast", "the compiled step")  # MissingExtra, not a bare ImportError
from numba import njit  # noqa: E402

#: Plain Python functions of other modules that the kernels call, compiled here as they are
#: (one implementation for both paths).
SHARED = (linalg.rules_out_damping,)


def _invalidate_on_shared_edits() -> None:
    """Make numba recompile after an edit of a :data:`SHARED` function.

    numba's disk cache of a kernel is keyed by this file's time stamp and does not notice an
    edit of a function the kernel calls from another module (a documented limit). The
    sources of :data:`SHARED` are hashed; when the hash differs from the one stored beside
    the cache, this file's time stamp is renewed, which invalidates every cached kernel.
    Nothing happens where the package folder is read-only (an installed, unedited copy).
    """
    digest = hashlib.sha256("".join(inspect.getsource(f) for f in SHARED).encode()).hexdigest()
    stamp = Path(__file__).with_name("__pycache__") / "kernels.shared.sha256"
    try:
        if stamp.read_text(encoding="ascii") == digest:
            return
    except OSError:
        pass
    try:
        os.utime(__file__)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest, encoding="ascii")
    except OSError:
        pass


_invalidate_on_shared_edits()
rules_out_damping = njit(cache=True, error_model="numpy")(linalg.rules_out_damping)

# integer row of ``par``
I_M, I_NV, I_NQ, I_ORDER, I_S, I_ROBUST, I_REDUNDANT, I_VECTOR, I_UNWRAP, I_GIVEN = range(10)
I_LIMITED, I_OZ, I_OY, I_OMEAS, I_OPREV, I_OQ, I_OV, I_OCMD, I_OPOST, I_OLAM = range(10, 20)
I_OZDOT, I_OWORK, I_RQ, I_RV, I_RQDD, I_RLAM, I_RXM, I_RE, I_RST, I_ORK = range(20, 30)
I_ROWS = 30
N_INTS = 31  # then the task rows (m), then the rows of J to read (m)
# float row of ``par``
F_DT, F_THRESHOLD, F_MAX_DAMPING, F_KN, F_DN, F_ERR, F_SPEED = range(7)

#: Return codes (NOT_FINITE: the measured q or qdot; BAD_COMMAND: a tick's command or states).
OK, SOLVE_IN_PYTHON, CHECK_DIVERGENCE, LIMIT_IN_PYTHON, NOT_FINITE, BAD_COMMAND = range(6)

_TWO_PI = 2.0 * math.pi


@njit(cache=True, error_model="numpy")
def _law(par, buf, q, v, d, H, J, Jd, commit):  # noqa: N803 (H, J as in the docs)
    """Measure, form the law and solve; the command lands in ``buf[OCMD:]``. Returns OK,
    SOLVE_IN_PYTHON (damping needed, singular or non-finite) or LIMIT_IN_PYTHON."""
    ip = par.shape[0] - 4
    m, nv, order = int(par[ip, I_M]), int(par[ip, I_NV]), int(par[ip, I_ORDER])
    oz, oy, om = int(par[ip, I_OZ]), int(par[ip, I_OY]), int(par[ip, I_OMEAS])
    op, oc, opo = int(par[ip, I_OPREV]), int(par[ip, I_OCMD]), int(par[ip, I_OPOST])
    ow = int(par[ip, I_OWORK])
    rows, jrows = I_ROWS, I_ROWS + m
    # measured pose: translation rows, or planar's angle unwrapped against the previous one
    for i in range(m):
        r = int(par[ip, rows + i])
        if r < 3:
            buf[om + i] = H[r, 3]
        else:
            phi = math.atan2(H[1, 0], H[0, 0])
            last = buf[op + i]
            delta = phi - last
            buf[om + i] = last + (delta - _TWO_PI * np.rint(delta / _TWO_PI))
    if par[ip, I_UNWRAP] > 0 and commit:
        for i in range(m):
            buf[op + i] = buf[om + i]
    # velocity J v and drift Jdot v, unless the caller wrote them (an uncertainty's edits)
    if par[ip, I_GIVEN] == 0:
        for i in range(m):
            r = int(par[ip, jrows + i])
            acc = 0.0
            for j in range(nv):
                acc += J[r, j] * v[j]
            buf[om + m + i] = acc
            if order == 2:
                acc = 0.0
                for j in range(nv):
                    acc += Jd[r, j] * v[j]
                buf[om + 2 * m + i] = acc
    # z = [x_d, xdot_d, ff] - [x, xdot, Jdot v] (then the states), y = L z
    for i in range(3 * m):
        buf[oz + i] = d[i] - buf[om + i]
    n_out, n_in = par.shape[0] - 4, (3 + int(par[ip, I_S])) * m
    for i in range(n_out):
        acc = 0.0
        for j in range(n_in):
            acc += par[i, j] * buf[oz + j]
        buf[oy + i] = acc
    robust = int(par[ip, I_ROBUST])
    if robust >= 0:
        for i in range(m):
            buf[oy + i] += par[ip + 2, i] * np.sign(buf[oy + robust + i])
    # posture term of a redundant task: -K_n (q - q_rest) [- D_n qdot]
    redundant = par[ip, I_REDUNDANT] > 0
    if redundant:
        kn, dn = par[ip + 1, F_KN], par[ip + 1, F_DN]
        for j in range(nv):
            p = (q[j] - par[ip + 3, j]) * -kn
            if order == 2:
                p = p - v[j] * dn
            buf[opo + j] = p
    code = _solve(par, buf, J, ip, m, nv, oy, oc, opo, ow, jrows, redundant)
    if code == OK and par[ip, I_LIMITED] > 0:
        return LIMIT_IN_PYTHON
    return code


@njit(cache=True, error_model="numpy")
def _solve(par, buf, J, ip, m, nv, oy, oc, opo, ow, jrows, redundant):  # noqa: N803
    """``J y = rhs`` as :meth:`DampedInverse.solve_fast` then :meth:`DampedInverse.solve`:
    one LU with partial pivoting of ``[G | b | I]`` (``G = J``, or ``J J^T`` for a redundant
    task); when the trace of ``G^-1`` cannot rule damping out, ``sigma_min`` from the
    singular values, and the damped system ``J J^T + lambda^2 I`` if it is below the
    threshold. Returns OK, or SOLVE_IN_PYTHON (more rows than joints, a zero pivot, or a
    non-finite ``J`` or ``rhs``)."""
    if nv < m:
        return SOLVE_IN_PYTHON
    for i in range(m):
        if not math.isfinite(buf[oy + i]):
            return SOLVE_IN_PYTHON
        for j in range(nv):
            if not math.isfinite(J[int(par[ip, jrows + i]), j]):
                return SOLVE_IN_PYTHON
    direct, width = nv == m, 2 * m + 1
    _fill(par, buf, J, ip, m, nv, oy, opo, ow, jrows, redundant, direct, 0.0)
    if not _eliminate(buf, ow, m, width):
        return SOLVE_IN_PYTHON
    trace, norm2 = 0.0, 0.0  # trace((J J^T)^-1) (||J^-1||_F^2 for a square J), ||G^-1||_F^2
    for i in range(m):
        for c in range(m):
            a = buf[ow + i * width + m + 1 + c]
            norm2 += a * a
        if not direct:
            trace += buf[ow + i * width + m + 1 + i]
    if direct:
        trace, norm2 = norm2, 0.0
    threshold, max_damping = par[ip + 1, F_THRESHOLD], par[ip + 1, F_MAX_DAMPING]
    lam = 0.0
    if max_damping > 0.0 and not rules_out_damping(trace, norm2, threshold):
        rows = np.empty((m, nv))
        for i in range(m):
            for j in range(nv):
                rows[i, j] = J[int(par[ip, jrows + i]), j]
        sigma_min = np.linalg.svd(rows)[1][m - 1]
        if sigma_min < threshold:  # else the undamped solution stands
            lam = max_damping * math.sqrt(1.0 - (sigma_min / threshold) ** 2)
            direct = False
            _fill(par, buf, J, ip, m, nv, oy, opo, ow, jrows, redundant, False, lam * lam)
            if not _eliminate(buf, ow, m, width):
                return SOLVE_IN_PYTHON
    if direct:
        for i in range(m):
            buf[oc + i] = buf[ow + i * width + m]
    else:
        for j in range(nv):
            acc = 0.0
            for i in range(m):
                acc += J[int(par[ip, jrows + i]), j] * buf[ow + i * width + m]
            buf[oc + j] = acc + buf[opo + j] if redundant else acc
    buf[int(par[ip, I_OLAM])] = lam
    return OK


@njit(cache=True, error_model="numpy")
def _fill(par, buf, J, ip, m, nv, oy, opo, ow, jrows, redundant, direct, lam2):  # noqa: N803
    """``[G | b | I]`` in ``buf[ow:]``: ``G = J`` (``direct``) or ``J J^T + lam2 I``, and
    ``b = rhs`` (``- J posture`` for a redundant task)."""
    width = 2 * m + 1
    for i in range(m):
        r = int(par[ip, jrows + i])
        for c in range(m):
            if direct:
                g = J[r, c]
            else:
                rc = int(par[ip, jrows + c])
                g = 0.0
                for j in range(nv):
                    g += J[r, j] * J[rc, j]
                if c == i:
                    g += lam2
            buf[ow + i * width + c] = g
        b = buf[oy + i]
        if redundant:
            for j in range(nv):
                b -= J[r, j] * buf[opo + j]
        buf[ow + i * width + m] = b
        for c in range(m):
            buf[ow + i * width + m + 1 + c] = 1.0 if c == i else 0.0


@njit(cache=True, error_model="numpy")
def _eliminate(buf, ow, m, width):
    """Gaussian elimination with partial pivoting of the m x width block at ``buf[ow:]``,
    then back substitution of its last ``width - m`` columns; False on a zero pivot."""
    for col in range(m):
        best, pivot = -1.0, col
        for i in range(col, m):
            a = abs(buf[ow + i * width + col])
            if a > best:
                best, pivot = a, i
        if best == 0.0:
            return False
        if pivot != col:
            for c in range(width):
                a = buf[ow + col * width + c]
                buf[ow + col * width + c] = buf[ow + pivot * width + c]
                buf[ow + pivot * width + c] = a
        diag = buf[ow + col * width + col]
        for i in range(col + 1, m):
            f = buf[ow + i * width + col] / diag
            if f != 0.0:
                for c in range(col, width):
                    buf[ow + i * width + c] -= f * buf[ow + col * width + c]
    for col in range(m, width):
        for i in range(m - 1, -1, -1):
            acc = buf[ow + i * width + col]
            for c in range(i + 1, m):
                acc -= buf[ow + i * width + c] * buf[ow + c * width + col]
            buf[ow + i * width + col] = acc / buf[ow + i * width + i]
    return True


@njit(cache=True, error_model="numpy")
def euler_step(k, stage, rec, par, buf, desired, H, J, Jd):  # noqa: N803
    """Semi-implicit Euler step k of ``track()``, from ``stage`` 0 (the start), 1 (the
    command is in ``buf``) or 2 (the divergence check passed). Returns OK or the code of
    the part Python must do before calling again with the next stage."""
    ip = par.shape[0] - 4
    m, nv, nq, order = int(par[ip, I_M]), int(par[ip, I_NV]), int(par[ip, I_NQ]), par[ip, I_ORDER]
    oq, ov, oc, oz = (
        int(par[ip, I_OQ]),
        int(par[ip, I_OV]),
        int(par[ip, I_OCMD]),
        int(par[ip, I_OZ]),
    )
    rv, dt = int(par[ip, I_RV]), par[ip + 1, F_DT]
    q, v = buf[oq : oq + nq], buf[ov : ov + nv]
    if stage == 0:
        code = _law(par, buf, q, v, desired[k], H, J, Jd, True)
        if code != OK:
            return code
    if stage <= 1:
        s_m = int(par[ip, I_S]) * m
        rec[k, int(par[ip, I_RLAM])] = buf[int(par[ip, I_OLAM])]
        rxm, re, rst, rqdd = (
            int(par[ip, I_RXM]),
            int(par[ip, I_RE]),
            int(par[ip, I_RST]),
            int(par[ip, I_RQDD]),
        )
        om = int(par[ip, I_OMEAS])
        for i in range(2 * m):
            rec[k, rxm + i] = buf[om + i]
        for i in range(m):
            rec[k, re + i] = buf[oz + i]
        for i in range(s_m):
            rec[k, rst + i] = buf[oz + 3 * m + i]
        ee, vv = 0.0, 0.0
        for j in range(nv):
            c = buf[oc + j]
            if order == 2:
                rec[k, rqdd + j] = c
                w = v[j] + c * dt
            else:
                rec[k, rqdd + j] = (c - v[j]) / dt
                w = c
            rec[k + 1, rv + j] = w
            vv += w * w
        for i in range(m):
            ee += buf[oz + i] * buf[oz + i]
        if not (ee < par[ip + 1, F_ERR] and vv < par[ip + 1, F_SPEED]):
            return CHECK_DIVERGENCE
    if k + 1 < rec.shape[0] - 1:
        oy, rq = int(par[ip, I_OY]), int(par[ip, I_RQ])
        for i in range(int(par[ip, I_S]) * m):
            buf[oz + 3 * m + i] += buf[oy + m + i] * dt
        for j in range(nv):
            v[j] = rec[k + 1, rv + j]
        if par[ip, I_VECTOR] > 0:
            for j in range(nq):
                q[j] = q[j] + v[j] * dt
                rec[k + 1, rq + j] = q[j]
    return OK


@njit(cache=True, error_model="numpy")
def tick(par, buf, q, v, d, H, J, Jd, since, h, out):  # noqa: N803
    """One tracker tick: advance the states by ``since`` [s] with the previous rates, form
    the command and write ``[qddot, qdot_ref, q_ref, x_d, x, error]`` into ``out``
    (``q_ref`` only on a vector-space arm). With ``since < 0`` only the part after a
    Python solve runs (``buf`` holds the command). Returns OK, NOT_FINITE (q or qdot),
    SOLVE_IN_PYTHON, LIMIT_IN_PYTHON or BAD_COMMAND (``qddot``, ``h qdot_ref`` or a state
    not finite, or beyond 1e154 so that their squares overflow: never returned)."""
    ip = par.shape[0] - 4
    m, nv, nq, order = int(par[ip, I_M]), int(par[ip, I_NV]), int(par[ip, I_NQ]), par[ip, I_ORDER]
    oz, oy, oc, ozd = (
        int(par[ip, I_OZ]),
        int(par[ip, I_OY]),
        int(par[ip, I_OCMD]),
        int(par[ip, I_OZDOT]),
    )
    s_m = int(par[ip, I_S]) * m
    if since >= 0.0:
        acc = 0.0
        for j in range(nq):
            acc += q[j] * q[j]
        for j in range(nv):
            acc += v[j] * v[j]
        if not math.isfinite(acc):
            return NOT_FINITE
        if since > 0.0:
            for i in range(s_m):
                buf[oz + 3 * m + i] += buf[ozd + i] * since
        code = _law(par, buf, q, v, d, H, J, Jd, True)
        if code != OK:
            return code
    for i in range(s_m):
        buf[ozd + i] = buf[oy + m + i]
    for j in range(nv):
        c = buf[oc + j]
        if order == 2:
            out[j] = c
            out[nv + j] = v[j] + h * c
        else:
            out[j] = (c - v[j]) / h if h > 0.0 else 0.0
            out[nv + j] = c
    if par[ip, I_VECTOR] > 0:
        for j in range(nq):
            out[2 * nv + j] = q[j] + h * out[nv + j]
    base, om = 2 * nv + nq, int(par[ip, I_OMEAS])
    for i in range(m):
        out[base + i] = d[i]
        out[base + m + i] = buf[om + i]
        out[base + 2 * m + i] = buf[oz + i]
    # as Tracker.step: the squares of qddot, h qdot_ref and the states sum to a finite number
    acc = 0.0
    for j in range(nv):
        w = h * out[nv + j]
        acc += out[j] * out[j] + w * w
    for i in range(s_m):
        acc += buf[oz + 3 * m + i] * buf[oz + 3 * m + i]
    return OK if math.isfinite(acc) else BAD_COMMAND


@njit(cache=True, error_model="numpy")
def rk4_stage(k, stage, rec, par, buf, desired, desired_mid, H, J, Jd):  # noqa: N803
    """Stage 1-4 of RK4 step k (``stage + 10``: after a Python solve), then the next
    stage's ``(q, qdot, z)`` in ``buf``; 5 commits step k after Python's divergence check.
    Returns OK, SOLVE_IN_PYTHON or CHECK_DIVERGENCE (after stage 4, or stage 1 of the
    last step; ``buf`` then holds the next state)."""
    ip = par.shape[0] - 4
    m, nv, nq, order = int(par[ip, I_M]), int(par[ip, I_NV]), int(par[ip, I_NQ]), par[ip, I_ORDER]
    oq, ov, oc, oz = (
        int(par[ip, I_OQ]),
        int(par[ip, I_OV]),
        int(par[ip, I_OCMD]),
        int(par[ip, I_OZ]),
    )
    oy, s_m, dt = int(par[ip, I_OY]), int(par[ip, I_S]) * m, par[ip + 1, F_DT]
    rq = int(par[ip, I_ORK])  # base q, v, z, then the sums dq, dv, dz, then c1
    rv, rz = rq + nq, rq + nq + nv
    sq, sv = rz + s_m, rz + s_m + nv
    sz, c1 = sv + nv, sv + nv + s_m
    q, v, zs = buf[oq : oq + nq], buf[ov : ov + nv], buf[oz + 3 * m : oz + 3 * m + s_m]
    last = k + 1 >= rec.shape[0] - 1
    if stage == 5:
        _rk4_commit(k, rec, par, buf, q, v, zs, rq, rv, rz)
        return OK
    s = stage % 10
    if stage < 10:
        if s == 1:
            for i in range(s_m):
                zs[i] = buf[rz + i]
        d = desired[k] if s == 1 else (desired_mid[k] if s < 4 else desired[k + 1])
        code = _law(par, buf, q, v, d, H, J, Jd, s == 1)
        if code != OK:
            return code
    half = 0.5 * dt
    weight = 1.0 if s == 1 or s == 4 else 2.0
    if s == 1:
        rec[k, int(par[ip, I_RLAM])] = buf[int(par[ip, I_OLAM])]
        rxm, re, rst = int(par[ip, I_RXM]), int(par[ip, I_RE]), int(par[ip, I_RST])
        om, rqdd = int(par[ip, I_OMEAS]), int(par[ip, I_RQDD])
        for i in range(2 * m):
            rec[k, rxm + i] = buf[om + i]
        for i in range(m):
            rec[k, re + i] = buf[oz + i]
        for i in range(s_m):
            rec[k, rst + i] = buf[rz + i]
        for j in range(nv):
            c = buf[oc + j]
            rec[k, rqdd + j] = c if order == 2 else (c - v[j]) / dt
            buf[c1 + j] = c
            buf[sv + j], buf[sq + j] = 0.0, 0.0
        for i in range(s_m):
            buf[sz + i] = 0.0
        if last:
            rvv = int(par[ip, I_RV])
            for j in range(nv):
                w = v[j] + dt * buf[c1 + j] if order == 2 else buf[c1 + j]
                rec[k + 1, rvv + j] = w
            return CHECK_DIVERGENCE
    # accumulate this stage: dq += w v (order 1: w c), dv += w c, dz += w r
    for j in range(nv):
        c = buf[oc + j]
        buf[sq + j] += weight * v[j] if order == 2 else weight * c
        buf[sv + j] += weight * c
    for i in range(s_m):
        buf[sz + i] += weight * buf[oy + m + i]
    if s < 4:  # the next stage's state from the base one
        h = half if s < 3 else dt
        for j in range(nq):
            q[j] = buf[rq + j] + h * (v[j] if order == 2 else buf[oc + j])
        for j in range(nv):
            c = buf[oc + j]
            v[j] = buf[rv + j] + h * c if order == 2 else c
        for i in range(s_m):
            zs[i] = buf[rz + i] + h * buf[oy + m + i]
        return OK
    sixth = dt / 6.0
    finite = True
    for j in range(nq):
        q[j] = buf[rq + j] + sixth * buf[sq + j]
        finite = finite and math.isfinite(q[j])
    rvv, vv = int(par[ip, I_RV]), 0.0
    for j in range(nv):
        w = buf[rv + j] + sixth * buf[sv + j] if order == 2 else buf[c1 + j]
        v[j] = w
        rec[k + 1, rvv + j] = w
        vv += w * w
    for i in range(s_m):
        zs[i] = buf[rz + i] + sixth * buf[sz + i]
        finite = finite and math.isfinite(zs[i])
    ee = 0.0
    for i in range(m):
        ee += rec[k, int(par[ip, I_RE]) + i] ** 2
    if finite and ee < par[ip + 1, F_ERR] and vv < par[ip + 1, F_SPEED]:
        _rk4_commit(k, rec, par, buf, q, v, zs, rq, rv, rz)
        return OK
    return CHECK_DIVERGENCE


@njit(cache=True, error_model="numpy")
def _rk4_commit(k, rec, par, buf, q, v, zs, rq, rv, rz):
    """The next state becomes the base of step k + 1 (and sample k + 1's q)."""
    ip = par.shape[0] - 4
    for j in range(q.size):
        buf[rq + j] = q[j]
        rec[k + 1, int(par[ip, I_RQ]) + j] = q[j]
    for j in range(v.size):
        buf[rv + j] = v[j]
    for i in range(zs.size):
        buf[rz + i] = zs[i]

"""The compiled step: the part of a step between the measurement and ``pin.integrate``.

numba functions (compiled on first use, cached on disk) over the buffers that
:mod:`aik_pin.sim.compiled` lays out. They only orchestrate: every piece of arithmetic is a
plain function that the readable path (:class:`~aik_pin.sim.closed_loop.ClosedLoop`'s
``rates``, :func:`aik_pin.sim.integrators.euler`, :meth:`aik_pin.sim.tracker.Tracker.step`)
calls too, compiled here as it is (:data:`SHARED`):

- the measurement of a built-in task map without uncertainty: pose, ``J v``, ``Jdot v``
  and the task's rows of ``J`` from the placement and the 6xnv ``J`` and ``Jdot``
  (:func:`~aik_pin.model.tasks.measurement_into`, with
  :func:`~aik_pin.model.tasks.unwrap_angle` and :func:`~aik_pin.model.tasks.remainder`), and
  ``q - q_rest`` on a vector space (:func:`~aik_pin.controllers.posture.offset_into`);
- the law's signals and matrix with its sign term (:func:`closed_loop.task_signals_into`,
  :func:`closed_loop.law_into`);
- the posture term (:func:`~aik_pin.controllers.posture.posture_into`) and the damped solve
  (:func:`~aik_pin.controllers.linalg.damped_solve_into`, with
  :func:`~aik_pin.controllers.linalg.rules_out_damping` and
  :func:`~aik_pin.controllers.linalg.damping_from_sigma`);
- the semi-implicit Euler update and its cheap divergence test
  (:func:`integrators.euler_joint_into`, :func:`integrators.euler_states_into`,
  :func:`integrators.within_bounds`), a tick's command and its test
  (:func:`tracker.tick_command_into`, :func:`tracker.command_finite`).

Python calls Pinocchio (``computeJointJacobiansTimeVariation``, the frame placement, ``J``
and ``Jdot``) and passes the arrays. What the kernels do not measure themselves (``I_MEASURE``
0: an uncertainty, a task map's own pose), Python fills with the readable code before each
call (:meth:`ClosedLoop.measure`): the measured ``[x, xdot, Jdot v]``, the task's ``J``
(shape (m, nv)), ``q (-) q_rest``; so does ``pin.difference`` off a vector space
(``I_OFFSET`` 0). ``pin.integrate`` and RK4's stages stay in Python (RK4's loop is the
readable one, over :func:`command`).

Every kernel reads its sizes, offsets and constants from one parameter array ``par`` of
four rows: the integers (indices ``I_*``), the floats (``F_*``), the robust gain, the task's
rows. ``buf``
is the loop's one working vector (offsets ``I_O*``). A return code hands back to Python
what a kernel does not do. The error model is numpy's.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..controllers import linalg, posture
from ..extras import require
from ..model import tasks
from ..numba_cache import invalidate_on_edits
from . import closed_loop, integrators, tracker

require("numba", "fast", "the compiled step")  # MissingExtra, not a bare ImportError
import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

#: Plain Python functions of other modules that the kernels call, compiled here as they are
#: (one implementation for both paths). A shared function may call another one of its own
#: module only (numba caches it by its own file's time stamp).
SHARED = (
    tasks.remainder,
    tasks.unwrap_angle,
    tasks.measurement_into,
    posture.offset_into,
    linalg.rules_out_damping,
    linalg.damping_from_sigma,
    linalg.damped_solve_into,
    posture.posture_into,
    closed_loop.task_signals_into,
    closed_loop.law_into,
    integrators.euler_joint_into,
    integrators.euler_states_into,
    integrators.within_bounds,
    tracker.tick_command_into,
    tracker.command_finite,
)


def _invalidate_on_shared_edits() -> None:
    """Make numba recompile the kernels after an edit of a :data:`SHARED` function (their
    cache is keyed by this file's time stamp: :func:`aik_pin.numba_cache.invalidate_on_edits`)."""
    stamp = Path(__file__).with_name("__pycache__") / "kernels.shared.sha256"
    invalidate_on_edits(SHARED, stamp, [__file__])


_invalidate_on_shared_edits()
_COMPILED: dict[str, Any] = {}


def _shared(function: Callable[..., Any]) -> Any:
    """``function`` compiled as it is, its calls of earlier :data:`SHARED` functions
    resolved to their compiled versions (a copy of the function with those globals)."""
    names = function.__code__.co_names
    scope = dict(function.__globals__)
    scope.update({name: f for name, f in _COMPILED.items() if name in names})
    copy = types.FunctionType(
        function.__code__, scope, function.__name__, function.__defaults__, function.__closure__
    )
    copy.__module__, copy.__qualname__ = function.__module__, function.__qualname__
    copy.__doc__ = function.__doc__
    compiled = njit(cache=True, error_model="numpy")(copy)
    _COMPILED[function.__name__] = compiled
    return compiled


@njit(cache=True, error_model="numpy")
def lu_solve(lhs, rhs):
    """numba's binding of LAPACK ``gesv`` in place of :func:`linalg.lu_solve`'s SciPy one
    (which numba cannot call): the same routine, raising on a zero pivot alike."""
    return np.linalg.solve(lhs, rhs)


_COMPILED["lu_solve"] = lu_solve
for _function in SHARED:
    _shared(_function)
remainder = _COMPILED["remainder"]
unwrap_angle = _COMPILED["unwrap_angle"]
measurement_into = _COMPILED["measurement_into"]
offset_into = _COMPILED["offset_into"]
rules_out_damping = _COMPILED["rules_out_damping"]
damping_from_sigma = _COMPILED["damping_from_sigma"]
damped_solve_into = _COMPILED["damped_solve_into"]
posture_into = _COMPILED["posture_into"]
task_signals_into = _COMPILED["task_signals_into"]
law_into = _COMPILED["law_into"]
euler_joint_into = _COMPILED["euler_joint_into"]
euler_states_into = _COMPILED["euler_states_into"]
within_bounds = _COMPILED["within_bounds"]
tick_command_into = _COMPILED["tick_command_into"]
command_finite = _COMPILED["command_finite"]

# integer row of ``par``
I_M, I_NV, I_ORDER, I_S, I_ROBUST, I_REDUNDANT, I_LIMITED = range(7)
I_OZ, I_OY, I_OMEAS, I_OCMD, I_OPOST, I_OLAM, I_OZDOT, I_OWORK, I_OTMP = range(7, 16)
I_RV, I_RQDD, I_RLAM, I_RXM, I_RE, I_RST, I_RQ = range(16, 23)
I_MEASURE, I_OFFSET, I_UNWRAP, I_NQ = range(23, 27)
I_OPREV, I_OREST, I_OJAC, I_OJACD = range(27, 31)
N_INTS = 31
# float row of ``par``
F_DT, F_THRESHOLD, F_MAX_DAMPING, F_KN, F_DN, F_ERR, F_SPEED, F_HUGE = range(8)

#: Return codes (BAD_COMMAND: a tick's command or states not finite).
OK, SOLVE_IN_PYTHON, CHECK_DIVERGENCE, LIMIT_IN_PYTHON, BAD_COMMAND = range(5)


@njit(cache=True, error_model="numpy")
def command(matrix, par, buf, d, q, v, H, J, Jd, commit):  # noqa: N803 (H, J as in the docs)
    """Measure (``I_MEASURE``: from the placement ``H`` and the 6xnv ``J``, ``Jd``; else
    Python wrote the measurement into ``buf``), then the law and the solve: the command
    lands in ``buf[OCMD:]``, the state rates in ``buf[OY + m:]``. Returns OK,
    SOLVE_IN_PYTHON (a system for :meth:`DampedInverse.solve`) or LIMIT_IN_PYTHON."""
    ints, floats = par[0], par[1]
    m, nv, s = int(ints[I_M]), int(ints[I_NV]), int(ints[I_S])
    oz, oy, olam = int(ints[I_OZ]), int(ints[I_OY]), int(ints[I_OLAM])
    om, oc, opo = int(ints[I_OMEAS]), int(ints[I_OCMD]), int(ints[I_OPOST])
    ow, ot = int(ints[I_OWORK]), int(ints[I_OTMP])
    oj, ojd = int(ints[I_OJAC]), int(ints[I_OJACD])
    jac = buf[oj : oj + m * nv].reshape((m, nv))
    if ints[I_MEASURE] > 0:
        op = int(ints[I_OPREV])
        measurement_into(
            H,
            J,
            Jd,
            v,
            par[3, :m],
            ints[I_ORDER] == 2,
            buf[op : op + m],
            commit and ints[I_UNWRAP] > 0,
            buf[om : om + 3 * m],
            jac,
            buf[ojd : ojd + m * nv].reshape((m, nv)),
        )
    if ints[I_OFFSET] > 0:
        orest, nq = int(ints[I_OREST]), int(ints[I_NQ])
        offset_into(q, buf[orest : orest + nq], buf[opo : opo + nv])
    z, y = buf[oz : oz + (3 + s) * m], buf[oy : oy + (1 + s) * m]
    task_signals_into(d, buf[om : om + 3 * m], z)
    law_into(matrix, z, par[2, :m], int(ints[I_ROBUST]), y)
    redundant = ints[I_REDUNDANT] > 0
    post = buf[opo : opo + nv]
    if redundant:  # buf[OPOST:] holds q (-) q_rest
        posture_into(
            post, v, floats[F_KN], floats[F_DN], ints[I_ORDER] == 2, post, buf[ot : ot + nv]
        )
    work = buf[ow : ow + m * (m + 1)].reshape((m, m + 1))
    threshold, max_damping = floats[F_THRESHOLD], floats[F_MAX_DAMPING]
    lam = damped_solve_into(
        jac, y[:m], post, redundant, threshold, max_damping, work, buf[oc : oc + nv]
    )
    if lam < 0.0:
        return SOLVE_IN_PYTHON
    buf[olam] = lam
    return LIMIT_IN_PYTHON if ints[I_LIMITED] > 0 else OK


@njit(cache=True, error_model="numpy")
def euler_step(k, stage, rec, matrix, par, buf, desired, H, J, Jd):  # noqa: N803
    """Semi-implicit Euler step k of ``track()`` after Python's Pinocchio calls, from ``stage``
    0 (the start), 1 (the command is in ``buf``) or 2 (the divergence check passed): the
    sample row k of ``rec``, ``rec``'s velocity row k + 1 and the states. Returns OK or the
    code of the part Python must do before calling again with the next stage."""
    ints, floats = par[0], par[1]
    m, nv, s_m = int(ints[I_M]), int(ints[I_NV]), int(ints[I_S]) * int(ints[I_M])
    oz, oy, oc, ot = int(ints[I_OZ]), int(ints[I_OY]), int(ints[I_OCMD]), int(ints[I_OTMP])
    rv, dt = int(ints[I_RV]), floats[F_DT]
    v = rec[k, rv : rv + nv]
    if stage == 0:
        rq = int(ints[I_RQ])
        q = rec[k, rq : rq + int(ints[I_NQ])]
        code = command(matrix, par, buf, desired[k], q, v, H, J, Jd, True)
        if code != OK:
            return code
    if stage <= 1:
        rec[k, int(ints[I_RLAM])] = buf[int(ints[I_OLAM])]
        rxm, re, rst = int(ints[I_RXM]), int(ints[I_RE]), int(ints[I_RST])
        om, rqdd = int(ints[I_OMEAS]), int(ints[I_RQDD])
        rec[k, rxm : rxm + 2 * m] = buf[om : om + 2 * m]
        rec[k, re : re + m] = buf[oz : oz + m]
        rec[k, rst : rst + s_m] = buf[oz + 3 * m : oz + 3 * m + s_m]
        v_next = rec[k + 1, rv : rv + nv]
        euler_joint_into(
            int(ints[I_ORDER]), dt, v, buf[oc : oc + nv], v_next, rec[k, rqdd : rqdd + nv]
        )
        if not within_bounds(buf[oz : oz + m], v_next, floats[F_ERR], floats[F_SPEED]):
            return CHECK_DIVERGENCE
    if k + 1 < rec.shape[0] - 1:
        zs = buf[oz + 3 * m : oz + 3 * m + s_m]
        euler_states_into(zs, buf[oy + m : oy + m + s_m], dt, buf[ot : ot + s_m])
    return OK


@njit(cache=True, error_model="numpy")
def tick(matrix, par, buf, q, v, d, H, J, Jd, since, h, out):  # noqa: N803
    """One tracker tick after Python's Pinocchio calls: advance the states by ``since`` [s]
    with the previous rates, form the command and write ``[qddot, qdot_ref, (q_ref: left
    to Python), x_d, x, error]`` into ``out``. With ``since < 0`` only the part after a
    Python solve runs (``buf`` holds the command). Returns OK, SOLVE_IN_PYTHON,
    LIMIT_IN_PYTHON or BAD_COMMAND (``qddot``, ``h qdot_ref`` or a state beyond 1e154 or
    not finite: never returned)."""
    ints, floats = par[0], par[1]
    m, nv, s_m = int(ints[I_M]), int(ints[I_NV]), int(ints[I_S]) * int(ints[I_M])
    oz, oy, oc = int(ints[I_OZ]), int(ints[I_OY]), int(ints[I_OCMD])
    ozd, ot = int(ints[I_OZDOT]), int(ints[I_OTMP])
    zs = buf[oz + 3 * m : oz + 3 * m + s_m]
    if since >= 0.0:
        if since > 0.0:
            euler_states_into(zs, buf[ozd : ozd + s_m], since, buf[ot : ot + s_m])
        code = command(matrix, par, buf, d, q, v, H, J, Jd, True)
        if code != OK:
            return code
    buf[ozd : ozd + s_m] = buf[oy + m : oy + m + s_m]
    qddot, qdot_ref = out[:nv], out[nv : 2 * nv]
    tick_command_into(int(ints[I_ORDER]), h, v, buf[oc : oc + nv], qddot, qdot_ref)
    base, om = out.size - 3 * m, int(ints[I_OMEAS])
    out[base : base + m] = d[:m]
    out[base + m : base + 2 * m] = buf[om : om + m]
    out[base + 2 * m : base + 3 * m] = buf[oz : oz + m]
    return OK if command_finite(qddot, qdot_ref, h, zs, floats[F_HUGE]) else BAD_COMMAND

"""The loops of the compiled path: semi-implicit Euler, RK4 and a tracker's tick.

Each is the readable loop of :mod:`aik_pin.sim.integrators` or
:meth:`aik_pin.sim.tracker.Tracker.step` with the rate evaluation, the update and the
recording replaced by one call of a kernel of :mod:`aik_pin.sim.kernels` per evaluation
(through its compiled entry point: :meth:`CompiledStep.entry`), after the Pinocchio calls
of :attr:`CompiledStep.kinematics`. A kernel's return code hands back to Python what it
does not do: the divergence message, a damped or singular solve, the limited solve.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, SolverFailure
from .closed_loop import ClosedLoop
from .compiled import CompiledStep
from .integrators import NONFINITE_MODEL, Divergence, Recorder, _stopped

# Tracker imports this module; its Command is read at call time (a circular import).
from . import tracker as _tracker  # noqa: E402  isort: skip

if TYPE_CHECKING:
    from .tracker import Command, Tracker

_UNIT = (8,)  # the strides of a C-ordered float64 vector


def euler_compiled(
    loop: ClosedLoop,
    rec: Recorder,
    t: np.ndarray,
    desired: np.ndarray,
    dt: float,
    max_error: np.ndarray,
    max_speed: float,
    divergence: Divergence,
) -> tuple[bool, str, int]:
    """:func:`euler` with one compiled call per step (:mod:`aik_pin.sim.kernels`); the
    states are the loop's own (``loop.z_view``)."""
    c, n = loop.compiled, t.size
    assert c is not None
    k_ = c.k
    c.set_step(
        dt, float(np.min(max_error)) ** 2 * (1 - 1e-9), (max_speed**2) * (1 - 1e-9), rec.columns
    )
    q, v, table, par, buf = c.q, c.v, rec.table, c.par, c.buf
    q[:], v[:] = rec.q[0], rec.v[0]
    kinematics, vector = c.kinematics, c.vector
    ok, check, pmodel = k_.OK, k_.CHECK_DIVERGENCE, loop.measured.model
    step = None
    for k in range(n):
        placement, jac, jdot = kinematics(t[k], q, v)
        if step is None:  # the kernel for these types (the same every step)
            step = c.entry("euler_step", k, 0, table, par, buf, desired, placement, jac, jdot)
        code = step(k, 0, table, par, buf, desired, placement, jac, jdot)
        while code != ok:
            if code == check:
                v_next = rec.v[k + 1]
                reason = divergence(rec.e[k], v_next, max_error, max_speed)
                if reason and loop.bound and not loop.model_finite():
                    reason = NONFINITE_MODEL
                if reason:
                    return _stopped(rec, k, reason, float(t[k]))
                code = step(k, 2, table, par, buf, desired, placement, jac, jdot)
            else:
                try:
                    c.finish_in_python(code, jac, q, v)
                except SolverFailure as exc:  # track() stops the run at this step
                    exc.t = float(t[k])
                    raise
                code = step(k, 1, table, par, buf, desired, placement, jac, jdot)
        if not vector and k + 1 < n:
            q[:] = pin.integrate(pmodel, q, v * dt)
            rec.q[k + 1] = q
    return True, "ok", n


def rk4_compiled(
    loop: ClosedLoop,
    rec: Recorder,
    t: np.ndarray,
    desired: np.ndarray,
    desired_mid: np.ndarray,
    z: np.ndarray,
    dt: float,
    max_error: np.ndarray,
    max_speed: float,
    divergence: Divergence,
) -> tuple[bool, str, int]:
    """:func:`rk4` with one compiled call per evaluation (:func:`kernels.rk4_stage`), on
    arms whose ``integrate`` is ``q + v``."""
    c, n = loop.compiled, t.size
    assert c is not None
    k_ = c.k
    c.set_step(
        dt, float(np.min(max_error)) ** 2 * (1 - 1e-9), (max_speed**2) * (1 - 1e-9), rec.columns
    )
    q, v, zs, table, par, buf = c.q, c.v, loop.z_view, rec.table, c.par, c.buf
    q[:], v[:], zs[:] = rec.q[0], rec.v[0], z
    kinematics, ok, check = c.kinematics, k_.OK, k_.CHECK_DIVERGENCE
    nq, nv = q.size, v.size
    base = c.rk4_base
    base[:nq], base[nq : nq + nv], base[nq + nv : nq + nv + z.size] = q, v, z
    half = 0.5 * dt
    stage_fn = None
    for k in range(n):
        tk = float(t[k])
        for stage, ts in ((1, tk), (2, tk + half), (3, tk + half), (4, tk + dt)):
            placement, jac, jdot = kinematics(ts, q, v)
            if stage_fn is None:  # the kernel for these types (the same every stage)
                args = (table, par, buf, desired, desired_mid, placement, jac, jdot)
                stage_fn = c.entry("rk4_stage", k, stage, *args)
            code = stage_fn(k, stage, table, par, buf, desired, desired_mid, placement, jac, jdot)
            if code == k_.SOLVE_IN_PYTHON:
                c.finish_in_python(code, jac, q, v, commit=stage == 1)
                code = stage_fn(
                    k, stage + 10, table, par, buf, desired, desired_mid, placement, jac, jdot
                )
            if code == check:
                reason = divergence(rec.e[k], rec.v[k + 1], max_error, max_speed)
                if not reason and not (np.all(np.isfinite(zs)) and np.all(np.isfinite(q))):
                    reason = "non-finite state"
                if reason and loop.bound and not loop.model_finite():
                    reason = NONFINITE_MODEL
                if reason:
                    return _stopped(rec, k, reason, tk)
                if stage == 1:  # the last sample: no step follows
                    return True, "ok", n
                stage_fn(k, 5, table, par, buf, desired, desired_mid, placement, jac, jdot)
            elif code != ok:
                raise RuntimeError(f"unexpected code {code} from the compiled RK4 stage")
    return True, "ok", n


def compiled_tick(
    tracker: Tracker, c: CompiledStep, t: float, q: np.ndarray, qdot: np.ndarray
) -> Command:
    """:meth:`Tracker.step` (of ``tracker``) in one compiled call after the kinematics
    (:func:`kernels.tick`)."""
    if not tracker._plain(q, qdot):
        q, qdot = tracker._measured(q, qdot)
    if q.strides != _UNIT or qdot.strides != _UNIT:  # the warmed entry takes C-ordered ones
        q, qdot = np.ascontiguousarray(q), np.ascontiguousarray(qdot)
    since = tracker._since(t)
    desired = tracker.desired.at(t)
    since = float(since)
    h = tracker.period if tracker.period is not None else since
    loop = c.loop
    loop.horizon = h
    placement, jac, jdot = c.kinematics(t, q, qdot)
    out = np.empty(c.tick_size)
    k = c.k
    if c.tick_entry is None:  # a loop made compiled after its tracker's reset (track())
        c.warm_tick(q, qdot, desired, h)
    tick = c.tick_entry
    if c.tick_types is not None:  # the first tick: the types the reset warmed, or compile
        args = (c.par, c.buf, q, qdot, desired, placement, jac, jdot, since, h, out)
        if c.types(args) != c.tick_types:
            tick = c.tick_entry = c.entry("tick", *args)
        c.tick_types = None
    code = tick(c.par, c.buf, q, qdot, desired, placement, jac, jdot, since, h, out)
    if code != k.OK and code != k.BAD_COMMAND:
        if code == k.NOT_FINITE:
            raise InvalidInput(f"expected finite q and qdot, got {q.tolist()}, {qdot.tolist()}")
        try:
            c.finish_in_python(code, jac, q, qdot)
        except SolverFailure as exc:
            exc.t = t
            raise
        code = tick(c.par, c.buf, q, qdot, desired, placement, jac, jdot, -1.0, h, out)
    if code == k.BAD_COMMAND:
        raise tracker.not_finite(t, since)
    tracker._t = t
    a, b, d, e, f = c.tick_slices
    if not c.vector:
        out[b:d] = pin.integrate(loop.measured.model, q, h * out[a:b])
    lam = c.buf[c.lam_index]
    return _tracker.Command(
        t, out[:a], out[a:b], out[b:d], out[d:e], out[e:f], out[f:], lam, h, loop.order
    )

"""The loops of the compiled path: semi-implicit Euler and a tracker's tick.

Each is the readable loop of :func:`aik_pin.sim.integrators.euler` or
:meth:`aik_pin.sim.tracker.Tracker.step` with the law, the solve, the update and the
recording replaced by one call of a kernel of :mod:`aik_pin.sim.kernels` per step
(through its compiled entry point: :meth:`CompiledStep.entry`), after the Pinocchio calls
(:attr:`CompiledStep.kinematics`; the kernel measures from their arrays) and before
``pin.integrate``. A kernel's return
code hands back to Python what it does not do: the divergence message, a singular solve,
the limited solve. RK4 runs its readable loop over :attr:`CompiledStep.rates`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import SolverFailure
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
    """:func:`euler` with one compiled call per step (:func:`kernels.euler_step`); the
    states are the loop's own (``loop.z_view``)."""
    c, n = loop.compiled, t.size
    assert c is not None
    k_ = c.k
    c.set_step(
        dt, float(np.min(max_error)) ** 2 * (1 - 1e-9), (max_speed**2) * (1 - 1e-9), rec.columns
    )
    table, matrix, par, buf = rec.table, c.matrix, c.par, c.buf
    kinematics, integrate, multiply = c.kinematics, pin.integrate, np.multiply
    jac = loop.jacobian
    out_q, out_v, tmp_nv = rec.q, rec.v, np.empty(loop.nv)
    ok, check, pmodel = k_.OK, k_.CHECK_DIVERGENCE, loop.measured.model
    step = None
    for k in range(n):
        q, v = out_q[k], out_v[k]
        placement, full, full_dot = kinematics(t[k], q, v)
        if step is None:  # the kernel for these types (the same every step)
            step = c.entry(
                "euler_step", k, 0, table, matrix, par, buf, desired, placement, full, full_dot
            )
        code = step(k, 0, table, matrix, par, buf, desired, placement, full, full_dot)
        while code != ok:
            if code == check:
                reason = divergence(rec.e[k], out_v[k + 1], max_error, max_speed)
                if reason and loop.bound and not loop.model_finite():
                    reason = NONFINITE_MODEL
                if reason:
                    return _stopped(rec, k, reason, float(t[k]))
                code = step(k, 2, table, matrix, par, buf, desired, placement, full, full_dot)
            else:
                try:
                    c.finish_in_python(code, jac, q, v)
                except SolverFailure as exc:  # track() stops the run at this step
                    exc.t = float(t[k])
                    raise
                code = step(k, 1, table, matrix, par, buf, desired, placement, full, full_dot)
        if k + 1 < n:
            out_q[k + 1] = integrate(pmodel, q, multiply(out_v[k + 1], dt, out=tmp_nv))
    return True, "ok", n


def compiled_tick(
    tracker: Tracker, c: CompiledStep, t: float, q: np.ndarray, qdot: np.ndarray
) -> Command:
    """:meth:`Tracker.step` (of ``tracker``) in one compiled call after the measurement
    (:func:`kernels.tick`)."""
    q, qdot = tracker._measured(q, qdot)
    if q.strides != _UNIT or qdot.strides != _UNIT:  # the warmed entry takes C-ordered ones
        q, qdot = np.ascontiguousarray(q), np.ascontiguousarray(qdot)
    since = float(tracker._since(t))
    desired = tracker.desired.at(t)
    h = tracker.period if tracker.period is not None else since
    loop = c.loop
    loop.horizon = h
    placement, full, full_dot = c.kinematics(t, q, qdot)
    jac = loop.jacobian
    out = np.empty(c.tick_size)
    k = c.k
    if c.tick_entry is None:  # a loop made compiled after its tracker's reset (track())
        c.warm_tick(q, qdot, desired, h)
    tick = c.tick_entry
    if c.tick_types is not None:  # the first tick: the types the reset warmed, or compile
        args = (c.matrix, c.par, c.buf, q, qdot, desired, placement, full, full_dot, since, h, out)
        if c.types(args) != c.tick_types:
            tick = c.tick_entry = c.entry("tick", *args)
        c.tick_types = None
    code = tick(c.matrix, c.par, c.buf, q, qdot, desired, placement, full, full_dot, since, h, out)
    if code != k.OK and code != k.BAD_COMMAND:
        try:
            c.finish_in_python(code, jac, q, qdot)
        except SolverFailure as exc:
            exc.t = t
            raise
        code = tick(
            c.matrix, c.par, c.buf, q, qdot, desired, placement, full, full_dot, -1.0, h, out
        )
    if code == k.BAD_COMMAND:
        raise tracker.not_finite(t, since)
    tracker._t = t
    a, b, d, e, f = c.tick_slices
    out[b:d] = pin.integrate(loop.measured.model, q, h * out[a:b])
    lam = c.buf[c.lam_index]
    return _tracker.Command(
        t, out[:a], out[a:b], out[b:d], out[d:e], out[e:f], out[f:], lam, h, loop.order
    )

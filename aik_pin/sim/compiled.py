"""The compiled path of a closed loop: its parameter array, the Python around each
compiled step (:mod:`aik_pin.sim.kernels`), and the rare parts left to Python.

The readable path (:class:`~aik_pin.sim.closed_loop.ClosedLoop`'s ``rates``) is the
reference; this one runs the same functions (the kernels compile them as they are) with
one compiled call per step, so the numbers agree to rounding (``tests/test_compiled.py``).
It is used unless ``AIK_PIN_COMPILED=0`` is set, numba is missing, or the loop is one it
does not cover (:func:`unsupported`): a task with its own pose or error (``pose``, whose
error is the SO(3) log map), or a one-joint arm.

What stays in Python, per step: the Pinocchio calls (``computeJointJacobiansTimeVariation``,
the frame placement, ``J`` and ``Jdot``, whose arrays the kernel reads and measures from
with the readable path's :func:`~aik_pin.model.tasks.measurement_into`); off a vector space
``pin.difference(q_rest, q)`` of a redundant task; with an uncertainty, the whole readable
measurement (:meth:`ClosedLoop.measure`), which fills the buffers the kernel reads;
``pin.integrate``; with joint limits, the limited solve's box test and QP
(:meth:`~aik_pin.controllers.limited.LimitedInverse.limit`) and the anti-windup; and a
solve with more task rows than joints, a singular or a non-finite system
(:meth:`DampedInverse.solve`, counted in :attr:`CompiledStep.python_solves`; the kernel
damps near singular configurations itself).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..controllers.antiwindup import freeze_windup
from ..errors import SolverFailure
from ..model.tasks import PlanarTask, Task

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

if TYPE_CHECKING:
    from .closed_loop import ClosedLoop

#: A tick's command or state beyond this is refused as not finite: its square overflows.
HUGE = 1e154

#: Environment variable: ``0`` the readable Python path, ``1`` the compiled one whenever it
#: covers the loop, unset (or ``auto``) the compiled one for long runs (:func:`wanted`).
SWITCH = "AIK_PIN_COMPILED"

#: Automatic choice of ``track()``: a run of at least this many rate evaluations (steps,
#: four per RK4 step) goes compiled (a tracker chooses at its reset: :func:`tracker_wants`).
#: Importing numba and loading the cached kernels costs about 0.3-0.5 s once per process,
#: and a step saves 10-40 us, so a shorter run would end later. The choice depends on the
#: run alone, never on what the process ran before, so a run gives the same numbers in any
#: process.
AUTO_EVALUATIONS = 20_000


def kernels() -> Any:
    """The compiled functions (imported, hence compiled or read from the cache, on first use)."""
    from . import kernels as module

    return module


def mode() -> str:
    """``"0"``, ``"1"`` or ``"auto"``: the value of :data:`SWITCH`."""
    value = os.environ.get(SWITCH, "auto").strip().lower()
    return value if value in ("0", "1") else "auto"


def available() -> bool:
    """Whether numba is installed (the compiled path needs it)."""
    if f"{__package__}.kernels" in sys.modules:
        return True
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def wanted(evaluations: float) -> bool:
    """Whether a loop of ``evaluations`` rate evaluations should take the compiled path:
    never with ``AIK_PIN_COMPILED=0`` or without numba; always with ``1``; otherwise when
    ``evaluations >= AUTO_EVALUATIONS``."""
    choice = mode()
    if choice == "0" or (choice == "auto" and evaluations < AUTO_EVALUATIONS):
        return False
    return available()


def batch_wants() -> bool:
    """Whether the runs of ``aik-pin reproduce`` take the compiled path, whatever their
    length: yes unless ``AIK_PIN_COMPILED=0`` or numba is missing. The kernels load once per
    process, so its many short runs gain too (a 4000-step three-link run: about 7 times less
    CPU); the numbers are those of the readable path. A user's sweep keeps the choice by run
    length: on a cold cache its workers would compile first, and Ctrl-C cannot stop a worker
    inside a compile."""
    return mode() != "0" and available()


@contextlib.contextmanager
def batch_switch() -> Iterator[None]:
    """Within the block, processes started from this one (a sweep's workers) take the
    compiled path for every run when :func:`batch_wants` (``AIK_PIN_COMPILED=1`` in the
    environment, restored after)."""
    if mode() != "auto" or not batch_wants():
        yield
        return
    previous = os.environ.get(SWITCH)
    os.environ[SWITCH] = "1"
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop(SWITCH, None)
        else:
            os.environ[SWITCH] = previous


def tracker_wants(choice: bool | None) -> bool:
    """Whether a :class:`~aik_pin.sim.tracker.Tracker` takes the compiled path, decided at
    its reset and fixed until the next one: ``choice`` when given; else from
    :data:`SWITCH`: ``0`` no, ``1`` or unset yes (a tracker serves a loop of unknown
    length, and its reset pays the one-time cost). Never without numba."""
    if choice is None:
        choice = mode() != "0"
    return bool(choice) and available()


def unsupported(loop: ClosedLoop) -> str:
    """Why the compiled path does not cover ``loop``, or ``""``."""
    task = loop.measured.task
    if getattr(loop.controller, "peer", False):
        return f"the {loop.controller.law} law solves its own step"
    if type(task) not in (Task, PlanarTask):
        return f"the {task.name!r} task has its own pose or error"
    if loop.nv < 2:
        return "a one-joint arm"
    return ""


class CompiledStep:
    """The compiled path of one :class:`ClosedLoop`: parameters, and the Python around it.

    Attributes:
        matrix: The law's matrix ``L`` (:class:`~aik_pin.controllers.base.LawKernel`).
        par: Parameter array: the integers, floats, robust gain and task row rows
            (:mod:`aik_pin.sim.kernels`).
        cmd: View of the loop's buffer: the command.
        python_solves: Steps whose solve went through :meth:`DampedInverse.solve` (more
            rows than joints, singular or non-finite).
        rates: The loop's rate function on this path (the readable ``rates``' signature).
    """

    def __init__(self, loop: ClosedLoop, offsets: dict[str, int]):
        from . import kernels as k

        self.loop, self.k = loop, k
        ctrl, m, nv, nq = loop.controller, loop.m, loop.nv, loop.nq
        kern = loop.kernel
        self.matrix = np.ascontiguousarray(kern.matrix, dtype=float)
        par = np.zeros((4, max(k.N_INTS, 8, m)))
        ints, floats = par[0], par[1]
        ints[k.I_M], ints[k.I_NV], ints[k.I_ORDER] = m, nv, loop.order
        ints[k.I_S] = loop.n_states
        ints[k.I_ROBUST] = -1 if kern.robust_gain is None else kern.robust.start
        ints[k.I_REDUNDANT] = m < nv
        ints[k.I_LIMITED] = loop.limited_inverse is not None
        ints[k.I_NQ], ints[k.I_UNWRAP] = nq, loop.measured.task.unwrapped
        #: The kernel measures itself (:attr:`ClosedLoop.builtin_measurement`).
        self.builtin = loop.builtin_measurement
        ints[k.I_MEASURE] = self.builtin
        ints[k.I_OFFSET] = self.builtin and m < nv and loop.vector_space
        for name, index in (
            ("z", k.I_OZ),
            ("y", k.I_OY),
            ("meas", k.I_OMEAS),
            ("cmd", k.I_OCMD),
            ("post", k.I_OPOST),
            ("lam", k.I_OLAM),
            ("zdot", k.I_OZDOT),
            ("work", k.I_OWORK),
            ("tmp", k.I_OTMP),
            ("prev", k.I_OPREV),
            ("rest", k.I_OREST),
            ("jac", k.I_OJAC),
            ("jac_dot", k.I_OJACD),
        ):
            ints[index] = offsets[name]
        par[3, :m] = loop.rows
        floats[k.F_THRESHOLD] = ctrl.inverse.threshold
        floats[k.F_MAX_DAMPING] = ctrl.inverse.max_damping
        floats[k.F_KN], floats[k.F_DN] = ctrl.posture_gain, ctrl.posture_damping
        floats[k.F_HUGE] = HUGE
        if kern.robust_gain is not None:
            par[2, :m] = kern.robust_gain
        self.par, self.buf = par, loop.buffer
        work = self.buf[offsets["work"] : offsets["work"] + m * (m + 1)].reshape(m, m + 1)
        work[:, 1:] = np.eye(m)  # the solve's [b | I]
        self.cmd = self.buf[offsets["cmd"] : offsets["cmd"] + nv]
        self.lam_index = offsets["lam"]
        self.posture = self.buf[offsets["post"] : offsets["post"] + nv] if m < nv else None
        self.python_solves = 0
        #: :func:`kernels.tick` without the dispatcher, once a tick has fixed its types.
        self.tick_entry: Any = None
        #: The types :attr:`tick_entry` was warmed for; the first tick checks its own
        #: against them (an entry point does not), then sets this to ``None``.
        self.tick_types: tuple[Any, ...] | None = None
        #: A tick's output ``[qddot, qdot_ref, q_ref, x_d, x, error]`` and where each ends.
        self.tick_size = 2 * nv + nq + 3 * m
        self.tick_slices = (nv, 2 * nv, 2 * nv + nq, 2 * nv + nq + m, 2 * nv + nq + 2 * m)
        self.kinematics = self._build_kinematics()
        self.rates = self._build_rates()

    def _build_kinematics(self) -> Any:
        """``kinematics(t, q, v, commit) -> (H, J, Jdot)``, what the kernels read: with
        :attr:`builtin`, Pinocchio's placement and 6xnv frame Jacobians (and off a vector
        space ``pin.difference(q_rest, q)`` into the buffer); else the readable measurement
        (:meth:`ClosedLoop.measure`) into the buffers, and placeholders."""
        loop = self.loop
        jac = loop.jacobian
        if not self.builtin:
            measure, copyto, placement = loop.measure, np.copyto, np.zeros((4, 4))

            def measured(t: float, q: np.ndarray, v: np.ndarray, commit: bool = True) -> Any:
                copyto(jac, measure(t, q, v, commit))
                return placement, jac, jac

            return measured
        model, data, fid = loop.model.model, loop.model.data, loop.measured.frame_id
        jtv, ufp = pin.computeJointJacobiansTimeVariation, pin.updateFramePlacement
        gfj, gfjtv, difference = (
            pin.getFrameJacobian,
            pin.getFrameJacobianTimeVariation,
            pin.difference,
        )
        drift = loop.order == 2
        rest, offset = loop.rest, loop.posture_offset
        differ = loop.m < loop.nv and not loop.vector_space

        def kinematics(t: float, q: np.ndarray, v: np.ndarray, commit: bool = True) -> Any:
            jtv(model, data, q, v)
            full = gfj(model, data, fid, _LWA)
            if differ:
                np.copyto(offset, difference(model, rest, q))
            placement = ufp(model, data, fid).homogeneous
            return placement, full, gfjtv(model, data, fid, _LWA) if drift else full

        return kinematics

    def _build_rates(self) -> Any:
        """The rate function of this path: the Pinocchio calls, then one call of
        :func:`kernels.command` (and the parts it hands back)."""
        loop, k = self.loop, self.k
        kinematics, command, ok = self.kinematics, k.command, k.OK
        matrix, par, buf, cmd, lam_index = self.matrix, self.par, self.buf, self.cmd, self.lam_index
        z_states, copyto, jac = loop.z_view, np.copyto, loop.jacobian

        def rates(
            t: float,
            desired: np.ndarray,
            q: np.ndarray,
            v: np.ndarray,
            zs: np.ndarray,
            commit: bool = True,
        ) -> tuple[np.ndarray, float]:
            placement, full, full_dot = kinematics(t, q, v, commit)
            if zs is not z_states:
                copyto(z_states, zs)
            q = np.ascontiguousarray(q, dtype=float)
            v = np.ascontiguousarray(v, dtype=float)
            d = np.ascontiguousarray(desired, dtype=float)
            code = command(matrix, par, buf, d, q, v, placement, full, full_dot, commit)
            if code != ok:
                try:
                    self.finish_in_python(code, jac, q, v, commit)
                except SolverFailure as exc:  # the loops stop the run at this time
                    exc.t = t
                    raise
            return cmd, float(buf[lam_index])

        return rates

    def entry(self, name: str, *args: Any) -> Any:
        """The compiled kernel ``name`` for exactly the types of ``args``, without numba's
        dispatcher (which costs about 0.1 us per argument and call): only for arguments
        whose types stay those of ``args`` (the loop's own arrays, C-ordered float
        arrays), since the entry point does not check them."""
        from numba import typeof

        kernel = getattr(self.k, name)
        signature = tuple(typeof(a) for a in args)
        kernel.compile(signature)
        return kernel.overloads[signature].entry_point

    def warm_tick(self, q: np.ndarray, v: np.ndarray, desired: np.ndarray, h: float) -> None:
        """Compile (or load from numba's cache) :func:`kernels.tick` for the types a tick
        passes and run it once on copies of the buffers, so that no tick compiles
        (:meth:`~aik_pin.sim.tracker.Tracker.reset` calls it). The placement and Jacobians
        are zero ones of the types :attr:`kinematics` returns; nothing the next tick reads
        changes."""
        loop = self.loop
        v = np.ascontiguousarray(v, dtype=float)
        q = np.ascontiguousarray(q, dtype=float)
        placement, full = np.zeros((4, 4)), np.zeros((6, loop.nv))
        d = np.ascontiguousarray(desired, dtype=float)
        par, buf, out = self.par.copy(), self.buf.copy(), np.empty(self.tick_size)
        args = (self.matrix, par, buf, q, v, d, placement, full, full, 0.0, float(h), out)
        self.tick_entry = self.entry("tick", *args)
        self.tick_entry(*args)
        self.tick_types = self.types(args)

    @staticmethod
    def types(args: tuple[Any, ...]) -> tuple[Any, ...]:
        """numba's types of ``args`` (what an entry point is compiled for), arrays taken as
        writable: a kernel compiled for writable ones reads a read-only ``q`` alike."""
        from numba import typeof, types

        found = (typeof(a) for a in args)
        return tuple(t.copy(readonly=False) if isinstance(t, types.Array) else t for t in found)

    def set_step(
        self, dt: float, err_lim: float, speed_lim: float, columns: dict[str, int]
    ) -> None:
        """The Euler step [s], the squared bounds of the cheap divergence test, and where
        each block of the recorder's table starts (:attr:`Recorder.columns`)."""
        k, ints, floats = self.k, self.par[0], self.par[1]
        floats[k.F_DT], floats[k.F_ERR], floats[k.F_SPEED] = dt, err_lim, speed_lim
        for name, index in (
            ("q", k.I_RQ),
            ("v", k.I_RV),
            ("qdd", k.I_RQDD),
            ("lam", k.I_RLAM),
            ("x_xdot", k.I_RXM),
            ("e", k.I_RE),
            ("st", k.I_RST),
        ):
            ints[index] = columns[name]

    def finish_in_python(
        self, code: int, jac: np.ndarray, q: np.ndarray, v: np.ndarray, commit: bool = True
    ) -> None:
        """The parts of a step the kernel handed back (``code``): the damped or singular
        solve, then with joint limits the limited solve and the anti-windup."""
        loop, k = self.loop, self.k
        rhs = loop.kernel.out[: loop.m]
        if code == k.SOLVE_IN_PYTHON:
            cmd, lam = loop.controller.inverse.solve(jac, rhs, self.posture)
            self.python_solves += 1
            self.cmd[:] = cmd
            self.buf[self.lam_index] = lam
        limits = loop.limited_inverse
        if limits is None:
            return
        y, lam, active = limits.limit(
            self.cmd, float(self.buf[self.lam_index]), jac, q, v, loop.horizon, commit
        )
        loop.active = active
        if y is not self.cmd:
            self.cmd[:] = y
        if loop.anti_windup and loop.n_states and active is not limits.none_active and active.any():
            block = loop.zdot.reshape(-1, loop.m)
            np.copyto(block, freeze_windup(block, rhs, jac @ self.cmd))

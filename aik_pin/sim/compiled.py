"""The compiled path of a closed loop: its parameter array, the Pinocchio calls around each
compiled step (:mod:`aik_pin.sim.kernels`), and the rare parts left to Python.

The readable path (:class:`~aik_pin.sim.closed_loop.ClosedLoop`'s ``rates``) is the
reference; this one computes the same numbers (``tests/test_compiled.py`` keeps them equal)
in one compiled call per step. It is used unless ``AIK_PIN_COMPILED=0`` is set, numba is
missing, or the loop is one it does not cover (:func:`unsupported`): a task with its own
pose or error (``pose``, whose error is the SO(3) log map), a one-joint arm, or a redundant
task on an arm whose ``pin.difference`` is not ``q1 - q0`` (continuous or free joints,
``nq != nv``: the kernel's posture term subtracts coordinates).

What stays in Python, per step: the Pinocchio calls; with an uncertainty, its update and
edits of the velocity, ``J`` and ``Jdot v``; with joint limits, the limited solve's box
test and QP (:meth:`~aik_pin.controllers.limited.LimitedInverse.limit`) and the
anti-windup; a solve with more task rows than joints, a zero pivot or a non-finite
system (:meth:`DampedInverse.solve`, counted in :attr:`CompiledStep.python_solves`; the
kernel damps near singular configurations itself); and, on arms that are not a vector
space (continuous or free joints), ``pin.integrate``.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..controllers.antiwindup import freeze_windup
from ..model.tasks import PlanarTask, Task

if TYPE_CHECKING:
    from .closed_loop import ClosedLoop

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Joints whose ``integrate`` is ``q + v`` (nq = nv = 1).
VECTOR_JOINTS = frozenset(
    "JointModel" + name
    for name in ("RX", "RY", "RZ", "PX", "PY", "PZ", "RevoluteUnaligned", "PrismaticUnaligned")
)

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
    if type(task) not in (Task, PlanarTask):
        return f"the {task.name!r} task has its own pose or error"
    if loop.nv < 2:
        return "a one-joint arm"
    if loop.m < loop.nv and not (
        vector_space(loop.model.model) and vector_space(loop.measured.model)
    ):
        # the kernel's posture term is q - q_rest per coordinate, pin.difference's only there
        return "a redundant task on joints that are not a vector space (continuous, nq != nv)"
    return ""


def vector_space(model: pin.Model) -> bool:
    """True when ``pin.integrate(model, q, v)`` is ``q + v`` (revolute and prismatic joints)."""
    return all(j.shortname() in VECTOR_JOINTS for j in list(model.joints)[1:])


class CompiledStep:
    """The compiled path of one :class:`ClosedLoop`: parameters, and the Python around it.

    Attributes:
        par: Parameter array: the law's matrix ``L``, then the integers, floats, robust gain
            and rest posture rows (:mod:`aik_pin.sim.kernels`).
        q, v, cmd: Views of the loop's buffer: the joint state the step reads, the command.
        python_solves: Steps whose solve went through :meth:`DampedInverse.solve` (more
            rows than joints, singular or non-finite).
        vector: Whether the kernel integrates ``q`` itself (see :func:`vector_space`).
    """

    def __init__(self, loop: ClosedLoop, offsets: dict[str, int]):
        from . import kernels as k

        self.loop, self.k = loop, k
        ctrl, task, m, nv, nq = loop.controller, loop.measured.task, loop.m, loop.nv, loop.nq
        kern = loop.kernel
        rows_l, cols_l = kern.matrix.shape
        width = max(cols_l, k.N_INTS + 2 * m, 7, nq, m)
        par = np.zeros((rows_l + 4, width))
        par[:rows_l, :cols_l] = kern.matrix
        ints, floats = par[rows_l], par[rows_l + 1]
        self.given = bool(loop.bound)
        self.vector = vector_space(loop.measured.model)
        ints[k.I_M], ints[k.I_NV], ints[k.I_NQ], ints[k.I_ORDER] = m, nv, nq, loop.order
        ints[k.I_S] = loop.n_states
        ints[k.I_ROBUST] = -1 if kern.robust_gain is None else kern.robust.start
        ints[k.I_REDUNDANT] = m < nv
        ints[k.I_VECTOR], ints[k.I_UNWRAP] = self.vector, task.unwrapped
        ints[k.I_GIVEN], ints[k.I_LIMITED] = self.given, loop.limited_inverse is not None
        for name, index in (
            ("z", k.I_OZ),
            ("y", k.I_OY),
            ("meas", k.I_OMEAS),
            ("prev", k.I_OPREV),
            ("q", k.I_OQ),
            ("v", k.I_OV),
            ("cmd", k.I_OCMD),
            ("post", k.I_OPOST),
            ("lam", k.I_OLAM),
            ("zdot", k.I_OZDOT),
            ("work", k.I_OWORK),
            ("rk", k.I_ORK),
        ):
            ints[index] = offsets[name]
        rows = list(task.rows)
        ints[k.I_ROWS : k.I_ROWS + m] = rows
        ints[k.I_ROWS + m : k.I_ROWS + 2 * m] = range(m) if self.given else rows
        floats[k.F_THRESHOLD] = ctrl.inverse.threshold
        floats[k.F_MAX_DAMPING] = ctrl.inverse.max_damping
        floats[k.F_KN], floats[k.F_DN] = ctrl.posture_gain, ctrl.posture_damping
        if kern.robust_gain is not None:
            par[rows_l + 2, :m] = kern.robust_gain
        par[rows_l + 3, :nq] = loop.rest
        self.par, self.buf = par, loop.buffer
        self.q = self.buf[offsets["q"] : offsets["q"] + nq]
        self.v = self.buf[offsets["v"] : offsets["v"] + nv]
        self.cmd = self.buf[offsets["cmd"] : offsets["cmd"] + nv]
        self.lam_index = offsets["lam"]
        #: RK4's base state ``(q, v, z)`` at the start of a step, then its sums.
        self.rk4_base = self.buf[offsets["rk"] :]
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
        self.kinematics = self._given_kinematics if self.given else self._shared_kinematics()

    def entry(self, name: str, *args: Any) -> Any:
        """The compiled kernel ``name`` for exactly the types of ``args``, without numba's
        dispatcher (which costs about 0.1 us per argument and call): only for arguments
        whose types stay those of ``args`` (the loop's own arrays, Pinocchio's C-ordered
        matrices), since the entry point does not check them."""
        from numba import typeof

        kernel = getattr(self.k, name)
        signature = tuple(typeof(a) for a in args)
        kernel.compile(signature)
        return kernel.overloads[signature].entry_point

    def warm_tick(self, q: np.ndarray, v: np.ndarray, desired: np.ndarray, h: float) -> None:
        """Compile (or load from numba's cache) :func:`kernels.tick` for the types a tick
        passes and run it once on copies of the buffers, so that no tick compiles
        (:meth:`~aik_pin.sim.tracker.Tracker.reset` calls it). The kinematics come from a
        scratch ``Data`` of the controller's model: they have the types of
        :attr:`kinematics`' results, and nothing the next tick reads changes."""
        loop = self.loop
        model, fid = loop.model.model, loop.measured.frame_id
        data = model.createData()
        q, v = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(v, dtype=float)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        placement = pin.updateFramePlacement(model, data, fid).homogeneous
        jac = pin.getFrameJacobian(model, data, fid, _LWA)
        jdot = pin.getFrameJacobianTimeVariation(model, data, fid, _LWA) if loop.order == 2 else jac
        if self.given:
            jac = jdot = np.ascontiguousarray(jac[loop.measured.task.row_index], dtype=float)
        d = np.ascontiguousarray(desired, dtype=float)
        par, buf, out = self.par.copy(), self.buf.copy(), np.empty(self.tick_size)
        args = (par, buf, q, v, d, placement, jac, jdot, 0.0, float(h), out)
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
        k, ints, floats = self.k, self.par[-4], self.par[-3]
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

    def _shared_kinematics(self) -> Any:
        """``kinematics(t, q, v) -> (H, J, Jdot)``: one pass when plant and model are equal."""
        loop = self.loop
        model, data, fid = loop.model.model, loop.model.data, loop.measured.frame_id
        jtv, ufp = pin.computeJointJacobiansTimeVariation, pin.updateFramePlacement
        gfj, gfjtv = pin.getFrameJacobian, pin.getFrameJacobianTimeVariation
        if loop.order == 2:

            def kinematics(t: float, q: np.ndarray, v: np.ndarray) -> tuple[Any, Any, Any]:
                jtv(model, data, q, v)
                jac = gfj(model, data, fid, _LWA)
                return ufp(model, data, fid).homogeneous, jac, gfjtv(model, data, fid, _LWA)

        else:

            def kinematics(t: float, q: np.ndarray, v: np.ndarray) -> tuple[Any, Any, Any]:
                jtv(model, data, q, v)
                jac = gfj(model, data, fid, _LWA)
                return ufp(model, data, fid).homogeneous, jac, jac

        return kinematics

    def _given_kinematics(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[Any, Any, Any]:
        """The measurement and model of the readable path, edited by the uncertainties;
        writes ``xdot`` and ``Jdot v`` into the buffer and returns ``(H, J, J)``."""
        loop = self.loop
        plant, model = loop.measured, loop.model
        pmodel, pdata, fid, rows = plant.model, plant.data, plant.frame_id, plant.task.row_index
        for b in loop.bound:
            b.update(t)
        pin.forwardKinematics(pmodel, pdata, q, v)
        placement = pin.updateFramePlacement(pmodel, pdata, fid).homogeneous
        xdot = pin.getFrameVelocity(pmodel, pdata, fid, _LWA).vector[rows]
        for b in loop.bound:
            xdot = b.plant_velocity(q, xdot)
        np.copyto(loop.xdot, xdot)
        pin.computeJointJacobiansTimeVariation(model.model, model.data, q, v)
        jac = pin.getFrameJacobian(model.model, model.data, fid, _LWA)[rows]
        drift = pin.getFrameJacobianTimeVariation(model.model, model.data, fid, _LWA)[rows] @ v
        for b in loop.bound:
            jac, drift = b.jacobian(q, v, jac, drift)
        loop.last_model[0], loop.last_model[1] = jac, drift
        if loop.order == 2:
            np.copyto(loop.measured_vector[2 * loop.m :], drift)
        jac = np.ascontiguousarray(jac, dtype=float)
        return placement, jac, jac

    def task_jacobian(self, jac: np.ndarray) -> np.ndarray:
        """The task's rows of what :attr:`kinematics` returned, shape (m, nv)."""
        return jac if self.given else jac[self.loop.measured.task.row_index]

    def finish_in_python(
        self, code: int, jac: np.ndarray, q: np.ndarray, v: np.ndarray, commit: bool = True
    ) -> None:
        """The parts of a step the kernel handed back (``code``): the damped or singular
        solve, then with joint limits the limited solve and the anti-windup."""
        loop, k = self.loop, self.k
        rows = self.task_jacobian(jac)
        rhs = loop.kernel.out[: loop.m]
        if code == k.SOLVE_IN_PYTHON:
            cmd, lam = loop.controller.inverse.solve(rows, rhs, self.posture)
            self.python_solves += 1
            self.cmd[:] = cmd
            self.buf[self.lam_index] = lam
        limits = loop.limited_inverse
        if limits is None:
            return
        y, lam, active = limits.limit(
            self.cmd, float(self.buf[self.lam_index]), rows, q, v, loop.horizon, commit
        )
        loop.active = active
        if y is not self.cmd:
            self.cmd[:] = y
        if loop.anti_windup and loop.n_states and active is not limits.none_active and active.any():
            block = loop.zdot.reshape(-1, loop.m)
            np.copyto(block, freeze_windup(block, rhs, rows @ self.cmd))

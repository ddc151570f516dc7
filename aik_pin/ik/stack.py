"""``TaskStack``: tasks bound to a model, each with its law, and one step of all of them.

Each task gets the law's command on its own error: the law (the task's own, or a copy of
the stack's) is bound to the task's dimension, and its description's step matrix ``L``
(:meth:`aik_pin.Controller.kernel`) maps ``z = [e, edot, ff, states]`` to ``[rhs, state
rates]``, with the robust sign term added to ``rhs``. ``ff`` is ``xddot_d - Jdot v`` at
order 2 and ``xdot_d`` at order 1, so every task's row is ``J y = rhs``. The rows, weighted
by ``sqrt(weight)`` and ordered by priority, go to :mod:`aik_pin.ik.hierarchy`; the limits'
rows decide whether the projection stands or the QP cascade runs.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers.antiwindup import freeze_windup
from ..controllers.base import Controller
from ..controllers.linalg import DampedInverse
from ..errors import InvalidInput, SolverFailure
from ..kinematics import Snapshot
from ..limits.base import Limit, relax_soft_rows
from ..limits.joints import (
    AccelerationLimit,
    ConfigurationLimit,
    VelocityLimit,
    _JointLimit,
    intersect_boxes,
    settle_empty,
)
from ..tasks.base import KinematicTask
from ..tasks.frame import FrameTask
from . import hierarchy, numerics


@dataclass(frozen=True, repr=False)
class StepResult:
    """The command of one step and how it was found.

    Per-row arrays hold every task's rows in the order the tasks were given
    (:meth:`TaskStack.rows_of` gives a task's slice).

    Attributes:
        command: ``qddot`` (order 2) or ``qdot`` (order 1), shape (nv,).
        damping_factor: The largest damping factor of any level (0: exact).
        limited: True when a limit bound the command (the QP cascade ran).
        active: Per joint, whether its command sits on a box bound, shape (nv,).
        x, xdot, error: The measured coordinates, velocities and errors, shape (M,).
        rhs: Each row's law output ``J y = rhs``, shape (M,).
        jacobian: Each row's ``J`` (the controller's), shape (M, nv).
        state_rates: The laws' state rates, task after task, shape (S,).
        rows: Each task's slice of the per-row arrays.
    """

    command: np.ndarray
    damping_factor: float
    limited: bool
    active: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    error: np.ndarray
    rhs: np.ndarray
    jacobian: np.ndarray
    state_rates: np.ndarray
    rows: tuple[slice, ...]

    def __repr__(self) -> str:
        err = float(np.max(np.abs(self.error))) if self.error.size else 0.0
        flags = ", limited" if self.limited else ""
        return (
            f"StepResult(command of {self.command.size} joints, max|error| {err:.3g}, "
            f"damping {self.damping_factor:.3g}{flags})"
        )


class TaskStack:
    """Tasks bound to one model, each with a bound law.

    Args:
        tasks: The tasks (at least one).
        law: The law of every task without its own (copied per task, so each task keeps
            its own states).
        model: The Pinocchio model the tasks' names refer to.
        limits: Limits on the command.
        inverse: The damping rule (threshold, max_damping) of the levels whose first task
            has no law of its own; such a level damps by its law's inverse.
    """

    def __init__(
        self,
        tasks: Sequence[KinematicTask],
        law: Controller,
        model: pin.Model,
        limits: Sequence[Limit] = (),
        inverse: DampedInverse | None = None,
    ):
        tasks = list(tasks) if not isinstance(tasks, KinematicTask) else [tasks]
        if not tasks:
            raise InvalidInput("expected at least one task")
        for task in tasks:
            if not isinstance(task, KinematicTask):
                raise InvalidInput(f"expected aik_pin tasks, got {type(task).__name__}")
        if not isinstance(law, Controller):
            raise InvalidInput(f"expected an aik_pin Controller, got {type(law).__name__}")
        for limit in limits:
            if not isinstance(limit, Limit):
                raise InvalidInput(f"expected aik_pin limits, got {type(limit).__name__}")
            lim = getattr(limit, "joint_limits", None)
            if lim is not None and lim.nv != model.nv:
                raise InvalidInput(
                    f"the {limit.name} limit is for {lim.nv} joints, the model has {model.nv}"
                )
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            raise InvalidInput(f"task names must differ (name= each task), got {names}")
        self.model, self.tasks, self.limits = model, tasks, list(limits)
        #: Whether the laws' states stop on the axes a limit holds back
        #: (:attr:`Limit.holds_windup`).
        self._holds_windup = any(lim.holds_windup for lim in self.limits)
        self.inverse = inverse if inverse is not None else law.inverse
        self.laws: list[Controller] = []
        for task in tasks:
            task.bind(model)
            ctrl = copy.deepcopy(task.law if task.law is not None else law)
            ctrl.bind(task.dim)
            self.laws.append(ctrl)
        orders = {c.order for c in self.laws}
        if len(orders) != 1:
            raise InvalidInput("every task's law must be of the same order (all 2, or all 1)")
        self.order = orders.pop()
        self.kernels = [c.kernel(1.0) for c in self.laws]
        # priority levels, top first
        order = sorted(range(len(tasks)), key=lambda i: tasks[i].priority)
        self.level_tasks: list[list[int]] = []
        for i in order:
            if self.level_tasks and tasks[self.level_tasks[-1][0]].priority == tasks[i].priority:
                self.level_tasks[-1].append(i)
            else:
                self.level_tasks.append([i])
        self._layout()

    def _layout(self) -> None:
        """The arrays of :mod:`aik_pin.ik.numerics` (its module docstring)."""
        tasks, dims = self.tasks, [t.dim for t in self.tasks]
        first = np.concatenate([[0], np.cumsum(dims)]).astype(np.intp)
        self._rows = [slice(int(first[i]), int(first[i + 1])) for i in range(len(tasks))]
        total, nv = int(first[-1]), int(self.model.nv)
        self.state_sizes = [
            len(c.state_names) * t.dim for c, t in zip(self.laws, tasks, strict=True)
        ]
        state_first = np.concatenate([[0], np.cumsum(self.state_sizes)]).astype(np.intp)
        shapes = [k.matrix.shape for k in self.kernels]
        law_first = np.concatenate([[0], np.cumsum([r for r, _ in shapes])]).astype(np.intp)
        self.laws_matrix = np.zeros((int(law_first[-1]), max(c for _, c in shapes)))
        self.table = np.zeros((len(tasks), 8), dtype=np.int64)
        self.robust_gain = np.zeros(total)
        for i, kern in enumerate(self.kernels):
            rows, cols = shapes[i]
            self.laws_matrix[law_first[i] : law_first[i] + rows, :cols] = kern.matrix
            robust = -1
            if kern.robust_gain is not None:
                robust = kern.robust.start
                self.robust_gain[self._rows[i]] = kern.robust_gain
            self.table[i] = (
                first[i],
                dims[i],
                law_first[i],
                rows,
                cols,
                state_first[i],
                self.state_sizes[i],
                robust,
            )
        self.perm = np.concatenate(
            [np.arange(first[i], first[i + 1]) for level in self.level_tasks for i in level]
        ).astype(np.int64)
        starts = [0]
        for level in self.level_tasks:
            starts.append(starts[-1] + sum(dims[i] for i in level))
        self.starts = np.array(starts, dtype=np.int64)
        self.sqrt_w = np.concatenate([np.sqrt(t.weights) for t in tasks])
        rules = [self._level_inverse(level) for level in self.level_tasks]
        self.thresholds = np.array([r.threshold for r in rules])
        self.max_dampings = np.array([r.max_damping for r in rules])
        self.identity = np.zeros(len(self.level_tasks))
        for k, level in enumerate(self.level_tasks):
            task = tasks[level[0]]
            if len(level) == 1 and task.identity_jacobian and np.ptp(task.weights) == 0.0:
                self.identity[k] = float(np.sqrt(task.weights[0]))
        self._e, self._edot, self._ff = np.zeros(total), np.zeros(total), np.zeros(total)
        self._x, self._xdot = np.zeros(total), np.zeros(total)
        self._jac = np.zeros((total, nv))
        self._drift = np.zeros(total)
        self._rhs, self._rates = np.zeros(total), np.zeros(self.n_states)
        #: Compiled functions without numba's dispatcher, once a call fixed their types.
        self._entries: dict[str, Any] = {}
        self._row_tuple = tuple(self._rows)
        self._layout_frames(first, nv)
        self._layout_limits(nv)
        self._none_active = np.zeros(nv, dtype=bool)
        self._none_active.setflags(write=False)

    def _layout_frames(self, first: np.ndarray, nv: int) -> None:
        """The frame tasks the fused step reads from their frames' arrays (a frame in the
        world without a model offset, on an arm of two joints or more)."""
        self._frame_of = [-1] * len(self.tasks)
        entries: list[tuple[int, int, int]] = []
        rows: list[int] = []
        for i, task in enumerate(self.tasks):
            if nv >= 2 and isinstance(task, FrameTask) and task.compiled_form:
                self._frame_of[i] = len(entries)
                entries.append((int(first[i]), task.dim, len(rows)))
                rows.extend(int(r) for r in task.rows)
        count = len(entries)
        #: Per task whether the fused step reads it (a frame's or a joint-space task's).
        self._fused_task = [f >= 0 for f in self._frame_of]
        #: ``(entry, frame id)`` of the frames the fused step reads.
        self._fused_frames = [
            (f, int(task.frame_id))  # type: ignore[attr-defined]
            for f, task in zip(self._frame_of, self.tasks, strict=True)
            if f >= 0
        ]
        self._joints = np.zeros((0, 3), dtype=np.int64)
        self._joint_q = self._joint_v = np.zeros(0, dtype=np.int64)
        self._joint_ref = np.zeros(0)
        self._frames = np.array(entries, dtype=np.int64).reshape(count, 3)
        self._no_frames = np.zeros((0, 3), dtype=np.int64)
        self._frame_rows = np.array(rows, dtype=np.int64)
        self._placements = np.zeros((count, 4, 4))
        self._jac6, self._jdot6 = np.zeros((count, 6, nv)), np.zeros((count, 6, nv))

    def _layout_joints(self) -> None:
        """The joint-space tasks the fused step reads from ``q`` (their ``joint_form``, known
        once the tasks have read their start)."""
        entries: list[tuple[int, int, int]] = []
        q_index: list[int] = []
        v_index: list[int] = []
        refs: list[float] = []
        self._fused_task = [f >= 0 for f in self._frame_of]
        for i, task in enumerate(self.tasks):
            form = getattr(task, "joint_form", None)
            found = form() if form is not None and self.model.nv >= 2 else None
            if found is None:
                continue
            self._fused_task[i] = True
            entries.append((self._rows[i].start, task.dim, len(q_index)))
            q_index.extend(found[0])
            v_index.extend(found[1])
            refs.extend(found[2])
        self._joints = np.array(entries, dtype=np.int64).reshape(len(entries), 3)
        self._joint_q = np.array(q_index, dtype=np.int64)
        self._joint_v = np.array(v_index, dtype=np.int64)
        self._joint_ref = np.array(refs, dtype=float)

    def _layout_limits(self, nv: int) -> None:
        """The joint limits of one :class:`JointLimits` go to the fused step's joint box;
        every other limit gives its rows in Python."""
        joint = [lim for lim in self.limits if isinstance(lim, _JointLimit)]
        same = joint and all(lim.joint_limits is joint[0].joint_limits for lim in joint)
        kinds = [type(lim) for lim in joint]
        self._box_limit: _JointLimit | None = None
        self._box_flags = np.zeros(3, dtype=np.int64)
        self._box, self._box_gain, self._no_p = np.zeros(6 * nv), 0.5, np.zeros(nv)
        self._other_limits = list(self.limits)
        if not same or len(set(kinds)) != len(kinds):
            return
        base = joint[0]
        lim = base.joint_limits
        self._box_limit = base
        self._other_limits = [x for x in self.limits if not isinstance(x, _JointLimit)]
        for item in joint:
            if isinstance(item, ConfigurationLimit):
                self._box_flags[0] = int(lim.enforce_position)
                self._box_gain = item.gain
            elif isinstance(item, VelocityLimit):
                self._box_flags[1] = int(lim.enforce_velocity and item._has_velocity)
            elif isinstance(item, AccelerationLimit):
                self._box_flags[2] = int(item._has_accel)
        self._box = np.concatenate(
            [base._upper, base._lower, base._accel2, lim.velocity, lim.acceleration]
        )

    def rows_of(self, i: int) -> slice:
        """The rows of task ``i`` (in the order given) in a step's per-row arrays."""
        return self._rows[i]

    def _level_inverse(self, level: list[int]) -> DampedInverse:
        """The damping rule of a level: its first task's own law's, else the stack's."""
        own = self.tasks[level[0]].law
        return own.inverse if own is not None else self.inverse

    @property
    def n_states(self) -> int:
        """Total size of the stacked law states."""
        return int(sum(self.state_sizes))

    def states(self) -> np.ndarray:
        """The laws' states stacked task by task (each law's in its ``state_names`` order)."""
        parts = [
            np.concatenate([c.states[n] for n in c.state_names]) if c.state_names else np.zeros(0)
            for c in self.laws
        ]
        return np.concatenate(parts) if parts else np.zeros(0)

    def start(self, measured: Snapshot) -> None:
        """Let every task read its start value (targets held from ``q0``)."""
        for task in self.tasks:
            task.start(measured)

    def set_targets(self, grids: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        """Every task's targets on a time grid (its :meth:`~KinematicTask.targets`), which
        :meth:`step_at` reads by sample index without copies."""
        n = int(np.asarray(grids[0][0]).shape[0])
        total, count = int(self._x.size), int(self._frames.shape[0])
        self._layout_joints()
        self._grid_xdot_d, self._grid_xddot_d = np.zeros((n, total)), np.zeros((n, total))
        self._grid_x_d_rows = np.zeros((n, total))
        self._grid_frames = np.zeros((n, count, 6))
        self._grid_x_d = []
        for i, (x_d, xdot_d, xddot_d) in enumerate(grids):
            rows = self._rows[i]
            self._grid_xdot_d[:, rows], self._grid_xddot_d[:, rows] = xdot_d, xddot_d
            f = self._frame_of[i]
            if f >= 0:
                self._grid_frames[:, f] = x_d
            elif np.shape(x_d)[1:] == (rows.stop - rows.start,):
                self._grid_x_d_rows[:, rows] = x_d
            self._grid_x_d.append(np.asarray(x_d, dtype=float))
        self._cache_arguments()

    def step(
        self,
        t: float,
        desired: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
        measured: Snapshot,
        model: Snapshot,
        z: np.ndarray,
        h: float,
        solver: Any = None,
    ) -> StepResult:
        """One step at time ``t`` [s] with the targets ``desired`` (per task ``(x_d, xdot_d,
        xddot_d)``, shapes (k,), (m,), (m,)); the result's arrays are copies."""
        self.set_targets(
            [
                (
                    np.asarray(x_d, float)[None],
                    np.asarray(v_d, float)[None],
                    np.asarray(a_d, float)[None],
                )
                for x_d, v_d, a_d in desired
            ]
        )
        res = self.step_at(0, t, measured, model, z, h, solver)
        return StepResult(
            res.command.copy(),
            res.damping_factor,
            res.limited,
            res.active.copy(),
            res.x.copy(),
            res.xdot.copy(),
            res.error.copy(),
            res.rhs.copy(),
            res.jacobian.copy(),
            res.state_rates.copy(),
            res.rows,
        )

    def step_at(
        self,
        k: int,
        t: float,
        measured: Snapshot,
        model: Snapshot,
        z: np.ndarray,
        h: float,
        solver: Any = None,
    ) -> StepResult:
        """One step at sample ``k`` of the grid of :meth:`set_targets`, time ``t`` [s].

        Args:
            measured, model: Snapshots of the measured arm and of the controller's model,
                both updated at this ``(q, v)`` (they may be the same object).
            z: The stacked law states, shape (:attr:`n_states`,).
            h: The period the command is held [s] (the limits' horizon).
            solver: The numerics (:mod:`aik_pin.ik.numerics` or its compiled twin).

        The result's per-row arrays are the stack's own buffers, valid until the next step.
        """
        num = numerics if solver is None else solver
        fused = self._entry(num, "fused_step")
        head = self._gather(k, t, measured, model)
        with np.errstate(invalid="ignore", divide="ignore"):  # inf / inf: an unbounded joint
            y, lams, a, b, lam, lo, hi, inside = fused(k, *head, *self._tail(k, z, model, h))
        y, limited, active = self._settle(y, lams, a, b, lo, hi, inside, model, t, h, num)
        return StepResult(
            y,
            lam,
            limited,
            active,
            self._x,
            self._xdot,
            self._e,
            self._rhs,
            self._jac,
            self._rates,
            self._row_tuple,
        )

    def tick(
        self,
        k: int,
        t: float,
        measured: Snapshot,
        model: Snapshot,
        z: np.ndarray,
        h: float,
        solver: Any,
        record: TickRecord,
    ) -> int:
        """One tick of the semi-implicit Euler loop at sample ``k`` (:meth:`step_at`'s
        arguments): the step, the record of the sample into ``record`` and the update of the
        velocity (``record.vs[k + 1]``) and, in place, of ``z``
        (:func:`aik_pin.ik.numerics.euler_tick`).

        Returns:
            A ``TICK_*`` code of :mod:`aik_pin.ik.numerics` (never ``TICK_LIMITED``).

        Raises:
            SolverFailure: The limited solve found no command.
        """
        num = numerics if solver is None else solver
        head = self._gather(k, t, measured, model)
        tail = self._tail(k, z, model, h)
        r = record
        decide = not self._other_limits
        if num is numerics:
            with np.errstate(invalid="ignore", divide="ignore"):  # inf / inf: unbounded joints
                status = numerics.euler_tick(k, r.n, decide, *head, *tail, *r.outputs)
        else:  # compiled code raises no floating-point warnings
            status = self._entry(num, "euler_tick")(k, r.n, decide, *head, *tail, *r.outputs)
        if status != numerics.TICK_LIMITED:
            return int(status)
        inside = bool(num.inside_box(r.y, r.lo, r.hi, 1e-12))
        y, limited, _ = self._settle(
            r.y, r.level_lams, r.a, r.b, r.lo, r.hi, inside, model, t, h, num
        )
        rates = self.held_rates(y) if limited and self._holds_windup else self._rates
        lam = float(np.max(r.level_lams)) if r.level_lams.size else 0.0
        v = model.v
        return int(
            self._entry(num, "finish_tick")(
                k,
                r.n,
                y,
                lam,
                limited,
                model.q,
                v,
                z,
                rates,
                self._x,
                self._e,
                self.order,
                float(h),
                r.bound_rows,
                r.max_speed,
                *r.arrays,
            )
        )

    def held_rates(self, y: np.ndarray) -> np.ndarray:
        """The laws' state rates of the last step, stopped on the task axes where the
        command ``y`` falls short of the law's (a limit held them back:
        :func:`~aik_pin.controllers.antiwindup.freeze_windup`, task by task)."""
        rates = self._rates.copy()
        offset = 0
        for i, task in enumerate(self.tasks):
            size = self.state_sizes[i]
            if size:
                rows = self._rows[i]
                realized = self._jac[rows] @ y
                block = rates[offset : offset + size].reshape(-1, task.dim)
                rates[offset : offset + size] = freeze_windup(
                    block, self._rhs[rows], realized
                ).ravel()
            offset += size
        return rates

    def _entry(self, num: Any, name: str) -> Any:
        """``num``'s function ``name``, compiled ones without numba's dispatcher once
        :meth:`use_entry` has found their entry points."""
        if num is numerics:
            return getattr(numerics, name)
        return self._entries.get(name) or getattr(num, name)

    def use_entry(self, solver: Any) -> None:
        """Call ``solver``'s compiled functions without numba's dispatcher (which checks
        every argument's type on every call): each once a call has fixed its types, which
        the stack's own buffers keep."""
        for name in ("fused_step", "euler_tick", "finish_tick"):
            fn = getattr(solver, name, None)
            if fn is not None and len(getattr(fn, "signatures", ())) == 1:
                self._entries[name] = fn.overloads[fn.signatures[0]].entry_point

    def _gather(self, k: int, t: float, measured: Snapshot, model: Snapshot) -> tuple:
        """Fill the rows of the tasks the fused step does not read, and the frames' arrays
        of those it does; the fused step's arguments after ``k`` up to ``v``."""
        shared = measured is model
        joints_fused = shared or (measured.q is model.q and measured.v is model.v)
        if shared:  # the fused step reads these frames' arrays
            for f, frame_id in self._fused_frames:
                place, jac6, jdot6 = model.frame_arrays(frame_id)
                self._placements[f], self._jac6[f], self._jdot6[f] = place, jac6, jdot6
        python_tasks = (
            self._python_tasks[0] if shared else self._python_tasks[1 if joints_fused else 2]
        )
        for i, task in python_tasks:
            task.update(t)
            rows = self._rows[i]
            x, xdot, e = task.measure(measured, self._grid_x_d[i][k])
            jac, drift = task.model(model)
            self._x[rows], self._xdot[rows], self._e[rows] = x, xdot, e
            self._jac[rows], self._drift[rows] = jac, drift
        frames = self._frame_args if shared else self._no_frame_args
        joints = self._joint_args if joints_fused else self._no_joint_args
        return (*frames, *joints, measured.q, model.v)

    def _tail(self, k: int, z: np.ndarray, model: Snapshot, h: float) -> tuple:
        """The fused step's arguments after ``v``."""
        p = self._box_limit.positions(model.q) if self._box_limit is not None else self._no_p
        return (*self._row_args, z, *self._layout_args, p, float(h), *self._box_args)

    def _cache_arguments(self) -> None:
        """The fused step's arguments that stay the same objects from tick to tick (the
        buffers, the layout, the targets' grids), grouped as :meth:`_gather` and
        :meth:`_tail` pass them; and the tasks Python reads (``(index, task)``) when the
        measured arm is the model, when only the joint tasks are fused, and when none is."""
        tasks = list(enumerate(self.tasks))
        fused, frame_of = self._fused_task, self._frame_of
        self._python_tasks = (
            [(i, task) for i, task in tasks if not fused[i]],
            [(i, task) for i, task in tasks if not (fused[i] and frame_of[i] < 0)],
            tasks,
        )
        self._frame_args = (
            self._placements,
            self._jac6,
            self._jdot6,
            self._frames,
            self._frame_rows,
            self._grid_frames,
        )
        self._no_frame_args = (*self._frame_args[:3], self._no_frames, *self._frame_args[4:])
        self._joint_args = (
            self._joints,
            self._joint_q,
            self._joint_v,
            self._joint_ref,
            self._grid_x_d_rows,
        )
        self._no_joint_args = (self._no_frames, *self._joint_args[1:])
        self._row_args = (
            self._x,
            self._xdot,
            self._e,
            self._jac,
            self._drift,
            self._grid_xdot_d,
            self._grid_xddot_d,
            self.order,
        )
        self._layout_args = (
            self.laws_matrix,
            self.table,
            self.robust_gain,
            self.sqrt_w,
            self.perm,
            self.starts,
            self.thresholds,
            self.max_dampings,
            self.identity,
            self._rhs,
            self._rates,
            self._box,
        )
        self._box_args = (self._box_gain, self._box_flags)

    def _settle(
        self,
        y: np.ndarray,
        lams: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        inside: bool,
        model: Snapshot,
        t: float,
        h: float,
        num: Any,
    ) -> tuple[np.ndarray, bool, np.ndarray]:
        """The limits on the unlimited command ``y``: the other limits' rows, and the QP
        cascade when ``y`` leaves them. Returns ``(y, limited, active)``."""
        if not self.limits:
            return y, False, self._none_active
        for lim in self._other_limits:
            lim.update(t)
        found = [
            r for lim in self._other_limits if (r := lim.rows(model, h, self.order)) is not None
        ]
        fits = inside
        general = []
        if found:
            general = [r for r in found if r.matrix is not None]
            for r in found:
                if r.matrix is None:
                    intersect_boxes(lo, hi, r.lower, r.upper)
            if len(found) > len(general):
                settle_empty(lo, hi)
            fits = bool(num.inside_box(y, lo, hi, 1e-12))
            if fits and general:
                fits = hierarchy.within(y, (lo, hi), general, 1e-12)
        if fits or not np.all(np.isfinite(y)):
            return y, False, self._none_active
        try:
            y_star = y
            y = hierarchy.limited_cascade(a, b, self.starts, lams, y, (lo, hi), general)
        except SolverFailure:
            if not any(r.soft for r in general):
                raise
            general = relax_soft_rows(general, (lo, hi), y_star)
            y = hierarchy.limited_cascade(a, b, self.starts, lams, y, (lo, hi), general)
            for lim in self._other_limits:
                lim.relaxed()
        tol = 1e-9 * (1.0 + np.abs(y))
        return y, True, (y >= hi - tol) | (y <= lo + tol)


@dataclass(frozen=True)
class TickRecord:
    """The buffers a run's ticks record into (:meth:`TaskStack.tick`), and the loop's
    bounds.

    Attributes:
        n: Samples of the run.
        bound_rows: Per row the error bound that stops the run, shape (M,).
        max_speed: The joint speed that stops the run.
        y, level_lams, a, b, lo, hi: The last step's command, per-level damping factors,
            weighted rows and right-hand sides, and joint box.
        arrays: ``(qs, vs, qdds, zs, lams, limited, x, e)``, each with one row per sample
            (``vs`` one more: the velocity after each sample).
    """

    n: int
    bound_rows: np.ndarray
    max_speed: float
    y: np.ndarray
    level_lams: np.ndarray
    a: np.ndarray
    b: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    arrays: tuple[np.ndarray, ...]
    #: ``euler_tick``'s arguments from ``bound_rows`` on, in its order.
    outputs: tuple = field(init=False)

    def __post_init__(self) -> None:
        outputs = (self.bound_rows, self.max_speed, self.y, self.level_lams, self.a, self.b)
        object.__setattr__(self, "outputs", (*outputs, self.lo, self.hi, *self.arrays))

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
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers.base import Controller
from ..controllers.linalg import DampedInverse
from ..errors import InvalidInput
from ..kinematics import Snapshot
from ..limits.base import Limit, LimitRows
from ..limits.joints import box_of
from ..tasks.base import KinematicTask
from . import hierarchy, numerics


@dataclass(frozen=True)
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
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            raise InvalidInput(f"task names must differ (name= each task), got {names}")
        self.model, self.tasks, self.limits = model, tasks, list(limits)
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
        self._none_active = np.zeros(nv, dtype=bool)
        self._none_active.setflags(write=False)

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
        """One step at time ``t`` [s].

        Args:
            desired: Per task ``(x_d, xdot_d, xddot_d)`` at ``t`` (shapes (k,), (m,), (m,)).
            measured, model: Snapshots of the measured arm and of the controller's model,
                both updated at this ``(q, v)`` (they may be the same object).
            z: The stacked law states, shape (:attr:`n_states`,).
            h: The period the command is held [s] (the limits' horizon).
            solver: The numerics (:mod:`aik_pin.ik.hierarchy` or its compiled twin).
        """
        num = numerics if solver is None else solver
        order2 = self.order == 2
        e_all, edot_all, ff_all = self._e, self._edot, self._ff
        x_all, xdot_all, jac_all = self._x, self._xdot, self._jac
        for i, task in enumerate(self.tasks):
            task.update(t)
            x_d, xdot_d, xddot_d = desired[i]
            x, xdot, e = task.measure(measured, x_d)
            jac, drift = task.model(model)
            rows = self._rows[i]
            x_all[rows], xdot_all[rows], e_all[rows], jac_all[rows] = x, xdot, e, jac
            edot_all[rows] = xdot_d - xdot
            ff_all[rows] = xddot_d - drift if order2 else xdot_d
        rhs, rates = np.empty(e_all.size), np.empty(self.n_states)
        y, lams, a, b, lam = num.step_command(
            e_all,
            edot_all,
            ff_all,
            z,
            jac_all,
            self.laws_matrix,
            self.table,
            self.robust_gain,
            self.sqrt_w,
            self.perm,
            self.starts,
            self.thresholds,
            self.max_dampings,
            self.identity,
            rhs,
            rates,
        )
        limited = False
        active = self._none_active
        if self.limits:
            found = [r for lim in self.limits if (r := lim.rows(model, h, self.order)) is not None]
            boxes = [r for r in found if r.matrix is None]
            general = [r for r in found if r.matrix is not None]
            lo, hi = box_of(boxes, model.nv)
            fits = bool(num.inside_box(y, lo, hi, 1e-12))
            if fits and general:
                fits = hierarchy.within(y, (lo, hi), general, 1e-12)
            if np.all(np.isfinite(y)) and not fits:
                y = hierarchy.limited_cascade(a, b, self.starts, lams, y, (lo, hi), general)
                limited = True
                tol = 1e-9 * (1.0 + np.abs(y))
                active = (y >= hi - tol) | (y <= lo + tol)
        return StepResult(
            y,
            lam,
            limited,
            active,
            x_all.copy(),
            xdot_all.copy(),
            e_all.copy(),
            rhs,
            jac_all.copy(),
            rates,
            tuple(self._rows),
        )


def limit_rows_of(limits: Sequence[Limit], snap: Snapshot, h: float, order: int) -> list[LimitRows]:
    """Every limit's rows at this state (those that bind at ``order``)."""
    return [r for lim in limits if (r := lim.rows(snap, h, order)) is not None]

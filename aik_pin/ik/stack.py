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
from . import hierarchy


@dataclass(frozen=True)
class TaskReading:
    """One task at one tick: measured ``x``, ``xdot``, error ``e``, ``J``, drift, ``rhs``."""

    x: np.ndarray
    xdot: np.ndarray
    error: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    rhs: np.ndarray


@dataclass(frozen=True)
class StepResult:
    """The command of one step and how it was found.

    Attributes:
        command: ``qddot`` (order 2) or ``qdot`` (order 1), shape (nv,).
        damping_factor: The largest damping factor of any level (0: exact).
        limited: True when a limit bound the command (the QP cascade ran).
        active: Per joint, whether its command sits on a box bound, shape (nv,).
        readings: Per task, its :class:`TaskReading`.
        state_rates: Per task, its law's state rates, shape (S_i m_i,).
    """

    command: np.ndarray
    damping_factor: float
    limited: bool
    active: np.ndarray
    readings: tuple[TaskReading, ...]
    state_rates: tuple[np.ndarray, ...]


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
        # priority levels, top first; rows of each task in the stacked system
        order = sorted(range(len(tasks)), key=lambda i: tasks[i].priority)
        self.level_tasks: list[list[int]] = []
        for i in order:
            if self.level_tasks and tasks[self.level_tasks[-1][0]].priority == tasks[i].priority:
                self.level_tasks[-1].append(i)
            else:
                self.level_tasks.append([i])
        sizes = [tasks[i].dim for level in self.level_tasks for i in level]
        self.row_order = [i for level in self.level_tasks for i in level]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.rows = {i: slice(offsets[k], offsets[k + 1]) for k, i in enumerate(self.row_order)}
        starts = [0]
        for level in self.level_tasks:
            starts.append(starts[-1] + sum(tasks[i].dim for i in level))
        self.starts = np.array(starts, dtype=np.intp)
        self.sqrt_weights = [np.sqrt(t.weights) for t in tasks]
        rules = [self._level_inverse(level) for level in self.level_tasks]
        self.thresholds = np.array([r.threshold for r in rules])
        self.max_dampings = np.array([r.max_damping for r in rules])
        self.state_sizes = [
            len(c.state_names) * t.dim for c, t in zip(self.laws, tasks, strict=True)
        ]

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
        num = hierarchy if solver is None else solver
        readings, rates = [], []
        total = int(self.starts[-1])
        a, b = np.empty((total, model.nv)), np.empty(total)
        offset = 0
        for i, task in enumerate(self.tasks):
            task.update(t)
            x_d, xdot_d, xddot_d = desired[i]
            x, xdot, e = task.measure(measured, x_d)
            jac, drift = task.model(model)
            m = task.dim
            kern = self.kernels[i]
            size = self.state_sizes[i]
            signals = np.concatenate(
                [
                    e,
                    xdot_d - xdot,
                    xddot_d - drift if self.order == 2 else xdot_d,
                    z[offset : offset + size],
                ]
            )
            out = kern.matrix @ signals
            if kern.robust_gain is not None:
                out[:m] += kern.robust_gain * np.sign(out[kern.robust])
            offset += size
            rhs = out[:m]
            rates.append(out[m:])
            readings.append(TaskReading(x, xdot, e, jac, drift, rhs))
            rows, w = self.rows[i], self.sqrt_weights[i]
            a[rows] = w[:, None] * jac
            b[rows] = w * rhs
        y, lams = num.prioritized_projection(
            a, b, self.starts, self.thresholds, self.max_dampings
        )
        limited = False
        active = np.zeros(model.nv, dtype=bool)
        if self.limits:
            found = [r for lim in self.limits if (r := lim.rows(model, h, self.order)) is not None]
            boxes = [r for r in found if r.matrix is None]
            general = [r for r in found if r.matrix is not None]
            box = box_of(boxes, model.nv)
            if np.all(np.isfinite(y)) and not hierarchy.within(y, box, general, 1e-12):
                y = hierarchy.limited_cascade(a, b, self.starts, lams, y, box, general)
                limited = True
                tol = 1e-9 * (1.0 + np.abs(y))
                active = (y >= box[1] - tol) | (y <= box[0] + tol)
        lam = float(np.max(lams)) if lams.size else 0.0
        return StepResult(y, lam, limited, active, tuple(readings), tuple(rates))


def limit_rows_of(limits: Sequence[Limit], snap: Snapshot, h: float, order: int) -> list[LimitRows]:
    """Every limit's rows at this state (those that bind at ``order``)."""
    return [r for lim in limits if (r := lim.rows(snap, h, order)) is not None]

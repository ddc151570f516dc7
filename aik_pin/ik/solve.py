"""``aik_pin.solve``: one multi-task step from a snapshot, outside any loop."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..checks import real_number
from ..controllers.base import Controller
from ..errors import InvalidInput
from ..kinematics import Snapshot
from ..limits.base import Limit
from ..tasks.base import KinematicTask
from .stack import StepResult, TaskStack


def solve(
    snapshot: Snapshot,
    tasks: Sequence[KinematicTask],
    limits: Sequence[Limit] = (),
    *,
    law: Controller | None = None,
    t: float = 0.0,
    h: float = 0.0,
    measured: Snapshot | None = None,
) -> StepResult:
    """The command that meets ``tasks`` by weight and priority within ``limits``.

    Args:
        snapshot: The controller's kinematics at ``(q, v)`` (:meth:`Snapshot.update` done).
        tasks: The tasks; a task that holds its start value holds the snapshot's.
        limits: Limits on the command (their rows at ``h``).
        law: The law of every task without its own (default :class:`aik_pin.CLIK` with
            ``K = 1/h``, or 20 1/s without ``h``, a velocity-level step); its states start at
            zero: a loop keeps them (:func:`aik_pin.track_tasks`).
        t: Time [s] at which the tasks' targets are read.
        h: Period the command is held [s] (the limits' horizon; 0: not known).
        measured: The measured arm's snapshot when it is not ``snapshot`` (a model error).

    Returns:
        The :class:`~aik_pin.ik.stack.StepResult` (``command`` is ``qddot`` or ``qdot``).
    """
    for what, snap in (("snapshot", snapshot), ("measured", measured)):
        if snap is None:
            continue
        if not isinstance(snap, Snapshot):
            raise InvalidInput(f"expected {what} as an aik_pin Snapshot, got {type(snap).__name__}")
        if not snap.updated:
            raise InvalidInput(f"{what} has no state yet: call its update(q, v) first")
    if measured is not None and (
        measured.nq != snapshot.nq
        or measured.nv != snapshot.nv
        or list(measured.model.names) != list(snapshot.model.names)
    ):
        raise InvalidInput("measured is a snapshot of another model (its joints differ)")
    t = real_number(t, "t [s]")
    h = real_number(h, "h [s]")
    if not (math.isfinite(h) and h >= 0.0):
        raise InvalidInput(f"expected h >= 0 and finite [s] (0: not known), got {h!r}")
    if law is None:
        from ..controllers import CLIK

        law = CLIK(K=1.0 / h if h > 0.0 else 20.0)
    stack = TaskStack(tasks, law, snapshot.model, limits, law.inverse)
    seen = measured if measured is not None else snapshot
    stack.start(seen)
    desired = []
    for task in stack.tasks:
        x_d, xdot_d, xddot_d = task.targets(np.array([float(t)]))
        desired.append((x_d[0], xdot_d[0], xddot_d[0]))
    return stack.step(float(t), desired, seen, snapshot, stack.states(), float(h))

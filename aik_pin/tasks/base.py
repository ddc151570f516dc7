"""``KinematicTask``: what every task of the multi-task solve gives, and nothing more.

A task owns its target (a fixed value or a trajectory), and reads its coordinates, error,
Jacobian and drift from a :class:`~aik_pin.kinematics.Snapshot`. The loop evaluates it in
two halves, as the single-task loop does:

- :meth:`KinematicTask.measure` on the *measured* snapshot: the coordinates ``x``, the
  velocity ``xdot`` and the error ``e = x_d (-) x`` (the task's own difference: the SO(3)
  log map for orientations);
- :meth:`KinematicTask.model` on the *controller's* snapshot (its own, possibly perturbed,
  model copy): ``J`` and ``Jdot v``, so that ``xddot = J qddot + Jdot v``.

The law then forms the task's command from ``e``, ``edot = xdot_d - xdot`` and the
feedforward (``xddot_d - Jdot v`` at order 2, ``xdot_d`` at order 1), and the solve
(:mod:`aik_pin.solve`) meets every task's ``J y = rhs`` by weight and priority.

A new task type subclasses :class:`KinematicTask`, sets :attr:`kind` and gives
:meth:`bind`, :meth:`targets`, :meth:`measure` and :meth:`model` (and :meth:`start` when it
holds where it started); :func:`aik_pin.tasks.register_task` makes its kind known to
experiment files.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from ..controllers.base import Controller
from ..errors import InvalidInput
from ..kinematics import Snapshot

#: ``(x_d, xdot_d, xddot_d)`` at N times: shapes (N, k) for the task's full coordinates
#: (what :meth:`KinematicTask.measure` differences against), (N, dim), (N, dim).
Targets = tuple[np.ndarray, np.ndarray, np.ndarray]


class KinematicTask(ABC):
    """Base of the tasks of :func:`aik_pin.solve` and multi-task :func:`aik_pin.track`.

    Args:
        weight: Cost weight, one number or one per axis (> 0). Tasks of equal priority are
            met in the least-squares sense, ``sum_i weight_i ||J_i y - rhs_i||^2``.
        priority: 0 is the highest; a task of priority p works only in the null space of
            the tasks of priorities below p.
        law: This task's own law (an unbound :class:`~aik_pin.Controller`), or ``None`` for
            the loop's law.
        name: Label of the task in results; the kind by default.

    Attributes:
        dim: Number of task rows (after :meth:`bind`).
        axes, units: Name and unit of each row.
    """

    kind: ClassVar[str] = ""
    #: True when the loop stops a run whose error on this task passes the arm's reach (rows
    #: in metres) or pi (radians): a target that cannot be reached. A posture is a
    #: preference, not a target, and says False.
    bounded_error: ClassVar[bool] = True
    #: True when :meth:`model`'s ``J`` is always the identity (nv rows): a level of this
    #: task alone, of one weight, is solved in closed form.
    identity_jacobian: ClassVar[bool] = False

    def __init__(
        self,
        *,
        weight: float | Any = 1.0,
        priority: int = 0,
        law: Controller | None = None,
        name: str = "",
    ):
        if isinstance(priority, bool) or not isinstance(priority, (int, np.integer)):
            raise InvalidInput(f"expected priority as an integer >= 0, got {priority!r}")
        if priority < 0:
            raise InvalidInput(f"expected priority >= 0 (0 is the highest), got {priority}")
        if law is not None and not isinstance(law, Controller):
            raise InvalidInput(f"expected law to be an aik_pin Controller, got {law!r}")
        if not isinstance(name, str):
            raise InvalidInput(f"expected name as a string, got {name!r}")
        self.priority = int(priority)
        self.law = law
        self.name = name or self.kind
        weight_vector(weight, int(np.size(weight)), f"the {self.name!r} task's weight")
        self._weight = weight
        self.dim = 0
        self.axes: tuple[str, ...] = ()
        self.units: tuple[str, ...] = ()
        self.weights = np.ones(0)

    def __repr__(self) -> str:
        axes = ", ".join(self.axes) if self.axes else "unbound"
        return f"{type(self).__name__}({self.name!r}, priority {self.priority}, axes {axes})"

    # ----------------------------------------------------------------- set-up
    def bind(self, model: pin.Model) -> None:
        """Resolve names against ``model`` and fix :attr:`dim`, :attr:`axes`, :attr:`units`.
        Subclasses call :meth:`set_axes` from here."""

    def set_axes(self, axes: tuple[str, ...], units: tuple[str, ...]) -> None:
        """Fix the rows and check the weight against them (one number or one per row)."""
        self.axes, self.units, self.dim = tuple(axes), tuple(units), len(axes)
        self.weights = weight_vector(self._weight, self.dim, f"the {self.name!r} task's weight")

    def start(self, measured: Snapshot) -> None:
        """Called at the start of a run with the measured snapshot at ``q0``: a task that
        holds its start value reads it here."""

    def update(self, t: float) -> None:
        """Called before each evaluation at time ``t`` [s] (a time-switched model error)."""

    # ----------------------------------------------------------------- per tick
    @abstractmethod
    def targets(self, t: np.ndarray) -> Targets:
        """Desired coordinates, velocity and acceleration at times ``t`` [s]."""

    @abstractmethod
    def measure(self, snap: Snapshot, x_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, xdot, e)`` on the measured snapshot, each shape (dim,): the coordinates,
        the velocity and the error ``x_d (-) x`` against the full desired ``x_d`` (k,)."""

    @abstractmethod
    def model(self, snap: Snapshot) -> tuple[np.ndarray, np.ndarray]:
        """``(J, Jdot v)`` on the controller's snapshot, shapes (dim, nv), (dim,)."""

    def record(self) -> dict[str, Any]:
        """Name, kind, priority and weights, JSON-ready (results and ``--json``)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "priority": self.priority,
            "weight": self.weights.tolist(),
            "axes": list(self.axes),
            "units": list(self.units),
        }


#: The keywords every task takes (:class:`KinematicTask`).
COMMON = ("weight", "priority", "law", "name")


def check_keywords(kind: str, given: dict[str, Any], own: tuple[str, ...]) -> None:
    """Refuse a keyword that neither the task nor :class:`KinematicTask` takes, in one line.

    Raises:
        InvalidInput: Names the keyword and the ones the task takes.
    """
    unknown = sorted(set(given) - set(COMMON))
    if unknown:
        allowed = ", ".join((*own, *COMMON))
        raise InvalidInput(f"{kind} task: unknown keyword {unknown[0]!r}; it takes: {allowed}")


def weight_vector(value: Any, dim: int, what: str) -> np.ndarray:
    """``value`` as positive finite weights of shape (dim,) (one number is broadcast).

    Raises:
        InvalidInput: Not a number or ``dim`` numbers, or not positive and finite.
    """
    if isinstance(value, (str, bytes, bool)):
        raise InvalidInput(f"expected {what} as a number or {dim} numbers, got {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"expected {what} as a number or {dim} numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,):
        raise InvalidInput(f"expected {what} as a number or {dim} numbers, got shape {arr.shape}")
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0.0)):
        raise InvalidInput(f"expected {what} > 0 and finite, got {arr.tolist()}")
    return arr


def fixed_targets(value: np.ndarray, t: np.ndarray, dim: int) -> Targets:
    """A constant target at every time: ``(value, 0, 0)`` per sample."""
    n = np.asarray(t).size
    return np.tile(np.asarray(value, dtype=float), (n, 1)), np.zeros((n, dim)), np.zeros((n, dim))


def trajectory_targets(trajectory: Any, t: np.ndarray, dim: int, what: str) -> Targets:
    """Sample a :class:`~aik_pin.trajectories.Trajectory` of dimension ``dim``.

    Raises:
        InvalidInput: Another dimension, or a non-finite sample (names the first time).
    """
    if getattr(trajectory, "dim", None) != dim:
        raise InvalidInput(
            f"expected a trajectory of dimension {dim} for {what}, got "
            f"{getattr(trajectory, 'dim', type(trajectory).__name__)}"
        )
    samples = tuple(
        np.asarray(s, dtype=float).reshape(np.size(t), dim) for s in trajectory.sample(t)
    )
    for arr in samples:
        bad = ~np.all(np.isfinite(arr), axis=1)
        if bad.any():
            raise InvalidInput(
                f"{what}: the trajectory is not finite at t = {float(np.asarray(t)[bad][0]):g} s"
            )
    return samples[0], samples[1], samples[2]


def finite_vector(value: Any, size: int, what: str) -> np.ndarray:
    """``value`` as a finite float vector of shape (size,)."""
    if isinstance(value, (str, bytes, bool)):
        raise InvalidInput(f"expected {what} as {size} numbers, got {value!r}")
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInput(f"expected {what} as {size} numbers, got {value!r}") from None
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise InvalidInput(
            f"expected {what} as {size} finite numbers, got {np.asarray(value).tolist()}"
        )
    return arr

"""``ComTask``: the centre of mass of the whole model (Pinocchio's ``centerOfMass``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ..kinematics import Snapshot
from .base import (
    KinematicTask,
    Targets,
    check_keywords,
    finite_vector,
    fixed_targets,
    trajectory_targets,
)

_AXES = ("x", "y", "z")


class ComTask(KinematicTask):
    """The centre of mass [m] towards a point or along a trajectory, in world axes.

    Args:
        target: A 3-vector [m], a trajectory of the kept axes, or ``None`` (hold the start).
        axes: Rows kept, a subset of ``("x", "y", "z")`` (``("x", "y")``: the ground
            projection).
        **common: ``weight``, ``priority``, ``law``, ``name``.
    """

    kind = "com"

    def __init__(self, target: Any = None, *, axes: tuple[str, ...] = _AXES, **common: Any):
        check_keywords("com", common, ("target", "axes"))
        super().__init__(**common)
        if isinstance(axes, str):
            raise InvalidInput(
                f"expected axes as a tuple of names such as ('x', 'y'), got {axes!r}"
            )
        chosen = tuple(axes)
        if not chosen or any(a not in _AXES for a in chosen) or len(set(chosen)) != len(chosen):
            raise InvalidInput(f"expected axes among x, y, z (each once), got {axes!r}")
        self.rows = np.array([_AXES.index(a) for a in _AXES if a in chosen], dtype=np.intp)
        self._target = target
        self._hold = np.zeros(3)

    def bind(self, model: pin.Model) -> None:
        if sum(inertia.mass for inertia in model.inertias) <= 0.0:
            raise InvalidInput("the model has no mass: a ComTask needs the URDF's inertias")
        self.set_axes(tuple(_AXES[r] for r in self.rows), ("m",) * self.rows.size)
        if self._target is not None and not hasattr(self._target, "sample"):
            self._target = finite_vector(self._target, 3, f"the {self.name!r} task's target [m]")
        elif self._target is not None and getattr(self._target, "dim", None) != self.dim:
            raise InvalidInput(f"expected a trajectory of dimension {self.dim} for {self.name!r}")

    def start(self, measured: Snapshot) -> None:
        self._hold = measured.com().position.copy()

    def targets(self, t: np.ndarray) -> Targets:
        t = np.asarray(t, dtype=float).reshape(-1)
        if self._target is None or not hasattr(self._target, "sample"):
            value = self._hold if self._target is None else self._target
            x_d, v_d, a_d = fixed_targets(value, t, 3)
            return x_d, v_d[:, self.rows], a_d[:, self.rows]
        x, v, a = trajectory_targets(self._target, t, self.dim, f"the {self.name!r} task")
        x_d = np.tile(self._hold, (t.size, 1))
        x_d[:, self.rows] = x
        return x_d, v, a

    def measure(self, snap: Snapshot, x_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        com = snap.com()
        rows = self.rows
        return com.position[rows], com.velocity[rows], (x_d - com.position)[rows]

    def model(self, snap: Snapshot) -> tuple[np.ndarray, np.ndarray]:
        com = snap.com()
        return com.jacobian[self.rows], com.drift[self.rows]

"""Joint-space tasks: ``PostureTask`` (every joint to a rest configuration) and
``JointTask`` (some joints to given values or a trajectory)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, UnknownName, names_list
from ..kinematics import Snapshot
from .base import (
    KinematicTask,
    Targets,
    check_keywords,
    finite_vector,
    fixed_targets,
    trajectory_targets,
)

#: Joints with one configuration entry per velocity whose value is the joint coordinate.
_SCALAR_JOINTS = ("JointModelR", "JointModelP")


def _scalar(joint: Any) -> bool:
    """True for a 1-DoF revolute or prismatic joint whose coordinate is one entry of q."""
    return joint.nq == 1 and joint.nv == 1 and joint.shortname().startswith(_SCALAR_JOINTS)


class PostureTask(KinematicTask):
    """All joints towards ``q_rest``: coordinates ``x = q_rest^-1 (+) q`` = ``pin.difference(
    q_rest, q)`` (nv), target 0, ``J = I``, drift 0. Works on any joint (continuous, a
    mobile or floating root) through ``pin.difference``.

    Args:
        q_rest: Rest configuration, shape (nq,); ``None`` holds the start ``q0``.
        **common: ``weight`` (one number or one per velocity), ``priority``, ``law``, ``name``.
    """

    kind = "posture"
    identity_jacobian = True
    bounded_error = False

    def __init__(self, q_rest: Any = None, **common: Any):
        check_keywords("posture", common, ("q_rest",))
        super().__init__(**common)
        self._q_rest_given = q_rest
        self.q_rest = np.zeros(0)
        self._model: pin.Model | None = None
        self._identity, self._zero = np.zeros((0, 0)), np.zeros(0)

    def bind(self, model: pin.Model) -> None:
        self._model = model
        if self._q_rest_given is not None:
            self.q_rest = finite_vector(self._q_rest_given, model.nq, "q_rest")
        names = [n for j in range(1, model.njoints) for n in _dof_names(model, j)]
        self.set_axes(tuple(names), tuple(_dof_units(model)))

    def start(self, measured: Snapshot) -> None:
        if self._q_rest_given is None:
            self.q_rest = np.array(measured.q, dtype=float)

    def targets(self, t: np.ndarray) -> Targets:
        n = np.asarray(t).size
        zero = np.zeros((n, self.dim))
        return zero, zero.copy(), zero.copy()

    def measure(self, snap: Snapshot, x_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.asarray(pin.difference(snap.model, self.q_rest, snap.q))
        return x, np.array(snap.v, dtype=float), x_d - x

    def joint_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(q_index, v_index, ref)`` with ``x = q[q_index] - ref`` when every joint's
        coordinate is one entry of ``q`` (then ``pin.difference`` is that subtraction), else
        None. The compiled step reads such a task from ``q`` itself."""
        model = self._model
        if model is None or not all(_scalar(model.joints[j]) for j in range(1, model.njoints)):
            return None
        q_index = np.array([model.joints[j].idx_q for j in range(1, model.njoints)], np.int64)
        v_index = np.array([model.joints[j].idx_v for j in range(1, model.njoints)], np.int64)
        return q_index, v_index, np.asarray(self.q_rest, dtype=float)[q_index]

    def model(self, snap: Snapshot) -> tuple[np.ndarray, np.ndarray]:
        if self._identity.shape[0] != self.dim:
            self._identity, self._zero = np.eye(self.dim), np.zeros(self.dim)
            self._identity.setflags(write=False)
            self._zero.setflags(write=False)
        return self._identity, self._zero


class JointTask(KinematicTask):
    """Some 1-DoF revolute or prismatic joints to given values (or a trajectory).

    Args:
        joints: Joint names.
        values: Targets [rad or m], one per joint; a trajectory of ``len(joints)``
            coordinates; or ``None`` (hold the start).
        **common: ``weight``, ``priority``, ``law``, ``name``.
    """

    kind = "joint"

    def __init__(self, joints: Sequence[str], values: Any = None, **common: Any):
        if isinstance(joints, str) or not joints:
            raise InvalidInput(f"expected joints as a list of joint names, got {joints!r}")
        check_keywords("joint", common, ("joints", "values"))
        super().__init__(**common)
        self.joints = tuple(joints)
        self._values = values
        self.q_index = np.zeros(0, dtype=np.intp)
        self.v_index = np.zeros(0, dtype=np.intp)
        self._hold = np.zeros(len(self.joints))

    def bind(self, model: pin.Model) -> None:
        q_index, v_index, units = [], [], []
        for name in self.joints:
            if not isinstance(name, str) or not model.existJointName(name):
                raise UnknownName(
                    f"joint {name!r} not in model; joints: {names_list(list(model.names)[1:])}"
                )
            joint = model.joints[model.getJointId(name)]
            kind = joint.shortname()
            if not _scalar(joint):
                raise InvalidInput(
                    f"joint {name!r} is a {kind}: a JointTask takes 1-DoF revolute or prismatic "
                    "joints (use a PostureTask for continuous and multi-DoF joints)"
                )
            q_index.append(joint.idx_q)
            v_index.append(joint.idx_v)
            units.append("m" if kind.startswith("JointModelP") else "rad")
        self.q_index, self.v_index = np.array(q_index), np.array(v_index)
        self.set_axes(self.joints, tuple(units))
        if self._values is not None and not hasattr(self._values, "sample"):
            self._values = finite_vector(self._values, self.dim, f"the {self.name!r} task's values")
        elif self._values is not None and getattr(self._values, "dim", None) != self.dim:
            raise InvalidInput(
                f"expected a trajectory of dimension {self.dim} for the {self.name!r} task"
            )

    def start(self, measured: Snapshot) -> None:
        self._hold = np.asarray(measured.q, dtype=float)[self.q_index]

    def targets(self, t: np.ndarray) -> Targets:
        t = np.asarray(t, dtype=float).reshape(-1)
        if self._values is None:
            return fixed_targets(self._hold, t, self.dim)
        if hasattr(self._values, "sample"):
            return trajectory_targets(self._values, t, self.dim, f"the {self.name!r} task")
        return fixed_targets(self._values, t, self.dim)

    def measure(self, snap: Snapshot, x_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.asarray(snap.q, dtype=float)[self.q_index]
        return x, np.asarray(snap.v, dtype=float)[self.v_index], x_d - x

    def joint_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_index, v_index, ref)`` with ``x = q[q_index] - ref`` (``ref = 0``): what the
        compiled step reads from ``q`` itself."""
        return (
            self.q_index.astype(np.int64),
            self.v_index.astype(np.int64),
            np.zeros(self.q_index.size),
        )

    def model(self, snap: Snapshot) -> tuple[np.ndarray, np.ndarray]:
        jac = np.zeros((self.dim, snap.nv))
        jac[np.arange(self.dim), self.v_index] = 1.0
        return jac, np.zeros(self.dim)


def _dof_names(model: pin.Model, joint_id: int) -> list[str]:
    name, nv = model.names[joint_id], model.joints[joint_id].nv
    return [name] if nv == 1 else [f"{name}[{i}]" for i in range(nv)]


def _dof_units(model: pin.Model) -> list[str]:
    units = []
    for j in range(1, model.njoints):
        kind, nv = model.joints[j].shortname(), model.joints[j].nv
        if nv == 1:
            units.append("m" if kind.startswith("JointModelP") else "rad")
        elif kind == "JointModelPlanar":
            units += ["m", "m", "rad"]
        elif kind == "JointModelFreeFlyer":
            units += ["m"] * 3 + ["rad"] * 3
        else:
            units += ["-"] * nv
    return units

r"""``FrameTask``: the position, the orientation or the whole pose of a frame.

Coordinates (``k = 6``): ``[x, y, z, rx, ry, rz]``, the position [m] and the rotation
vector ``log3(R)`` [rad] of the frame in the world, or, with ``relative_to=B``, of the frame
in frame B (``p = R_B^T (p_A - p_B)``, ``R = R_B^T R_A``, both velocities in B's axes).
``kind`` picks the rows: ``position`` (x, y, z), ``orientation`` (rx, ry, rz) or ``pose``
(all six); ``axes=`` keeps a subset of them.

- Error: ``p_d - p`` and ``log3(R_d R^T)`` (the rotation that takes the frame to its target,
  as a rotation vector in world axes, or B's).
- Velocity: ``J v`` in ``LOCAL_WORLD_ALIGNED`` (the frame's linear and angular velocity in
  world axes), so ``edot = [pdot_d - v, w_d - w]``: exact for the position; for the
  orientation the derivative of the log map, to first order in the error.
- Relative to B (``r = p_A - p_B``, ``w_B`` B's angular velocity, ``u = v_A - v_B - w_B x r``):
  ``J_p = R_B^T (J_vA - J_vB + [r]_x J_wB)``, drift ``R_B^T (a_A - a_B - alpha_B x r -
  w_B x (v_A - v_B) - w_B x u)``; ``J_R = R_B^T (J_wA - J_wB)``, drift ``R_B^T (alpha_A -
  alpha_B - w_B x (w_A - w_B))`` (``a``, ``alpha``: the frames' drifts ``Jdot v``).

Targets: ``position`` a 3-vector or a :class:`~aik_pin.trajectories.Trajectory` of the
position axes kept (x, y, z order), ``orientation`` a 3x3 rotation matrix or an
:class:`OrientationTrajectory`; ``None`` holds the value at the start of the run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, UnknownName, names_list
from ..kinematics import Snapshot
from ..uncertainty.jacobian import JacobianOffset
from .base import KinematicTask, Targets, check_keywords, finite_vector, trajectory_targets
from .so3 import frame_measure, frame_model

AXES = ("x", "y", "z", "rx", "ry", "rz")
UNITS = ("m", "m", "m", "rad", "rad", "rad")
KINDS = {"position": AXES[:3], "orientation": AXES[3:], "pose": AXES}


@runtime_checkable
class OrientationTrajectory(Protocol):
    """``t -> (R_d, w_d, alpha_d)``: rotation vectors ``log3(R_d)`` (N, 3) [rad], angular
    velocity (N, 3) [rad/s] and acceleration (N, 3) [rad/s^2], in world axes (or B's)."""

    def sample_orientation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Samples at times ``t`` [s]."""
        ...


@dataclass(frozen=True)
class RotationAboutAxis:
    """``R_d(t) = exp3(theta(t) a) R_0`` with ``theta = amplitude sin(2 pi frequency t)``.

    The axis ``a`` is fixed in world axes, so ``w_d = theta' a`` and ``alpha_d = theta'' a``
    exactly.

    Attributes:
        start: ``R_0``, a 3x3 rotation matrix.
        axis: Unit vector (normalised here) in world axes.
        amplitude: [rad]; frequency: [Hz].
    """

    start: np.ndarray
    axis: np.ndarray
    amplitude: float
    frequency: float

    def sample_orientation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float).reshape(-1)
        axis = np.asarray(self.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        omega = 2.0 * np.pi * self.frequency
        theta = self.amplitude * np.sin(omega * t)
        rate = self.amplitude * omega * np.cos(omega * t)
        accel = -self.amplitude * omega**2 * np.sin(omega * t)
        start = np.asarray(self.start, dtype=float)
        rotvec = np.array([pin.log3(pin.exp3(th * axis) @ start) for th in theta])
        return rotvec, np.outer(rate, axis), np.outer(accel, axis)


class FrameTask(KinematicTask):
    """A frame's position, orientation or pose (see the module docstring).

    Args:
        frame: Frame name.
        kind: ``"position"``, ``"orientation"`` or ``"pose"``.
        position: Target position: a 3-vector [m], a trajectory of the kept position axes,
            or ``None`` (hold the start).
        orientation: Target orientation: a 3x3 rotation matrix, an
            :class:`OrientationTrajectory`, or ``None`` (hold the start).
        axes: Rows kept, a subset of the kind's (``("x", "y")``...); all by default.
        relative_to: Another frame: the task is then the frame's pose in that frame.
        jacobian_offset: A :class:`~aik_pin.uncertainty.JacobianOffset` on the controller's
            rows of this task (an ``expr`` or ``function`` of shape (dim, nv)).
        **common: ``weight``, ``priority``, ``law``, ``name`` (:class:`KinematicTask`).
    """

    kind = "frame"

    def __init__(
        self,
        frame: str,
        kind: str = "position",
        *,
        position: Any = None,
        orientation: Any = None,
        axes: tuple[str, ...] | None = None,
        relative_to: str | None = None,
        jacobian_offset: JacobianOffset | None = None,
        **common: Any,
    ):
        if kind not in KINDS:
            raise InvalidInput(
                f"unknown frame task kind {kind!r}; expected one of: {', '.join(KINDS)}"
            )
        check_keywords(
            "frame",
            common,
            ("frame", "kind", "position", "orientation", "axes", "relative_to", "jacobian_offset"),
        )
        if not common.get("name"):
            common["name"] = frame if isinstance(frame, str) else ""
        super().__init__(**common)
        if isinstance(axes, str):
            raise InvalidInput(
                f"expected axes as a tuple of names such as ('x', 'y'), got {axes!r}"
            )
        if position is not None and kind == "orientation":
            raise InvalidInput(
                f"the {self.name!r} task is an orientation task: it takes no position"
            )
        if orientation is not None and kind == "position":
            raise InvalidInput(
                f"the {self.name!r} task is a position task: it takes no orientation"
            )
        self.frame, self.frame_kind, self.relative_to = frame, kind, relative_to
        allowed = KINDS[kind]
        chosen = tuple(allowed if axes is None else axes)
        if not chosen or any(a not in allowed for a in chosen) or len(set(chosen)) != len(chosen):
            raise InvalidInput(
                f"expected axes of the {kind} task among {', '.join(allowed)} (each once), "
                f"got {axes!r}"
            )
        self.rows = np.array([AXES.index(a) for a in AXES if a in chosen], dtype=np.intp)
        self._position, self._orientation = position, orientation
        if jacobian_offset is not None and not isinstance(jacobian_offset, JacobianOffset):
            raise InvalidInput(
                f"expected jacobian_offset as a JacobianOffset, got {jacobian_offset!r}"
            )
        self.jacobian_offset = jacobian_offset
        self._offset: Any = None
        self._hold = np.zeros(6)
        self.frame_id = self.base_id = -1

    def bind(self, model: pin.Model) -> None:
        for name in (self.frame, self.relative_to):
            if name is not None and (not isinstance(name, str) or not model.existFrame(name)):
                frames = [f.name for f in model.frames]
                raise UnknownName(f"frame {name!r} not in model; frames: {names_list(frames)}")
        self.frame_id = int(model.getFrameId(self.frame))
        self.base_id = -1 if self.relative_to is None else int(model.getFrameId(self.relative_to))
        self.set_axes(tuple(AXES[r] for r in self.rows), tuple(UNITS[r] for r in self.rows))
        n_pos = int(np.sum(self.rows < 3))
        pos = self._position
        if pos is not None and not hasattr(pos, "sample"):
            self._position = finite_vector(pos, 3, f"the {self.name!r} task's position [m]")
        elif pos is not None and getattr(pos, "dim", None) != n_pos:
            raise InvalidInput(
                f"expected a position trajectory of dimension {n_pos} (axes "
                f"{', '.join(self.axes[:n_pos])}) for the {self.name!r} task, got {pos.dim}"
            )
        rot = self._orientation
        if rot is not None and not isinstance(rot, OrientationTrajectory):
            rot = np.asarray(rot, dtype=float)
            if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
                raise InvalidInput(
                    f"expected the {self.name!r} task's orientation as a 3x3 rotation matrix"
                )
            if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
                raise InvalidInput(f"the {self.name!r} task's orientation is not a rotation matrix")
            self._orientation = rot
        self._offset = None
        if self.jacobian_offset is not None:
            self._offset = self.jacobian_offset.bind_rows(self.dim, model)

    def start(self, measured: Snapshot) -> None:
        self._hold = self._coordinates(measured)[0]

    def update(self, t: float) -> None:
        if self._offset is not None:
            self._offset.update(t)

    # ----------------------------------------------------------------- targets
    def targets(self, t: np.ndarray) -> Targets:
        t = np.asarray(t, dtype=float).reshape(-1)
        n = t.size
        x_d, v_d, a_d = np.tile(self._hold, (n, 1)), np.zeros((n, 6)), np.zeros((n, 6))
        pos, rot = self._position, self._orientation
        pos_rows = self.rows[self.rows < 3]
        if pos is not None and hasattr(pos, "sample"):
            p, pv, pa = trajectory_targets(pos, t, pos_rows.size, f"the {self.name!r} task")
            x_d[:, pos_rows], v_d[:, pos_rows], a_d[:, pos_rows] = p, pv, pa
        elif pos is not None:
            x_d[:, :3] = pos
        if isinstance(rot, OrientationTrajectory):
            r, w, alpha = (
                np.asarray(a, dtype=float).reshape(n, 3) for a in rot.sample_orientation(t)
            )
            x_d[:, 3:], v_d[:, 3:], a_d[:, 3:] = r, w, alpha
        elif rot is not None:
            x_d[:, 3:] = pin.log3(rot)
        return x_d, v_d[:, self.rows], a_d[:, self.rows]

    # ----------------------------------------------------------------- per tick
    def _coordinates(self, snap: Snapshot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full ``[p, log3(R)]``, the 6-vector velocity, and ``R`` (world or B's axes)."""
        a = snap.frame(self.frame_id)
        if self.base_id < 0:
            rot = a.placement.rotation
            return np.concatenate([a.placement.translation, pin.log3(rot)]), a.twist, rot
        b = snap.frame(self.base_id)
        rb = b.placement.rotation
        r = a.placement.translation - b.placement.translation
        w_b = b.twist[3:]
        p = rb.T @ r
        rot = rb.T @ a.placement.rotation
        vel = np.concatenate(
            [rb.T @ (a.twist[:3] - b.twist[:3] - np.cross(w_b, r)), rb.T @ (a.twist[3:] - w_b)]
        )
        return np.concatenate([p, pin.log3(rot)]), vel, rot

    def measure(self, snap: Snapshot, x_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, xdot, e = np.empty(self.dim), np.empty(self.dim), np.empty(self.dim)
        if self.base_id < 0:
            a = snap.frame(self.frame_id)
            place = a.placement
            frame_measure(place.translation, place.rotation, a.twist, x_d, self.rows, x, xdot, e)
            return x, xdot, e
        full, twist, rot = self._coordinates(snap)
        frame_measure(full[:3], rot, twist, x_d, self.rows, x, xdot, e)
        return x, xdot, e

    def model(self, snap: Snapshot) -> tuple[np.ndarray, np.ndarray]:
        a = snap.frame(self.frame_id)
        if self.base_id < 0:
            jac, drift = np.empty((self.dim, snap.nv)), np.empty(self.dim)
            frame_model(a.jacobian, a.jdot, snap.v, self.rows, jac, drift)
        else:
            jac, drift = self._relative(a, snap.frame(self.base_id))
        if self._offset is not None:
            jac, drift = self._offset.jacobian(snap.q, snap.v, jac, drift)
        return jac, drift

    @property
    def compiled_form(self) -> bool:
        """True when the compiled step can read this task from the frame's arrays (a frame
        in the world, no model offset of its own)."""
        return self.base_id < 0 and self._offset is None

    def _relative(self, a: Any, b: Any) -> tuple[np.ndarray, np.ndarray]:
        """``J`` and ``Jdot v`` of the pose of A in B (the module docstring's formulas)."""
        rb = b.placement.rotation
        r = a.placement.translation - b.placement.translation
        v_rel, w_b, w_rel = a.twist[:3] - b.twist[:3], b.twist[3:], a.twist[3:] - b.twist[3:]
        u = v_rel - np.cross(w_b, r)
        jac = np.empty((6, a.jacobian.shape[1]))
        jac[:3] = rb.T @ (a.jacobian[:3] - b.jacobian[:3] + pin.skew(r) @ b.jacobian[3:])
        jac[3:] = rb.T @ (a.jacobian[3:] - b.jacobian[3:])
        drift = np.empty(6)
        lin = a.drift[:3] - b.drift[:3] - np.cross(b.drift[3:], r) - np.cross(w_b, v_rel)
        drift[:3] = rb.T @ (lin - np.cross(w_b, u))
        drift[3:] = rb.T @ (a.drift[3:] - b.drift[3:] - np.cross(w_b, w_rel))
        return jac[self.rows], drift[self.rows]

    def record(self) -> dict[str, Any]:
        out = super().record()
        out.update(kind=self.frame_kind, frame=self.frame)
        if self.relative_to is not None:
            out["relative_to"] = self.relative_to
        return out

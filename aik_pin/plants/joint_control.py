"""Joint-level controllers: torques that make a dynamic arm follow the IK's joint reference.

Both run on the controller's *nominal* Pinocchio model of the arm (the URDF's inertias), so
plant-side dynamic uncertainty (:mod:`aik_pin.plants.edits`) makes them wrong. With
``e = q_r (-) q``, ``edot = qdot_r - qdot`` and the reference acceleration ``a``:

- :class:`ComputedTorque` (the default) linearises the nominal arm at the measured state,
  ``tau = M(q) (a + K_d edot + K_p e) + C(q, qdot) qdot + g(q)``, evaluated as one
  recursive Newton-Euler pass ``pin.rnea(q, qdot, a + K_d edot + K_p e)``. With exact
  inertias every joint error then obeys ``eddot + K_d edot + K_p e = 0``.
- :class:`PDFeedForward` is the independent-joint servo: each joint has its own PD and
  acceleration feed-forward through a constant inertia, plus the nominal gravity,
  ``tau = Mbar (a + K_d edot + K_p e) + g(q)``, where ``Mbar`` is the diagonal of the
  nominal ``M(q)`` (``pin.crba``) at the reset configuration. The coupling between joints
  (off-diagonal inertia, Coriolis and centrifugal torques, the change of ``M`` with ``q``)
  is left to the feedback, as a disturbance.

The gains come from one bandwidth ``omega`` [rad/s]: ``K_p = omega^2``, ``K_d = 2 omega``
(critically damped).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, UnknownName, names_list
from ..model.arm import Arm


class JointController(ABC):
    """Torque law of a joint servo on a nominal Pinocchio model.

    Args:
        bandwidth: ``omega`` [rad/s] of the joint error dynamics.
    """

    name: ClassVar[str] = ""
    #: Whether the torque law inverts the nominal mass matrix ``M(q)`` (computed torque),
    #: so that a feed-forward acceleration is followed as it is on the nominal model.
    inverts_inertia: ClassVar[bool] = False

    def __init__(self, bandwidth: float = 100.0):
        if isinstance(bandwidth, bool) or not (
            isinstance(bandwidth, (int, float)) and math.isfinite(bandwidth) and bandwidth > 0
        ):
            raise InvalidInput(f"expected a joint bandwidth > 0 [rad/s], got {bandwidth!r}")
        self.bandwidth = float(bandwidth)
        self.kp = self.bandwidth**2
        self.kd = 2.0 * self.bandwidth
        self.model: pin.Model | None = None
        self.data: pin.Data | None = None

    def bind(self, arm: Arm, q: np.ndarray) -> None:
        """Use a private copy of ``arm``'s model (nominal dynamics); ``q`` is the start."""
        self.model = arm.model.copy()
        self.data = self.model.createData()

    @abstractmethod
    def torque(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        q_ref: np.ndarray,
        qdot_ref: np.ndarray,
        qddot_ref: np.ndarray,
        error: np.ndarray,
    ) -> np.ndarray:
        """Joint torques [N m or N], shape (nv,).

        Args:
            q: Measured configuration, shape (nq,).
            qdot: Measured joint velocity, shape (nv,).
            q_ref: Reference configuration, shape (nq,).
            qdot_ref: Reference joint velocity, shape (nv,).
            qddot_ref: Reference (feed-forward) joint acceleration, shape (nv,).
            error: ``q_ref (-) q``, shape (nv,).
        """

    def record(self) -> dict[str, Any]:
        """JSON-able description."""
        return {"law": self.name, "bandwidth": self.bandwidth, "Kp": self.kp, "Kd": self.kd}


class ComputedTorque(JointController):
    """Computed torque with Pinocchio's RNEA on the nominal model (see the module)."""

    name = "computed-torque"
    inverts_inertia = True

    def torque(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        q_ref: np.ndarray,
        qdot_ref: np.ndarray,
        qddot_ref: np.ndarray,
        error: np.ndarray,
    ) -> np.ndarray:
        assert self.model is not None and self.data is not None, "bind() first"
        a = qddot_ref + self.kd * (qdot_ref - qdot) + self.kp * error
        return np.asarray(pin.rnea(self.model, self.data, q, qdot, a))


class PDFeedForward(JointController):
    """Independent-joint PD with feed-forward on the nominal model (see the module)."""

    name = "pd-feedforward"

    def bind(self, arm: Arm, q: np.ndarray) -> None:
        super().bind(arm, q)
        assert self.model is not None and self.data is not None
        self.inertia = np.diag(pin.crba(self.model, self.data, q)).copy()

    def torque(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        q_ref: np.ndarray,
        qdot_ref: np.ndarray,
        qddot_ref: np.ndarray,
        error: np.ndarray,
    ) -> np.ndarray:
        assert self.model is not None and self.data is not None, "bind() first"
        gravity = np.asarray(pin.computeGeneralizedGravity(self.model, self.data, q))
        a = qddot_ref + self.kd * (qdot_ref - qdot) + self.kp * error
        return self.inertia * a + gravity


#: Joint controllers by name (the values of ``[plant] joint_controller``).
JOINT_CONTROLLERS: dict[str, type[JointController]] = {
    ComputedTorque.name: ComputedTorque,
    PDFeedForward.name: PDFeedForward,
}


def joint_controller(name: str | JointController, bandwidth: float = 100.0) -> JointController:
    """A joint controller by name (``"computed-torque"`` or ``"pd-feedforward"``)."""
    if isinstance(name, JointController):
        return name
    if not isinstance(name, str) or name not in JOINT_CONTROLLERS:
        raise UnknownName(
            f"unknown joint controller {name!r}; expected one of: "
            f"{names_list(list(JOINT_CONTROLLERS))}"
        )
    return JOINT_CONTROLLERS[name](bandwidth)

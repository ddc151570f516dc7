"""pink as a law of aik_pin: ``law = "pink"``.

What pink is given each tick (:class:`PinkLaw`): a ``pink.Configuration`` of the
controller's model copy (its Pinocchio model, edited by the uncertainties) at the measured
``q``; one ``pink.FrameTask`` on the arm's end-effector frame with cost 1 on the task's
axes and 0 on the others, task gain ``alpha = K dt`` and no Levenberg-Marquardt damping,
whose target is the model's frame pose moved by the measured error (and the lead
``xdot_d / K``, :mod:`aik_pin.peers.base`); ``pink.solve_ik`` with its defaults: the
model's configuration and velocity limits, damping 1e-12, ``safety_break=True``, the DAQP
solver. Under a Jacobian offset the configuration reports the offset Jacobian.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import SolverFailure
from ..extras import require
from ..model.arm import Arm
from .base import PeerLaw, axis_costs


def import_pink() -> Any:
    """The ``pink`` module, or :class:`~aik_pin.errors.MissingExtra`."""
    return require("pink", "peers", "the pink law")


class PinkLaw(PeerLaw):
    """pink's differential IK as a first-order law (see the module for what it is given)."""

    law = "pink"
    title = "pink"

    def _open(self, model_arm: Arm) -> None:
        pink = import_pink()
        position_cost, orientation_cost = axis_costs(model_arm.task.rows)
        frame = model_arm.model.frames[model_arm.frame_id].name
        self._pink = pink
        self._task = pink.FrameTask(
            frame, position_cost=position_cost, orientation_cost=orientation_cost
        )
        self._configuration_class = _offset_configuration(pink.Configuration)

    def velocity(
        self,
        q: np.ndarray,
        error: np.ndarray,
        xdot_d: np.ndarray,
        dt: float,
        jacobian: np.ndarray | None = None,
    ) -> np.ndarray:
        arm, pink, task = self._ready(), self._pink, self._task
        task.gain = self.task_gain(dt)
        task.set_target(self.target(q, error, xdot_d))
        offset = self.jacobian_offset(q, jacobian)
        if offset is None:
            configuration = pink.Configuration(arm.model, self._data, q)
        else:
            configuration = self._configuration_class(arm.model, self._data, q)
            configuration.offset = offset
        try:
            return np.asarray(
                pink.solve_ik(
                    configuration, [task], dt, solver=self.solver, damping=self.qp_damping
                )
            )
        except (pink.exceptions.PinkError, ValueError) as exc:
            raise SolverFailure(f"pink could not solve its step: {exc}".splitlines()[0]) from None


def _offset_configuration(base: type) -> type:
    """A ``pink.Configuration`` whose frame Jacobian carries an offset (local, (6, nv))."""

    class OffsetConfiguration(base):  # type: ignore[misc, valid-type]
        offset: np.ndarray

        def get_frame_jacobian(self, frame: str) -> np.ndarray:
            return super().get_frame_jacobian(frame) + self.offset  # type: ignore[no-any-return]

    return OffsetConfiguration

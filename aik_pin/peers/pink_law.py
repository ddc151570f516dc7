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

from ..extras import require
from ..model.arm import Arm
from .base import PeerLaw, axis_costs, offset_configuration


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
        self._peer, self._peer_error = pink, pink.exceptions.PinkError
        self._task = pink.FrameTask(
            frame, position_cost=position_cost, orientation_cost=orientation_cost
        )
        self._configuration_class = offset_configuration(pink.Configuration)

    def _configuration(self, q: np.ndarray, offset: np.ndarray | None) -> Any:
        arm = self._ready()
        if offset is None:
            return self._peer.Configuration(arm.model, self._data, q)
        configuration = self._configuration_class(arm.model, self._data, q)
        configuration.offset = offset
        return configuration

"""Dynamic plants under the IK: :class:`MuJoCoPlant` (the ``[mujoco]`` extra) and its joint
controllers.

``track(..., plant=None)`` keeps the kinematic double integrator; a plant from here makes
the law drive an arm with inertia through a joint-level controller. Importing this package
never needs ``mujoco``; building a :class:`MuJoCoPlant` without it raises
:class:`~aik_pin.errors.MissingExtra` with the install command.
"""

from .edits import DynamicEdits
from .joint_control import JOINT_CONTROLLERS, ComputedTorque, JointController, PDFeedForward
from .mujoco_plant import TIMESTEP, MuJoCoPlant

__all__ = [
    "JOINT_CONTROLLERS",
    "TIMESTEP",
    "ComputedTorque",
    "DynamicEdits",
    "JointController",
    "MuJoCoPlant",
    "PDFeedForward",
]

"""Uncertainty injection: perturb the controller's model copy or the plant, over time.

See :mod:`aik_pin.uncertainty.base` for the mechanism and the list of kinds.
"""

from .base import TARGETS, Bound, Uncertainty, bind_all
from .geometry import link_lengths, link_slots
from .jacobian import JacobianOffset
from .model_edits import JointOffsets, LinkLengths, LinkScale, RandomPlacements
from .offsets import BUILTIN_OFFSETS, expression_offset, paper_eq45, paper_eq50
from .parse import KINDS, from_table
from .signals import Delay, MeasurementNoise, Quantization, ServoLag, SignalError
from .time_varying import SinusoidLinks

__all__ = [
    "BUILTIN_OFFSETS",
    "KINDS",
    "Delay",
    "MeasurementNoise",
    "Quantization",
    "ServoLag",
    "SignalError",
    "TARGETS",
    "Bound",
    "JacobianOffset",
    "JointOffsets",
    "LinkLengths",
    "LinkScale",
    "RandomPlacements",
    "SinusoidLinks",
    "Uncertainty",
    "bind_all",
    "expression_offset",
    "from_table",
    "link_lengths",
    "link_slots",
    "paper_eq45",
    "paper_eq50",
]

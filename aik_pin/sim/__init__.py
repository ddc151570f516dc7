"""Simulation and the online loop: :class:`Tracker` (one control tick), the closed loop's
rate function, the integrators, plants, :func:`track`, metrics and result files."""

from .metrics import tracking_metrics
from .plant import KinematicPlant, Plant
from .results import TrackingResult
from .simulate import INTEGRATORS, track
from .tracker import Command, Tracker

__all__ = [
    "INTEGRATORS",
    "Command",
    "KinematicPlant",
    "Plant",
    "Tracker",
    "TrackingResult",
    "track",
    "tracking_metrics",
]

"""Simulation: :func:`track`, its step loops, metrics and result files."""

from .metrics import tracking_metrics
from .results import TrackingResult
from .simulate import INTEGRATORS, track

__all__ = ["INTEGRATORS", "TrackingResult", "track", "tracking_metrics"]

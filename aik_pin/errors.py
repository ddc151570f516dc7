"""Exceptions raised by aik_pin.

Every error that bad input can cause derives from :class:`AikPinError` and also from the
builtin exception it means, so ``except ValueError`` keeps working for callers who do not
know aik_pin.
"""

from __future__ import annotations


class AikPinError(Exception):
    """Base class of every error aik_pin raises on purpose."""


class InvalidGain(AikPinError, ValueError):
    """A gain is not positive, not finite, or of the wrong shape."""


class InvalidInput(AikPinError, ValueError):
    """An argument has the wrong shape, type or value (q0, dt, duration, ...)."""


class InvalidURDF(AikPinError, ValueError):
    """A URDF is missing, not XML, or not a serial chain to the requested frame."""


class InvalidDynamics(InvalidURDF):
    """A URDF a physics plant cannot use: a moving link without mass or inertia, or a
    model the physics engine refuses (the message names the link)."""


class MissingExtra(AikPinError, ImportError):
    """An optional dependency is not installed; the message says which extra to install."""


class UnknownName(AikPinError, LookupError):
    """A frame, robot, law, task or uncertainty kind that does not exist."""


class InvalidExperiment(AikPinError, ValueError):
    """An experiment (TOML) file has unknown keys, wrong types or missing tables."""


class ResultFileError(AikPinError, ValueError):
    """A saved result is truncated, foreign, or cannot be written."""


class SolverFailure(AikPinError, RuntimeError):
    """A numerical solve could not be done: its data are not finite, so far out of scale
    that the solver cannot be trusted (a runaway law), or the solver itself failed. The
    message says which. ``t`` is the tick's time [s] when the loop that hit it knows it."""

    t: float | None = None


class NonFiniteCommand(SolverFailure):
    """A control tick's command or the law's states came out non-finite, or so large that
    their squares overflow (beyond about 1e154): a gap between ticks too long for the
    states' explicit Euler update, or a law that diverged. ``Tracker.reset`` starts again;
    :func:`aik_pin.track` ends such a run as diverged."""


def names_list(names: list[str] | tuple[str, ...], limit: int = 40) -> str:
    """Return ``names`` as a comma-separated list, cut after ``limit`` entries."""
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown

"""Validation of gains: scalars or per-axis vectors, positive and finite."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidGain


def gain_vector(value: object, dim: int, name: str, *, allow_zero: bool = False) -> np.ndarray:
    """Return a gain as a vector of shape (dim,).

    Args:
        value: A scalar (applied to every axis) or a sequence of ``dim`` values.
        dim: Task dimension ``m``.
        name: Gain name, for the error message.
        allow_zero: Accept zero entries (e.g. a switched-off robust gain).

    Raises:
        InvalidGain: Wrong shape, not finite, or not positive.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidGain(
            f"gain {name} must be a number or a list of numbers, got {value!r}"
        ) from None
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,):
        raise InvalidGain(f"expected gain {name} of shape ({dim},) or a scalar, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidGain(f"gain {name} must be finite, got {arr.tolist()}")
    if np.any(arr < 0.0) or (not allow_zero and np.any(arr == 0.0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidGain(f"gain {name} must be {bound} on every axis, got {arr.tolist()}")
    return arr


def check_gain(value: object, name: str, *, allow_zero: bool = False) -> None:
    """Constructor-time check of a gain's entries; the shape is checked when bound to a task."""
    try:
        ndim = np.ndim(value)  # type: ignore[arg-type]
    except ValueError:  # a ragged list: gain_vector names the problem
        ndim = 0
    if ndim > 1:
        shape = np.shape(value)  # type: ignore[call-overload]
        raise InvalidGain(f"gain {name} must be a scalar or a vector, got shape {shape}")
    size = np.size(value) if ndim == 1 else 1  # type: ignore[arg-type]
    gain_vector(value, size, name, allow_zero=allow_zero)


def check_bandwidth(value: object) -> float:
    """A closed-loop bandwidth ``omega`` [1/s]: a positive finite number.

    Raises:
        InvalidGain: Not a number, not finite, or not positive.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidGain(f"expected bandwidth to be a number [1/s], got {value!r}")
    omega = float(value)
    if not np.isfinite(omega) or omega <= 0.0:
        raise InvalidGain(f"expected bandwidth > 0 and finite [1/s], got {value!r}")
    return omega

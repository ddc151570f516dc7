"""Validators of numeric input, shared by every public entry point.

Each returns the value in the form the code uses (a float, a float array) or raises an
:class:`~aik_pin.errors.AikPinError` subclass that says what was expected and what came.
Gains have their own error class and live in :mod:`aik_pin.controllers.gains`; the TOML
schema and the URDF check prefix their messages with where the value was read.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import AikPinError, InvalidInput


def real_number(value: Any, what: str) -> float:
    """``value`` as a finite float; bools and non-numbers raise :class:`InvalidInput`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInput(f"expected {what} to be a number, got {value!r}")
    val = float(value)
    if not math.isfinite(val):
        raise InvalidInput(f"expected a finite {what}, got {value!r}")
    return val


def positive_number(value: object, what: str) -> float:
    """``value`` as a float that is > 0 and finite, or raise :class:`InvalidInput`."""
    val = _float(value, what, InvalidInput)
    if not math.isfinite(val) or val <= 0.0:
        raise InvalidInput(f"expected {what} > 0 and finite, got {value!r}")
    return val


def nonnegative_number(value: object, what: str, error: type[AikPinError] = InvalidInput) -> float:
    """``value`` as a float that is >= 0 and finite, or raise ``error``."""
    val = _float(value, what, error)
    if not math.isfinite(val) or val < 0.0:
        raise error(f"expected {what} >= 0 and finite, got {value!r}")
    return val


def _float(value: object, what: str, error: type[AikPinError]) -> float:
    if isinstance(value, (str, bytes, bool)):
        raise error(f"expected {what} to be a number, got {value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise error(f"expected {what} to be a number, got {value!r}") from None


def real_array(value: object) -> np.ndarray:
    """``value`` as a float array, or ``TypeError``/``ValueError``: unlike
    ``np.asarray(value, dtype=float)``, complex numbers are refused (not cut to their real
    part with only a ``ComplexWarning``), and so is text (not parsed: ``"0.5"`` is no
    number)."""
    raw = value if isinstance(value, np.ndarray) else np.asarray(value)
    if raw.dtype.kind in "cUSV":
        raise TypeError(f"expected real numbers, got {raw.dtype}")
    return np.asarray(raw, dtype=float)


def number_array(value: object, what: str) -> np.ndarray:
    """``value`` as a float array; strings, complex and non-numbers raise
    :class:`InvalidInput`."""
    if isinstance(value, (str, bytes)) or (
        isinstance(value, (list, tuple)) and any(isinstance(v, (str, bytes)) for v in value)
    ):
        raise InvalidInput(f"expected {what} as numbers, got {value!r}")
    try:
        return real_array(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"expected {what} as real numbers, got {value!r}") from None


def finite_vector(value: object, what: str, size: int | None = None) -> np.ndarray:
    """``value`` flattened to a finite 1-D float array, of ``size`` entries when given."""
    arr = number_array(value, what).reshape(-1)
    if size is not None and arr.shape != (size,):
        raise InvalidInput(f"expected {what} of shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"expected finite {what}, got {value!r}")
    return arr


def float_vector(value: Any, what: str) -> np.ndarray:
    """``value`` (a number or a flat sequence of numbers) as a finite 1-D float array."""
    items = [value] if isinstance(value, numbers.Number) else value
    if isinstance(items, (str, bytes)) or not isinstance(items, (Sequence, np.ndarray)):
        raise InvalidInput(f"expected {what} as a number or a list of numbers, got {value!r}")
    if isinstance(items, np.ndarray) and items.ndim > 1:
        raise InvalidInput(f"expected {what} as a flat list of numbers, got shape {items.shape}")
    return np.array([real_number(x, what) for x in items], dtype=float)


def joint_vector(value: Any, size: int, what: str) -> np.ndarray:
    """``value`` as a finite float vector of shape (size,), or :class:`InvalidInput`."""
    if isinstance(value, (str, bytes)):
        raise InvalidInput(f"expected {what} as {size} numbers, got {value!r}")
    try:
        arr = real_array(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"expected {what} as {size} real numbers, got {value!r}") from None
    if arr.ndim <= 1:
        arr = arr.reshape(-1)
    if arr.shape != (size,):
        raise InvalidInput(f"expected {what} of shape ({size},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{what} must be finite, got {arr.tolist()}")
    return arr


#: Memory a run may plan for when the machine does not say what it has available [bytes].
FALLBACK_MEMORY = 16 << 30


def available_memory() -> int:
    """Memory this process can still allocate without swapping [bytes].

    Linux's ``MemAvailable`` (``/proc/meminfo``), else the free physical pages
    (``os.sysconf``), else :data:`FALLBACK_MEMORY`.
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return FALLBACK_MEMORY


def gib(nbytes: float) -> str:
    """``nbytes`` as text in GiB (``'15.3 GiB'``), or MiB below one GiB."""
    if nbytes < 1 << 30:
        return f"{nbytes / (1 << 20):.3g} MiB"
    size = nbytes / (1 << 30)
    return f"{size:,.0f} GiB" if size >= 1000 else f"{size:.3g} GiB"

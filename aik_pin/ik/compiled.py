"""The compiled numerics of the multi-task step: numba compilations of the plain functions
of :mod:`aik_pin.ik.hierarchy` that both paths call (one implementation)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from ..sim import compiled as single
from . import hierarchy

_COMPILED: Any = None


def numerics(choice: bool | None) -> Any:
    """The readable numerics (:mod:`aik_pin.ik.hierarchy`) or their numba twin: ``choice``
    when given, else ``AIK_PIN_COMPILED=1``; never without numba."""
    wanted = single.mode() == "1" if choice is None else bool(choice)
    if not wanted or not single.available():
        return hierarchy
    return compiled_numerics()


def compiled_numerics() -> Any:
    """``prioritized_projection`` compiled by numba from the readable function."""
    global _COMPILED
    if _COMPILED is None:
        from numba import njit

        damping = njit(cache=False)(hierarchy.damping_for)
        glob = dict(hierarchy.prioritized_projection.__globals__)
        glob["damping_for"] = damping
        import types

        fn = types.FunctionType(
            hierarchy.prioritized_projection.__code__, glob, "prioritized_projection"
        )
        _COMPILED = SimpleNamespace(
            prioritized_projection=njit(cache=False)(fn),
            within=hierarchy.within,
            limited_cascade=hierarchy.limited_cascade,
        )
    return _COMPILED

"""The compiled numerics of the multi-task step: numba compilations of the plain functions
of :mod:`aik_pin.ik.numerics` and :mod:`aik_pin.ik.hierarchy` that the readable path calls
too (one implementation; each compiled function calls the compiled versions of the
functions it calls)."""

from __future__ import annotations

import inspect
import types
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from ..numba_cache import invalidate_on_edits
from ..sim import compiled as single
from . import hierarchy, numerics

_COMPILED: Any = None


def numerics_for(choice: bool | None) -> Any:
    """The readable numerics (:mod:`aik_pin.ik.numerics`) or their numba twin: ``choice``
    when given, else ``AIK_PIN_COMPILED=1``; never without numba."""
    wanted = single.mode() == "1" if choice is None else bool(choice)
    if not wanted or not single.available():
        return numerics
    return compiled_numerics()


def _jit(fn: Callable[..., Any], **calls: Any) -> Any:
    """``fn`` compiled (cached on disk), its calls to other functions of aik_pin bound to
    their compiled versions (``calls``: name -> compiled function)."""
    from numba import njit

    scope = dict(fn.__globals__)
    scope.update(calls)
    copy = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__)
    copy.__qualname__ = fn.__qualname__
    copy.__module__ = fn.__module__
    return njit(cache=True, error_model="numpy")(copy)


def _invalidate_on_edits(functions: list[Callable[..., Any]]) -> None:
    """Make numba recompile after an edit of any compiled function: every one of their
    files gets a new time stamp when their sources change
    (:func:`aik_pin.numba_cache.invalidate_on_edits`)."""
    stamp = Path(__file__).with_name("__pycache__") / "ik_compiled.sha256"
    files = sorted({path for f in functions if (path := inspect.getsourcefile(f))})
    invalidate_on_edits(functions, stamp, files)


def compiled_numerics() -> Any:
    """:func:`~aik_pin.ik.numerics.step_command` and
    :func:`~aik_pin.ik.numerics.inside_box` compiled (once per process)."""
    global _COMPILED
    if _COMPILED is None:
        from ..controllers import limited, linalg
        from ..limits import joints
        from ..tasks import so3

        _invalidate_on_edits(
            [
                hierarchy.prioritized_projection,
                hierarchy.damping_for,
                hierarchy.spd_inverse,
                hierarchy.lift,
                linalg.rules_out_damping,
                numerics.task_laws,
                numerics.step_command,
                numerics.fused_step,
                numerics.joint_measure,
                numerics.finish_tick,
                numerics.euler_tick,
                numerics.inside_box,
                so3.log3,
                so3.exp3,
                so3.frame_coordinates,
                so3.frame_error,
                so3.frame_measure,
                so3.frame_model,
                joints.intersect_boxes,
                joints.settle_empty,
                joints.configuration_box,
                joints.velocity_box,
                joints.joint_box,
                limited.stopping_speed,
            ]
        )

        projection = _jit(
            hierarchy.prioritized_projection,
            damping_for=_jit(hierarchy.damping_for),
            rules_out_damping=_jit(linalg.rules_out_damping),
            spd_inverse=_jit(hierarchy.spd_inverse),
            lift=_jit(hierarchy.lift),
        )
        laws = _jit(numerics.task_laws)
        inside = _jit(numerics.inside_box)
        step_command = _jit(
            numerics.step_command, task_laws=laws, prioritized_projection=projection
        )
        log3, exp3 = _jit(so3.log3), _jit(so3.exp3)
        coordinates = _jit(so3.frame_coordinates, log3=log3)
        error = _jit(so3.frame_error, log3=log3, exp3=exp3)
        measure = _jit(so3.frame_measure, frame_coordinates=coordinates, frame_error=error)
        intersect, settle = _jit(joints.intersect_boxes), _jit(joints.settle_empty)
        configuration = _jit(joints.configuration_box, stopping_speed=_jit(limited.stopping_speed))
        box = _jit(
            joints.joint_box,
            configuration_box=configuration,
            velocity_box=_jit(joints.velocity_box),
            intersect_boxes=intersect,
            settle_empty=settle,
        )
        fused = _jit(
            numerics.fused_step,
            frame_measure=measure,
            frame_model=_jit(so3.frame_model),
            joint_measure=_jit(numerics.joint_measure),
            step_command=step_command,
            joint_box=box,
            inside_box=inside,
        )
        finish = _jit(numerics.finish_tick)
        _COMPILED = SimpleNamespace(
            fused_step=fused,
            finish_tick=finish,
            euler_tick=_jit(numerics.euler_tick, fused_step=fused, finish_tick=finish),
            TICK_LIMITED=numerics.TICK_LIMITED,
            step_command=step_command,
            inside_box=inside,
            prioritized_projection=projection,
        )
    return _COMPILED

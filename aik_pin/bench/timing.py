"""Timers: aik_pin's ``track()``, the bare Pinocchio floor of the same step, and pink.

Every timer returns microseconds per step. Callers repeat them and take medians.
"""

from __future__ import annotations

import gc
import time
import warnings

import numpy as np
import pinocchio as pin

import aik_pin
from aik_pin import TrackingResult
from aik_pin.extras import installed

from .cases import LAWS, Case

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _timed(fn: object, *args: object, **kwargs: object) -> tuple[float, object]:
    """Wall time [s] of one call, with the garbage collector paused."""
    gc.collect()
    gc.disable()
    try:
        start = time.perf_counter()
        out = fn(*args, **kwargs)  # type: ignore[operator]
        return time.perf_counter() - start, out
    finally:
        gc.enable()


def track_case(case: Case, law: str, steps: int, **kwargs: object) -> TrackingResult:
    """``track()`` of one law on one case for ``steps`` steps (``steps + 1`` samples).

    ``dt`` in ``kwargs`` replaces the case's step.
    """
    dt = float(kwargs.pop("dt", case.dt))  # type: ignore[arg-type]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return aik_pin.track(
            case.arm,
            case.trajectory,
            LAWS[law](),
            q0=case.q0,
            duration=steps * dt,
            dt=dt,
            **kwargs,  # type: ignore[arg-type]
        )


def aik_step_us(case: Case, law: str, steps: int, **kwargs: object) -> tuple[float, TrackingResult]:
    """Whole ``track()`` call (set-up, loop, result) divided by its samples [us].

    ``kwargs`` go to ``track()`` (e.g. ``joint_limits=True``).
    """
    seconds, result = _timed(track_case, case, law, steps, **kwargs)
    assert isinstance(result, TrackingResult)  # noqa: S101 - internal invariant
    if not result.success:
        raise RuntimeError(f"{case.name}/{law} did not track: {result.message}")
    return seconds / result.steps * 1e6, result


def floor_step_us(case: Case, result: TrackingResult) -> float:
    """The Pinocchio calls that one step needs, bare, over the states of ``result`` [us].

    Plant: ``forwardKinematics`` (q, v), ``updateFramePlacement``, ``getFrameVelocity``.
    Controller model: ``computeJointJacobiansTimeVariation``, ``getFrameJacobian``,
    ``getFrameJacobianTimeVariation``. Then ``integrate``. Two ``Data``, as in ``track()``.
    """
    model, fid = case.arm.model, case.arm.frame_id
    plant, ctrl = model.createData(), model.createData()
    qs, vs = result.q, result.qdot
    dvs = np.ascontiguousarray(result.qdot * result.dt)
    fk, ufp, gfv = pin.forwardKinematics, pin.updateFramePlacement, pin.getFrameVelocity
    jtv, gfj, gfjtv = (
        pin.computeJointJacobiansTimeVariation,
        pin.getFrameJacobian,
        pin.getFrameJacobianTimeVariation,
    )
    integrate = pin.integrate

    def loop() -> None:
        for q, v, dv in zip(qs, vs, dvs, strict=True):
            fk(model, plant, q, v)
            ufp(model, plant, fid)
            gfv(model, plant, fid, _LWA)
            jtv(model, ctrl, q, v)
            gfj(model, ctrl, fid, _LWA)
            gfjtv(model, ctrl, fid, _LWA)
            integrate(model, q, dv)

    seconds, _ = _timed(loop)
    return seconds / len(qs) * 1e6


def pink_available() -> bool:
    """True when pin-pink (the ``bench`` extra) is installed; daqp is a core dependency."""
    return installed("pink")


def pink_step_us(case: Case, steps: int, limits: bool = True) -> float:
    """pink's ``solve_ik`` (daqp) plus ``integrate_inplace`` on the same circle [us].

    A position-only ``FrameTask`` on the case's frame follows the case's trajectory; the
    targets are built before timing. ``limits=True`` keeps pink's default configuration
    and velocity limits, ``False`` passes ``limits=[]``.
    """
    import pink
    from pink.tasks import FrameTask

    arm, dt = case.arm, case.dt
    t = np.arange(steps) * dt
    x_d, _, _ = case.trajectory.sample(t)
    config = pink.Configuration(arm.model, arm.model.createData(), case.q0.copy())
    task = FrameTask(arm.frame, position_cost=1.0, orientation_cost=0.0)
    rotation = config.get_transform_frame_to_world(arm.frame).rotation
    targets = [pin.SE3(rotation, x) for x in x_d]
    extra: dict[str, object] = {} if limits else {"limits": []}
    solve_ik = pink.solve_ik

    def loop() -> None:
        for target in targets:
            task.set_target(target)
            velocity = solve_ik(config, [task], dt, solver="daqp", **extra)
            config.integrate_inplace(velocity, dt)

    seconds, _ = _timed(loop)
    return seconds / steps * 1e6

"""Each function the compiled step shares with the readable path gives the same result
compiled (``kernels.SHARED``) and plain, on random inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aik_pin.controllers import linalg, posture
from aik_pin.model import tasks
from aik_pin.sim import closed_loop, compiled, integrators, tracker

pytest.importorskip("numba")
RNG_SEEDS = range(25)


def both(name: str, plain, *args):  # noqa: ANN001, ANN201
    """``plain(*args)`` and the compiled version on copies: results and array arguments."""
    k = compiled.kernels()
    fast = getattr(k, name)
    assert fast.py_func.__code__ is plain.__code__  # the same function, compiled
    a = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    b = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    return (plain(*a), a), (fast(*b), b)


def assert_same(left, right, rtol: float = 1e-12) -> None:  # noqa: ANN001
    (r1, a1), (r2, a2) = left, right
    if isinstance(r1, float):
        assert r2 == pytest.approx(r1, rel=rtol, abs=1e-300)
    else:
        assert r1 == r2
    for x, y in zip(a1, a2, strict=True):
        if isinstance(x, np.ndarray):
            np.testing.assert_allclose(
                y, x, rtol=rtol, atol=rtol * (np.abs(x).max(initial=0.0) + 1e-300)
            )


def test_every_shared_function_is_checked() -> None:
    checked = {
        "remainder",
        "unwrap_angle",
        "measurement_into",
        "offset_into",
        "rules_out_damping",
        "damping_from_sigma",
        "damped_solve_into",
        "posture_into",
        "task_signals_into",
        "law_into",
        "euler_joint_into",
        "euler_states_into",
        "within_bounds",
        "tick_command_into",
        "command_finite",
    }
    assert {f.__name__ for f in compiled.kernels().SHARED} == checked


@pytest.mark.parametrize("seed", RNG_SEEDS)
@pytest.mark.parametrize(("m", "n"), [(3, 3), (3, 6), (2, 7), (6, 6), (4, 3)])
def test_damped_solve(seed: int, m: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    scale = 10.0 ** rng.uniform(-4, 0)  # some below the threshold: the damped branch
    jac, rhs, p = scale * rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=n)
    if seed % 5 == 0:
        jac[-1] = jac[0]  # rank-deficient
    work = linalg.solve_workspace(m)
    args = (jac, rhs, p, n > m, 0.05, 0.05, work, np.zeros(n))
    assert_same(*both("damped_solve_into", linalg.damped_solve_into, *args), rtol=1e-8)
    for sigma in (0.0, 0.01, 0.05, 0.2):
        assert_same(*both("damping_from_sigma", linalg.damping_from_sigma, sigma, 0.05, 0.05))
    trace, norm2 = rng.uniform(-10, 1e4), rng.uniform(0, 1e8)
    assert_same(*both("rules_out_damping", linalg.rules_out_damping, trace, norm2, 0.05))


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_law_posture_and_updates(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m, s, nv = int(rng.integers(1, 7)), int(rng.integers(0, 3)), int(rng.integers(2, 8))
    z, y = rng.normal(size=(3 + s) * m), rng.normal(size=(1 + s) * m)
    matrix, gain = rng.normal(size=((1 + s) * m, (3 + s) * m)), rng.uniform(0, 5, size=m)
    d, meas = rng.normal(size=3 * m), rng.normal(size=3 * m)
    assert_same(*both("task_signals_into", closed_loop.task_signals_into, d, meas, z))
    start = m if s else -1
    assert_same(*both("law_into", closed_loop.law_into, matrix, z, gain, start, y))
    off, v, out, work = (rng.normal(size=nv) for _ in range(4))
    for damped in (True, False):
        args = (off, v, 10.0, 2.0 * np.sqrt(10.0), damped, out, work)
        assert_same(*both("posture_into", posture.posture_into, *args))
    cmd, v_next, qdd = (rng.normal(size=nv) for _ in range(3))
    for order in (1, 2):
        args = (order, 1e-3, v, cmd, v_next, qdd)
        assert_same(*both("euler_joint_into", integrators.euler_joint_into, *args))
        for h in (0.0, 2e-3):
            args = (order, h, v, cmd, v_next, qdd)
            assert_same(*both("tick_command_into", tracker.tick_command_into, *args))
    zs, zdot = rng.normal(size=s * m), rng.normal(size=s * m)
    args = (zs, zdot, 1e-3, np.empty(s * m))
    assert_same(*both("euler_states_into", integrators.euler_states_into, *args))
    e = rng.normal(size=m)
    for lim in (0.1, 1.0, 100.0):
        args = (e, v_next, lim, lim)
        assert_same(*both("within_bounds", integrators.within_bounds, *args))
    big = v_next.copy()
    big[-1] = [1e160, np.nan, 1.0][seed % 3]
    for h in (1.0, 1e-3):
        args = (cmd, big, h, zs, compiled.HUGE)
        assert_same(*both("command_finite", tracker.command_finite, *args))


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_measurement_and_posture_offset(seed: int) -> None:
    rng = np.random.default_rng(seed)
    nv = int(rng.integers(2, 8))
    rows = [np.array([0, 1, 5]), np.array([0, 1, 2]), np.array([0, 2])][seed % 3]
    m = rows.size
    angle = rng.uniform(-np.pi, np.pi)
    placement = np.eye(4)
    placement[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    placement[:3, 3] = rng.normal(size=3)
    jacobian, jacobian_dot, v = (
        rng.normal(size=(6, nv)),
        rng.normal(size=(6, nv)),
        rng.normal(size=nv),
    )
    previous = rng.uniform(-20.0, 20.0, size=m)  # some turns away: the unwrapping moves phi
    for drift in (True, False):
        for commit in (True, False):
            args = (placement, jacobian, jacobian_dot, v, rows, drift, previous, commit)
            args += (np.zeros(3 * m), np.zeros((m, nv)), np.zeros((m, nv)))
            assert_same(*both("measurement_into", tasks.measurement_into, *args), rtol=0.0)
    q, q_rest = rng.normal(size=nv), rng.normal(size=nv)
    assert_same(*both("offset_into", posture.offset_into, q, q_rest, np.zeros(nv)), rtol=0.0)
    for x in (*rng.uniform(-50.0, 50.0, size=4), np.pi, -3.0 * np.pi, 0.0):
        assert_same(*both("remainder", tasks.remainder, float(x), 2.0 * np.pi), rtol=0.0)
        assert tasks.remainder(float(x), 2.0 * np.pi) == math.remainder(x, 2.0 * np.pi)
        assert_same(*both("unwrap_angle", tasks.unwrap_angle, float(x), 0.3), rtol=0.0)


def test_measurement_is_the_readable_pose_and_velocity() -> None:
    """On an arm, :func:`measurement_into` gives the task map's pose and the frame velocity."""
    import pinocchio as pin

    from aik_pin.model import robots

    arm = robots.three_link()
    data = arm.model.createData()
    rng = np.random.default_rng(3)
    q, v = rng.normal(size=arm.nq), rng.normal(size=arm.nv)
    pin.computeJointJacobiansTimeVariation(arm.model, data, q, v)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    oMf = pin.updateFramePlacement(arm.model, data, arm.frame_id)
    jac = pin.getFrameJacobian(arm.model, data, arm.frame_id, lwa)
    jac_dot = pin.getFrameJacobianTimeVariation(arm.model, data, arm.frame_id, lwa)
    previous, out = np.array([0.0, 0.0, 4 * np.pi]), np.zeros(9)
    rows = np.array(arm.task.rows)
    tasks.measurement_into(
        oMf.homogeneous, jac, jac_dot, v, rows, True, previous, True, out,
        np.zeros((3, arm.nv)), np.zeros((3, arm.nv)),
    )  # fmt: skip
    np.testing.assert_allclose(out[:3], arm.task.pose(oMf, 4 * np.pi), rtol=0, atol=1e-15)
    assert out[2] > 3 * np.pi  # unwrapped near the previous angle
    velocity = pin.getFrameVelocity(arm.model, data, arm.frame_id, lwa).vector[rows]
    np.testing.assert_allclose(out[3:6], velocity, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(out[6:], jac_dot[rows] @ v, rtol=1e-12, atol=1e-14)
    assert previous[2] == out[2]

"""The fast step of ``track()`` against the plain, readable path it replaces.

- each law's :class:`LawKernel` against its ``task_command`` and ``advance``;
- ``DampedInverse.solve_fast`` against ``DampedInverse.solve``;
- the shared Pinocchio pass against ``forwardKinematics`` (bit for bit);
- ``track()`` against a plain loop over the public per-step API (laws, arm, uncertainty).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, DampedInverse, robots, track
from aik_pin.trajectories import Circle, preset
from aik_pin.uncertainty import JacobianOffset, LinkLengths, bind_all

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

LAWS = {
    "tik": lambda: TIK(Kp=[450.0, 300.0, 200.0], Kd=[450.0, 50.0, 90.0]),
    "sosmik": lambda: SOSMIK(Kp=450, Kd=[250, 100, 30], Ki=300, K1=150, Kr=[600, 0, 5]),
    "sosmik-printed": lambda: SOSMIK(Kp=450, Kd=250, Ki=300, K1=150, Kr=600, form="printed"),
    "csosm-aik": lambda: CSOSMAIK(Kp=450, Kd=[200, 20, 70], Ki=400, K1=[150, 10, 3]),
    "csosm-aik-eq40": lambda: CSOSMAIK(Kp=450, Kd=200, Ki=400, K1=150, adaptive_gain="eq40"),
    "clik": lambda: CLIK(K=[50.0, 20.0, 5.0]),
}


@pytest.mark.parametrize("name", sorted(LAWS))
def test_kernel_equals_task_command_and_advance(name: str) -> None:
    rng = np.random.default_rng(7)
    law, dt = LAWS[name](), 1e-3
    law.bind(3)
    for _ in range(20):
        law.reset(**{s: rng.normal(size=3) for s in law.state_names})
        e, edot, xdot_d, xddot_d, drift = rng.normal(size=(5, 3))
        kernel = law.kernel(dt)
        ff = xddot_d - drift if law.order == 2 else xdot_d
        kernel.signals[:9] = np.concatenate([e, edot, ff])
        np.dot(kernel.matrix, kernel.signals, out=kernel.out)
        rhs = kernel.out[:3].copy()
        if kernel.robust_gain is not None:
            rhs += kernel.robust_gain * np.sign(kernel.out[kernel.robust])
        plain = law.task_command(e, edot, xdot_d, xddot_d)
        expected = plain - drift if law.order == 2 else plain
        np.testing.assert_allclose(rhs, expected, rtol=1e-13, atol=1e-11)
        before = {s: v.copy() for s, v in law.states.items()}
        law.advance(e, edot, dt)
        steps = kernel.out[3:].reshape(len(law.state_names), 3)
        for i, s in enumerate(law.state_names):
            np.testing.assert_allclose(before[s] + steps[i], law.states[s], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize(("m", "n"), [(3, 3), (3, 6), (2, 7), (6, 3)])
@pytest.mark.parametrize("scale", [1.0, 1e-3])
def test_solve_fast_equals_solve(m: int, n: int, scale: float) -> None:
    """Undamped (scale 1) and damped (scale 1e-3: below the threshold) cases."""
    rng = np.random.default_rng(m * 10 + n)
    inverse = DampedInverse(threshold=0.02, max_damping=0.05)
    for _ in range(20):
        jac, rhs = scale * rng.normal(size=(m, n)), rng.normal(size=m)
        posture = rng.normal(size=n) if n > m else None
        y_fast, lam_fast = inverse.solve_fast(jac, rhs, posture)
        y, lam = inverse.solve(jac, rhs, posture)
        assert lam_fast == pytest.approx(lam, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(y_fast, y, rtol=1e-9, atol=1e-9 * np.abs(y).max())


@pytest.mark.parametrize("arm_name", ["three-link", "ur5", "chain"])
def test_shared_pass_is_bit_identical(arm_name: str) -> None:
    """``computeJointJacobiansTimeVariation`` gives the same pose and twist as FK (q, v)."""
    if arm_name == "three-link":
        arm = robots.three_link()
    elif arm_name == "ur5":
        arm = robots.example("ur5")
    else:
        from aik_pin import load_arm
        from aik_pin.model.urdfgen import uniform_chain_urdf

        arm = load_arm(uniform_chain_urdf(7), task="position")
    model, fid = arm.model, arm.frame_id
    d_fk, d_jtv = model.createData(), model.createData()
    rng = np.random.default_rng(3)
    for q in robots.random_configurations(arm, 50, seed=3):
        v = rng.normal(size=model.nv)
        pin.forwardKinematics(model, d_fk, q, v)
        pin.computeJointJacobiansTimeVariation(model, d_jtv, q, v)
        m_fk = pin.updateFramePlacement(model, d_fk, fid)
        m_jtv = pin.updateFramePlacement(model, d_jtv, fid)
        assert np.array_equal(m_fk.homogeneous, m_jtv.homogeneous)
        t_fk = pin.getFrameVelocity(model, d_fk, fid, LWA).vector
        t_jtv = pin.getFrameVelocity(model, d_jtv, fid, LWA).vector
        assert np.array_equal(t_fk, t_jtv)


def plain_track(arm, trajectory, controller, q0, duration, dt, uncertainty=None):  # noqa: ANN001, ANN201
    """The step loop written with the public per-step API only: the reference."""
    q, v = np.array(q0, dtype=float), np.zeros(arm.nv)
    rest = q.copy()
    t = np.arange(int(round(duration / dt)) + 1) * dt
    x_d, xdot_d, xddot_d = trajectory.sample(t)
    controller.bind(arm.task.dim)
    controller.reset()
    plant, copy = arm.copy(), arm.copy()
    bound = bind_all(uncertainty, plant=plant, controller=copy)
    phi_row = arm.task.axes.index("phi") if "phi" in arm.task.axes else None
    phi = float(x_d[0, phi_row]) if phi_row is not None else None
    qs, es = [], []
    for k in range(t.size):
        for b in bound:
            b.update(float(t[k]))
        x, xdot = plant.task_state(q, v, phi)
        for b in bound:
            xdot = b.plant_velocity(q, xdot)
        if phi_row is not None:
            phi = float(x[phi_row])
        e, edot = arm.task.error(x_d[k], x), xdot_d[k] - xdot
        qs.append(q)
        es.append(e)
        jac, drift = copy.jacobian_and_drift(q, v)
        for b in bound:
            jac, drift = b.jacobian(q, v, jac, drift)
        offset = copy.difference(rest, q) if jac.shape[0] < jac.shape[1] else None
        cmd, _ = controller.command(e, edot, xdot_d[k], xddot_d[k], jac, drift, offset, v)
        v_next = v + dt * cmd if controller.order == 2 else cmd
        if k + 1 < t.size:
            controller.advance(e, edot, dt)
            v = v_next
            q = plant.integrate(q, dt * v)
    return np.array(qs), np.array(es)


def _cases():  # noqa: ANN202
    three = robots.three_link()
    q3 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
    ur5 = robots.example("ur5")
    q5 = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.3])
    x0 = ur5.task_pose(q5)
    circle = Circle(tuple(x0 - [0.1, 0, 0]), 0.1, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    yield "three-link", three, preset("paper-three-link"), q3, None
    eq45 = JacobianOffset(builtin="paper-eq45", at=0.1)
    yield "three-link-eq45", three, preset("paper-three-link"), q3, eq45
    plant_step = LinkLengths(lengths=[0.55, 0.5, 0.45], at=0.1, target="plant")
    yield "three-link-plant", three, preset("paper-three-link"), q3, plant_step
    yield "ur5", ur5, circle, q5, None


CASES = list(_cases())
GAINS = {
    "tik": lambda: TIK(Kp=450.0, Kd=450.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=50.0),
}


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("law", sorted(GAINS))
def test_track_equals_plain_loop(case: tuple, law: str) -> None:
    """Same joint path and error as the plain loop, to rounding (1e-10 relative)."""
    _, arm, trajectory, q0, uncertainty = case
    result = track(
        arm, trajectory, GAINS[law](), q0=q0, duration=0.3, dt=1e-3, uncertainty=uncertainty
    )
    qs, es = plain_track(arm, trajectory, GAINS[law](), q0, 0.3, 1e-3, uncertainty)
    assert result.success
    np.testing.assert_allclose(result.q, qs, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(result.error, es, rtol=1e-8, atol=1e-11)

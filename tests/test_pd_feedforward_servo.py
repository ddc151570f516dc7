"""Tests of the independent-joint PD servo (``pd-feedforward``, :mod:`aik_pin.plants`) on an
exact model, alone and under the IK.

The servo knows the URDF's inertias exactly but keeps only the diagonal of ``M`` at the
start, so on a coupled arm its feed-forward is off by ``M^-1 Mbar`` (eigenvalues 0.5 to 9
on the 4-joint chain below). It must still follow a joint reference with a bounded error,
whether the reference comes from an acceleration-level law (order 2) or a velocity-level
one (order 1), at any servo bandwidth.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import aik_pin
from aik_pin import CLIK, Command, robots
from aik_pin.model import urdfgen

if os.environ.get("CI"):
    import mujoco  # noqa: F401  CI installs the [mujoco] extra: these tests must run there
else:
    pytest.importorskip("mujoco")

from aik_pin.plants import MuJoCoPlant  # noqa: E402

pytestmark = pytest.mark.mujoco

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-3  # control period [s]
Q0 = np.array([0.3, 0.5, 0.8, 0.2])  # [rad]
BANDWIDTHS = (10.0, 25.0, 100.0, 200.0)  # [rad/s]


@pytest.fixture(scope="module")
def chain() -> aik_pin.Arm:
    """Four revolute joints (axes z, y, y, z), 0.3 m apart: strongly coupled inertias."""
    return robots.load_arm(urdfgen.uniform_chain_urdf(4), "ee", "position")


def test_the_chain_is_strongly_coupled(chain: aik_pin.Arm) -> None:
    """The premise: the diagonal inertia misses the coupling by a factor up to ~9."""
    mass = pin.crba(chain.model, chain.model.createData(), Q0)
    mass = np.triu(mass) + np.triu(mass, 1).T
    ratio = np.linalg.eigvals(np.linalg.solve(mass, np.diag(np.diag(mass)))).real
    assert ratio.max() > 4.0 and ratio.min() < 0.6


def _command(order: int, q: np.ndarray, v: np.ndarray, qddot: np.ndarray) -> Command:
    qdot_ref = v + DT * qddot
    zero = np.zeros(3)
    return Command(0.0, qddot, qdot_ref, q + DT * qdot_ref, zero, zero, zero, 0.0, DT, order)


def _follow(arm: aik_pin.Arm, plant: MuJoCoPlant, order: int, seconds: float = 1.0) -> float:
    """A joint-space loop on a sinusoid, ``q_d = q0 + A sin(w t)`` on every joint: order 2
    commands ``qddot = a_d + 40 (v_d - v) + 400 (q_d - q)``, order 1 ``qdot_ref = v_d + 20
    (q_d - q)`` (poles at -20 1/s), each as a :class:`Command`. Returns the largest joint
    error ``|q_d - q|`` after the first 0.1 s [rad]; inf once the plant blew up."""
    amplitude, omega = 0.3, 3.0
    v0 = np.full(arm.nv, amplitude * omega)
    plant.reset(arm, Q0, v0)
    q, v, worst = Q0.copy(), v0.copy(), 0.0
    for k in range(int(round(seconds / DT))):
        t = k * DT
        q_d = Q0 + amplitude * math.sin(omega * t)
        v_d = np.full(arm.nv, amplitude * omega * math.cos(omega * t))
        a_d = np.full(arm.nv, -amplitude * omega**2 * math.sin(omega * t))
        if order == 2:
            qddot = a_d + 40.0 * (v_d - v) + 400.0 * (q_d - q)
        else:
            qddot = (v_d + 20.0 * (q_d - q) - v) / DT
        q, v = plant.advance(_command(order, q, v, qddot), DT)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return math.inf
        if t >= 0.1:
            worst = max(worst, float(np.max(np.abs(q_d - q))))
    return worst


@pytest.mark.parametrize("bandwidth", BANDWIDTHS)
@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.slow
def test_the_servo_follows_a_sinusoid_at_any_bandwidth(
    chain: aik_pin.Arm, order: int, bandwidth: float
) -> None:
    """A reference that corrected the measured velocity error within one period through the
    feed-forward, whose ``M^-1 Mbar`` gain multiplies that error by up to -8 per tick, would
    make order 1 unstable. Measured from 10 to 200 rad/s: 9.2e-3 to
    1.0e-3 rad (order 1), 8.9e-3 to 5.5e-3 rad (order 2); computed torque gives 8.7e-4 and
    9.5e-4 rad."""
    gap = _follow(chain, MuJoCoPlant("pd-feedforward", joint_bandwidth=bandwidth), order)
    assert gap < 0.02, gap


@pytest.mark.parametrize("order", [1, 2])
def test_computed_torque_on_the_exact_model_follows_both_orders(
    chain: aik_pin.Arm, order: int
) -> None:
    """The second opinion: the exact servo, where the joint loop alone sets the error."""
    exact = _follow(chain, MuJoCoPlant("computed-torque"), order)
    servo = _follow(chain, MuJoCoPlant("pd-feedforward"), order)
    assert exact < 1e-3 and servo < 10 * exact + 2e-3, (exact, servo)


def _circle(arm: aik_pin.Arm) -> aik_pin.trajectories.Circle:
    x0 = arm.task_pose(Q0)
    return aik_pin.trajectories.Circle(
        tuple(x0 - 0.05 * np.array([1.0, 0.0, 0.0])), 0.05, 2.0, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    )


@pytest.mark.parametrize("bandwidth", [25.0, 100.0])
def test_clik_on_the_4_joint_chain_does_not_diverge(chain: aik_pin.Arm, bandwidth: float) -> None:
    """``CLIK.matched(bandwidth=20)``, no payload, servo at 25 and 100 rad/s. Measured: max
    |e| 1.2e-3 m and 4.2e-4 m; computed torque gives 1.1e-5 m."""
    result = aik_pin.track(
        chain,
        _circle(chain),
        CLIK.matched(bandwidth=20.0),
        q0=Q0,
        duration=0.5,
        dt=DT,
        plant=MuJoCoPlant("pd-feedforward", joint_bandwidth=bandwidth),
    )
    assert result.success, result.message
    assert float(np.abs(result.error).max()) < 5e-3


def test_clik_on_the_ur5_at_no_payload_does_not_diverge() -> None:
    """The report's case: ``ur5_circle.toml`` under the independent-joint PD at 0 kg;
    CLIK stays within 2.6e-4 m over 1 s (measured)."""
    from aik_pin.experiment import load_experiment, run_experiment
    from aik_pin.experiment.plant import PlantSpec

    exp = load_experiment(ROOT / "examples" / "ur5_circle.toml")
    exp = dataclasses.replace(
        exp,
        plant=PlantSpec("mujoco", {"joint_controller": "pd-feedforward"}),
        simulation=dataclasses.replace(exp.simulation, duration=0.3),
        controllers=tuple(c for c in exp.controllers if c.law == "clik"),
    )
    (result,) = run_experiment(exp)
    assert result.success, result.message
    assert float(np.abs(result.error).max()) < 1e-3

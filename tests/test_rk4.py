"""Tests of ``track(integrator="rk4")`` (:mod:`aik_pin.sim.integrators`): the continuous closed
loop.

Second opinions: the order of convergence against a fine reference (about 2^4 per halving of
the step; semi-implicit Euler about 2), the closed-form solution of the linear nominal loop,
and the adaptive identity ``zeta_hat - s = const`` through the four stages.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import aik_pin
import aik_pin.model.urdfgen
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK
from aik_pin import trajectories as tr

Q0 = (math.pi, -math.pi / 2, -math.pi / 2)


def _run(arm: aik_pin.Arm, law: aik_pin.Controller, dt: float, integrator: str, **kw):
    return aik_pin.track(
        arm,
        tr.preset("paper-three-link"),
        law,
        q0=Q0,
        duration=kw.pop("duration", 1.0),
        dt=dt,
        integrator=integrator,
        **kw,
    )


def test_integrator_is_recorded_and_checked(three_link: aik_pin.Arm):
    r = _run(three_link, TIK(450, 450), 1e-3, "rk4", duration=0.01)
    assert r.integrator == "rk4"
    with pytest.raises(aik_pin.InvalidInput, match="unknown integrator"):
        _run(three_link, TIK(450, 450), 1e-3, "rk45", duration=0.01)


def _final_error(arm: aik_pin.Arm, make, dt: float, integrator: str, ref: np.ndarray) -> float:
    r = _run(arm, make(), dt, integrator, duration=0.5)
    # compare the samples every 20 ms, common to all the grids used here
    stride = int(round(0.02 / dt))
    return float(np.abs(r.error[::stride] - ref).max())


@pytest.mark.parametrize(
    "make",
    [lambda: TIK(100.0, 20.0), lambda: CSOSMAIK(4000.0, 100.0, 40000.0, 40.0)],
    ids=["tik", "csosm-aik"],
)
def test_rk4_is_fourth_order_and_euler_first(three_link: aik_pin.Arm, make):
    fine = _run(three_link, make(), 1.25e-4, "rk4", duration=0.5)
    ref = fine.error[:: int(round(0.02 / 1.25e-4))]
    rk = [_final_error(three_link, make, dt, "rk4", ref) for dt in (4e-3, 2e-3)]
    eu = [_final_error(three_link, make, dt, "semi-implicit-euler", ref) for dt in (4e-3, 2e-3)]
    assert rk[0] / rk[1] > 10.0, rk  # 16 for a clean fourth-order method
    assert 1.5 < eu[0] / eu[1] < 2.6, eu  # first order
    assert rk[1] < 1e-2 * eu[1]


def test_rk4_matches_the_closed_form_of_the_nominal_loop():
    """Two prismatic joints along x and y: J = I, so the closed loop is exactly linear.

    With e(0) = 0 and edot(0) = v0 (the target moves, the arm starts at rest), TIK's error
    on x is the first entry of expm(A t) [0, v0] with A = [[0, 1], [-Kp, -Kd]] (eq. 10).
    """
    spec = aik_pin.model.urdfgen.JointSpec
    urdf = aik_pin.model.urdfgen.serial_chain_urdf(
        "xy-slider",
        [
            spec("prismatic", (1, 0, 0), (0, 0, 0), lower=-5, upper=5),
            spec("prismatic", (0, 1, 0), (0, 0, 0), lower=-5, upper=5),
        ],
        (0.0, 0.0, 0.0),
    )
    arm = aik_pin.load_arm(urdf, "ee", "planar-position")
    v0, kp, kd = 0.3, 400.0, 10.0
    r = aik_pin.track(
        arm, _Line(v0), TIK(kp, kd), q0=[0.0, 0.0], duration=1.0, dt=2e-3, integrator="rk4"
    )
    a = np.array([[0.0, 1.0], [-kp, -kd]])
    exact = np.array([(scipy.linalg.expm(a * t) @ [0.0, v0])[0] for t in r.t])
    np.testing.assert_allclose(r.error[:, 0], exact, atol=1e-7)
    np.testing.assert_allclose(r.error[:, 1], 0.0, atol=1e-12)


class _Line:
    """x_d = v0 t along x, at y = 0."""

    dim = 2

    def __init__(self, v0: float):
        self.v0 = v0

    def sample(self, t: np.ndarray):
        t = np.asarray(t, dtype=float)
        x = np.zeros((t.size, 2))
        x[:, 0] = self.v0 * t
        xd = np.zeros((t.size, 2))
        xd[:, 0] = self.v0
        return x, xd, np.zeros((t.size, 2))


def test_adaptive_identity_holds_under_rk4(three_link: aik_pin.Arm):
    s0, z0 = np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.0, -0.1])
    r = _run(
        three_link,
        CSOSMAIK(450, 200, 400, 150),
        1e-3,
        "rk4",
        initial_states={"s": s0, "zeta_hat": z0},
    )
    drift = r.states["zeta_hat"] - (r.states["s"] - s0 + z0)
    assert np.abs(drift).max() < 1e-9


@pytest.mark.parametrize(
    "make",
    [
        lambda: TIK(450, 450),
        lambda: SOSMIK(450, 250, 300, 150, 600),
        lambda: CSOSMAIK(450, 200, 400, 150),
        lambda: CLIK(50),
    ],
    ids=["tik", "sosmik", "csosm-aik", "clik"],
)
def test_rk4_agrees_with_fine_euler(three_link: aik_pin.Arm, make):
    """Both integrators approach the same continuous solution (SOSMIK up to its chatter)."""
    rk = _run(three_link, make(), 5e-4, "rk4")
    eu = _run(three_link, make(), 2.5e-5, "semi-implicit-euler")
    stride = int(round(5e-4 / 2.5e-5))
    gap = np.abs(rk.error - eu.error[::stride]).max()
    scale = np.abs(eu.error).max()
    bound = 0.1 if rk.law == "sosmik" else 0.02
    # CLIK's error is itself first order in dt under Euler (about 5e-7 m here): atol
    assert gap < bound * scale + 1e-6, (gap, scale)


def test_printed_form_diverges_cleanly_under_rk4(three_link: aik_pin.Arm):
    r = _run(three_link, CSOSMAIK(450, 200, 400, 150, form="printed"), 5e-4, "rk4", duration=4.0)
    assert not r.success and r.message.startswith("diverged at t = ")
    for name in ("q", "qdot", "qddot", "x", "error"):
        assert np.all(np.isfinite(getattr(r, name)))

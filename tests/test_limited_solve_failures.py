"""Tests of the limited solve on inputs DAQP cannot solve: a typed ``SolverFailure`` with a
one-line reason, never a bare ``RuntimeError``; in ``track()`` the run ends as diverged.

DAQP sees a finite but runaway linear term (``|H y*|`` from 1e20 to 1e307 against a box of
+-11 rad/s^2) and reports the QP infeasible (exit flag -1).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import aik_pin
from aik_pin import CLIK, TIK, AikPinError, JointLimits, trajectories
from aik_pin.controllers import LimitedInverse
from aik_pin.controllers.tuning import matched_controller
from aik_pin.errors import SolverFailure

Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # the Panda's ready pose [rad]


def _circle(arm: aik_pin.Arm, radius: float) -> trajectories.Circle:
    x0 = arm.task_pose(Q0)
    u = np.array([1.0, 0.0, 0.0])
    return trajectories.Circle(tuple(x0 - radius * u), radius, 2.0, tuple(u), (0.0, 1.0, 0.0))


def _diverged_on_the_solve(result: aik_pin.TrackingResult) -> None:
    assert not result.success
    assert result.message.startswith("diverged at t = ") and "limited solve" in result.message
    assert "\n" not in result.message
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.qddot))


def test_solver_failure_is_an_aik_pin_runtime_error() -> None:
    assert issubclass(SolverFailure, AikPinError) and issubclass(SolverFailure, RuntimeError)


def test_a_circle_of_1e20_m_ends_the_run_as_diverged(panda_position: aik_pin.Arm) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # beyond the arm's reach
        result = aik_pin.track(
            panda_position,
            _circle(panda_position, 1e20),
            TIK.matched(20.0),
            q0=Q0,
            duration=0.05,
            dt=1e-3,
            joint_limits=True,
        )
    _diverged_on_the_solve(result)
    assert "ran away" in result.message


@pytest.mark.parametrize("law", [TIK(Kp=1e308, Kd=1e308), CLIK(K=1e308)], ids=["tik", "clik"])
def test_gains_of_1e308_end_the_run_as_diverged(
    panda_position: aik_pin.Arm, law: aik_pin.Controller
) -> None:
    result = aik_pin.track(
        panda_position,
        _circle(panda_position, 0.05),
        law,
        q0=Q0,
        duration=0.05,
        dt=1e-3,
        joint_limits=True,
    )
    _diverged_on_the_solve(result)


@pytest.mark.parametrize("law", ["sosmik", "csosm-aik"])
def test_a_tracker_after_a_1e300_s_gap_raises_a_typed_error(
    panda_position: aik_pin.Arm, law: str
) -> None:
    """No period: the states advance by the gap, and the law's command by as much."""
    tracker = aik_pin.Tracker(
        panda_position,
        _circle(panda_position, 0.05),
        matched_controller(law, 20.0),
        joint_limits=True,
    )
    tracker.reset(Q0)
    v = np.zeros(7)
    tracker.step(0.0, Q0, v)
    tracker.step(1e-3, Q0, v)
    with pytest.raises(SolverFailure, match=r"ran away") as info:
        tracker.step(1e300, Q0, v)
    assert info.value.t == 1e300 and "\n" not in str(info.value)


def test_non_finite_qp_cost_is_named() -> None:
    """A finite command whose QP cost overflows (``|J|`` near 1e200) is refused before DAQP."""
    limits = JointLimits(-np.ones(2), np.ones(2), np.full(2, 2.0), np.full(2, 10.0))
    inv = LimitedInverse(limits, order=2)
    jac = np.array([[1e200, 0.0], [0.0, 1e200]])
    y = np.array([50.0, 0.0])  # outside the box, so the QP runs
    with pytest.raises(SolverFailure, match="non-finite QP cost"):
        inv.limit(y, 0.0, jac, np.zeros(2), np.zeros(2), 1e-3)


def test_a_daqp_failure_says_its_exit_flag(monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever else makes DAQP fail is a SolverFailure with the flag's meaning."""
    import aik_pin.controllers.limited as limited

    limits = JointLimits(-np.ones(1), np.ones(1), np.full(1, 2.0), np.full(1, 10.0))
    inv = LimitedInverse(limits, order=2)
    monkeypatch.setattr(limited.daqp, "solve", lambda *a, **k: (None, None, -1, None))
    with pytest.raises(SolverFailure, match=r"exit flag -1: infeasible"):
        inv.solve(np.array([[1.0]]), np.array([50.0]), None, [0.0], [0.0], 1e-3)


def test_ordinary_large_commands_still_reach_daqp() -> None:
    """The runaway threshold leaves every physical command to the QP: 1e9 times the box
    is still solved, to the box."""
    limits = JointLimits(-np.ones(2), np.ones(2), np.full(2, 2.0), np.full(2, 10.0))
    inv = LimitedInverse(limits, order=2)
    rhs, zero = np.array([1e10, -3.0]), np.zeros(2)
    y, _, active = inv.solve(np.eye(2), rhs, None, zero, zero, 1e-3)
    assert y[0] == pytest.approx(10.0) and y[1] == pytest.approx(-3.0) and active[0]
    assert math.isfinite(float(y @ y))


@pytest.mark.mujoco
@pytest.mark.parametrize("servo", ["computed-torque", "pd-feedforward"])
def test_a_30_joint_arm_on_mujoco_with_limits_ends_with_a_result(servo: str) -> None:
    """The measured state of a dynamic plant never is the predicted one, so every tick
    forms the box; under the independent-joint PD the plant blows up in the first period
    (its 30 coupled inertias), and the run must still end as a result, not a traceback."""
    pytest.importorskip("mujoco")
    from aik_pin import robots
    from aik_pin.model import urdfgen
    from aik_pin.plants import MuJoCoPlant

    arm = robots.load_arm(urdfgen.uniform_chain_urdf(30, 0.05), "ee", "position")
    q0 = np.full(30, 0.1)
    x0 = arm.task_pose(q0)
    u = np.array([1.0, 0.0, 0.0])
    circle = trajectories.Circle(tuple(x0 - 0.1 * u), 0.1, 2.0, tuple(u), (0.0, 1.0, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = aik_pin.track(
            arm,
            circle,
            TIK.matched(20.0),
            q0=q0,
            duration=0.1,
            dt=1e-3,
            joint_limits=True,
            plant=MuJoCoPlant(servo),
        )
    if servo == "computed-torque":
        assert result.success and result.within_limits, result.message
    else:
        assert not result.success and result.message.startswith("diverged at t = ")
        assert "\n" not in result.message

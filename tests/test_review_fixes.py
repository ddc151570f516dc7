"""Regression tests of review findings: singular solves, frozen results, input types, ...

Each test failed before its fix. Second opinions: numpy's least squares and SVD null
spaces for the inverse, the planar task for the pose task, the nominal run for a run that
stops on a non-finite offset.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.linalg import null_space

import aik_pin
from aik_pin import (
    CLIK,
    CSOSMAIK,
    SOSMIK,
    TIK,
    Arm,
    DampedInverse,
    InvalidGain,
    InvalidInput,
    ResultFileError,
    TrackingResult,
    track,
)
from aik_pin import trajectories as tr
from aik_pin.controllers import base as controller_base
from aik_pin.controllers.analysis import closed_loop_matrix, closed_loop_states
from aik_pin.model.tasks import get_task
from aik_pin.sim.results import jsonable
from aik_pin.uncertainty import JacobianOffset, LinkLengths

INTEGRATORS = ("semi-implicit-euler", "rk4")
Q0_THREE = np.array([math.pi, -math.pi / 2, -math.pi / 2])
UNDAMPED = DampedInverse(0.05, 0.0)


# ----------------------------------------------------------------------- 1. singular solves
def test_undamped_singular_square_solve_is_least_squares():
    jac = np.array([[0.0, 0.0], [2.5, 1.3]])  # two-link arm stretched out: rank 1
    rhs = np.array([0.3, -0.7])
    expected = np.linalg.lstsq(jac, rhs, rcond=None)[0]
    for solve in (UNDAMPED.solve, UNDAMPED.solve_fast, DampedInverse(0.0, 0.05).solve):
        y, lam = solve(jac, rhs)
        np.testing.assert_allclose(y, expected, rtol=1e-12, atol=1e-14)
        assert lam == 0.0


@pytest.mark.parametrize("inverse", [UNDAMPED, DampedInverse(0.0, 0.0)])
def test_more_rows_than_joints_without_damping_is_least_squares(inverse: DampedInverse):
    rng = np.random.default_rng(7)
    jac, rhs = rng.normal(size=(6, 3)), rng.normal(size=6)
    expected = np.linalg.lstsq(jac, rhs, rcond=None)[0]
    for solve in (inverse.solve, inverse.solve_fast):
        y, lam = solve(jac, rhs, rng.normal(size=3))  # full column rank: no null space
        np.testing.assert_allclose(y, expected, rtol=1e-10, atol=1e-12)
        assert lam == 0.0


def test_singular_wide_solve_keeps_the_null_space_term():
    rng = np.random.default_rng(11)
    row = rng.normal(size=3)
    jac = np.vstack([row, 2.0 * row])  # 2 x 3 of rank 1: J J^T is singular
    rhs, posture = rng.normal(size=2), rng.normal(size=3)
    y, _ = UNDAMPED.solve(jac, rhs, posture)
    # J y is the projection of rhs on the range of J (least squares) ...
    np.testing.assert_allclose(jac @ y, jac @ np.linalg.lstsq(jac, rhs, rcond=None)[0], atol=1e-12)
    # ... and y differs from the posture only in the row space of J
    np.testing.assert_allclose(null_space(jac).T @ (y - posture), 0.0, atol=1e-12)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_undamped_two_link_at_its_singularity_does_not_raise(integrator: str):
    arm = aik_pin.model.robots.two_link()
    result = track(
        arm,
        tr.Circle(center=(2.4, 0.1), radius=0.05, period=2.0),
        TIK(100, 20, damping=UNDAMPED),
        q0=(0.0, 0.0),
        duration=0.5,
        dt=1e-3,
        integrator=integrator,
    )
    for name in ("q", "qdot", "qddot", "x", "error", "damping"):
        assert np.all(np.isfinite(getattr(result, name))), name


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_undamped_pose_task_on_the_planar_arm_equals_the_planar_task(integrator: str):
    """The pose task's out-of-plane rows of J are zero; least squares drops them exactly."""
    three = aik_pin.model.robots.three_link()
    pose = Arm(three.model, three.frame, get_task("pose"))
    circle: dict[str, Any] = dict(radius=0.05, period=2.0)
    spatial = tr.Circle(center=(0.05, 0.5, 0.0), u=(-1, 0, 0), v=(0, 1, 0), **circle)
    planar = tr.Stacked(
        (tr.Circle(center=(0.05, 0.5), u=(-1, 0), v=(0, 1), **circle), tr.Sinusoid())
    )
    run: dict[str, Any] = dict(q0=Q0_THREE, duration=0.5, dt=1e-3, integrator=integrator)
    r_pose = track(pose, tr.PoseTrajectory(spatial), TIK(100, 20, damping=UNDAMPED), **run)
    r_planar = track(three, planar, TIK(100, 20, damping=UNDAMPED), **run)
    assert r_pose.success and r_planar.success
    np.testing.assert_allclose(r_pose.q, r_planar.q, atol=1e-12)
    np.testing.assert_allclose(r_pose.error[:, [0, 1, 5]], r_planar.error, atol=1e-12)


# ----------------------------------------------------------------------- 2. analysis
def test_closed_loop_matrix_leaves_the_controller_alone():
    law = CSOSMAIK([450, 500], 200, 400, 150)
    reference = copy.deepcopy(law)
    reference.bind(2)
    a1 = closed_loop_matrix(law, axis=1)
    assert law.dim == 0 and law.states == {} and law.gains == {}  # still unbound
    np.testing.assert_array_equal(a1, closed_loop_matrix(reference, axis=1))
    i = closed_loop_states(law).index("edot")
    assert a1[i, i] == -500.0 / 200.0  # -Kp/Kd of axis 1
    np.testing.assert_array_equal(law.gains_for(2)["Kp"], [450.0, 500.0])
    assert law.gain_dim == 2
    bound = SOSMIK(450, 250, 300, 150, 600)
    bound.bind(3)
    bound.reset(s=np.array([1.0, 2.0, 3.0]))
    closed_loop_matrix(bound, axis=2)
    np.testing.assert_array_equal(bound.states["s"], [1.0, 2.0, 3.0])
    with pytest.raises(InvalidInput, match="expected axis"):
        closed_loop_matrix(bound, axis=3)


# ----------------------------------------------------------------------- 3. frozen results
@pytest.fixture(scope="module")
def perturbed() -> TrackingResult:
    return track(
        aik_pin.model.robots.three_link(),
        tr.preset("paper-three-link"),
        SOSMIK([450, 450, 400], 250, 300, 150, 600),
        q0=Q0_THREE,
        duration=0.05,
        dt=1e-3,
        uncertainty=LinkLengths([0.55, 0.5, 0.5]),
    )


def test_result_is_frozen_at_every_level(perturbed: TrackingResult):
    with pytest.raises(TypeError):
        perturbed.options["gains"]["Kp"] = [0.0]  # type: ignore[index]
    with pytest.raises(TypeError):
        perturbed.options["damping"]["threshold"] = 1.0  # type: ignore[index]
    assert isinstance(perturbed.options["gains"]["Kp"], tuple)
    record = perturbed.uncertainty[0]
    with pytest.raises(TypeError):
        record["kind"] = "other"  # type: ignore[index]
    assert isinstance(record["lengths"], tuple)


def test_result_does_not_share_nested_data_with_its_inputs(perturbed: TrackingResult):
    options = {"gains": {"K": [1.0]}}
    lengths = [0.5]
    records = ({"kind": "link-lengths", "lengths": lengths},)
    result = dataclasses.replace(perturbed, options=options, uncertainty=records)
    options["gains"]["K"].append(2.0)
    lengths[0] = 9.0
    assert result.options["gains"]["K"] == (1.0,)
    assert result.uncertainty[0]["lengths"] == (0.5,)


def test_frozen_result_still_saves_loads_and_prints_json(perturbed: TrackingResult, tmp_path):
    perturbed.save(tmp_path / "r")
    loaded = TrackingResult.load(tmp_path / "r")
    assert loaded.options == perturbed.options
    assert loaded.uncertainty == perturbed.uncertainty
    text = json.dumps(jsonable(loaded.options), allow_nan=False)
    assert json.loads(text)["gains"]["Kp"] == [450.0, 450.0, 400.0]
    json.dumps(loaded.summary(), allow_nan=False)


# ----------------------------------------------------------------------- 4. sliding surface
@pytest.mark.parametrize("law", [SOSMIK(450, 250, 300, 150, 600), CSOSMAIK(450, 200, 400, 150)])
def test_advance_right_after_reset_moves_no_state(law: SOSMIK | CSOSMAIK):
    e, edot, dt = np.array([0.1, -0.2]), np.array([0.3, 0.4]), 1e-3
    law.bind(2)
    law.advance(e, edot, dt)  # before any task_command: every rate is still zero
    for state in law.states.values():
        np.testing.assert_array_equal(state, 0.0)
    law.task_command(e, edot, np.zeros(2), np.zeros(2))  # sdot != 0 now
    law.reset()
    law.advance(e, edot, dt)
    np.testing.assert_array_equal(law.states["s"], 0.0)
    if "zeta_hat" in law.states:
        np.testing.assert_array_equal(law.states["zeta_hat"], 0.0)


# ----------------------------------------------------------------------- 5. input types
BAD_INPUTS = [
    (InvalidGain, lambda: TIK(1, 1, posture_gain="x")),
    (InvalidGain, lambda: TIK(1, 1, posture_gain=None)),
    (InvalidInput, lambda: TIK(1, 1, damping="none")),
    (InvalidInput, lambda: DampedInverse("a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: DampedInverse(0.05, None)),  # type: ignore[arg-type]
    (InvalidInput, lambda: aik_pin.model.robots.three_link().check_configuration("ab", "q0")),
    (InvalidInput, lambda: aik_pin.model.robots.three_link().check_configuration("123", "q0")),
    (InvalidInput, lambda: tr.Circle(center=(0, 0), radius="a", period=1.0)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Circle(center="ab", radius=1.0, period=1.0)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Circle(center=(0, 0), radius=1.0, period=None)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Circle(center=(0, 0), radius=1.0, period=1.0, phase="a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Sinusoid("a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Sinusoid(1.0, frequency=None)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Stacked(("a",))),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.PoseTrajectory("a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.PoseTrajectory(tr.preset("paper-anthropomorphic"), rotation0="a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.PoseTrajectory(tr.preset("paper-anthropomorphic"), axis="ab")),  # type: ignore[arg-type]
]


@pytest.mark.parametrize(("error", "build"), BAD_INPUTS)
def test_bad_input_types_raise_aik_pin_errors(error: type[Exception], build):  # noqa: ANN001
    with pytest.raises(error, match="expected"):
        build()


@pytest.mark.parametrize("qdot0", ["ab", [0.0, "a", 0.0], object()])
def test_track_rejects_bad_qdot0(qdot0: object):
    with pytest.raises(InvalidInput, match="expected qdot0"):
        track(
            aik_pin.model.robots.three_link(),
            tr.preset("paper-three-link"),
            TIK(450, 450),
            q0=Q0_THREE,
            duration=0.01,
            dt=1e-3,
            qdot0=qdot0,  # type: ignore[arg-type]
        )


# ----------------------------------------------------------------------- 6. non-finite offset
def _nan_offset(q: np.ndarray) -> np.ndarray:
    return np.full((3, 3), np.nan)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_non_finite_offset_stops_the_run_and_keeps_the_samples(integrator: str):
    three, dt, at = aik_pin.model.robots.three_link(), 1e-3, 0.1
    run: dict[str, Any] = dict(q0=Q0_THREE, duration=0.2, dt=dt, integrator=integrator)
    nominal = track(three, tr.preset("paper-three-link"), CSOSMAIK(450, 200, 400, 150), **run)
    result = track(
        three,
        tr.preset("paper-three-link"),
        CSOSMAIK(450, 200, 400, 150),
        uncertainty=JacobianOffset(function=_nan_offset, at=at),
        **run,
    )
    assert not result.success
    assert "non-finite controller Jacobian" in result.message
    # Euler stops at the step where the offset is on; RK4 one step before (its last stage)
    assert at - 1.5 * dt < result.t[-1] < at + 0.5 * dt
    for name in ("q", "qdot", "qddot", "x", "error", "damping", "xdot"):
        assert np.all(np.isfinite(getattr(result, name))), name
    for values in result.states.values():
        assert np.all(np.isfinite(values))
    k = result.steps
    np.testing.assert_allclose(result.q, nominal.q[:k], atol=1e-12)
    np.testing.assert_allclose(result.error, nominal.error[:k], atol=1e-12)


# ----------------------------------------------------------------------- 7. result files
def test_non_finite_metrics_save_as_null_and_load_as_nan(perturbed: TrackingResult, tmp_path):
    metrics = dict(perturbed.metrics)
    metrics["ISE"] = np.array([np.nan, 1.0, np.inf])
    metrics["chattering"] = np.array(np.nan)
    # only a run that stopped early may carry non-finite metrics
    result = dataclasses.replace(perturbed, metrics=metrics, success=False, message="diverged")
    _, json_path = result.save(tmp_path / "diverged")
    meta = json.loads(json_path.read_text())
    assert meta["metrics"]["ISE"] == [None, 1.0, None]
    assert meta["metrics"]["chattering"] is None
    loaded = TrackingResult.load(tmp_path / "diverged")
    assert np.isnan(loaded.metrics["ISE"][0]) and loaded.metrics["ISE"][1] == 1.0
    assert np.isnan(loaded.metrics["ISE"][2])  # inf is not JSON either: read back as nan
    assert np.isnan(loaded.metrics["chattering"])


def test_save_wraps_os_errors_with_the_path(perturbed: TrackingResult, tmp_path: Path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ResultFileError, match="cannot write result file .*file"):
        perturbed.save(blocker / "sub" / "r")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


# ----------------------------------------------------------------------- 8. docstrings
def test_docstrings_match_the_code():
    assert "manipulability" not in (DampedInverse.__doc__ or "")
    assert "singular value" in (DampedInverse.__doc__ or "")
    assert "D_n = 2 sqrt(K_n)" in (controller_base.__doc__ or "")
    sosmik_doc = SOSMIK.__doc__ or ""
    assert "``Kp / Kd`` is [1/s]" in sosmik_doc and "``Ki / Kd`` is [1/s^2]" in sosmik_doc
    assert "command of step k - 1" in (TrackingResult.__doc__ or "")
    package_doc = aik_pin.__doc__ or ""
    for module in (
        "controllers.analysis",
        "controllers.tuning",
        "viewer",
        "report",
        "plotting",
        "model.urdf_check",
        "sim.closed_loop",
        "sim.integrators",
        "sim.tracker",
    ):
        assert f":mod:`aik_pin.{module}`" in package_doc, module


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_velocity_law_qdot_is_the_previous_command(integrator: str):
    """What the ``qdot`` docstring says: qdot[k + 1] = qdot[k] + dt qddot[k] for CLIK."""
    dt = 1e-3
    result = track(
        aik_pin.model.robots.three_link(),
        tr.preset("paper-three-link"),
        CLIK(50),
        q0=Q0_THREE,
        duration=0.05,
        dt=dt,
        qdot0=(0.1, 0.2, 0.3),
        integrator=integrator,
    )
    np.testing.assert_array_equal(result.qdot[0], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(
        result.qdot[1:], result.qdot[:-1] + dt * result.qddot[:-1], rtol=0, atol=1e-12
    )


# ----------------------------------------------------------------------- 9. one posture term
def test_posture_term_is_written_once():
    rng = np.random.default_rng(3)
    offset, qdot = rng.normal(size=4), rng.normal(size=4)
    tik, clik = TIK(1, 1, posture_gain=9.0), CLIK(1, posture_gain=9.0)
    np.testing.assert_allclose(tik.posture(offset, qdot), -9.0 * offset - 6.0 * qdot, rtol=1e-15)
    np.testing.assert_allclose(clik.posture(offset, qdot), -9.0 * offset, rtol=1e-15)
    buf = offset.copy()
    out = tik.posture(buf, qdot, out=buf, work=np.empty(4))
    assert out is buf
    np.testing.assert_array_equal(out, tik.posture(offset, qdot))
    tik.bind(2)
    assert not hasattr(tik, "_q_rest")


def test_loops_share_their_validators():
    from aik_pin import trajectories
    from aik_pin.sim import simulate

    assert simulate.positive_number is trajectories.positive_number
    assert not hasattr(simulate, "_positive") and not hasattr(trajectories, "_positive")

"""Tests of :class:`aik_pin.JointLimits` (:mod:`aik_pin.model.limits`) and the limit report of
every result: reading the model, the acceleration rule, checks, files and the command line."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import aik_pin
from aik_pin import InvalidInput, JointLimits, robots
from aik_pin.experiment.trajectory import trajectory_from_table
from aik_pin.model.limits import RAMP_TIME
from aik_pin.model.urdfgen import JointSpec, serial_chain_urdf
from aik_pin.sim.limits_report import SUMMARY_KEYS, limits_report

#: Franka's published limits (the URDF of example-robot-data) [rad], [rad/s].
PANDA_UPPER = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
PANDA_VELOCITY = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]


@pytest.fixture(scope="module")
def mixed_arm(tmp_path_factory: pytest.TempPathFactory) -> aik_pin.Arm:
    """revolute, continuous, prismatic: nq = 4, nv = 3."""
    joints = [
        JointSpec("revolute", (0, 0, 1), (0, 0, 0), lower=-1.5, upper=2.0),
        JointSpec("continuous", (0, 1, 0), (0.3, 0, 0)),
        JointSpec("prismatic", (1, 0, 0), (0.3, 0, 0), lower=-0.2, upper=0.4),
    ]
    path = tmp_path_factory.mktemp("urdf") / "mixed.urdf"
    path.write_text(serial_chain_urdf("mixed", joints, (0.1, 0, 0)))
    return aik_pin.load_arm(path, "ee", "position")


def test_from_model_reads_the_panda_urdf(panda_position: aik_pin.Arm) -> None:
    limits = JointLimits.from_model(panda_position.model)
    np.testing.assert_allclose(limits.upper, PANDA_UPPER)
    np.testing.assert_allclose(limits.velocity, PANDA_VELOCITY)
    np.testing.assert_allclose(limits.acceleration, np.array(PANDA_VELOCITY) / RAMP_TIME)
    assert limits.names == panda_position.joint_names and limits.nv == 7
    assert not limits.upper.flags.writeable


def test_continuous_joint_has_no_position_bound(mixed_arm: aik_pin.Arm) -> None:
    limits = JointLimits.from_model(mixed_arm.model)
    assert mixed_arm.nq == 4 and mixed_arm.nv == 3
    assert limits.continuous == (False, True, False) and limits.q_index == (0, 1, 3)
    np.testing.assert_array_equal(limits.lower, [-1.5, -math.inf, -0.2])
    np.testing.assert_array_equal(limits.upper, [2.0, math.inf, 0.4])
    q = pin.integrate(mixed_arm.model, mixed_arm.neutral(), np.array([0.7, 2.5, 0.1]))
    np.testing.assert_allclose(limits.positions(q), [0.7, 2.5, 0.1], atol=1e-12)
    stacked = limits.positions(np.vstack([q, q]))
    assert stacked.shape == (2, 3)


def test_acceleration_overrides(panda_position: aik_pin.Arm) -> None:
    model = panda_position.model
    assert np.all(JointLimits.from_model(model, acceleration=5.0).acceleration == 5.0)
    per_joint = list(range(1, 8))
    np.testing.assert_array_equal(
        JointLimits.from_model(model, acceleration=per_joint).acceleration, per_joint
    )
    by_name = JointLimits.from_model(model, acceleration={"panda_joint1": 3.0}).acceleration
    assert by_name[0] == 3.0 and by_name[1] == pytest.approx(2.175 / RAMP_TIME)
    with pytest.raises(InvalidInput, match="unknown joint 'elbow'.*panda_joint1"):
        JointLimits.from_model(model, acceleration={"elbow": 3.0})
    with pytest.raises(InvalidInput, match=r"shape \(7,\)"):
        JointLimits.from_model(model, acceleration=[1.0, 2.0])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"lower": [1.0], "upper": [0.0]}, "lower \\+ 2 margin < upper"),
        ({"margin": 0.6}, "lower \\+ 2 margin < upper"),
        ({"margin": -0.1}, "margin >= 0"),
        ({"margin": True}, "margin as a number"),
        ({"velocity": [0.0]}, "velocity limit > 0"),
        ({"acceleration": [-1.0]}, "acceleration limit > 0"),
        ({"acceleration": [math.nan]}, "must not be nan"),
        ({"upper": [1.0, 2.0]}, "shape \\(1,\\)"),
        ({"lower": [-1.0], "continuous": (True,)}, "continuous"),
        ({"names": ("a", "b")}, "names of 1 entries"),
    ],
)
def test_bad_limits_are_one_clear_error(kwargs: dict, match: str) -> None:
    args = {"lower": [-0.5], "upper": [0.5], "velocity": [1.0], "acceleration": [1.0]}
    args.update(kwargs)
    with pytest.raises(InvalidInput, match=match):
        JointLimits(**args)


# ----------------------------------------------------------------------- the report
def _direct_report(limits: JointLimits, q: np.ndarray, qdot: np.ndarray) -> tuple:
    """The excursions, written out sample by sample (a second opinion)."""
    pos, vel = np.zeros(limits.nv), np.zeros(limits.nv)
    for qk, vk in zip(q, qdot, strict=True):
        for i in range(limits.nv):
            p = qk[limits.q_index[i]]
            if limits.continuous[i]:
                p = math.atan2(qk[limits.q_index[i] + 1], qk[limits.q_index[i]])
            pos[i] = max(pos[i], p - limits.upper[i], limits.lower[i] - p)
            vel[i] = max(vel[i], abs(vk[i]) - limits.velocity[i])
    return pos, vel


def test_report_against_the_samples(mixed_arm: aik_pin.Arm) -> None:
    limits = JointLimits.from_model(mixed_arm.model)
    rng = np.random.default_rng(0)
    v = rng.uniform([-2.0, -5.0, -0.5], [2.5, 5.0, 0.6], size=(50, 3))
    q = np.array([pin.integrate(mixed_arm.model, mixed_arm.neutral(), vk) for vk in v])
    qdot = rng.normal(scale=8.0, size=(50, 3))
    record, mask = limits_report(limits, q, qdot)
    pos, vel = _direct_report(limits, q, qdot)
    np.testing.assert_allclose(record["position_violation"], pos, atol=1e-15)
    np.testing.assert_allclose(record["velocity_violation"], vel, atol=1e-15)
    assert record["within"] is False and record["position_violation"][1] == 0.0
    assert record["max_position_violation"] == pytest.approx(max(pos))
    assert mask.shape == (50, 3) and record["saturated_fraction"] == pytest.approx(mask.mean(0))


def test_report_within_and_at_bound() -> None:
    limits = JointLimits([-1.0], [1.0], [2.0], [5.0])
    q = np.array([[0.0], [1.0], [1.0], [0.5]])  # at the bound for two of four samples
    record, mask = limits_report(limits, q, np.zeros((4, 1)))
    assert record["within"] is True and record["max_position_violation"] == 0.0
    assert record["saturated_fraction"] == [0.5] and mask[:, 0].tolist() == [0, 1, 1, 0]
    record, _ = limits_report(limits, np.array([[1.0 + 1e-13]]), np.zeros((1, 1)))
    assert record["within"] is True  # rounding, not an excursion
    record, _ = limits_report(limits, np.array([[np.nan]]), np.zeros((1, 1)))
    assert record["within"] is False


@pytest.fixture(scope="module")
def panda_result(panda_position: aik_pin.Arm) -> aik_pin.TrackingResult:
    """The Panda without enforcement: joint 1 at 2.8 rad, a 15 cm circle."""
    q0 = np.array([2.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    table = {"type": "circle-relative", "radius": 0.15, "period": 3.0, "normal": (0, 0, 1)}
    circle = trajectory_from_table(table, panda_position, q0)
    return aik_pin.track(
        panda_position, circle, aik_pin.TIK(Kp=400.0, Kd=40.0), q0=q0, duration=3.0, dt=1e-3
    )


def test_every_result_reports_its_limits(panda_result: aik_pin.TrackingResult) -> None:
    res = panda_result
    assert res.success and res.within_limits is False
    limits = JointLimits.from_model(robots.example("panda").model)
    pos, vel = _direct_report(limits, res.q, res.qdot)
    assert res.limit_report["enforced"] is False
    np.testing.assert_allclose(res.limit_report["position_violation"], pos, atol=1e-15)
    assert 0.09 < pos[0] < 0.12 and np.all(pos[1:] == 0.0)
    assert res.at_bound is not None and res.at_bound.shape == res.qdot.shape
    assert res.summary()["limits"]["saturated_fraction"][0] == pytest.approx(
        res.at_bound[:, 0].mean()
    )


def test_report_survives_save_and_load(
    panda_result: aik_pin.TrackingResult, tmp_path: Path
) -> None:
    panda_result.save(tmp_path / "run")
    loaded = aik_pin.TrackingResult.load(tmp_path / "run")
    assert loaded.within_limits is False
    assert loaded.summary()["limits"] == panda_result.summary()["limits"]
    np.testing.assert_array_equal(loaded.at_bound, panda_result.at_bound)
    # a file of the previous format (no report) still loads, as "not checked"
    meta = json.loads((tmp_path / "run.json").read_text())
    meta["format"] = "aik_pin.result/1"
    del meta["limits"]
    (tmp_path / "old.json").write_text(json.dumps(meta))
    with np.load(tmp_path / "run.npz") as npz:
        np.savez(tmp_path / "old.npz", **{k: npz[k] for k in npz.files if k != "at_bound"})
    old = aik_pin.TrackingResult.load(tmp_path / "old")
    assert old.within_limits is None and old.at_bound is None
    assert old.summary()["limits"] is None


@pytest.mark.slow
def test_cli_reports_limits(tmp_path: Path) -> None:
    """The installed console script, from a folder outside the checkout."""
    exe = shutil.which("aik-pin")
    assert exe is not None
    text = (Path(__file__).parents[1] / "examples" / "panda_circle.toml").read_text()
    for old, new in (
        ("q0 = [0.0,", "q0 = [2.8,"),
        ("radius = 0.1", "radius = 0.15"),
        ("period = 4.0", "period = 3.0"),
        ("duration = 4.0", "duration = 3.0"),
    ):
        text = text.replace(old, new)  # the case of panda_result
    (tmp_path / "case.toml").write_text(text)
    proc = subprocess.run(
        [exe, "run", "case.toml", "--json", "--quiet"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    for c in json.loads(proc.stdout)["controllers"]:
        assert set(c["limits"]) == set(SUMMARY_KEYS) and c["limits"]["within"] is False
        assert (
            c["limits"]["max_position_violation"] > 0.0
            and len(c["limits"]["saturated_fraction"]) == 7
        )
    table = subprocess.run(
        [exe, "run", "case.toml", "--quiet"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert table.returncode == 0 and "limits" in table.stdout.splitlines()[1]
    assert "pos+" in table.stdout


# ----------------------------------------------------------------------- the [limits] table
BASE = (Path(__file__).parents[1] / "examples" / "panda_joint_limits.toml").read_text()


@pytest.mark.parametrize(
    "table, match",
    [
        ("[limits]\nposition = 1\n", "expected position = true or false"),
        ("[limits]\nspeed = true\n", "unknown key 'speed'; allowed keys: position, velocity"),
        ("[limits]\nacceleration = -1.0\n", "acceleration \\[rad/s\\^2\\] > 0"),
        ("[limits]\nacceleration = [1.0, 2.0]\n", "one number or 7 numbers"),
        ("[limits]\nacceleration = [1.0, 0.0, 1, 1, 1, 1, 1]\n", "acceleration > 0"),
        ("[limits]\nmargin = -0.1\n", "margin >= 0"),
        ("[limits]\nmargin = 3.0\n", "panda_joint1.*lower \\+ 2 margin < upper"),
        ("[limits]\n[simulation]\nintegrator = 'rk4'\n", "semi-implicit-euler"),
    ],
)
def test_bad_limits_table(table: str, match: str) -> None:
    from aik_pin.errors import InvalidExperiment
    from aik_pin.experiment import load_experiment, run_experiment

    head, rest = BASE.split("\n[limits]", 1)
    text = head + "\n" + table + "\n[[controller]]" + rest.split("[[controller]]", 1)[1]
    if "integrator" in table:
        text = text.replace("[simulation]\nintegrator = 'rk4'\n", "").replace(
            "dt = 1e-3\n", "dt = 1e-3\nintegrator = 'rk4'\n"
        )
    with pytest.raises(InvalidExperiment, match=match):
        run_experiment(load_experiment(text))


@pytest.mark.slow
def test_limits_table_reaches_track() -> None:
    from aik_pin.experiment import load_experiment, run_experiment

    text = re.sub(r"# acceleration = .*", "acceleration = 6.0", BASE)
    text = re.sub(r"# margin = .*", "margin = 0.05", text)
    exp = load_experiment(text)
    assert exp.joint_limits is not None and exp.joint_limits.acceleration == 6.0
    result = run_experiment(exp)[0]
    record = result.limit_report["limits"]
    assert result.limit_report["enforced"] and record["margin"] == 0.05
    assert list(record["acceleration"]) == [6.0] * 7
    assert result.q[:, 0].max() <= 2.8973 - 0.05 + 1e-9  # the margin is kept
    assert np.abs(result.qddot).max() <= 6.0 * (1 + 1e-9)


def test_track_and_tracker_check_their_limits(panda_position: aik_pin.Arm) -> None:
    q0 = np.array([2.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    circle = trajectory_from_table(
        {"type": "circle-relative", "radius": 0.15, "period": 3.0}, panda_position, q0
    )
    law = aik_pin.TIK(Kp=400.0, Kd=40.0)
    with pytest.raises(InvalidInput, match="semi-implicit Euler"):
        aik_pin.track(
            panda_position,
            circle,
            law,
            q0=q0,
            duration=0.1,
            dt=1e-3,
            joint_limits=True,
            integrator="rk4",
        )
    with pytest.raises(InvalidInput, match="JointLimits for 7 joints, got 1"):
        aik_pin.Tracker(
            panda_position, circle, law, joint_limits=JointLimits([-1.0], [1.0], [1.0], [1.0])
        )
    with pytest.raises(InvalidInput, match="JointLimits or True"):
        aik_pin.Tracker(panda_position, circle, law, joint_limits="urdf")  # type: ignore[arg-type]


def test_online_tracker_keeps_the_limits_with_a_variable_tick(
    panda_position: aik_pin.Arm,
) -> None:
    """The user's own loop: no period (h = time since the previous tick), jittered ticks,
    the joints following q_ref and qdot_ref."""
    q0 = np.array([2.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    circle = trajectory_from_table(
        {"type": "circle-relative", "radius": 0.15, "period": 3.0}, panda_position, q0
    )
    limits = JointLimits.from_model(panda_position.model)
    tracker = aik_pin.Tracker(
        panda_position, circle, aik_pin.TIK(Kp=400.0, Kd=40.0), joint_limits=True
    )
    rng = np.random.default_rng(0)
    q, qdot, t = q0.copy(), np.zeros(7), 0.0
    tracker.reset(q, qdot)
    cmd = tracker.step(t, q, qdot)
    worst, top = 0.0, -np.inf
    while t < 3.0:
        t += 1e-3 * rng.uniform(0.8, 1.2)
        q, qdot = cmd.q_ref, cmd.qdot_ref  # the joints reach the reference of the last tick
        cmd = tracker.step(t, q, qdot)
        top = max(top, float(q[0]))
        if t > 0.5:
            worst = max(worst, float(np.linalg.norm(cmd.error)))
    # the horizon is the previous interval; the next one may be 20 % longer: the bound is
    # kept to the distance covered in that difference
    assert top <= limits.upper[0] + 0.25e-3 * limits.velocity[0]
    assert worst < 2e-3

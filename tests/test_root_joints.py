"""Arms on a planar (mobile) or free-flyer root: loading, limits, tracking, experiment files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import aik_pin
from aik_pin import robots, trajectories, uncertainty
from aik_pin.errors import InvalidInput, InvalidURDF
from aik_pin.experiment import load_experiment
from aik_pin.experiment.loader import build_arm
from aik_pin.model.limits import JointLimits, rotation_vector
from aik_pin.model.urdfgen import three_link_urdf
from aik_pin.sim.simulate import error_bounds, unreachable_mask

ROOT = Path(__file__).resolve().parents[1]
UR5_Q = [0.0, -1.2, 1.6, -1.9, -1.57, 0.0]
CSOSMAIK_GAINS = {"Kp": 16000.0, "Kd": 400.0, "Ki": 160000.0, "K1": 40.0}


def _mobile_ur5_start() -> tuple[aik_pin.Arm, np.ndarray]:
    arm = robots.example("ur5", root="planar")
    q0 = arm.neutral()
    q0[4:] = UR5_Q
    return arm, q0


def _horizontal_circle(arm: aik_pin.Arm, q0: np.ndarray, radius: float, period: float):
    start = arm.task_pose(q0)
    return trajectories.Circle(
        center=tuple(start - radius * np.array([1.0, 0.0, 0.0])),
        radius=radius,
        period=period,
        u=(1.0, 0.0, 0.0),
        v=(0.0, 1.0, 0.0),
    )


# ----------------------------------------------------------------------- loading
@pytest.mark.parametrize(
    ("root", "nq", "nv", "kind"),
    [
        ("fixed", 6, 6, "JointModelRUBZ"),
        ("planar", 10, 9, "JointModelPlanar"),
        ("free-flyer", 13, 12, "JointModelFreeFlyer"),
    ],
)
def test_example_ur5_on_each_root(root: str, nq: int, nv: int, kind: str) -> None:
    arm = robots.example("ur5", root=root)
    assert (arm.nq, arm.nv, arm.root) == (nq, nv, root)
    assert arm.model.joints[1].shortname() == kind or root == "fixed"
    names = arm.joint_names
    assert names[-6:] == robots.example("ur5").joint_names
    assert (names[0] == "root_joint") == (root != "fixed")
    assert arm.copy().root == root
    assert (f"{root} root" in repr(arm)) == (root != "fixed")
    if root != "fixed":
        assert arm.visual_model is not None and arm.visual_model.ngeoms == 7


@pytest.mark.parametrize("root", ["planar", "free-flyer"])
def test_urdf_text_builtins_and_files_take_a_root(root: str, tmp_path: Path) -> None:
    extra = {"planar": (4, 3), "free-flyer": (7, 6)}[root]
    text = three_link_urdf((0.5, 0.5, 0.5))
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    for arm in (
        aik_pin.load_arm(text, "ee", "planar", root=root),
        aik_pin.load_arm(path, "ee", "planar", root=root),
        robots.three_link(root=root),
        robots.builtin("anthropomorphic", root=root),
    ):
        assert arm.root == root
        assert (arm.nq, arm.nv) == (extra[0] + 3, extra[1] + 3)


@pytest.mark.parametrize("bad", ["mobile", "", None, 3])
def test_a_bad_root_is_one_line_naming_the_choices(bad: object) -> None:
    for load in (
        lambda: robots.example("ur5", root=bad),  # type: ignore[arg-type]
        lambda: robots.three_link(root=bad),  # type: ignore[arg-type]
        lambda: aik_pin.load_arm(three_link_urdf((0.5, 0.5, 0.5)), "ee", root=bad),  # type: ignore[arg-type]
    ):
        with pytest.raises(
            InvalidInput, match=r"^unknown root .*; expected one of: fixed, planar, free-flyer$"
        ):
            load()


def test_a_root_joint_elsewhere_than_first_is_refused() -> None:
    arm = robots.example("ur5", root="planar")
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "turn")
    model.addJoint(root, pin.JointModelPlanar(), pin.SE3.Identity(), "base")
    model.addFrame(pin.Frame("ee", 2, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(InvalidURDF, match="only as the root"):
        aik_pin.Arm(model, "ee", "position")
    assert arm.root == "planar"


def test_a_urdf_floating_joint_is_refused_even_with_a_root() -> None:
    text = three_link_urdf((0.5, 0.5, 0.5)).replace('type="revolute"', 'type="floating"', 1)
    with pytest.raises(InvalidURDF, match="JointModelFreeFlyer"):
        aik_pin.load_arm(text, "ee", "planar", root="planar")


# ----------------------------------------------------------------------- reach and limits
def test_reach_is_the_chain_above_the_root_and_nothing_is_unreachable() -> None:
    mobile, fixed = robots.example("ur5", root="planar"), robots.example("ur5")
    base_height = float(fixed.model.jointPlacements[1].translation[2])
    assert mobile.reach() == pytest.approx(fixed.reach() + base_height)
    far = np.array([[10.0, -7.0, 0.3], [0.0, 0.0, mobile.reach() + 0.1]])
    assert unreachable_mask(mobile, far).tolist() == [False, True]  # a planar base: height only
    flyer = robots.example("ur5", root="free-flyer")
    assert not unreachable_mask(flyer, far).any()
    assert np.all(error_bounds(mobile, None) == mobile.reach())


def test_root_limits_are_unbounded_and_read_from_q() -> None:
    arm = robots.example("ur5", root="planar")
    limits = JointLimits.from_model(arm.model)
    assert limits.names[:4] == (
        "root_joint.x",
        "root_joint.y",
        "root_joint.yaw",
        "shoulder_pan_joint",
    )
    assert np.all(np.isinf(limits.lower[:3])) and np.all(np.isinf(limits.upper[:3]))
    assert np.all(np.isinf(limits.velocity[:3]))  # Pinocchio's default: the largest double
    assert limits.velocity[3] == pytest.approx(3.15)
    q = arm.integrate(arm.neutral(), np.array([1.0, -2.0, 0.7, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]))
    p = limits.positions(q)
    assert p[2] == pytest.approx(np.arctan2(q[3], q[2]))
    assert p[3:] == pytest.approx(q[4:])

    flyer = robots.example("ur5", root="free-flyer")
    ff = JointLimits.from_model(flyer.model)
    assert ff.rotation[:7] == (False, False, False, True, True, True, False)
    v = np.zeros(flyer.nv)
    v[:6] = [0.5, -0.5, 0.2, 0.3, -0.4, 1.1]
    q = flyer.integrate(flyer.neutral(), v)
    expected = pin.log3(pin.Quaternion(q[6], *q[3:6]).toRotationMatrix())
    assert ff.positions(q)[3:6] == pytest.approx(expected)
    assert ff.positions(np.stack([q, q]))[:, 3:6] == pytest.approx(np.stack([expected] * 2))
    assert rotation_vector(-q[3:7]) == pytest.approx(expected)  # q and -q: one rotation


def test_a_finite_root_speed_limit_is_kept() -> None:
    arm = robots.example("ur5", root="planar")
    model = arm.model.copy()
    model.velocityLimit[:3] = [1.0, 1.0, 0.5]
    assert JointLimits.from_model(model).velocity[:3].tolist() == [1.0, 1.0, 0.5]


# ----------------------------------------------------------------------- tracking
def test_the_mobile_ur5_follows_a_circle_wider_than_its_reach() -> None:
    arm, q0 = _mobile_ur5_start()
    reach = robots.example("ur5").reach()
    circle = _horizontal_circle(arm, q0, radius=1.5, period=8.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no beyond-reach warning
        result = aik_pin.track(
            arm, circle, aik_pin.CSOSMAIK(**CSOSMAIK_GAINS), q0=q0, duration=4.0, dt=1e-3
        )
    assert result.success, result.message
    assert not result.unreachable.any() and not result.warnings
    error = np.linalg.norm(result.error, axis=1)
    after = result.t >= 0.5
    assert error[after].max() < 1e-3  # measured 0.26 mm (the start-up transient is over)
    assert error[-1] < 1e-4  # measured 9e-6 m
    base = result.q[:, :2]
    assert np.max(np.linalg.norm(base - base[0], axis=1)) > reach  # measured 1.82 m
    arm_travel = np.sum(np.abs(np.diff(result.q[:, 4:], axis=0)), axis=0)
    assert arm_travel[0] > 0.5  # the shoulder pan: measured 1.32 rad in 4 s
    assert np.sum(arm_travel[1:5]) > 0.2  # lift, elbow, wrists: measured 0.49 rad


def test_the_mobile_ur5_keeps_enforced_joint_limits() -> None:
    arm, q0 = _mobile_ur5_start()
    limits = JointLimits.from_model(arm.model)
    velocity = np.array(limits.velocity)
    velocity[:3] = [0.8, 0.8, 1.0]  # a slow base: the arm must take up the rest
    slow = JointLimits(
        limits.lower, limits.upper, velocity, velocity / 0.2,
        names=limits.names, q_index=limits.q_index, continuous=limits.continuous,
        rotation=limits.rotation,
    )  # fmt: skip
    circle = _horizontal_circle(arm, q0, radius=0.5, period=4.0)
    result = aik_pin.track(
        arm, circle, aik_pin.CLIK(K=20.0), q0=q0, duration=1.0, dt=1e-3, joint_limits=slow
    )
    assert result.success, result.message
    assert result.within_limits
    assert np.max(np.abs(result.qdot[:, :3]) - velocity[:3]) <= 1e-9
    assert np.max(np.linalg.norm(result.error, axis=1)) < 0.05


def test_q_integrates_consistently_on_the_planar_base() -> None:
    """Semi-implicit Euler: ``q[k+1] = q[k] (+) dt qdot[k+1]`` on the base's manifold."""
    arm, q0 = _mobile_ur5_start()
    circle = _horizontal_circle(arm, q0, radius=1.5, period=8.0)
    result = aik_pin.track(arm, circle, aik_pin.CLIK(K=20.0), q0=q0, duration=0.5, dt=1e-3)
    steps = np.array(
        [arm.difference(result.q[k], result.q[k + 1]) for k in range(result.t.size - 1)]
    )
    assert np.max(np.abs(steps / result.dt - result.qdot[1:])) < 1e-6
    assert np.max(np.abs(steps[:, 2])) > 0.0  # the base turns
    cos_sin = result.q[:, 2:4]
    assert np.linalg.norm(cos_sin, axis=1) == pytest.approx(np.ones(result.t.size))


@pytest.mark.parametrize(
    "law", [aik_pin.CSOSMAIK(**CSOSMAIK_GAINS), aik_pin.TIK(Kp=400.0, Kd=40.0)]
)
def test_a_free_flyer_arm_tracks_a_short_circle(law: aik_pin.Controller) -> None:
    arm = robots.example("ur5", root="free-flyer")
    q0 = arm.neutral()
    q0[7:] = UR5_Q
    start = arm.task_pose(q0)
    circle = trajectories.Circle(
        center=tuple(start - 0.3 * np.array([1.0, 0.0, 0.0])),
        radius=0.3,
        period=2.0,
        u=(1.0, 0.0, 0.0),
        v=(0.0, 0.0, 1.0),
    )
    result = aik_pin.track(arm, circle, law, q0=q0, duration=1.0, dt=1e-3)
    assert result.success, result.message
    assert np.max(np.linalg.norm(result.error[result.t >= 0.5], axis=1)) < 1e-3  # 0.19 mm
    assert np.ptp(result.q[:, 0]) > 0.05  # the base flies (measured 0.25 m in 1 s)
    quaternion = result.q[:, 3:7]
    assert np.linalg.norm(quaternion, axis=1) == pytest.approx(np.ones(result.t.size))


def test_model_edits_on_a_rooted_arm() -> None:
    arm, q0 = _mobile_ur5_start()
    fixed = robots.example("ur5")
    assert uncertainty.link_lengths(arm) == pytest.approx(uncertainty.link_lengths(fixed))
    with pytest.raises(InvalidInput, match="planar root do not commute"):
        uncertainty.JointOffsets(offsets=[0.01] * arm.nv).bind(arm.copy())
    offsets = uncertainty.JointOffsets(offsets=[0.0] * 3 + [0.01] * 6)
    circle = _horizontal_circle(arm, q0, radius=0.1, period=2.0)
    for edit in (offsets, uncertainty.RandomPlacements(std_translation=0.005, seed=1)):
        result = aik_pin.track(
            arm, circle, aik_pin.CSOSMAIK(**CSOSMAIK_GAINS), q0=q0, duration=0.3, dt=1e-3,
            uncertainty=edit,
        )  # fmt: skip
        assert result.success, result.message


def test_the_mujoco_plant_refuses_a_rooted_arm() -> None:
    pytest.importorskip("mujoco")
    from aik_pin.plants import MuJoCoPlant

    arm = robots.anthropomorphic(root="planar")
    with pytest.raises(
        InvalidInput, match="fixed-base arms only; arm 'anthropomorphic' is on a planar root"
    ):
        MuJoCoPlant().reset(arm, arm.neutral(), np.zeros(arm.nv))


# ----------------------------------------------------------------------- experiment files
MOBILE_TOML = """\
name = "mobile"
description = "the UR5 on a planar base"
[robot]
example = "ur5"
root = "planar"
[trajectory]
type = "circle-relative"
radius = 1.5
period = 8.0
normal = [0.0, 0.0, 1.0]
[simulation]
q0 = [0.0, 0.0, 1.0, 0.0, 0.0, -1.2, 1.6, -1.9, -1.57, 0.0]
duration = 0.6
dt = 1e-3
[[controller]]
law = "clik"
K = 20.0
"""


def test_a_toml_robot_takes_a_root() -> None:
    arm = build_arm(load_experiment(MOBILE_TOML))
    assert arm.root == "planar" and arm.nq == 10
    builtin = load_experiment(MOBILE_TOML.replace('example = "ur5"', 'builtin = "three-link"'))
    assert build_arm(builtin).root == "planar"
    with pytest.raises(aik_pin.InvalidExperiment, match=r"\[robot\]: unknown root 'wheels'"):
        load_experiment(MOBILE_TOML.replace('"planar"', '"wheels"'))


def test_cli_runs_a_mobile_arm_file_as_json(tmp_path: Path) -> None:
    path = tmp_path / "mobile.toml"
    path.write_text(MOBILE_TOML)
    done = subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", "run", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        check=False,
    )
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert record["success"] is True
    assert record["robot"]["root"] == "planar"
    (run,) = record["controllers"]
    assert max(run["metrics"]["max_abs"]) < 1e-3

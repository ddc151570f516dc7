"""Tests of :mod:`aik_pin.model.urdfgen`: generated URDFs, their names, visuals, files and checks.

Second opinions: yourdfpy, an independent URDF parser, for the forward kinematics of every
generated URDF, of random chains and of two example-robot-data arms (compared frame by
frame), and the paper's closed forms, eqs. (41), (47), for the built-in arms. All random
draws are seeded; the tolerance is ``TOL`` on every entry of a 4x4 pose.
"""

from __future__ import annotations

import io
import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import example_robot_data as erd
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from chain_helpers import CHAIN_SETTINGS, JOINT_TYPES, random_chain, random_configuration
from hypothesis import given
from hypothesis import strategies as st

from aik_pin.errors import InvalidInput
from aik_pin.model.urdfgen import (
    BUILTIN_URDFS,
    URDF_DIR,
    JointSpec,
    anthropomorphic_urdf,
    main,
    random_chain_urdf,
    serial_chain_urdf,
    stale_builtin_urdfs,
    three_link_urdf,
    two_link_urdf,
    uniform_chain_urdf,
    write_builtin_urdfs,
)

TOL = 1e-10  # [m] on translations, [-] on rotation entries
N_CONFIGS = 20
RANDOM_CHAINS = [(seed, 2 + seed % 7) for seed in range(20)]  # 2..8 moving joints


def _load_yourdfpy(source: str | Path) -> yourdfpy.URDF:
    """Parse a URDF file path or XML string with yourdfpy, without loading any mesh."""
    handle = str(source) if isinstance(source, Path) else io.StringIO(source)
    return yourdfpy.URDF.load(
        handle, build_scene_graph=True, load_meshes=False, build_collision_scene_graph=False
    )


def _random_cfg(urdf: yourdfpy.URDF, rng: np.random.Generator) -> dict[str, float]:
    """Draw a value per actuated joint, by name; continuous joints go beyond +-pi [rad]."""
    cfg = {}
    for joint in urdf.actuated_joints:
        limit = joint.limit
        unlimited = limit is None or limit.lower is None or limit.upper - limit.lower > 1e300
        if joint.type == "continuous" or unlimited:
            cfg[joint.name] = rng.uniform(-2 * math.pi, 2 * math.pi)
        else:
            cfg[joint.name] = rng.uniform(limit.lower, limit.upper)
    return cfg


def _pin_q(model: pin.Model, urdf: yourdfpy.URDF, cfg: dict[str, float]) -> np.ndarray:
    """Build Pinocchio's q from joint values by name.

    Continuous joints have nq = 2 in Pinocchio: (cos q, sin q). yourdfpy drives mimic
    joints from their master; Pinocchio parses them as independent joints, so they get
    ``multiplier * q_master + offset`` here.
    """
    values = dict(cfg)
    for joint in urdf.robot.joints:
        if joint.mimic is not None:
            values[joint.name] = cfg[joint.mimic.joint] * joint.mimic.multiplier + (
                joint.mimic.offset
            )
    q = pin.neutral(model)
    for jid in range(1, model.njoints):
        joint, value = model.joints[jid], values[model.names[jid]]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = math.cos(value), math.sin(value)
        elif joint.nq == 1:
            q[joint.idx_q] = value
        else:
            raise AssertionError(f"unexpected joint {joint.shortname()} in {model.name}")
    return q


def _assert_same_fk(model: pin.Model, urdf: yourdfpy.URDF, seed: int) -> None:
    """Compare the pose of every link in the root link frame on ``N_CONFIGS`` draws."""
    moving = {j.name for j in urdf.robot.joints if j.type != "fixed"}
    assert set(model.names[1:]) == moving, "joint names differ between the parsers"
    root = urdf.base_link
    data = model.createData()
    rng = np.random.default_rng(seed)
    for _ in range(N_CONFIGS):
        cfg = _random_cfg(urdf, rng)
        urdf.update_cfg(cfg)
        pin.framesForwardKinematics(model, data, _pin_q(model, urdf, cfg))
        for link in urdf.robot.links:
            expected = urdf.get_transform(link.name, root)
            actual = data.oMf[model.getFrameId(link.name, pin.BODY)].homogeneous
            np.testing.assert_allclose(actual, expected, rtol=0, atol=TOL, err_msg=link.name)


@pytest.mark.parametrize("stem", sorted(BUILTIN_URDFS))
def test_builtin_fk_matches_yourdfpy(stem: str) -> None:
    xml = BUILTIN_URDFS[stem]()
    _assert_same_fk(pin.buildModelFromXML(xml), _load_yourdfpy(xml), seed=1)


@pytest.mark.parametrize(("seed", "n_joints"), RANDOM_CHAINS)
def test_random_chain_fk_matches_yourdfpy(seed: int, n_joints: int) -> None:
    xml = random_chain_urdf(seed, n_joints, include_fixed=True)
    _assert_same_fk(pin.buildModelFromXML(xml), _load_yourdfpy(xml), seed=100 + seed)


def test_random_chains_cover_every_joint_type() -> None:
    kinds = set()
    for seed, n_joints in RANDOM_CHAINS:
        urdf = _load_yourdfpy(random_chain_urdf(seed, n_joints, include_fixed=True))
        kinds |= {j.type for j in urdf.robot.joints if j.name != "ee_joint"}
    assert kinds == {"revolute", "prismatic", "continuous", "fixed"}


@pytest.fixture(scope="session", params=[("ur5", "tool0"), ("panda", "panda_hand")])
def erd_robot(request: pytest.FixtureRequest) -> tuple[pin.Model, yourdfpy.URDF, str]:
    name, frame = request.param
    path = Path(erd.load(name).urdf)
    return pin.buildModelFromUrdf(str(path)), _load_yourdfpy(path), frame


def test_example_robot_data_fk_matches_yourdfpy(
    erd_robot: tuple[pin.Model, yourdfpy.URDF, str],
) -> None:
    model, urdf, frame = erd_robot
    assert model.existFrame(frame) and frame in urdf.link_map
    _assert_same_fk(model, urdf, seed=7)


def _ee_pose(xml: str, q: np.ndarray) -> pin.SE3:
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId("ee")]


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize("a", [(0.5, 0.5, 0.5), (0.3, 0.7, 0.45)])
def test_three_link_matches_eq_41(a: tuple[float, float, float]) -> None:
    xml = three_link_urdf(a)
    rng = np.random.default_rng(41)
    for q in rng.uniform(-math.pi, math.pi, (N_CONFIGS, 3)):
        pose = _ee_pose(xml, q)
        c1, c12, c123 = np.cos(np.cumsum(q))
        s1, s12, s123 = np.sin(np.cumsum(q))
        x = a[0] * c1 + a[1] * c12 + a[2] * c123  # eq. (41)
        y = a[0] * s1 + a[1] * s12 + a[2] * s123
        np.testing.assert_allclose(pose.translation, [x, y, 0.0], rtol=0, atol=TOL)
        angle = math.atan2(pose.rotation[1, 0], pose.rotation[0, 0])
        assert abs(_wrap(angle - q.sum())) < TOL
        np.testing.assert_allclose(pose.rotation, pin.rpy.rpyToMatrix(0, 0, q.sum()), atol=TOL)


def test_two_link_matches_closed_form() -> None:
    l1, l2 = 1.2, 1.3
    xml = two_link_urdf(l1, l2)
    rng = np.random.default_rng(2)
    for q in rng.uniform(-math.pi, math.pi, (N_CONFIGS, 2)):
        expected = [
            l1 * math.cos(q[0]) + l2 * math.cos(q[0] + q[1]),
            l1 * math.sin(q[0]) + l2 * math.sin(q[0] + q[1]),
            0.0,
        ]
        np.testing.assert_allclose(_ee_pose(xml, q).translation, expected, rtol=0, atol=TOL)


@pytest.mark.parametrize(("a2", "a3"), [(5.0, 5.0), (2.0, 1.3)])
def test_anthropomorphic_matches_eq_47(a2: float, a3: float) -> None:
    xml = anthropomorphic_urdf(a2, a3)
    rng = np.random.default_rng(47)
    for q1, q2, q3 in rng.uniform(-math.pi, math.pi, (N_CONFIGS, 3)):
        reach = a2 * math.cos(q2) + a3 * math.cos(q2 + q3)
        expected = [  # eq. (47)
            math.cos(q1) * reach,
            math.sin(q1) * reach,
            a2 * math.sin(q2) + a3 * math.sin(q2 + q3),
        ]
        pose = _ee_pose(xml, np.array([q1, q2, q3]))
        np.testing.assert_allclose(pose.translation, expected, rtol=0, atol=TOL)


def test_builtin_anthropomorphic_uses_documented_lengths() -> None:
    assert BUILTIN_URDFS["anthropomorphic"]() == anthropomorphic_urdf(5.0, 5.0)


def test_names_of_links_and_joints() -> None:
    specs = [
        JointSpec("revolute", (0, 0, 1), (0, 0, 0.1)),
        JointSpec("fixed", (1, 0, 0), (0.2, 0, 0)),
        JointSpec("prismatic", (1, 0, 0), (0, 0.1, 0), lower=-0.1, upper=0.2),
        JointSpec("continuous", (0, 1, 0), (0, 0, 0.3), name="wrist"),
    ]
    urdf = _load_yourdfpy(serial_chain_urdf("named", specs, (0.1, 0, 0)))
    assert [link.name for link in urdf.robot.links] == [
        "base_link", "link1", "link2", "link3", "link4", "ee"
    ]  # fmt: skip
    assert [j.name for j in urdf.robot.joints] == [
        "joint1", "fixed2", "joint2", "wrist", "ee_joint"
    ]  # fmt: skip
    assert urdf.joint_map["ee_joint"].parent == "link4"
    limit = urdf.joint_map["joint2"].limit
    assert (limit.lower, limit.upper) == (-0.1, 0.2)


def test_visuals_follow_segments_with_distinct_colours() -> None:
    urdf = _load_yourdfpy(random_chain_urdf(5, 6, include_fixed=True))
    colours = set()
    for link in urdf.robot.links:
        colours.add(tuple(link.visuals[0].material.color.rgba))
        (child_joint,) = [j for j in urdf.robot.joints if j.parent == link.name] or [None]
        cylinders = [v for v in link.visuals if v.geometry.cylinder is not None]
        if child_joint is None:  # the tool link
            assert not cylinders
            continue
        segment = child_joint.origin[:3, 3]
        (visual,) = cylinders
        np.testing.assert_allclose(visual.origin[:3, 3], segment / 2, atol=TOL)
        direction = visual.origin[:3, :3] @ [0.0, 0.0, 1.0]
        np.testing.assert_allclose(direction, segment / np.linalg.norm(segment), atol=TOL)
        assert visual.geometry.cylinder.length == pytest.approx(np.linalg.norm(segment), abs=TOL)
        has_inertial = link.inertial is not None and link.inertial.mass == 1.0
        assert has_inertial == (link.name != "base_link")
    assert len(colours) == len(urdf.robot.links)


def test_zero_length_segment_has_no_cylinder() -> None:
    link1 = _load_yourdfpy(anthropomorphic_urdf(2.0, 1.3)).link_map["link1"]
    assert [v.geometry.sphere is not None for v in link1.visuals] == [True]


@pytest.mark.parametrize("n_joints", [2, 3, 7, 30])
def test_uniform_chain(n_joints: int) -> None:
    model = pin.buildModelFromXML(uniform_chain_urdf(n_joints, 0.25))
    pattern = ["JointModelRZ", "JointModelRY", "JointModelRY"]
    assert [j.shortname() for j in model.joints[1:]] == [pattern[i % 3] for i in range(n_joints)]
    pose = _ee_pose(uniform_chain_urdf(n_joints, 0.25), pin.neutral(model))
    np.testing.assert_allclose(pose.translation, [0, 0, 0.25 * n_joints], atol=TOL)


def test_random_chain_is_seeded() -> None:
    assert random_chain_urdf(3, 5) == random_chain_urdf(3, 5)
    assert random_chain_urdf(3, 5) != random_chain_urdf(4, 5)
    model = pin.buildModelFromXML(random_chain_urdf(3, 5, joint_types=("revolute",)))
    assert model.nq == model.nv == 5


def test_checked_in_files_are_fresh() -> None:
    assert stale_builtin_urdfs() == []
    for stem, generate in BUILTIN_URDFS.items():
        assert (URDF_DIR / f"{stem}.urdf").read_text(encoding="utf-8") == generate()


def test_check_flags_a_stale_file_without_writing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paths = write_builtin_urdfs(tmp_path)
    assert sorted(p.name for p in paths) == sorted(f"{s}.urdf" for s in BUILTIN_URDFS)
    assert main(["--check", "--out", str(tmp_path)]) == 0
    paths[0].write_text("<robot/>", encoding="utf-8")
    assert main(["--check", "--out", str(tmp_path)]) == 1
    assert paths[0].name in capsys.readouterr().err
    assert paths[0].read_text(encoding="utf-8") == "<robot/>"


@pytest.mark.slow
def test_module_entry_point_checks_repo_files() -> None:
    run = subprocess.run(
        [sys.executable, "-m", "aik_pin.model.urdfgen", "--check"], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize(
    "kwargs",
    [
        {"type": "ball"},
        {"axis": (0, 0, 0)},
        {"axis": (0, math.nan, 1)},
        {"xyz": (0, 0)},
        {"xyz": (0, 0, math.inf)},
        {"rpy": "abc"},
        {"lower": 1.0, "upper": 1.0},
        {"lower": math.nan},
        {"upper": "1"},
        {"name": ""},
    ],
)
def test_bad_joint_spec_raises(kwargs: dict[str, object]) -> None:
    args: dict[str, object] = {"type": "revolute", "axis": (0, 0, 1), "xyz": (0, 0, 0)}
    with pytest.raises(InvalidInput, match="expected .*, got"):
        JointSpec(**(args | kwargs))  # type: ignore[arg-type]


def test_fixed_joint_may_have_zero_axis() -> None:
    assert JointSpec("fixed", (0, 0, 0), (0.1, 0, 0)).xyz == (0.1, 0.0, 0.0)


@pytest.mark.parametrize(
    "build",
    [
        lambda: serial_chain_urdf("x", [], (0, 0, 0)),
        lambda: serial_chain_urdf(
            "x",
            [JointSpec("revolute", (0, 0, 1), (0, 0, 0))],
            (0, 0),  # type: ignore[arg-type]
        ),
        lambda: serial_chain_urdf(
            "x", [JointSpec("revolute", (0, 0, 1), (0, 0, 0), name="ee_joint")], (0, 0, 0)
        ),
        lambda: serial_chain_urdf(
            "x", [JointSpec("revolute", (0, 0, 1), (0, 0, 0))], (0, 0, 0), link_radius=-1
        ),
        lambda: three_link_urdf((0.5, 0.5)),
        lambda: two_link_urdf(1.0, -1.0),
        lambda: anthropomorphic_urdf(math.nan, 1.0),
        lambda: random_chain_urdf(0, 0),
        lambda: random_chain_urdf(0, 3, joint_types=("fixed",)),
        lambda: uniform_chain_urdf(4, 0.0),
    ],
)
def test_bad_chain_arguments_raise(build: Callable[[], str]) -> None:
    with pytest.raises(InvalidInput, match="expected"):
        build()


# ----------------------------------------------------------------------- random chains
@CHAIN_SETTINGS
@given(st.integers(0, 10**6), st.integers(2, 8), JOINT_TYPES, st.booleans())
def test_pinocchio_fk_agrees_with_yourdfpy(
    seed: int, n: int, types: list[str], fixed: bool
) -> None:
    xml, arm = random_chain(seed, n, types, fixed)
    robot = yourdfpy.URDF.load(io.StringIO(xml), build_scene_graph=True, load_meshes=False)
    assert arm.nv == n and arm.nq == n + sum(j.nq == 2 for j in arm.model.joints[1:])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q, cfg = random_configuration(arm, rng)
        robot.update_cfg(cfg)
        expected = robot.get_transform("ee", robot.base_link)
        np.testing.assert_allclose(arm.placement(q).homogeneous, expected, atol=1e-9)

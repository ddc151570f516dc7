"""Every public entry refuses bad input with an ``AikPinError`` that names what it expected.

Each error class also inherits the builtin it means (``ValueError``, ``LookupError``), so
``except ValueError`` keeps working. Messages are checked for the offending name or value.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK
from aik_pin.errors import (
    AikPinError,
    InvalidExperiment,
    InvalidGain,
    InvalidInput,
    InvalidURDF,
    UnknownName,
)
from aik_pin.experiment import load_experiment
from aik_pin.model.urdfgen import JointSpec, random_chain_urdf, serial_chain_urdf, three_link_urdf

BUILTINS = {
    InvalidGain: ValueError,
    InvalidInput: ValueError,
    InvalidURDF: ValueError,
    UnknownName: LookupError,
    InvalidExperiment: ValueError,
    aik_pin.ResultFileError: ValueError,
}
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(("cls", "builtin"), list(BUILTINS.items()))
def test_every_error_inherits_the_base_and_its_builtin(cls: type, builtin: type) -> None:
    assert issubclass(cls, AikPinError) and issubclass(cls, builtin)


# ----------------------------------------------------------------------------------- URDF
def _joint_urdf(kind: str) -> str:
    """Two links joined by one joint of type ``kind``."""
    return (
        '<robot name="r"><link name="a"/><link name="b"/>'
        f'<joint name="j" type="{kind}"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )


@pytest.mark.parametrize(
    ("urdf", "match"),
    [
        ("/no/such/file.urdf", "not found"),
        (Path("/no/such/file.urdf"), "not found"),
        ("<robot", "not well-formed"),
        ("<html></html>", "expected a <robot> root element"),
        (_joint_urdf("floating"), "JointModelFreeFlyer"),
        (_joint_urdf("planar"), "JointModelPlanar"),
        (_joint_urdf("spherical"), "expected type in"),
        (_joint_urdf("fixed"), "no moving joint"),
        ('<robot name="r"><link name="a"/></robot>', "no moving joint"),
        (_joint_urdf("revolute").replace('link="a"/><child', 'link="b"/><child'), "root"),
        (_joint_urdf("revolute").replace('<parent link="a"/>', '<parent link="x"/>'), "'x'"),
        (_joint_urdf("revolute").replace('xyz="0 0 1"', 'xyz="0 nan 1"'), "finite"),
        (_joint_urdf("revolute").replace('xyz="0 0 1"', 'xyz="0 0 0"'), "non-zero axis"),
        (b"<robot/>", "expected a URDF file path or XML string, got bytes"),
    ],
)
def test_load_arm_refuses_bad_urdfs(urdf: object, match: str) -> None:
    with pytest.raises(InvalidURDF, match=match):
        aik_pin.load_arm(urdf, "b")  # type: ignore[arg-type]


def test_not_xml_file(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    with pytest.raises(InvalidURDF, match="arm.urdf"):
        aik_pin.load_arm(path, "ee")


def test_a_cycle_is_refused_before_pinocchio_sees_it() -> None:
    """Pinocchio 4.1.0 segfaults on this input; aik_pin must refuse it in Python."""
    xml = three_link_urdf().replace('<child link="link1"/>', '<child link="base_link"/>')
    with pytest.raises(InvalidURDF, match="child of two joints|root|cycle"):
        aik_pin.load_arm(xml, "ee")


def test_unknown_frame_lists_the_valid_ones() -> None:
    with pytest.raises(UnknownName, match=r"frame 'tool' not in model; frames: .*ee"):
        aik_pin.load_arm(three_link_urdf(), "tool")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: aik_pin.model.robots.builtin("four-link"), "three-link"),
        (lambda: aik_pin.model.robots.example("ur99"), "ur99'; available: a1"),
        (lambda: aik_pin.model.robots.example("ur5", frame="nope"), "tool0"),
        (lambda: aik_pin.load_arm(three_link_urdf(), "ee", "orientation"), "position"),
        (lambda: aik_pin.trajectories.preset("paper-nine-link"), "paper-three-link"),
    ],
)
def test_unknown_names_list_the_choices(call: object, match: str) -> None:
    with pytest.raises(UnknownName, match=match):
        call()  # type: ignore[operator]


def test_unknown_uncertainty_kind() -> None:
    with pytest.raises(AikPinError, match="link-lengths"):
        aik_pin.uncertainty.from_table({"kind": "wobble"})


# ------------------------------------------------------------------------ joint types (#6)
def test_continuous_prismatic_and_fixed_joints_in_the_chain() -> None:
    joints = [
        JointSpec("continuous", (0, 0, 1), (0, 0, 0)),
        JointSpec("fixed", (1, 0, 0), (0, 0, 0.2)),
        JointSpec("prismatic", (1, 0, 0), (0.3, 0, 0), lower=-0.5, upper=0.5),
        JointSpec("revolute", (0, 1, 0), (0.3, 0, 0)),
    ]
    arm = aik_pin.load_arm(serial_chain_urdf("mixed", joints, (0.2, 0, 0)), "ee", "position")
    assert (arm.nq, arm.nv) == (4, 3)  # the continuous joint takes (cos, sin)
    assert arm.joint_names == ("joint1", "joint2", "joint3")


def test_joints_off_the_chain_are_locked() -> None:
    """A branch (a second arm off link1) does not move ``ee``: it is removed from the model."""
    xml = random_chain_urdf(4, 3).replace(
        "</robot>",
        '<link name="side"/><joint name="side_joint" type="revolute"><parent link="link1"/>'
        '<child link="side"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>',
    )
    arm = aik_pin.load_arm(xml, "ee")
    assert arm.nv == 3 and "side_joint" not in arm.joint_names
    side = aik_pin.load_arm(xml, "side")
    assert side.joint_names == ("joint1", "side_joint")


# --------------------------------------------------------------------------------- gains
@pytest.mark.parametrize(
    "make",
    [
        lambda: TIK(Kp=-1.0, Kd=1.0),
        lambda: TIK(Kp=0.0, Kd=1.0),
        lambda: TIK(Kp=math.nan, Kd=1.0),
        lambda: TIK(Kp=math.inf, Kd=1.0),
        lambda: TIK(Kp="fast", Kd=1.0),
        lambda: TIK(Kp=[[1.0, 2.0]], Kd=1.0),
        lambda: SOSMIK(Kp=1, Kd=1, Ki=1, K1=-1, Kr=1),
        lambda: CSOSMAIK(Kp=1, Kd=1, Ki=math.nan, K1=1),
        lambda: CLIK(K=[1.0, -2.0]),
    ],
)
def test_bad_gains(make: object) -> None:
    with pytest.raises(InvalidGain):
        make()  # type: ignore[operator]


@pytest.fixture(scope="module")
def case() -> tuple[aik_pin.Arm, aik_pin.trajectories.Circle, np.ndarray]:
    arm = aik_pin.model.robots.two_link()
    q0 = np.array([0.3, 1.2])
    circle = aik_pin.trajectories.Circle(tuple(arm.task_pose(q0) - [0.01, 0]), 0.01, 2.0)
    return arm, circle, q0


def test_gain_of_the_wrong_shape_for_the_task(case: tuple) -> None:
    arm, circle, q0 = case
    with pytest.raises(InvalidGain, match=r"shape \(2,\)"):
        aik_pin.track(arm, circle, TIK(Kp=[1.0, 2.0, 3.0], Kd=1.0), q0=q0, duration=0.1, dt=0.01)


class _BadTrajectory:
    dim = 2

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.full((t.size, 2), np.nan)
        return x, x, x


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"q0": [0.1, 0.2, 0.3]}, r"q0 of shape \(2,\)"),
        ({"q0": [0.1, math.nan]}, "finite"),
        ({"dt": 0.0}, "dt > 0"),
        ({"dt": -1e-3}, "dt > 0"),
        ({"dt": math.nan}, "dt > 0"),
        ({"duration": 0.0}, "duration > 0"),
        ({"duration": -1.0}, "duration > 0"),
        ({"duration": 1e-5}, "shorter than one step"),
        ({"qdot0": [1.0]}, "qdot0"),
        (
            {"trajectory": aik_pin.trajectories.Circle((0, 0, 0), 0.1, 1.0, (1, 0, 0), (0, 1, 0))},
            "dimension 2",
        ),
        ({"trajectory": _BadTrajectory()}, "not finite"),
        ({"controller": "tik"}, "Controller"),
        ({"max_error": -1.0}, "max_error"),
    ],
)
def test_track_refuses_bad_arguments(case: tuple, changes: dict, match: str) -> None:
    arm, circle, q0 = case
    args = {"trajectory": circle, "controller": CLIK(10.0), "q0": q0, "duration": 0.1, "dt": 0.01}
    args.update(changes)
    with pytest.raises(InvalidInput, match=match):
        aik_pin.track(
            arm,
            args.pop("trajectory"),
            args.pop("controller"),
            **args,
        )


# ----------------------------------------------------------------------------------- TOML
def _toml(**replace: str) -> str:
    text = (EXAMPLES / "three_link_nominal.toml").read_text(encoding="utf-8")
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize(
    ("text", "cls", "match"),
    [
        (_toml(**{"dt = 5e-4": "dt = 1e-4\nstep = 2"}), InvalidExperiment, r"simulation.*step"),
        (
            _toml(**{'builtin = "three-link"': 'builtin = "three-link"\ncolour = 1'}),
            InvalidExperiment,
            r"robot.*colour",
        ),
        (_toml(**{"K = 50.0": "K = 50.0\nKq = 1.0"}), InvalidExperiment, "Kq"),
        (_toml(**{"name =": "nmae ="}), InvalidExperiment, "nmae"),
        (_toml(**{"dt = 5e-4": 'dt = "fast"'}), InvalidExperiment, "dt"),
        (_toml(**{"duration = 4.0": "duration = [4.0]"}), InvalidExperiment, "duration"),
        (
            _toml(**{'[trajectory]\nbuiltin = "paper-three-link"': ""}),
            InvalidExperiment,
            r"\[trajectory\]",
        ),
        (_toml(**{'law = "clik"': 'law = "pid"'}), AikPinError, "pid"),
        (_toml(**{'builtin = "three-link"': 'builtin = "nine-link"'}), AikPinError, "nine-link"),
        (_toml(**{"K = 50.0": "K = -50.0"}), InvalidGain, "K"),
        (_toml(**{"K = 50.0": "K = nan"}), InvalidGain, "K"),
        (_toml(**{"dt = 5e-4": "dt = 0.0"}), AikPinError, "dt"),
        ("[robot", InvalidExperiment, "TOML syntax error"),
    ],
)
def test_toml_errors(text: str, cls: type, match: str, tmp_path: Path) -> None:
    path = tmp_path / "case.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(cls, match=match):
        load_experiment(path)


def test_missing_experiment_file() -> None:
    with pytest.raises(InvalidExperiment, match="not found"):
        load_experiment("/no/such/experiment.toml")


@pytest.mark.parametrize("size", [300, 5000])
def test_long_toml_text_is_read_as_text(size: int) -> None:
    """A one-line text longer than a file name (255 bytes) or a path (4096) is still text."""
    with pytest.raises(InvalidExperiment, match=r"\[robot\]"):
        load_experiment('description = "' + "x" * size + '"')


def test_cli_prints_one_line_and_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from aik_pin.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(_toml(**{"dt = 5e-4": "dt = 1e-4\nstep = 2"}), encoding="utf-8")
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "step" in err[0] and "Traceback" not in err[0]

"""Tests of :mod:`aik_pin.experiment`: the shipped example files, the schema's mapping to objects,
and bad input.

Second opinions: the paper's closed forms for the start poses (eqs. 41, 47, 49) and a
hand-built ``track()`` call.
"""

from __future__ import annotations

import importlib.util
import math
import os
from pathlib import Path

import numpy as np
import pytest
from experiment_helpers import nominal_toml

from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, AikPinError, InvalidExperiment, InvalidGain, track
from aik_pin.experiment import (
    Experiment,
    build_arm,
    build_controller,
    build_trajectory,
    initial_configuration,
    load_experiment,
    result_stem,
    run_experiment,
    run_task_experiment,
    with_simulation,
)
from aik_pin.model.urdfgen import three_link_urdf
from aik_pin.trajectories import evaluate
from aik_pin.uncertainty import JacobianOffset, LinkLengths, RandomPlacements, SinusoidLinks

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# examples on a MuJoCo plant need the [mujoco] extra (CI installs it, so there they run)
NO_MUJOCO = importlib.util.find_spec("mujoco") is None and not os.environ.get("CI")
EXAMPLE_FILES = [
    pytest.param(
        p,
        marks=pytest.mark.skipif(
            NO_MUJOCO and 'engine = "mujoco"' in p.read_text(), reason="needs aik_pin[mujoco]"
        ),
    )
    for p in sorted(EXAMPLES.glob("*.toml"))
]
Q0_THREE = [math.pi, -math.pi / 2, -math.pi / 2]

BASE = """\
name = "base"
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.05
dt = 1e-3
[[controller]]
law = "tik"
Kp = 450.0
Kd = 450.0
"""


def _replace(old: str, new: str, text: str = BASE) -> str:
    if old not in text:
        raise ValueError(f"{old!r} not in the base text")
    return text.replace(old, new, 1)


@pytest.fixture(scope="module")
def eq45() -> Experiment:
    return load_experiment(EXAMPLES / "three_link_eq45.toml")


# ----------------------------------------------------------------------- shipped examples
def test_the_paper_examples_are_shipped() -> None:
    names = {p.name for p in EXAMPLES.glob("*.toml")}
    for name in (
        "three_link_eq45.toml",
        "three_link_length_step_plant.toml",
        "three_link_length_step_controller.toml",
        "anthropomorphic_eq50.toml",
        "two_link_sinusoid.toml",
        "three_link_nominal.toml",
        "ur5_circle.toml",
        "panda_circle.toml",
    ):
        assert name in names


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=lambda p: p.stem)
def test_every_example_parses_and_builds(path: Path) -> None:
    exp = load_experiment(path)
    assert exp.name == path.stem
    assert exp.description
    if exp.multi_task:  # [[task]] tables: every law's tasks bind to the arm and take a step
        runs = run_task_experiment(with_simulation(exp, duration=exp.simulation.dt))
        assert all(r.success for r in runs)
        return
    arm = build_arm(exp)
    q0 = initial_configuration(exp, arm)
    traj = build_trajectory(exp, arm, q0)
    assert traj.dim == arm.task.dim
    for spec in exp.controllers:
        build_controller(spec).bind(arm.task.dim)


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=lambda p: p.stem)
@pytest.mark.slow
def test_every_example_runs_successfully(path: Path) -> None:
    """At the file's own duration; dt = 1e-3 s (at most) keeps the suite fast."""
    exp = load_experiment(path)
    exp = with_simulation(exp, dt=max(exp.simulation.dt, 1e-3))
    if exp.multi_task:
        for run in run_task_experiment(exp):
            assert run.success, f"{path.name} {run.label}: {run.message}"
            assert run.t[-1] == pytest.approx(exp.simulation.duration, abs=1e-9)
        return
    results = run_experiment(exp)
    assert [r.label for r in results] == [c.label for c in exp.controllers]
    for r in results:
        assert r.success, f"{path.name} {r.label}: {r.message}"
        assert r.t[-1] == pytest.approx(exp.simulation.duration, abs=1e-9)
        for value in r.metrics.values():
            assert np.all(np.isfinite(value))


@pytest.mark.parametrize("name", ["ur5_circle", "panda_circle"])
def test_example_arms_track_within_a_centimetre(name: str) -> None:
    """The documented claim of these files, at their own dt (1e-3 s)."""
    exp = load_experiment(EXAMPLES / f"{name}.toml")
    assert exp.simulation.dt == 1e-3
    for r in run_experiment(exp):
        assert float(np.max(r.metrics["max_abs"])) < 0.01, r.label


def test_eq45_maps_to_table_1(eq45: Experiment) -> None:
    assert [c.law for c in eq45.controllers] == ["tik", "sosmik", "csosm-aik"]
    expected = [
        (TIK, {"Kp": 450.0, "Kd": 450.0}),
        (SOSMIK, {"Kp": 450.0, "Kd": 250.0, "Ki": 300.0, "K1": 150.0, "Kr": 600.0}),
        (CSOSMAIK, {"Kp": 450.0, "Kd": 200.0, "Ki": 400.0, "K1": 150.0}),
    ]
    for spec, (cls, gains) in zip(eq45.controllers, expected, strict=True):
        controller = build_controller(spec)
        assert type(controller) is cls
        assert controller.options()["gains"] == gains
        assert controller.options().get("form", "proof") == "proof"
    assert len(eq45.uncertainty) == 1
    offset = eq45.uncertainty[0]
    assert isinstance(offset, JacobianOffset)
    assert (offset.builtin, offset.at, offset.target) == ("paper-eq45", 2.0, "controller")
    assert (eq45.simulation.duration, eq45.simulation.dt) == (4.0, 5e-4)
    assert eq45.simulation.integrator == "rk4"
    assert eq45.simulation.q0 == pytest.approx(Q0_THREE, abs=1e-15)
    arm = build_arm(eq45)
    assert (arm.frame, arm.task.name, arm.nq) == ("ee", "planar", 3)
    # eq. (41) at q0 = (pi, -pi/2, -pi/2) with 0.5 m links: p = (0, 0.5), phi = 0 = p_d(0).
    assert arm.task_pose(np.array(Q0_THREE)) == pytest.approx([0.0, 0.5, 0.0], abs=1e-12)
    x_d0, _, _ = evaluate(build_trajectory(eq45, arm), 0.0)
    assert x_d0 == pytest.approx([0.0, 0.5, 0.0], abs=1e-12)


@pytest.mark.parametrize("target", ["plant", "controller"])
def test_length_step_examples(target: str) -> None:
    exp = load_experiment(EXAMPLES / f"three_link_length_step_{target}.toml")
    (step,) = exp.uncertainty
    assert isinstance(step, LinkLengths)
    assert np.array(step.lengths).tolist() == [0.75, 0.75, 0.75]
    assert (step.at, step.target) == (0.2, target)


def test_anthropomorphic_q0_is_the_inverse_kinematics_of_eq49() -> None:
    exp = load_experiment(EXAMPLES / "anthropomorphic_eq50.toml")
    assert [c.law for c in exp.controllers] == ["tik", "sosmik", "csosm-aik"]
    assert build_controller(exp.controllers[0]).options()["gains"] == {"Kp": 500.0, "Kd": 600.0}
    (offset,) = exp.uncertainty
    assert isinstance(offset, JacobianOffset)
    assert (offset.builtin, offset.at) == ("paper-eq50", 4.0)
    assert (exp.simulation.duration, exp.simulation.dt) == (8.0, 5e-4)
    q1, q2, q3 = exp.simulation.q0 or ()
    a2 = a3 = 5.0
    # eq. (47), written out here, against eq. (49) at t = 0 as printed.
    reach = a2 * math.cos(q2) + a3 * math.cos(q2 + q3)
    p = [math.cos(q1) * reach, math.sin(q1) * reach, a2 * math.sin(q2) + a3 * math.sin(q2 + q3)]
    p_d0 = [6.2621, -0.125 * math.sqrt(2.0) + 3.8342, 0.125 * math.sqrt(2.0) + 4.2041]
    assert p == pytest.approx(p_d0, abs=1e-12)
    assert q3 > 0.0  # the elbow branch nearer (pi/6, pi/6, pi/6)


def test_two_link_example() -> None:
    exp = load_experiment(EXAMPLES / "two_link_sinusoid.toml")
    assert exp.simulation.q0 == pytest.approx([0.0, math.pi / 2], abs=1e-15)
    assert (exp.simulation.duration, exp.simulation.dt) == (10.0, 5e-4)
    (links,) = exp.uncertainty
    assert isinstance(links, SinusoidLinks)
    assert tuple(links.base) == (1.2, 1.3)
    assert (links.amplitude, links.frequency, links.target) == (0.1, 1.0, "plant")
    assert {c.law for c in exp.controllers} == {"csosm-aik", "tik", "sosmik"}


def test_two_link_on_circle_example() -> None:
    from aik_pin import robots

    exp = load_experiment(EXAMPLES / "two_link_sinusoid_on_circle.toml")
    q0 = np.asarray(exp.simulation.q0)
    # the text's p(0) = (1.6, 1) m is where this start puts the tool (l1 = 1.2, l2 = 1.3 m)
    l1, l2 = 1.2, 1.3
    tool = [l1 * np.cos(q0[0]) + l2 * np.cos(q0.sum()), l1 * np.sin(q0[0]) + l2 * np.sin(q0.sum())]
    assert tool == pytest.approx([1.6, 1.0], abs=1e-12)
    assert robots.two_link().task_pose(q0) == pytest.approx([1.6, 1.0], abs=1e-12)
    assert exp.uncertainty == load_experiment(EXAMPLES / "two_link_sinusoid.toml").uncertainty


def test_ur5_example() -> None:
    exp = load_experiment(EXAMPLES / "ur5_circle.toml")
    assert [c.law for c in exp.controllers] == ["tik", "sosmik", "csosm-aik", "clik"]
    assert isinstance(build_controller(exp.controllers[3]), CLIK)
    (noise,) = exp.uncertainty
    assert isinstance(noise, RandomPlacements)
    assert (noise.seed, noise.std_translation, noise.std_rotation) == (1, 0.005, 0.01)
    arm = build_arm(exp)
    assert (arm.frame, arm.task.name) == ("tool0", "position")


# ----------------------------------------------------------------------- circle-relative
def _circle_relative(robot: str, extra: str = "") -> str:
    return f"""
[robot]
{robot}
[trajectory]
type = "circle-relative"
radius = 0.1
period = 2.0
{extra}
[simulation]
duration = 0.01
dt = 1e-3
[[controller]]
law = "clik"
K = 10.0
"""


@pytest.mark.parametrize("normal", [[0.0, 0.0, 1.0], [1.0, 1.0, 0.0], [0.3, -0.2, 0.9]])
def test_circle_relative_starts_at_the_start_pose(normal: list[float]) -> None:
    text = _circle_relative('example = "ur5"\ntask = "position"', f"normal = {normal}")
    text = text.replace("duration", "q0 = [0.0, -1.2, 1.6, -1.9, -1.57, 0.0]\nduration")
    exp = load_experiment(text)
    arm = build_arm(exp)
    q0 = initial_configuration(exp, arm)
    traj = build_trajectory(exp, arm, q0)
    p0 = np.asarray(arm.placement(q0).translation)
    n = np.array(normal) / np.linalg.norm(normal)
    t = np.linspace(0.0, 2.0, 41)
    x, xd, _ = traj.sample(t)
    assert x[0] == pytest.approx(p0, abs=1e-12)
    assert (x - p0) @ n == pytest.approx(np.zeros(t.size), abs=1e-12)  # in the plane
    center = x[:-1].mean(axis=0)  # 40 equally spaced samples over one period
    assert np.linalg.norm(x - center, axis=1) == pytest.approx(np.full(t.size, 0.1), abs=1e-12)
    assert np.linalg.norm(xd, axis=1) == pytest.approx(np.full(t.size, 2 * math.pi * 0.1 / 2.0))
    # counter-clockwise about the normal: (x - c) x xdot points along n
    assert np.cross(x[0] - center, xd[0]) @ n > 0.0


def test_circle_relative_pose_task_holds_the_start_orientation() -> None:
    text = _circle_relative('example = "ur5"\ntask = "pose"')
    exp = load_experiment(text)
    arm = build_arm(exp)
    q0 = arm.neutral()
    x, xd, xdd = build_trajectory(exp, arm, q0).sample(np.linspace(0, 2, 9))
    assert x.shape == (9, 6)
    x_e = arm.task_pose(q0)
    assert arm.task.error(x[0], x_e) == pytest.approx(np.zeros(6), abs=1e-12)
    assert np.ptp(x[:, 3:], axis=0) == pytest.approx(np.zeros(3), abs=1e-12)
    assert xd[:, 3:] == pytest.approx(np.zeros((9, 3)), abs=1e-15)


def test_planar_circle_orientation_defaults_to_the_start_angle() -> None:
    q0 = "q0 = [0.3, 0.4, 0.5]\n"
    exp = load_experiment(
        _circle_relative('builtin = "three-link"').replace("duration", q0 + "duration")
    )
    arm = build_arm(exp)
    x, _, _ = build_trajectory(exp, arm).sample(np.linspace(0, 1, 5))
    assert x[:, 2] == pytest.approx(np.full(5, 1.2), abs=1e-12)  # phi = q1 + q2 + q3
    assert x[0, :2] == pytest.approx(arm.task_pose(np.array([0.3, 0.4, 0.5]))[:2], abs=1e-12)
    profile = "orientation = { amplitude = 0.5, frequency = 0.25 }"
    exp = load_experiment(
        _circle_relative('builtin = "three-link"', profile).replace("duration", q0 + "duration")
    )
    x, _, _ = build_trajectory(exp, arm).sample(np.array([1.0]))
    assert x[0, 2] == pytest.approx(1.2 + 0.5 * math.sin(2 * math.pi * 0.25), abs=1e-12)


def test_absolute_circle_on_the_two_link_arm() -> None:
    text = _replace(
        'builtin = "paper-three-link"',
        'type = "circle"\ncenter = [1.0, 1.0]\nradius = 0.6\nperiod = 10.0',
        _replace('builtin = "three-link"', 'builtin = "two-link"'),
    ).replace("q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]", "")
    exp = load_experiment(text)
    arm = build_arm(exp)
    x, _, _ = build_trajectory(exp, arm).sample(np.array([0.0, 2.5]))
    np.testing.assert_allclose(x, [[1.6, 1.0], [1.0, 1.6]], atol=1e-12)


# ----------------------------------------------------------------------- mapping details
def test_build_controller_options() -> None:
    c = build_controller(
        {
            "law": "csosm-aik",
            "Kp": [1.0, 2.0, 3.0],
            "Kd": 2,
            "Ki": 3.0,
            "K1": 4.0,
            "form": "printed",
            "adaptive_gain": "eq40",
            "posture_gain": 5.0,
            "damping": {"threshold": 0.1, "max_damping": 0.2},
        }
    )
    assert isinstance(c, CSOSMAIK)
    opts = c.options()
    assert opts["gains"]["Kp"] == [1.0, 2.0, 3.0]
    assert (opts["form"], opts["adaptive_gain"], opts["posture_gain"]) == ("printed", "eq40", 5.0)
    assert opts["damping"] == {"threshold": 0.1, "max_damping": 0.2}


def test_builtin_parameters_and_overrides() -> None:
    text = _replace('builtin = "three-link"', 'builtin = "three-link"\nlengths = [0.5, 0.75, 1.0]')
    arm = build_arm(load_experiment(text))
    # eq. (41) at q = 0: the arm is stretched along x.
    assert arm.task_pose(np.zeros(3)) == pytest.approx([2.25, 0.0, 0.0], abs=1e-12)
    text = _replace('builtin = "three-link"', 'builtin = "three-link"\ntask = "planar-position"')
    text = text.replace(
        'builtin = "paper-three-link"',
        'type = "circle"\ncenter = [0.25, 0.5]\nradius = 0.25\nperiod = 2.0',
    )
    arm = build_arm(load_experiment(text))
    assert (arm.task.name, arm.task.dim) == ("planar-position", 2)


def test_urdf_path_is_relative_to_the_file(tmp_path: Path) -> None:
    (tmp_path / "arm.urdf").write_text(three_link_urdf((0.5, 0.5, 0.5)))
    text = _replace('builtin = "three-link"', 'urdf = "arm.urdf"\nframe = "ee"\ntask = "planar"')
    (tmp_path / "exp.toml").write_text(text)
    exp = load_experiment(tmp_path / "exp.toml")
    assert exp.source == tmp_path / "exp.toml"
    arm = build_arm(exp)
    assert arm.task_pose(np.array(Q0_THREE)) == pytest.approx([0.0, 0.5, 0.0], abs=1e-12)


def test_run_matches_a_hand_built_track_call() -> None:
    exp = load_experiment(BASE)
    calls: list[str] = []
    (result,) = run_experiment(exp, progress=calls.append)
    assert len(calls) == 1 and "tik" in calls[0]
    arm = build_arm(exp)
    direct = track(
        arm,
        build_trajectory(exp, arm),
        TIK(450.0, 450.0),
        q0=Q0_THREE,
        duration=0.05,
        dt=1e-3,
    )
    np.testing.assert_array_equal(result.q, direct.q)
    np.testing.assert_array_equal(result.error, direct.error)
    assert result.label == "tik"


def test_with_simulation_does_not_touch_the_original() -> None:
    exp = load_experiment(BASE)
    short = with_simulation(exp, duration=0.01)
    assert (exp.simulation.duration, short.simulation.duration) == (0.05, 0.01)
    with pytest.raises(InvalidExperiment, match="warp"):
        with_simulation(exp, warp=2.0)


def test_labels_and_file_stems() -> None:
    text = BASE + '[[controller]]\nlaw = "tik"\nlabel = "tik fast/1"\nKp = 900.0\nKd = 60.0\n'
    exp = load_experiment(text)
    assert [c.label for c in exp.controllers] == ["tik", "tik fast/1"]
    assert result_stem(exp, "tik fast/1") == "base_tik-fast-1"
    with pytest.raises(InvalidExperiment, match="label 'tik'"):
        load_experiment(BASE + '[[controller]]\nlaw = "tik"\nKp = 1.0\nKd = 1.0\n')


# ----------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("old", "new", "table"),
    [
        ('name = "base"', 'name = "base"\ncolour = "red"', "top level"),
        ('builtin = "three-link"', 'builtin = "three-link"\nmass = 1.0', "[robot]"),
        ('builtin = "paper-three-link"', 'builtin = "paper-three-link"\nspeed = 2', "[trajectory]"),
        ("dt = 1e-3", "dt = 1e-3\nsteps = 10", "[simulation]"),
        ("Kd = 450.0", "Kd = 450.0\nKr = 3.0", "[[controller]] #1 (tik)"),
        ("Kd = 450.0", "Kd = 450.0\ndamping = { limit = 1.0 }", "[[controller]] #1 (tik) damping"),
    ],
)
def test_unknown_keys_are_named_with_their_table(old: str, new: str, table: str) -> None:
    with pytest.raises(InvalidExperiment) as info:
        load_experiment(_replace(old, new))
    message = str(info.value)
    assert message.startswith(table) and "unknown key" in message
    assert "allowed keys" in message
    key = new.split("\n")[1].split("=")[0].strip()
    if "{" in new:
        key = "limit"
    assert repr(key) in message


def test_unknown_key_in_trajectory_orientation_and_uncertainty() -> None:
    text = _circle_relative('builtin = "three-link"', "orientation = { amp = 1.0 }")
    with pytest.raises(InvalidExperiment, match=r"orientation: unknown key 'amp'"):
        load_experiment(text)
    text = BASE + '[[uncertainty]]\nkind = "link-scale"\nfactor = 1.1\nwhen = 1.0\n'
    with pytest.raises(InvalidExperiment, match=r"\[\[uncertainty\]\] #1.*'when'"):
        load_experiment(text)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("dt = 1e-3", 'dt = "fast"', "dt"),
        ("duration = 0.05", "duration = true", "duration"),
        ("q0 = [3.141592653589793,", 'q0 = ["pi",', "q0[0]"),
        ("Kp = 450.0", 'Kp = "big"', "Kp"),
        ('builtin = "three-link"', "builtin = 3", "builtin"),
        ('name = "base"', "name = 7", "name"),
        ("dt = 1e-3", "dt = -1e-3", "dt"),
        ('builtin = "paper-three-link"', "builtin = []", "builtin"),
    ],
)
def test_wrong_types_name_the_key(old: str, new: str, key: str) -> None:
    with pytest.raises(
        InvalidExperiment, match=r"\b" + key.replace("[", r"\[").replace("]", r"\]")
    ):
        load_experiment(_replace(old, new))


@pytest.mark.parametrize("table", ["robot", "trajectory", "simulation"])
def test_missing_tables(table: str) -> None:
    start = BASE.index(f"[{table}]")
    end = BASE.index("\n[", start) + 1  # the next table header
    with pytest.raises(InvalidExperiment, match=rf"missing table \[{table}\]"):
        load_experiment(BASE[:start] + BASE[end:])


def test_missing_controller_and_keys() -> None:
    with pytest.raises(InvalidExperiment, match=r"at least one \[\[controller\]\]"):
        load_experiment(BASE[: BASE.index("[[controller]]")])
    with pytest.raises(InvalidExperiment, match="missing key 'dt'"):
        load_experiment(_replace("dt = 1e-3", ""))
    with pytest.raises(InvalidExperiment, match="missing gain 'Kd'"):
        load_experiment(_replace("Kd = 450.0", ""))
    with pytest.raises(InvalidExperiment, match="unknown law 'pid'"):
        load_experiment(_replace('law = "tik"', 'law = "pid"'))


def test_robot_sources() -> None:
    with pytest.raises(InvalidExperiment, match="exactly one robot source.*builtin, example"):
        load_experiment(
            _replace('builtin = "three-link"', 'builtin = "three-link"\nexample = "ur5"')
        )
    with pytest.raises(InvalidExperiment, match="exactly one robot source.*none"):
        load_experiment(_replace('builtin = "three-link"', 'frame = "ee"'))
    with pytest.raises(InvalidExperiment, match="unknown builtin 'four-link'"):
        load_experiment(_replace('builtin = "three-link"', 'builtin = "four-link"'))
    with pytest.raises(InvalidExperiment, match="'a2' does not apply to builtin 'three-link'"):
        load_experiment(_replace('builtin = "three-link"', 'builtin = "three-link"\na2 = 1.0'))
    with pytest.raises(InvalidExperiment, match="unknown task 'orbit'"):
        load_experiment(
            _replace('builtin = "three-link"', 'builtin = "three-link"\ntask = "orbit"')
        )


def test_toml_syntax_error_has_the_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text(_replace("dt = 1e-3", "dt = = 1e-3"))
    with pytest.raises(InvalidExperiment, match=r"broken\.toml: TOML syntax error.*line 9"):
        load_experiment(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidExperiment, match="not found"):
        load_experiment(tmp_path / "nothing.toml")
    with pytest.raises(InvalidExperiment, match="not found"):
        load_experiment(str(tmp_path / "nothing.toml"))


def test_gain_errors_are_prefixed_with_the_table() -> None:
    with pytest.raises(InvalidGain, match=r"^\[\[controller\]\] #1 \(tik\): .*Kp"):
        load_experiment(_replace("Kp = 450.0", "Kp = -450.0"))
    with pytest.raises(InvalidGain, match=r"^\[\[controller\]\] #1 \(tik\): .*shape \(3,\)"):
        load_experiment(_replace("Kp = 450.0", "Kp = [450.0, 450.0]"))
    with pytest.raises(AikPinError, match="form"):
        load_experiment(
            _replace(
                'law = "tik"\nKp = 450.0\nKd = 450.0',
                'law = "sosmik"\nKp = 1\nKd = 1\nKi = 1\nK1 = 1\nKr = 0\nform = "sideways"',
            )
        )


def test_case_errors_found_when_building() -> None:
    exp = load_experiment(_replace("q0 = [3.141592653589793,", "q0 = [1.0, 3.141592653589793,"))
    with pytest.raises(InvalidExperiment, match="expected q0 of 3 numbers"):
        run_experiment(exp)
    exp = load_experiment(_replace('builtin = "paper-three-link"', 'builtin = "paper-two-link"'))
    with pytest.raises(InvalidExperiment, match="dimension 2.*needs 3"):
        run_experiment(exp)
    with pytest.raises(InvalidExperiment, match="orientation applies to the planar task only"):
        load_experiment(_circle_relative('example = "ur5"', "orientation = { amplitude = 1.0 }"))


# ------------------------------------------------ bad input in the shipped nominal example
@pytest.mark.parametrize(
    ("text", "cls", "match"),
    [
        (
            nominal_toml(**{"dt = 5e-4": "dt = 1e-4\nstep = 2"}),
            InvalidExperiment,
            r"simulation.*step",
        ),
        (
            nominal_toml(**{'builtin = "three-link"': 'builtin = "three-link"\ncolour = 1'}),
            InvalidExperiment,
            r"robot.*colour",
        ),
        (nominal_toml(**{"K = 50.0": "K = 50.0\nKq = 1.0"}), InvalidExperiment, "Kq"),
        (nominal_toml(**{"name =": "nmae ="}), InvalidExperiment, "nmae"),
        (nominal_toml(**{"dt = 5e-4": 'dt = "fast"'}), InvalidExperiment, "dt"),
        (nominal_toml(**{"duration = 4.0": "duration = [4.0]"}), InvalidExperiment, "duration"),
        (
            nominal_toml(**{'[trajectory]\nbuiltin = "paper-three-link"': ""}),
            InvalidExperiment,
            r"\[trajectory\]",
        ),
        (nominal_toml(**{'law = "clik"': 'law = "pid"'}), AikPinError, "pid"),
        (
            nominal_toml(**{'builtin = "three-link"': 'builtin = "nine-link"'}),
            AikPinError,
            "nine-link",
        ),
        (nominal_toml(**{"K = 50.0": "K = -50.0"}), InvalidGain, "K"),
        (nominal_toml(**{"K = 50.0": "K = nan"}), InvalidGain, "K"),
        (nominal_toml(**{"dt = 5e-4": "dt = 0.0"}), AikPinError, "dt"),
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

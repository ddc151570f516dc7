"""Tests of the ``[plant]`` table of experiment files (:mod:`aik_pin.experiment.plant`), and the
MuJoCo example as a user runs it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import console_script

from aik_pin.errors import InvalidExperiment, MissingExtra
from aik_pin.experiment import load_experiment
from aik_pin.experiment.plant import PlantSpec

if os.environ.get("CI"):
    import mujoco  # noqa: F401  CI installs the [mujoco] extra: these tests must run there
else:
    pytest.importorskip("mujoco")

pytestmark = pytest.mark.mujoco

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "three_link_mujoco.toml"
BASE = """\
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
Kp = 400.0
Kd = 40.0
"""


def test_without_a_plant_table_the_plant_is_kinematic():
    assert load_experiment(BASE).plant == PlantSpec()
    assert load_experiment(BASE + '[plant]\nengine = "kinematic"\n').plant == PlantSpec()


def test_mujoco_keys_are_parsed():
    plant = load_experiment(
        BASE + '[plant]\nengine = "mujoco"\njoint_controller = "pd-feedforward"\ntimestep = 5e-4\n'
        "payload = 0.5\nmass_scale = 1.2\ndamping = [0.1, 0.2, 0.3]\nfriction = 0.02\n"
        "joint_bandwidth = 80.0\n"
    ).plant
    assert plant.engine == "mujoco"
    assert dict(plant.options) == {
        "joint_controller": "pd-feedforward",
        "timestep": 5e-4,
        "payload": 0.5,
        "mass_scale": 1.2,
        "joint_damping": (0.1, 0.2, 0.3),
        "friction": 0.02,
        "joint_bandwidth": 80.0,
    }


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('engine = "bullet"', "unknown engine 'bullet'; expected one of: kinematic, mujoco"),
        ("payload = 0.5", 'the keys payload apply to engine = "mujoco" only'),
        ('engine = "mujoco"\nspeed = 2', "unknown key 'speed'; allowed keys: engine,"),
        ('engine = "mujoco"\njoint_controller = "pid"', "unknown joint_controller 'pid'"),
        ('engine = "mujoco"\ntimestep = 0.0', "expected timestep > 0"),
        ('engine = "mujoco"\npayload = -0.5', "expected payload >= 0"),
        ('engine = "mujoco"\npayload = [0.5]', "expected payload to be one number"),
        ('engine = "mujoco"\nfriction = "high"', "expected friction to be a number"),
        ('engine = "mujoco"\nmass_scale = 0', "expected mass_scale > 0"),
    ],
)
def test_bad_plant_tables_name_the_key(table, message):
    with pytest.raises(InvalidExperiment, match=r"^\[plant\]: ") as info:
        load_experiment(BASE + "[plant]\n" + table + "\n")
    assert message in str(info.value)


def test_mujoco_engine_without_the_extra_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(MissingExtra, match=r'pip install "aik_pin\[mujoco\]"'):
        load_experiment(EXAMPLE)
    assert load_experiment(BASE).plant == PlantSpec()  # the kinematic plant needs nothing


@pytest.mark.slow
def test_cli_without_the_extra_is_one_line_and_exit_2(tmp_path):
    # a Python whose `import mujoco` fails: a sitecustomize shadowing the module
    (tmp_path / "shadow").mkdir()
    (tmp_path / "shadow" / "mujoco.py").write_text("raise ImportError('no mujoco here')\n")
    (tmp_path / "examples").mkdir()
    shutil.copy(EXAMPLE, tmp_path / "examples")
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "shadow")}
    proc = subprocess.run(
        [console_script(), "run", "examples/three_link_mujoco.toml"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "aik-pin: error: the MuJoCo plant needs the mujoco package; install it with: "
        'pip install "aik_pin[mujoco]"'
    )


def test_cli_names_the_link_without_inertia(tmp_path):
    from aik_pin.model import urdfgen

    text = urdfgen.three_link_urdf((0.5, 0.5, 0.5))
    start = text.index('<link name="link2">')
    inertial = text.index("<inertial>", start)
    end = text.index("</inertial>", inertial) + len("</inertial>")
    (tmp_path / "arm.urdf").write_text(text[:inertial] + text[end:])
    experiment = BASE.replace(
        'builtin = "three-link"', 'urdf = "arm.urdf"\nframe = "ee"\ntask = "planar"'
    )
    (tmp_path / "exp.toml").write_text(experiment + '[plant]\nengine = "mujoco"\n')
    proc = subprocess.run(
        [console_script(), "run", "exp.toml"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "aik-pin: error: link 'link2' (moved by joint 'joint2') has no <inertial> with a "
        "positive mass; a dynamic plant needs the mass and inertia of every moving link"
    )

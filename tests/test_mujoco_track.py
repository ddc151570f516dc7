"""Tests of ``track(..., plant=MuJoCoPlant(...))``: the laws on a dynamic plant, end to end.

Second opinion: the kinematic plant of ``track()``; with the URDF's exact inertias and
computed torque, MuJoCo must give the same tracking.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from cli_helpers import console_script

import aik_pin
from aik_pin import TrackingResult, robots, trajectories
from aik_pin.controllers.tuning import matched_controller
from aik_pin.experiment import load_experiment, run_experiment
from aik_pin.experiment.plant import PlantSpec

if os.environ.get("CI"):
    import mujoco  # noqa: F401  CI installs the [mujoco] extra: these tests must run there
else:
    pytest.importorskip("mujoco")

from aik_pin.plants import MuJoCoPlant  # noqa: E402

pytestmark = pytest.mark.mujoco

ROOT = Path(__file__).resolve().parents[1]
LAWS = ("tik", "sosmik", "csosm-aik", "clik")
Q0 = [math.pi, -math.pi / 2, -math.pi / 2]


def _paper_circle(law: str, plant: MuJoCoPlant | None, duration: float = 4.0):
    return aik_pin.track(
        robots.three_link(),
        trajectories.preset("paper-three-link"),
        matched_controller(law, 20.0),
        q0=Q0,
        duration=duration,
        dt=1e-3,
        plant=plant,
    )


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.slow
def test_exact_inertias_and_computed_torque_match_the_kinematic_plant(law):
    kinematic = _paper_circle(law, None)
    dynamic = _paper_circle(law, MuJoCoPlant())
    assert kinematic.success and dynamic.success
    iae_k, iae_m = np.asarray(kinematic.metrics["IAE"]), np.asarray(dynamic.metrics["IAE"])
    # 5 % allowed; measured: round-off, at most 1.3e-9 relative (CLIK), any axis
    np.testing.assert_allclose(iae_m, iae_k, rtol=0.05)
    np.testing.assert_allclose(iae_m, iae_k, rtol=1e-6)
    assert dynamic.integrator == "mujoco"
    assert dynamic.plant["engine"] == "mujoco"
    assert dynamic.plant["control_period"] == 1e-3
    assert dynamic.plant["mujoco_timestep"] == pytest.approx(2.5e-4)
    assert dynamic.plant["joint_controller"]["law"] == "computed-torque"


def test_a_payload_degrades_every_law_on_the_three_link_arm():
    for law in ("tik", "csosm-aik"):
        kinematic = _paper_circle(law, None, duration=1.0)
        heavy = _paper_circle(law, MuJoCoPlant(payload=0.05), duration=1.0)
        ratio = heavy.metrics["IAE"][:2].sum() / kinematic.metrics["IAE"][:2].sum()
        assert ratio > 5.0, law  # the servo's nominal model misses most of joint 3's inertia


@pytest.mark.parametrize("name", ["ur5_circle", "panda_circle"])
@pytest.mark.slow
def test_example_arms_track_the_10_cm_circle_in_mujoco_with_every_law(name):
    exp = load_experiment(ROOT / "examples" / f"{name}.toml")
    exp = dataclasses.replace(exp, plant=PlantSpec("mujoco"))
    assert {c.law for c in exp.controllers} == set(LAWS)
    for r in run_experiment(exp):
        assert r.success, f"{name} {r.label}: {r.message}"
        assert r.t[-1] == pytest.approx(exp.simulation.duration)
        assert float(np.max(r.metrics["max_abs"])) < 0.01, r.label  # as on the kinematic plant
        assert r.plant["meshes_dropped"] > 0  # their URDFs name Collada and STL meshes


@pytest.mark.slow
def test_results_with_a_plant_are_ordinary_results(tmp_path):
    from aik_pin import plotting, viewer

    result = _paper_circle("csosm-aik", MuJoCoPlant("pd-feedforward", payload=0.05), 0.3)
    npz, _ = result.save(tmp_path / "run")
    loaded = TrackingResult.load(tmp_path / "run")
    assert loaded.plant == result.plant
    assert loaded.plant["uncertainty"]["payload"] == 0.05
    np.testing.assert_array_equal(loaded.error, result.error)
    paths = plotting.experiment_figures([result, loaded], "mj", tmp_path, "MuJoCo")
    assert all(p.stat().st_size > 0 for p in paths)
    page = tmp_path / "page.html"
    args = SimpleNamespace(file=None, result=[str(npz)], html=str(page), port=None, no_serve=True)
    assert viewer.view_command(args) == 0
    assert "meshcat" in page.read_text()


def test_rk4_is_refused_with_a_plant():
    with pytest.raises(aik_pin.InvalidInput, match="integrates itself"):
        aik_pin.track(
            robots.three_link(),
            trajectories.preset("paper-three-link"),
            matched_controller("tik", 20.0),
            q0=Q0,
            duration=0.01,
            dt=1e-3,
            integrator="rk4",
            plant=MuJoCoPlant(),
        )
    text = (ROOT / "examples" / "three_link_mujoco.toml").read_text()
    text = text.replace("dt = 1e-3 ", 'dt = 1e-3\nintegrator = "rk4" ', 1)
    with pytest.raises(aik_pin.InvalidExperiment, match='engine = "mujoco" integrates itself'):
        load_experiment(text)


@pytest.mark.slow
def test_readme_command_runs_the_mujoco_example(tmp_path):
    (tmp_path / "examples").mkdir()
    shutil.copy(ROOT / "examples" / "three_link_mujoco.toml", tmp_path / "examples")
    proc = subprocess.run(
        [console_script(), "run", "examples/three_link_mujoco.toml", "--out", "out"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    for law in LAWS:
        assert f"{law} " in proc.stdout
        saved = TrackingResult.load(tmp_path / "out" / f"three_link_mujoco_{law}")
        assert saved.success and saved.plant["engine"] == "mujoco"


@pytest.mark.slow
def test_online_loop_with_mujoco_prints_the_error_as_it_goes():
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "online_loop.py"),
            "--mujoco",
            "--payload",
            "0.5",
            "--duration",
            "0.5",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len([line for line in lines if line.startswith("t = ")]) == 6  # every 100 ticks
    assert "MuJoCo: 4 steps of 0.25 ms per tick, computed-torque, payload 0.5 kg" in lines[-1]
    last = float(lines[-1].rsplit("=", 1)[1].split()[0])
    assert 0.0 <= last < 5.0  # [mm]

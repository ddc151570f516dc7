"""Tests of trajectory axes and units: one that does not fit the task is refused at
``track()``, at ``Tracker()`` and from an experiment file (exit 2), naming both."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import aik_pin
from aik_pin import CLIK, Tracker, robots, track
from aik_pin import trajectories as tr
from aik_pin.errors import InvalidExperiment, InvalidInput
from aik_pin.experiment import build_arm, build_trajectory, load_experiment, run_experiment

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("aik-pin")
UR5_Q0 = [0.0, -1.2, 1.6, -1.9, -1.57, 0.0]
MISMATCH = """\
name = "mismatch"
[robot]
example = "ur5"
[trajectory]
builtin = "paper-three-link"
[simulation]
duration = 0.1
dt = 1e-3
[[controller]]
law = "clik"
K = 20.0
"""
BOTH = (
    r"\(x \[m\], y \[m\], phi \[rad\]\) are not the axes of the task 'position' "
    r"\(x \[m\], y \[m\], z \[m\]\)"
)


class Undeclared:
    """A user's trajectory with a dimension and nothing else."""

    dim = 3

    def sample(self, t: np.ndarray) -> tr.Samples:
        x = np.zeros((np.size(t), 3)) + [0.3, 0.1, 0.4]
        return x, np.zeros_like(x), np.zeros_like(x)


@pytest.fixture(scope="module")
def ur5(ur5_position: aik_pin.Arm) -> aik_pin.Arm:
    """The session UR5 of conftest (position task)."""
    return ur5_position


@pytest.mark.parametrize("name", list(tr.PRESETS))
def test_every_preset_declares_every_axis(name: str) -> None:
    axes, units = tr.declared_axes(tr.preset(name))
    assert None not in axes and None not in units
    assert len(axes) == tr.preset(name).dim


def test_presets_fit_their_paper_arms() -> None:
    robots.three_link().task.check_trajectory(tr.preset("paper-three-link"))
    robots.anthropomorphic().task.check_trajectory(tr.preset("paper-anthropomorphic"))
    robots.two_link().task.check_trajectory(tr.preset("paper-two-link"))


def test_track_refuses_an_angle_tracked_as_a_position(ur5: aik_pin.Arm) -> None:
    with pytest.raises(InvalidInput, match=BOTH + r": coordinate 3 is phi \[rad\]"):
        track(ur5, tr.preset("paper-three-link"), CLIK(K=20.0), q0=UR5_Q0, duration=0.1, dt=1e-3)


def test_tracker_refuses_it_at_construction(ur5: aik_pin.Arm) -> None:
    with pytest.raises(InvalidInput, match=BOTH):
        Tracker(ur5, tr.preset("paper-three-link"), CLIK(K=20.0))


def test_a_3d_circle_is_not_a_planar_pose() -> None:
    circle = tr.Circle(center=(0.5, 0.5, 0.0), radius=0.1, period=2.0, u=(1, 0, 0), v=(0, 1, 0))
    with pytest.raises(InvalidInput, match=r"coordinate 3 is z \[m\] where the task has phi"):
        Tracker(robots.three_link(), circle, CLIK(K=20.0))


def test_stacked_parts_declare_their_own_axes() -> None:
    arm = robots.three_link()
    circle = tr.Circle(center=(0.25, 0.5), radius=0.25, period=2.0)
    assert tr.Stacked((circle, tr.Sinusoid(axis="phi", unit="rad"))).axes == ("x", "y", "phi")
    Tracker(arm, tr.Stacked((circle, tr.Sinusoid())), CLIK(K=20.0))  # phi undeclared: accepted
    with pytest.raises(InvalidInput, match=r"\(x \[m\], y \[m\], z \[m\]\)"):
        Tracker(arm, tr.Stacked((circle, tr.Sinusoid(axis="z", unit="m"))), CLIK(K=20.0))
    with pytest.raises(InvalidInput, match=r"\(x \[m\], y \[m\], phi \[deg\]\)"):
        Tracker(arm, tr.Stacked((circle, tr.Sinusoid(axis="phi", unit="deg"))), CLIK(K=20.0))


def test_a_trajectory_without_axes_is_accepted_by_dimension(ur5: aik_pin.Arm) -> None:
    result = track(ur5, Undeclared(), CLIK(K=5.0), q0=UR5_Q0, duration=0.01, dt=1e-3)
    assert result.steps == 11
    bad = Undeclared()
    bad.axes = ("x", "y")  # type: ignore[attr-defined]
    with pytest.raises(InvalidInput, match=r"trajectory axes as 3 names"):
        Tracker(ur5, bad, CLIK(K=5.0))


def test_experiment_trajectories_declare_the_task_axes(tmp_path: Path) -> None:
    for name in ("three_link_eq45.toml", "ur5_circle.toml", "anthropomorphic_eq50.toml"):
        exp = load_experiment(ROOT / "examples" / name)
        arm = build_arm(exp)
        traj = build_trajectory(exp, arm)
        assert tr.declared_axes(traj) == (arm.task.axes, arm.task.units)
    (tmp_path / "m.toml").write_text(MISMATCH)
    exp = load_experiment(tmp_path / "m.toml")
    with pytest.raises(InvalidExperiment, match=r"preset 'paper-three-link' .*" + BOTH):
        run_experiment(exp)


@pytest.mark.slow
def test_the_cli_exits_2_naming_both(tmp_path: Path) -> None:
    assert ROOT not in tmp_path.parents
    (tmp_path / "m.toml").write_text(MISMATCH)
    proc = subprocess.run(
        [str(SCRIPT), "run", "m.toml", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    (line,) = proc.stderr.splitlines()
    assert line.startswith("aik-pin: error: [trajectory]: preset 'paper-three-link'")
    assert "phi [rad]" in line and "z [m]" in line
    assert proc.stdout == ""

"""Tests of targets beyond the arm's reach: every result reports the fraction of samples beyond
reach, and ``aik-pin run`` exits 3 on it, even with ``--quiet`` (which hides the warning)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import aik_pin
from conftest import THREE_LINK_Q0

from aik_pin import CLIK, robots, track, trajectories
from aik_pin.cli import run_failed
from aik_pin.controllers import TIK

ROOT = Path(__file__).resolve().parents[1]

#: A 2 m circle through the two-link arm's start (reach 2.5 m): 209 of 301 samples beyond.
FAR = """\
name = "far"
[robot]
builtin = "two-link"
[trajectory]
type = "circle-relative"
radius = 2.0
period = 2.0
[simulation]
q0 = [0.3, 1.2]
duration = 0.3
dt = 1e-3
[[controller]]
law = "clik"
K = 20.0
"""
NEAR = FAR.replace("radius = 2.0", "radius = 0.05")


@pytest.fixture
def user(tmp_path: Path) -> Path:
    assert ROOT not in tmp_path.parents
    (tmp_path / "far.toml").write_text(FAR)
    (tmp_path / "near.toml").write_text(NEAR)
    return tmp_path


def test_track_reports_the_fraction_beyond_reach() -> None:
    arm = robots.two_link()
    q0 = np.array([0.3, 1.2])
    x0 = arm.task_pose(q0)
    far = trajectories.Circle(center=(x0[0] - 2.0, x0[1]), radius=2.0, period=2.0)
    with pytest.warns(RuntimeWarning, match="beyond the arm's reach"):
        result = track(arm, far, CLIK(K=20.0), q0=q0, duration=0.3, dt=1e-3)
    assert result.success  # the loop itself did not diverge ...
    fraction = float(result.metrics["unreachable"])
    assert fraction == pytest.approx(209 / 301)  # ... but most of the target is out of reach
    assert fraction == pytest.approx(result.unreachable.mean())
    assert result.summary()["metrics"]["unreachable"] == pytest.approx(fraction)
    assert result.summary()["metric_units"]["unreachable"] == "fraction"
    assert run_failed([result])
    near = trajectories.Circle(center=(x0[0] - 0.05, x0[1]), radius=0.05, period=2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ok = track(arm, near, CLIK(K=20.0), q0=q0, duration=0.3, dt=1e-3)
    assert ok.success and float(ok.metrics["unreachable"]) == 0.0 and not run_failed([ok])


@pytest.mark.parametrize("quiet", [False, True], ids=["verbose", "quiet"])
@pytest.mark.slow
def test_run_exits_3_with_the_fraction_in_the_table(user: Path, quiet: bool) -> None:
    proc = aik_pin("run", "far.toml", *(["--quiet"] if quiet else []), cwd=user)
    assert proc.returncode == 3, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[1].split()[-2:] == ["unreachable", "limits"]
    row = lines[4].split()
    assert row[:3] == ["clik", "clik", "yes"]
    assert float(row[-2]) == pytest.approx(100 * 209 / 301, abs=0.1)  # [%]
    assert "clik: unreachable: 209 of 301 desired samples lie beyond the arm's reach" in proc.stdout


@pytest.mark.slow
def test_run_json_reports_the_fraction_and_exits_3(user: Path) -> None:
    proc = aik_pin("run", "far.toml", "--json", "--quiet", cwd=user)
    assert proc.returncode == 3, proc.stderr
    record = json.loads(proc.stdout)
    assert record["reached"] is False
    (clik,) = record["controllers"]
    assert clik["metrics"]["unreachable"] == pytest.approx(209 / 301)
    assert clik["metric_units"]["unreachable"] == "fraction"


def test_run_within_reach_exits_0(user: Path) -> None:
    proc = aik_pin("run", "near.toml", "--json", "--quiet", cwd=user)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert record["reached"] is True and record["success"] is True
    assert record["controllers"][0]["metrics"]["unreachable"] == 0.0


def test_help_states_exit_3_for_a_target_out_of_reach(user: Path) -> None:
    text = aik_pin("run", "--help", cwd=user).stdout
    assert "3  a run failed (success = false) or its target left the arm's reach" in text


def test_an_out_of_reach_track_says_unreachable() -> None:
    """``track()`` itself, on a circle wholly out of reach from t = 0."""
    arm = robots.two_link()  # reach 2.5 m
    far = trajectories.Circle(center=(5.0, 0.0), radius=0.2, period=2.0)
    with pytest.warns(RuntimeWarning, match="beyond the arm's reach"):
        r = track(arm, far, TIK(Kp=100.0, Kd=20.0), q0=[0.3, 1.2], duration=0.2, dt=1e-3)
    assert not r.success
    assert r.message.startswith("unreachable: 201 of 201 desired samples lie beyond")
    # a run that stops for another reason, with every sample in reach, says why it stopped
    near = trajectories.preset("paper-three-link")
    r = track(
        robots.three_link(), near, TIK(Kp=100.0, Kd=20.0), q0=THREE_LINK_Q0, duration=0.2, dt=1e-3,
        max_error=1e-9,
    )  # fmt: skip
    assert not r.success and r.message.startswith("diverged at t = ")

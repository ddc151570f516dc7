"""Tests of the viewer's joint-limit markers: a joint gets a red sphere while it sits at a bound."""

from __future__ import annotations

import base64
import math
import re
from pathlib import Path

import numpy as np
import pytest

import aik_pin
from aik_pin import TIK, robots, trajectories, viewer
from aik_pin.model import urdfgen


def scene_bytes(page: Path) -> bytes:
    """Every meshcat command the offline page replays (base64 msgpack strings), joined."""
    blobs = re.findall(r'"([A-Za-z0-9+/=]{64,})"', page.read_text())
    return b"".join(base64.b64decode(b) for b in blobs)


@pytest.mark.slow
def test_a_joint_held_at_its_bound_gets_a_marker(tmp_path: Path) -> None:
    # the paper's three-link arm with joint limits of +-pi: its q0 puts joint 1 on pi
    limited = urdfgen._planar_urdf("three_link_limited", [0.5, 0.5, 0.5], limited=True)
    arm = aik_pin.load_arm(limited, "ee", "planar", name="three-link")
    q0 = [math.pi, -math.pi / 2, -math.pi / 2]
    circle = trajectories.preset("paper-three-link")
    held = aik_pin.track(arm, circle, TIK(Kp=400, Kd=40), q0=q0, duration=0.3, dt=1e-3)
    assert held.at_bound is not None
    at = held.at_bound.any(axis=0)
    assert at[0] and not at[1:].any()
    scene = scene_bytes(viewer.to_html(held, tmp_path / "held.html", arm))
    assert f"aik/limits/tik/{arm.model.names[1]}".encode() in scene
    for joint in (2, 3):
        assert f"aik/limits/tik/{arm.model.names[joint]}".encode() not in scene


@pytest.mark.slow
def test_an_arm_away_from_its_bounds_has_no_marker(tmp_path: Path) -> None:
    arm = robots.example("ur5")
    q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    x0 = arm.task_pose(q0)
    circle = trajectories.Circle(
        center=(x0[0] - 0.05, x0[1], x0[2]), radius=0.05, period=2.0, u=(1, 0, 0), v=(0, 0, 1)
    )
    free = aik_pin.track(arm, circle, TIK.matched(20.0), q0=q0, duration=0.3, dt=1e-3)
    assert free.within_limits and not np.any(free.at_bound)
    scene = scene_bytes(viewer.to_html(free, tmp_path / "free.html", arm))
    assert b"aik/markers/tik" in scene and b"aik/limits/" not in scene

"""Tests of the obstacles in the meshcat playback (:mod:`aik_pin.viewer.obstacles`): drawn in
the offline page, red while a link is near contact, moving ones along their trajectory; the
browser test reads the page's own three.js scene graph in headless Chromium."""

from __future__ import annotations

import base64
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import aik_pin
from aik_pin import trajectories, viewer
from aik_pin.collision import Line
from aik_pin.errors import InvalidInput
from aik_pin.viewer import obstacles as drawn

Q0 = np.array([2.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # examples/panda_obstacle.toml
RATE = 20.0


def scene_bytes(page: Path) -> bytes:
    """Every meshcat command the offline page replays (base64 msgpack strings), joined."""
    blobs = re.findall(r'"([A-Za-z0-9+/=]{64,})"', page.read_text())
    return b"".join(base64.b64decode(b) for b in blobs)


@pytest.fixture(scope="module")
def panda() -> aik_pin.Arm:
    return aik_pin.robots.example("panda_collision")


@pytest.fixture(scope="module")
def box_run(panda):
    """The circle of examples/panda_obstacle.toml run into its box (no avoidance)."""
    x0 = panda.task_pose(Q0)
    u = np.array([1.0, 0.0, 0.0])
    circle = trajectories.Circle(tuple(x0 - 0.15 * u), 0.15, 3.0, tuple(u), (0.0, 1.0, 0.0))
    box = aik_pin.Obstacle("box", [0.2, 0.1, 0.12], position=[-0.4393, 0.2728, 0.4869], name="box")
    run = aik_pin.track(panda, circle, aik_pin.TIK(Kp=400.0, Kd=40.0), q0=Q0, duration=1.5, dt=1e-3)
    return run, box


@pytest.fixture(scope="module")
def box_page(panda, box_run, tmp_path_factory: pytest.TempPathFactory) -> Path:
    run, box = box_run
    out = tmp_path_factory.mktemp("obstacles") / "box.html"
    sphere = aik_pin.Obstacle(
        "sphere", 0.03, trajectory=Line([0.3, -0.5, 0.3], [0.3, 0.5, 0.3], 1.0), name="ball"
    )
    return viewer.to_html(run, out, panda, rate=RATE, obstacles=[box, sphere])


def test_the_nearest_pair_is_near_only_while_the_hand_is_at_the_box(panda, box_run):
    run, box = box_run
    frames = np.arange(0, run.t.size, 50)
    pairs = drawn.closest(panda, [box], run.q[frames], run.t[frames], 0.07)
    near = pairs.distance < drawn.NEAR
    assert not near[0] and near.any() and pairs.distance.min() < -0.01
    assert np.all(pairs.obstacle[near] == 0)
    # the witness points are a distance apart: |d| between the arm's and the box's
    gap = np.linalg.norm(pairs.point_a[near] - pairs.point_b[near], axis=1)
    np.testing.assert_allclose(gap, np.abs(pairs.distance[near]), atol=1e-6)


def test_the_page_holds_the_obstacles_and_the_contact_rod(box_page):
    scene = scene_bytes(box_page)
    for path in ("aik/obstacles/box/shape/0", "aik/obstacles/box/near/0", "aik/contacts/tik"):
        assert path.encode() in scene
    assert b"aik/obstacles/ball/shape/0" in scene


def test_bad_obstacles_are_refused(panda, box_run):
    run, box = box_run
    with pytest.raises(InvalidInput, match="aik_pin.Obstacle"):
        viewer.play(run, panda, obstacles=["box"])  # type: ignore[list-item]
    with pytest.raises(InvalidInput, match="distinct names"):
        viewer.play(run, panda, obstacles=[box, box])
    with pytest.raises(InvalidInput, match="near-contact distance"):
        viewer.play(run, panda, obstacles=[box], near=float("nan"))


_NODES_JS = """() => {
  viewer.scene.updateMatrixWorld(true);
  const aik = viewer.scene_tree.find(['meshcat', 'aik']);
  const toAik = aik.object.matrixWorld.clone().invert();
  const world = path => toAik.clone().multiply(viewer.scene_tree.find(path).object.matrixWorld)
    .toArray();
  return {
    near: world(['meshcat', 'aik', 'obstacles', 'box', 'near']),
    box: world(['meshcat', 'aik', 'obstacles', 'box']),
    ball: world(['meshcat', 'aik', 'obstacles', 'ball']),
    rod: world(['meshcat', 'aik', 'contacts', 'tik']),
  };
}"""


@pytest.mark.browser
@pytest.mark.slow
def test_browser_shows_the_box_red_only_at_contact_and_moves_the_ball(box_page, box_run):
    if shutil.which("chromium") is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing; .ci/run installs it")
        pytest.skip("chromium not installed (apt-get install chromium)")
    from aik_pin.viewer import browser

    run, box = box_run
    panda = aik_pin.robots.example("panda_collision")
    frames = np.arange(0, int(1.5 * RATE) + 1)
    pairs = drawn.closest(
        panda, [box], run.q[np.rint(frames / RATE / run.dt).astype(int)], frames / RATE, 0.07
    )
    inside = int(np.argmin(pairs.distance))
    assert pairs.distance[inside] < drawn.NEAR and pairs.distance[0] > drawn.NEAR
    with browser.open_page(box_page, width=600, height=400) as page:
        seen = {}
        for frame in (0, inside):
            browser.seek(page, frame / RATE)
            seen[frame] = {
                k: np.array(v).reshape(4, 4).T for k, v in page.evaluate(_NODES_JS).items()
            }
    scale = {f: np.linalg.norm(s["near"][:3, 0]) for f, s in seen.items()}
    assert scale[0] < 1e-3 and abs(scale[inside] - 1.0) < 1e-6
    rod = {f: np.linalg.norm(s["rod"][:3, 1]) for f, s in seen.items()}  # its length, along y
    assert rod[0] < 1e-3
    np.testing.assert_allclose(rod[inside], abs(pairs.distance[inside]), atol=1e-4)
    np.testing.assert_allclose(seen[inside]["box"][:3, 3], box.position, atol=1e-9)
    for frame, s in seen.items():  # the ball on its line: y from -0.5 to 0.5 m in 1 s
        y = -0.5 + min(frame / RATE, 1.0)
        np.testing.assert_allclose(s["ball"][:3, 3], [0.3, y, 0.3], atol=1e-6)


def test_the_distance_figure_draws_each_run_and_the_margin(tmp_path: Path):
    """plotting.distance_figure on a point mass pushed into a wall: its line is the run's
    collision distance in mm, the margin a horizontal line."""
    pytest.importorskip("matplotlib")
    from aik_pin import plotting
    from aik_pin.limits import CollisionLimit

    point = """<robot name="point">
  <link name="world"/>
  <link name="a">{inertial}</link>
  <link name="ball">{inertial}
    <collision><geometry><sphere radius="0.05"/></geometry></collision></link>
  <joint name="x" type="prismatic"><parent link="world"/><child link="a"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="10"/></joint>
  <joint name="y" type="prismatic"><parent link="a"/><child link="ball"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="10"/></joint>
</robot>"""
    inertial = (
        '<inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    arm = aik_pin.load_arm(point.format(inertial=inertial), "ball")
    wall = aik_pin.Obstacle("box", [0.1, 1.0, 1.0], [0.3, 0.0, 0.0], name="wall")
    task = aik_pin.FrameTask("ball", "position", position=[0.4, 0.0, 0.0], axes=("x", "y"))
    limit = CollisionLimit(arm, 0.02, 0.10, obstacles=[wall])
    run = aik_pin.track_tasks(
        arm,
        [task],
        aik_pin.TIK(Kp=100.0, Kd=20.0),
        limits=[limit],
        q0=[0.0, 0.0],
        duration=1.0,
        dt=1e-2,
    )
    fig = plotting.distance_figure([run], "point mass at a wall")
    (line, margin, zero) = fig.axes[0].lines
    np.testing.assert_allclose(np.asarray(line.get_xdata()), run.t)
    expected = 1e3 * run.collision_distance
    got = np.asarray(line.get_ydata(), dtype=float)
    near = np.isfinite(expected)
    assert near.any() and not near.all()  # the ball starts out of reach, ends at the wall
    np.testing.assert_allclose(got[near], expected[near])
    assert np.all(np.isnan(got[~near]))
    assert np.allclose(margin.get_ydata(), 20.0)
    assert plotting.save(fig, tmp_path / "distance.png").stat().st_size > 0
    with pytest.raises(InvalidInput, match="no collision report"):
        plotting.distance_figure([object()], "none")

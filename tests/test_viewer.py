"""Tests of the meshcat playback (:mod:`aik_pin.viewer`): scene contents, the camera, offline
HTML, the loopback server, and a real browser.

The browser tests open the exported page in headless Chromium (Debian's ``chromium``) and
read the page's own three.js scene graph and pixels; CI installs Chromium, so there they
fail rather than skip when it is missing (`.ci/run` sets `CI`; elsewhere they skip).
"""

from __future__ import annotations

import base64
import io
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import types
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import psutil
import pytest
import umsgpack

import aik_pin as ap
from aik_pin import robots, trajectories, uncertainty, viewer
from aik_pin.errors import InvalidInput
from aik_pin.viewer import scene, shapes, staging

RATE = 30.0
ONSET = 0.5  # [s] eq. (45) switched on
SEEK = 0.8  # [s] the frame the browser tests look at


@pytest.fixture(scope="module")
def three() -> list[ap.TrackingResult]:
    arm, traj = robots.three_link(), trajectories.preset("paper-three-link")
    laws = {
        "TIK": ap.TIK(Kp=450, Kd=450),
        "SOSMIK": ap.SOSMIK(Kp=450, Kd=250, Ki=300, K1=150, Kr=600),
        "CSOSM-AIK": ap.CSOSMAIK(Kp=450, Kd=200, Ki=400, K1=150),
    }
    offset = [uncertainty.JacobianOffset(builtin="paper-eq45", at=ONSET)]
    q0 = (np.pi, -np.pi / 2, -np.pi / 2)
    return [
        ap.track(arm, traj, law, q0=q0, duration=2.0, dt=2e-3, uncertainty=offset, label=name)
        for name, law in laws.items()
    ]


@pytest.fixture(scope="module")
def page_file(three: list[ap.TrackingResult], tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("viewer") / "three.html"
    return viewer.to_html(three, out, rate=RATE, focus="CSOSM-AIK")


def _commands(page: str) -> list[dict]:
    found = re.search(r"var aikCommands = \[(.*?)\];", page, re.S)
    assert found, "page has no command list"
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([^"]*)"', found[1])]


def _placements(arm: ap.Arm, q: np.ndarray) -> dict[str, np.ndarray]:
    data, gdata = arm.model.createData(), arm.visual_model.createData()
    pin.forwardKinematics(arm.model, data, q)
    pin.updateGeometryPlacements(arm.model, data, arm.visual_model, gdata)
    return {
        g.name: gdata.oMg[i].homogeneous for i, g in enumerate(arm.visual_model.geometryObjects)
    }


# ------------------------------------------------------------------ page contents (no browser)
@pytest.mark.slow
def test_page_is_self_contained(page_file: Path) -> None:
    page = page_file.read_text()
    assert "<script src" not in page and "<link" not in page
    loads = (
        r"""(?:src|href)\s*=\s*["']?https?:"""
        r"""|(?:fetch|import)\s*\(\s*["']https?:|url\(\s*["']?https?:"""
    )
    assert re.findall(loads, page) == []
    assert "MeshCat.Viewer" in page  # the viewer script itself is inlined
    assert len(page) > 1_000_000


def test_scene_has_every_part_and_the_animation_matches_kinematics(
    page_file: Path, three: list[ap.TrackingResult]
) -> None:
    cmds = _commands(page_file.read_text())
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    arm = robots.three_link()
    for slug in ("tik", "sosmik", "csosm-aik"):
        for g in arm.visual_model.geometryObjects:
            assert f"/meshcat/aik/arms/{slug}/visuals/{g.name}" in objects
        for part in ("before", "after", "onset"):
            assert f"/meshcat/aik/traces/{slug}/{part}" in objects
    assert "/meshcat/aik/desired/0" in objects
    assert cmds[-1]["type"] == "set_animation"  # loaded after every pose it animates
    clips = {a["path"]: a["clip"] for a in cmds[-1]["animations"]}
    node = "/meshcat/aik/arms/csosm-aik/visuals/link3_1"
    assert clips[node]["fps"] == RATE
    position = next(t for t in clips[node]["tracks"] if t["name"] == ".position")
    times = np.array([k["time"] for k in position["keys"]])
    np.testing.assert_array_equal(times, np.arange(61))  # 2 s at 30 frames/s
    res = three[2]
    k = 21  # frame 21 is t = 0.7 s, recorded sample 350 at dt = 2 ms
    expected = _placements(arm, res.q[round(k / RATE / res.dt)])["link3_1"][:3, 3]
    np.testing.assert_allclose(position["keys"][k]["value"], expected, atol=1e-12)


def test_frame_indices_hold_real_time(three: list[ap.TrackingResult]) -> None:
    res = three[0]
    times = np.arange(0, 2.2, 1 / RATE)
    idx = scene.frame_indices(res, times)
    np.testing.assert_allclose(res.t[idx][times <= 2.0], times[times <= 2.0], atol=res.dt / 2)
    assert idx[-1] == res.steps - 1  # held at the end
    assert scene.onset_time(res) == ONSET


def test_tube_vertices_lie_at_the_radius() -> None:
    s = np.linspace(0, 2 * np.pi, 200)
    circle = np.column_stack([0.3 * np.cos(s), 0.3 * np.sin(s), np.zeros_like(s)])
    geom = shapes.tube(circle, 0.01, sides=8)
    ring_centre = 0.3 * geom.vertices[:, :2] / np.linalg.norm(geom.vertices[:, :2], axis=1)[:, None]
    dist = np.linalg.norm(
        np.column_stack([geom.vertices[:, :2] - ring_centre, geom.vertices[:, 2]]), axis=1
    )
    np.testing.assert_allclose(dist, 0.01, rtol=1e-3)
    assert geom.faces.max() < len(geom.vertices) and len(geom.faces) == 2 * 8 * 199


def test_colours_are_distinct_per_result() -> None:
    assert shapes.assign_colors(["tik", "tik", "csosm-aik"]) == [0x1F77B4, 0xD62728, 0x2CA02C]


def test_bad_inputs_are_refused(three: list[ap.TrackingResult]) -> None:
    with pytest.raises(ap.InvalidInput):
        viewer.play([])
    with pytest.raises(ap.InvalidInput, match="nq"):
        viewer.play(three[0], arm=robots.two_link())
    with pytest.raises(ap.InvalidInput, match="rate"):
        viewer.play(three[0], rate=0.0)
    import dataclasses

    foreign = dataclasses.replace(three[0], arm="no-such-arm")
    with pytest.raises(ap.UnknownName, match="arm="):
        viewer.arm_for(foreign)
    assert viewer.arm_for(three[0]).name == "three-link"


@pytest.mark.slow
def test_view_command_writes_html_from_saved_results(
    three: list[ap.TrackingResult], tmp_path: Path
) -> None:
    npz, _ = three[2].save(tmp_path / "csosm")
    out = tmp_path / "out.html"
    args = types.SimpleNamespace(
        file=None, result=[str(npz)], html=str(out), port=None, no_serve=True
    )
    assert viewer.view_command(args) == 0
    assert "/meshcat/aik/arms/csosm-aik/visuals/ee_0" in {
        c["path"] for c in _commands(out.read_text())
    }
    with pytest.raises(InvalidInput, match="got neither"):  # aik-pin prints it, exit 2
        viewer.view_command(types.SimpleNamespace(file=None, result=[], no_serve=True))


# ------------------------------------------------------------------------------ live server
def _listening(pid: int) -> list[tuple[str, int]]:
    conns = psutil.Process(pid).net_connections(kind="inet")
    return [(c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN]


@pytest.mark.slow
def test_live_server_binds_loopback_serves_and_stops(three: list[ap.TrackingResult]) -> None:
    player = viewer.play(three[2])
    try:
        server = player.server
        assert server is not None
        pid = server.process.pid
        deadline = time.monotonic() + 10
        while len(_listening(pid)) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        listening = _listening(pid)
        assert len(listening) >= 2  # the web page and the ZeroMQ socket
        assert {ip for ip, _ in listening} == {"127.0.0.1"}
        port = int(re.search(r":(\d+)/", player.url)[1])  # type: ignore[index]
        assert ("127.0.0.1", port) in listening
        with urllib.request.urlopen(player.url, timeout=10) as reply:
            body = reply.read().decode()
        assert reply.status == 200 and "main.min.js" in body
    finally:
        player.close()
    assert server.process.poll() is not None  # reaped, not a zombie
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    listeners = psutil.net_connections(kind="inet")
    assert not [c for c in listeners if c.status == psutil.CONN_LISTEN and c.laddr.port == port]
    with socket.socket() as sock:  # a new server can take the port (TIME_WAIT allowed)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", port))
        sock.listen()


def test_server_stops_on_sigint_like_ctrl_c() -> None:
    cmd = [sys.executable, "-u", "-m", "aik_pin.viewer.loopback"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().startswith("zmq_url=tcp://127.0.0.1:")
        assert proc.stdout.readline().startswith("web_url=http://127.0.0.1:")
        proc.send_signal(2)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)


# ---------------------------------------------------------------------------------- browser
def _need_chromium() -> None:
    if shutil.which("chromium") is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing; .ci/run installs it")
        pytest.skip("chromium not installed (apt-get install chromium)")


_SCENE_JS = """() => {
  viewer.scene.updateMatrixWorld(true);
  const aik = viewer.scene_tree.find(['meshcat', 'aik']);
  const toAik = aik.object.matrixWorld.clone().invert();
  const out = {arms: {}, desired: null};
  const arms = aik.children['arms'];
  for (const [slug, arm] of Object.entries(arms.children)) {
    out.arms[slug] = {};
    for (const [name, node] of Object.entries(arm.children['visuals'].children)) {
      const mesh = node.children['<object>'].object;  // the shape, under its placement node
      let shown = mesh.visible;
      for (let p = mesh.parent; p; p = p.parent) shown = shown && p.visible;
      out.arms[slug][name] = {type: mesh.type, shown: shown,
        vertices: mesh.geometry.attributes.position.count,
        matrix: toAik.clone().multiply(node.object.matrixWorld).toArray()};
    }
  }
  const d = aik.children['desired'].children['0'].children['<object>'].object;
  const rel = toAik.clone().multiply(d.matrixWorld);
  const pos = d.geometry.attributes.position;
  const pts = [];
  for (let i = 0; i < pos.count; i++) {
    const v = new d.position.constructor(pos.getX(i), pos.getY(i), pos.getZ(i)).applyMatrix4(rel);
    pts.push([v.x, v.y, v.z]);
  }
  out.desired = {type: d.type, shown: d.visible, points: pts};
  return out;
}"""

_PROJECT_JS = """pts => {
  viewer.scene.updateMatrixWorld(true);
  const aik = viewer.scene_tree.find(['meshcat', 'aik']).object;
  const c = viewer.camera, el = viewer.renderer.domElement;
  return pts.map(p => {
    const v = new c.position.constructor(p[0], p[1], p[2]).applyMatrix4(aik.matrixWorld).project(c);
    return [(v.x + 1) / 2 * el.clientWidth, (1 - v.y) / 2 * el.clientHeight];
  });
}"""

_HIDE_JS = """path => { viewer.scene_tree.find(path).object.visible = false; viewer.render(); }"""


@pytest.fixture(scope="module")
def page(page_file: Path):  # noqa: ANN201 - a Playwright page
    _need_chromium()
    from aik_pin.viewer import browser

    with browser.open_page(page_file, width=1000, height=700) as pg:
        browser.seek(pg, SEEK)
        yield pg


def _shot(pg) -> np.ndarray:  # noqa: ANN001
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(pg.screenshot())).convert("RGB")).astype(int)


@pytest.mark.browser
@pytest.mark.slow
def test_browser_loads_nothing_from_the_network(page) -> None:  # noqa: ANN001
    assert page.blocked_requests == []
    assert page.evaluate("() => viewer.renderer.getContext() !== null")


@pytest.mark.browser
def test_browser_scene_graph_has_the_arms_at_their_poses_and_the_circle(
    page,
    three: list[ap.TrackingResult],  # noqa: ANN001
) -> None:
    got = page.evaluate(_SCENE_JS)
    arm = robots.three_link()
    assert set(got["arms"]) == {"tik", "sosmik", "csosm-aik"}
    for slug, res in zip(("tik", "sosmik", "csosm-aik"), three, strict=True):
        expected = _placements(arm, res.q[round(SEEK / res.dt)])
        assert set(got["arms"][slug]) == set(expected)
        for name, node in got["arms"][slug].items():
            assert node["type"] == "Mesh" and node["shown"] and node["vertices"] > 0
            matrix = np.array(node["matrix"]).reshape(4, 4).T  # three.js is column-major
            np.testing.assert_allclose(matrix, expected[name], atol=1e-5)
    # the desired circle of eq. (43): centre (0.25, 0.5), radius 0.25 [m], in z = 0
    pts = np.array(got["desired"]["points"])
    assert got["desired"]["type"] == "Mesh" and got["desired"]["shown"]
    tube = 0.005 * arm.reach()
    radial = np.linalg.norm(pts[:, :2] - [0.25, 0.5], axis=1)
    assert np.all(np.abs(radial - 0.25) <= tube * 1.01)
    assert np.all(np.abs(pts[:, 2]) <= tube * 1.01)
    angles = np.unwrap(np.sort(np.arctan2(pts[:, 1] - 0.5, pts[:, 0] - 0.25)))
    assert np.ptp(angles) > np.radians(355)


@pytest.mark.browser
def test_browser_pixels_show_the_circle_and_the_links(page, three) -> None:  # noqa: ANN001
    s = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    circle = np.column_stack([0.25 + 0.25 * np.cos(s), 0.5 + 0.25 * np.sin(s), 0 * s])
    arm = robots.three_link()
    links = _placements(arm, three[2].q[round(SEEK / three[2].dt)])
    centres = np.array([links[f"link{i}_1"][:3, 3] for i in (1, 2, 3)])
    circle_px = np.rint(page.evaluate(_PROJECT_JS, circle.tolist())).astype(int)
    link_px = np.rint(page.evaluate(_PROJECT_JS, centres.tolist())).astype(int)
    full = _shot(page)
    page.evaluate(_HIDE_JS, ["meshcat", "aik", "desired"])
    no_circle = _shot(page)
    page.evaluate(_HIDE_JS, ["meshcat", "aik", "arms", "csosm-aik"])
    no_arm = _shot(page)

    def changed(a: np.ndarray, b: np.ndarray, px: np.ndarray, r: int = 3) -> np.ndarray:
        """Whether any pixel within r px of each point differs (the tube is a few px wide)."""
        diff = np.abs(a - b).sum(axis=2) > 30
        return np.array([diff[y - r : y + r + 1, x - r : x + r + 1].any() for x, y in px])

    # the circle is drawn where the camera projects eq. (43)'s circle (some of it may be
    # under an arm or a trace); the CSOSM-AIK arm covers its links' projected centres
    assert changed(full, no_circle, circle_px).mean() > 0.7
    assert changed(no_circle, no_arm, link_px).all()
    # a control: a pixel away from everything does not change
    assert not changed(full, no_arm, np.array([[990, 690]])).any()
    assert full.shape == (700, 1000, 3)


@pytest.mark.browser
@pytest.mark.slow
def test_screenshot_writes_a_png(page_file: Path, tmp_path: Path) -> None:
    _need_chromium()
    from PIL import Image

    # a child process: Playwright's sync API does not nest inside the open page fixture
    png = tmp_path / "shot.png"
    code = (
        "import sys; from aik_pin.viewer import screenshot; "
        f"screenshot(sys.argv[1], sys.argv[2], time={SEEK}, width=640, height=400)"
    )
    subprocess.run([sys.executable, "-c", code, str(page_file), str(png)], check=True, timeout=120)
    with Image.open(png) as img:
        assert img.size == (640, 400)
        pixels = np.asarray(img.convert("RGB")).reshape(-1, 3)
    assert len(np.unique(pixels, axis=0)) > 50  # not a blank page


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.slow
def test_view_command_serves_until_interrupted(
    three: list[ap.TrackingResult], tmp_path: Path, sig: signal.Signals
) -> None:
    npz, _ = three[0].save(tmp_path / "tik")
    code = (
        "import sys, types; from aik_pin.viewer import view_command; "
        "sys.exit(view_command(types.SimpleNamespace(file=None, result=[sys.argv[1]], "
        "html=None, port=None, no_serve=False)))"
    )
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", code, str(npz)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        line = ""
        deadline = time.monotonic() + 60
        while "serving" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
        assert "serving http://127.0.0.1:" in line
        children = psutil.Process(proc.pid).children()
        assert len(children) == 1  # the loopback server
        proc.send_signal(sig)
        assert proc.wait(timeout=15) == 0
        psutil.wait_procs(children, timeout=10)
        assert not any(c.is_running() and c.status() != psutil.STATUS_ZOMBIE for c in children)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)


# ----------------------------------------------------------------------- camera
def _projected(view: staging.View, pts: np.ndarray) -> np.ndarray:
    """Points in view coordinates: x and y over the half width and half height."""
    right, up, back = staging.camera_axes(view)
    rel = pts - (view.target + view.offset)
    depth = -rel @ back
    assert np.all(depth > 0)
    tan = math.tan(staging._HALF_FOV)
    return np.column_stack(
        [rel @ right / (depth * tan * staging._ASPECT), rel @ up / (depth * tan)]
    )


def test_camera_frames_a_small_circle_at_the_tip_of_a_long_arm() -> None:
    """The anthropomorphic case: 10 m of arm, a circle of 0.2 m radius at its tip."""
    arm = np.linspace([0.0, 0.0, 0.0], [6.2, 3.8, 4.2], 50)
    s = np.linspace(0.0, 2 * np.pi, 100)
    circle = np.column_stack([6.2 + 0.2 * np.cos(s), 3.8 + 0.2 * np.sin(s) * 0.6, 4.2 + 0.16 * s])
    view = staging.view(np.vstack([arm, circle]), circle)
    seen = _projected(view, np.vstack([arm, circle]))
    assert np.all(np.abs(seen) <= 1.0)  # everything in view
    ring = _projected(view, circle)
    assert np.ptp(ring[:, 1]) > 0.25 or np.ptp(ring[:, 0]) > 0.25  # and the circle is large
    # with the whole arm in the frame but the camera placed as for a big task, it was a dot
    wide = staging.View(view.target, np.array([1.0, -1.2, 0.7]) * 12.0, False, 1.0)
    assert np.ptp(_projected(wide, circle)[:, 1]) < 0.1

"""``aik-pin live``: the real-time loop, the page in headless Chromium, the CLI's lifetime.

The browser tests drive the system ``chromium`` through Playwright (never Playwright's own
download) and skip without it, or fail when ``CI`` is set, as the viewer's tests do.
"""

from __future__ import annotations

import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from aik_pin.errors import InvalidExperiment
from aik_pin.resources import examples_dir

pytest.importorskip("viser")
pytest.importorskip("ruckig")

UR5 = examples_dir() / "ur5_circle.toml"
ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _need_chromium() -> None:
    if shutil.which("chromium") is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing; .ci/run installs it")
        pytest.skip("chromium not installed (apt-get install chromium)")


@pytest.fixture
def app(tmp_path: Path) -> Iterator[object]:
    from aik_pin.live import LiveApp

    live = LiveApp(UR5, port=_free_port(), out_dir=str(tmp_path))
    live.start()
    yield live
    live.close()


def _browser(url: str, width: int = 1280, height: int = 800) -> Iterator[object]:
    sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    from aik_pin.viewer.browser import CHROMIUM_FLAGS, chromium_path

    with tempfile.TemporaryDirectory(prefix="aik-live-") as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile,
            executable_path=chromium_path(),
            headless=True,
            args=list(CHROMIUM_FLAGS),
            viewport={"width": width, "height": height},
        )
        try:
            page = context.pages[0] if context.pages else context.new_page()
            page.goto(url)
            page.get_by_text("real time x").wait_for(timeout=60_000)
            yield page
        finally:
            context.close()


def _scene_pixels(page: object) -> np.ndarray:
    from PIL import Image

    png = page.screenshot()  # type: ignore[attr-defined]
    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    return pixels[:, : pixels.shape[1] * 2 // 3]  # the scene, left of the panel


def _hand(app: object) -> np.ndarray:
    snap = app.loop.snapshot()  # type: ignore[attr-defined]
    return app.loop.arm.task_pose(snap.q[snap.active])  # type: ignore[attr-defined]


def test_live_refuses_a_planar_task() -> None:
    from aik_pin.live import LiveApp

    with pytest.raises(InvalidExperiment, match="position or pose target"):
        LiveApp(examples_dir() / "two_link_sinusoid.toml", port=_free_port())


@pytest.mark.slow
def test_loop_follows_a_target_and_records_a_result_file(tmp_path: Path) -> None:
    from aik_pin.experiment.loader import build_arm, initial_configuration, load_experiment
    from aik_pin.live.loop import ControlLoop
    from aik_pin.sim.results import TrackingResult

    exp = load_experiment(UR5)
    arm = build_arm(exp)
    loop = ControlLoop(exp, arm, initial_configuration(exp, arm), out_dir=str(tmp_path))
    goal = loop.start_pose + np.array([0.04, -0.03, 0.02])
    loop.request("record", True)
    loop.request("target", goal)
    for _ in range(1500):
        loop._drain()
        loop.tick()
    assert np.linalg.norm(arm.task_pose(loop.lanes[0].q) - goal) < 1e-3
    loop.request("law", 3)  # CLIK: the recording of TIK is saved, CLIK takes over
    loop._drain()
    assert loop.lanes[3].tracker.controller.law == "clik" and 0 not in loop.lanes
    saved = TrackingResult.load(loop.saved)
    assert saved.law == "tik" and saved.steps == 1500
    assert np.linalg.norm(saved.x[-1] - goal) < 1e-3


@pytest.mark.slow
def test_page_renders_moves_the_arm_and_switches_the_law(app: object) -> None:
    _need_chromium()
    for page in _browser(app.url):  # type: ignore[attr-defined]
        time.sleep(2.0)
        drawn = _scene_pixels(page)
        app.page.solid.show(False)  # type: ignore[attr-defined]
        time.sleep(1.0)
        empty = _scene_pixels(page)
        app.page.solid.show(True)  # type: ignore[attr-defined]
        assert np.mean(np.abs(drawn - empty) > 30) > 0.002  # the arm's pixels

        goal = app.loop.start_pose + np.array([0.05, 0.03, -0.04])  # type: ignore[attr-defined]
        first_id = page.evaluate(  # type: ignore[attr-defined]
            "() => [...document.querySelectorAll('label')]"
            ".find(l => l.innerText.trim() === 'target [m]').htmlFor"
        )
        inputs = page.locator("input[type=text]")  # type: ignore[attr-defined]
        ids = [inputs.nth(i).get_attribute("id") for i in range(inputs.count())]
        k0 = ids.index(first_id)
        for k in range(3):
            inputs.nth(k0 + k).fill(f"{goal[k]:.4f}")
            inputs.nth(k0 + k).press("Enter")
        goal = np.round(goal, 4)
        begin = time.monotonic()
        while time.monotonic() - begin < 2.0:
            if np.linalg.norm(_hand(app) - goal) < 1e-3:
                break
            time.sleep(0.02)
        assert np.linalg.norm(_hand(app) - goal) < 1e-3, time.monotonic() - begin

        page.get_by_label("law").click()  # type: ignore[attr-defined]
        page.get_by_role("option", name="clik").click()  # type: ignore[attr-defined]
        page.get_by_text("clik · t =").wait_for(timeout=5_000)  # type: ignore[attr-defined]
        lanes = app.loop.lanes  # type: ignore[attr-defined]
        assert app.loop.snapshot().active == 3  # type: ignore[attr-defined]
        assert lanes[3].tracker.controller.law == "clik"


@pytest.mark.slow
def test_loop_keeps_real_time_with_a_browser_connected(app: object) -> None:
    _need_chromium()
    for _page in _browser(app.url, 640, 400):  # type: ignore[attr-defined]
        time.sleep(1.0)
        loop = app.loop  # type: ignore[attr-defined]
        ticks0, wall0 = loop.ticks, time.perf_counter()
        time.sleep(10.0)
        ticks, wall = loop.ticks - ticks0, time.perf_counter() - wall0
        factor = ticks * loop.dt / wall
        assert abs(factor - 1.0) < 0.05, f"{ticks} ticks of {loop.dt} s in {wall:.2f} s"


@pytest.mark.slow
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT])
def test_cli_serves_on_loopback_and_stops_on_a_signal(tmp_path: Path, stop: int) -> None:
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "aik_pin.cli", "live", str(UR5), "--port", str(port)]
    proc = subprocess.Popen(
        [*cmd, "--out", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline().decode()
        assert f"http://127.0.0.1:{port}" in line, line
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
        proc.send_signal(stop)
        assert proc.wait(20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.slow
def test_loop_turns_a_pose_task_to_a_rotated_target() -> None:
    import pinocchio as pin

    from aik_pin.experiment.loader import build_arm, initial_configuration, load_experiment
    from aik_pin.live.loop import ControlLoop

    text = UR5.read_text().replace('task = "position"', 'task = "pose"')
    exp = load_experiment(text)
    arm = build_arm(exp)
    loop = ControlLoop(exp, arm, initial_configuration(exp, arm))
    start = loop.start_pose.copy()
    rotation = pin.exp3(np.array([0.0, 0.0, 0.3])) @ pin.exp3(start[3:].copy())
    goal = np.concatenate([start[:3] + [0.03, 0.02, -0.02], pin.log3(rotation)])
    loop.request("target", goal)
    for _ in range(1500):
        loop._drain()
        loop.tick()
    x = arm.task_pose(loop.lanes[0].q)
    assert np.linalg.norm(x[:3] - goal[:3]) < 1e-3
    assert np.linalg.norm(pin.log3(pin.exp3(x[3:].copy()).T @ rotation)) < 1e-3

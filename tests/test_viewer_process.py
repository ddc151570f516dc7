"""Tests of ``aik-pin view``'s processes and outputs (:mod:`aik_pin.viewer.command`): ``--html``,
``--port 0``, a server that dies with the command, missing meshes and folders.

The server dies with ``aik-pin view`` even on ``kill -9``, a warning names each missing mesh,
and a ``--html`` page's folder must exist. Servers listen on 127.0.0.1 only.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import psutil
import pytest
from cli_helpers import aik_pin
from conftest import THREE_LINK_Q0

from aik_pin import TIK, robots, track, trajectories
from aik_pin import trajectories as tr
from aik_pin.cli import main

ROOT = Path(__file__).resolve().parents[1]
#: Wall time allowed for the server to go after its parent is killed [s].
STOP_SECONDS = 2.0


@pytest.fixture(scope="module")
def result_stem(tmp_path_factory: pytest.TempPathFactory) -> Path:
    arm = robots.two_link()
    res = track(arm, tr.preset("paper-two-link"), TIK(Kp=500.0, Kd=600.0),
                q0=[-0.19247394548615204, 1.4325357367839902], duration=0.05, dt=1e-3)  # fmt: skip
    stem = tmp_path_factory.mktemp("view") / "two_link"
    res.save(stem)
    return stem


def _refused(port: int) -> bool:
    with socket.socket() as sock:
        sock.settimeout(1.0)
        return sock.connect_ex(("127.0.0.1", port)) != 0


def _serve(result_stem: Path, cwd: Path, *extra: str) -> tuple[subprocess.Popen[str], int]:
    """Start ``aik-pin view --result`` and return it with the port its line prints."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "aik_pin.cli", "view", "--result", str(result_stem), *extra],
        cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    line = ""
    deadline = time.monotonic() + 120
    while "serving" not in line and time.monotonic() < deadline:
        line = proc.stdout.readline() if proc.stdout else ""
        if not line and proc.poll() is not None:
            pytest.fail(f"aik-pin view exited: {proc.communicate()[1]}")
    found = re.search(r"serving http://127\.0\.0\.1:(\d+)/", line)
    assert found, line
    return proc, int(found[1])


def _kill_all(processes: list[psutil.Process], proc: subprocess.Popen[str]) -> None:
    for p in processes:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass
    proc.kill()
    proc.wait(10)


@pytest.mark.slow
def test_port_0_prints_the_port_it_serves_on(result_stem: Path, tmp_path: Path) -> None:
    proc, port = _serve(result_stem, tmp_path, "--port", "0")
    server = psutil.Process(proc.pid).children(recursive=True)
    try:
        assert port != 0
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/static/", timeout=10) as page:
            assert page.status == 200
    finally:
        _kill_all(server, proc)


@pytest.mark.slow
def test_kill_9_of_view_takes_its_server_along(result_stem: Path, tmp_path: Path) -> None:
    proc, port = _serve(result_stem, tmp_path)
    server = psutil.Process(proc.pid).children(recursive=True)
    try:
        assert any("aik_pin.viewer.loopback" in " ".join(p.cmdline()) for p in server)
        proc.kill()
        proc.wait(10)
        _, alive = psutil.wait_procs(server, timeout=STOP_SECONDS)
        assert alive == [], f"the meshcat server {[p.pid for p in alive]} outlived aik-pin view"
        assert _refused(port)
    finally:
        _kill_all(server, proc)


def test_html_into_a_missing_folder_is_refused_and_no_folder_is_made(
    result_stem: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "nonexistent_dir" / "x.html"
    start = time.perf_counter()
    assert main(["view", "--result", str(result_stem), "--html", str(target)]) == 2
    assert time.perf_counter() - start < 5.0  # refused before a server starts
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "does not exist" in err, err
    assert not target.parent.exists()


EXPERIMENT = """\
[robot]
urdf = "arm.urdf"
task = "planar-position"
[trajectory]
builtin = "paper-two-link"
[simulation]
q0 = [-0.19247394548615204, 1.4325357367839902]
duration = 0.05
dt = 1e-3
[[controller]]
law = "tik"
Kp = 500.0
Kd = 600.0
"""


@pytest.mark.slow
def test_a_missing_mesh_is_a_warning_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (ROOT / "urdf" / "two_link.urdf").read_text()
    box = '<box size="0.288 0.288 0.288"/>'
    assert box in text
    (tmp_path / "arm.urdf").write_text(
        text.replace(box, '<mesh filename="meshes/nothere.stl"/>', 1)
    )
    (tmp_path / "exp.toml").write_text(EXPERIMENT)
    page = tmp_path / "page.html"
    assert main(["view", str(tmp_path / "exp.toml"), "--html", str(page)]) == 0
    err = capsys.readouterr().err
    warned = [line for line in err.splitlines() if line.startswith("aik-pin: warning:")]
    assert len(warned) == 1 and "meshes/nothere.stl" in warned[0], err
    assert page.is_file()


# ----------------------------------------------------------------------- aik-pin view --html
@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A saved TIK result on the three-link arm (``results/tik.npz``)."""
    arm = robots.three_link()
    result = track(
        arm,
        trajectories.preset("paper-three-link"),
        TIK(Kp=450.0, Kd=450.0),
        q0=THREE_LINK_Q0,
        duration=0.5,
        dt=1e-3,
        label="TIK",
    )
    npz, _ = result.save(tmp_path_factory.mktemp("saved") / "results" / "tik")
    return npz


@pytest.mark.slow
def test_view_html_writes_the_page_and_exits(saved: Path, tmp_path: Path) -> None:
    start = time.monotonic()
    proc = aik_pin("view", "--result", str(saved), "--html", "tik.html", cwd=tmp_path, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - start < 60
    page = (tmp_path / "tik.html").read_text()
    assert "MeshCat.Viewer" in page and "aik-legend" in page
    # one line on stdout, the page; no server and no URL of one
    assert proc.stdout.splitlines() == ["aik-pin view: wrote tik.html"]
    assert "http" not in proc.stdout + proc.stderr and "7000" not in proc.stdout


def test_view_serves_only_without_html_or_with_serve() -> None:
    from aik_pin.cli import build_parser
    from aik_pin.viewer.command import serves

    parse = build_parser().parse_args
    assert not serves(parse(["view", "--result", "a.npz", "--html", "a.html"]))
    assert serves(parse(["view", "--result", "a.npz"]))
    assert serves(parse(["view", "--result", "a.npz", "--html", "a.html", "--serve"]))
    assert not serves(parse(["view", "--result", "a.npz", "--no-serve"]))


@pytest.mark.slow
def test_view_html_leaves_no_server_behind(saved: Path, tmp_path: Path) -> None:
    """The export starts a loopback server for a moment; it is gone when the command ends."""
    before = {p.pid for p in psutil.process_iter()}
    proc = aik_pin("view", "--result", str(saved), "--html", "a.html", cwd=tmp_path, timeout=60)
    assert proc.returncode == 0, proc.stderr
    loopback = [
        p
        for p in psutil.process_iter(["cmdline"])
        if p.pid not in before and "aik_pin.viewer.loopback" in " ".join(p.info["cmdline"] or [])
    ]
    assert loopback == []


@pytest.mark.slow
def test_view_missing_result_names_the_file_given(tmp_path: Path) -> None:
    proc = aik_pin("view", "--result", "nope.npz", "--html", "x.html", cwd=tmp_path, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == ["aik-pin: error: result file nope.npz not found"]
    proc = aik_pin("view", "--result", "nope", cwd=tmp_path, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith("aik-pin: error: result nope not found")

"""Tests of a sweep stopped from outside: Ctrl-C returns within 2 s with exit 130 and a
resumable table; ``kill -9`` of the parent takes its pool workers with it.

The same command then resumes (the lock belongs to a live parent only). Each case runs in a
child process, bounded in time, on local processes only.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import psutil
import pytest
from sweep_helpers import ROOT, SMALL

#: Wall time allowed for the children to exit after a signal [s].
STOP_SECONDS = 2.0


@pytest.fixture()
def sweep_file(tmp_path: Path) -> Path:
    """40 runs of 2 s (two laws): long enough to be caught midway on 2 workers."""
    path = tmp_path / "long.toml"
    path.write_text(SMALL.format(runs=20, seed=7, duration=2.0))
    return path


def _as_from_a_terminal() -> None:
    """In the child before exec: SIGINT acts by default, as in a terminal. A test run
    started in the background of a non-interactive shell inherits SIGINT ignored, and a
    Python started so never sees Ctrl-C (the sweep would run on to its end)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(sweep_file: Path, cwd: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "aik_pin.cli", "sweep", str(sweep_file), "--out", "out",
         "--workers", "2"],
        cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, preexec_fn=_as_from_a_terminal,
    )  # fmt: skip


@pytest.fixture()
def cleanup() -> Iterator[list[subprocess.Popen[str]]]:
    """Kill whatever a failed test leaves behind (the sweep's own process group)."""
    started: list[subprocess.Popen[str]] = []
    yield started
    for proc in started:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


def _wait_for_rows(proc: subprocess.Popen[str], table: Path, timeout: float = 120.0) -> None:
    """Wait until the first batch is in the table (the sweep is midway)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if table.exists() and len(table.read_text().splitlines()) > 1:
            return
        assert proc.poll() is None, proc.communicate()[1]
        time.sleep(0.05)
    pytest.fail(f"no batch finished within {timeout} s")


def _workers(proc: subprocess.Popen[str]) -> list[psutil.Process]:
    children = psutil.Process(proc.pid).children(recursive=True)
    assert children, "the sweep runs on a pool of 2 processes"
    return children


def _gone(processes: list[psutil.Process], timeout: float) -> list[psutil.Process]:
    _, alive = psutil.wait_procs(processes, timeout=timeout)
    return alive


def _resume(sweep_file: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", "sweep", str(sweep_file), "--out", "out",
         "--workers", "2"],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip


@pytest.mark.slow
def test_ctrl_c_returns_within_2_s_and_leaves_a_resumable_table(
    sweep_file: Path, tmp_path: Path, cleanup: list[subprocess.Popen[str]]
) -> None:
    proc = _start(sweep_file, tmp_path)
    cleanup.append(proc)
    _wait_for_rows(proc, tmp_path / "out" / "runs.csv")
    workers = _workers(proc)
    start = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail("aik-pin sweep did not stop within 30 s of Ctrl-C")
    took = time.monotonic() - start
    print(f"stopped {took:.2f} s after SIGINT")
    assert took < STOP_SECONDS, f"took {took:.2f} s to stop"
    assert proc.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("aik-pin: interrupted") and "resume" in last, err
    assert "Traceback" not in err, err
    assert _gone(workers, STOP_SECONDS) == []
    done = _resume(sweep_file, tmp_path)
    assert done.returncode == 0, done.stderr
    assert "runs already in out" in done.stderr


@pytest.mark.slow
def test_kill_9_of_the_parent_takes_its_workers_and_the_same_command_resumes(
    sweep_file: Path, tmp_path: Path, cleanup: list[subprocess.Popen[str]]
) -> None:
    proc = _start(sweep_file, tmp_path)
    cleanup.append(proc)
    _wait_for_rows(proc, tmp_path / "out" / "runs.csv")
    workers = _workers(proc)
    proc.kill()
    proc.wait(10)
    alive = _gone(workers, STOP_SECONDS)
    assert alive == [], f"workers {[p.pid for p in alive]} outlived their parent"
    done = _resume(sweep_file, tmp_path)
    assert "in use by another aik-pin sweep" not in done.stderr, done.stderr
    assert done.returncode == 0, done.stderr
    assert "runs already in out" in done.stderr
    assert f"pid {proc.pid}" in done.stderr  # the folder of the dead sweep, taken over

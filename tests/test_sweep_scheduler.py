"""Tests of ``--scheduler`` (:mod:`aik_pin.sweep.scheduler`): a malformed address is refused at
once, an unreachable one within ``CONNECT_TIMEOUT`` (5 s).

Each with one line, exit 2 and no traceback or "Exception ignored" noise. Only ports on
127.0.0.1 are used.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sweep_helpers import ROOT, small_file

from aik_pin.cli import main

#: The stated timeout of aik_pin.sweep.scheduler.CONNECT_TIMEOUT [s].
CONNECT_TIMEOUT = 5.0


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture()
def silent_port() -> Iterator[int]:
    """A port on 127.0.0.1 that accepts connections and never answers."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen(8)
        yield int(sock.getsockname()[1])


def _sweep(tmp_path: Path, address: str, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["sweep", str(small_file(tmp_path)), "--out", str(tmp_path / "out"),
                 "--scheduler", address, "--quiet"])  # fmt: skip
    return code, capsys.readouterr().err.strip()


MALFORMED = [
    "tls://127.0.0.1:1",
    "tcp://127.0.0.1",
    "tcp://127.0.0.1:99999",
    "tcp://127.0.0.1:0",
    "127.0.0.1:port",
    "http://127.0.0.1:8786",
    "tcp://127.0.0.1:8786/path",
    "",
]


@pytest.mark.parametrize("address", MALFORMED)
def test_a_malformed_address_is_refused_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], address: str
) -> None:
    start = time.perf_counter()
    code, err = _sweep(tmp_path, address, capsys)
    assert time.perf_counter() - start < 1.0
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "tcp://HOST:PORT" in err, err
    assert not (tmp_path / "out").exists()


def test_a_port_with_nothing_listening_is_refused_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    start = time.perf_counter()
    code, err = _sweep(tmp_path, f"tcp://127.0.0.1:{_free_port()}", capsys)
    assert time.perf_counter() - start < 2.0
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "cannot reach the scheduler" in err and "refused" in err, err


@pytest.mark.slow
def test_a_port_that_never_answers_is_refused_within_the_timeout(
    tmp_path: Path, silent_port: int
) -> None:
    """In a child process: its stderr must hold the one line and nothing else."""
    path = small_file(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = ["sweep", str(path), "--out", "out", "--scheduler", f"tcp://127.0.0.1:{silent_port}"]
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", *args],
        capture_output=True, text=True, cwd=tmp_path, timeout=90, env=env,
    )  # fmt: skip
    took = time.perf_counter() - start
    assert proc.returncode == 2, proc.stderr
    [line] = proc.stderr.strip().splitlines()
    assert line.startswith("aik-pin: error: cannot reach the scheduler") and "5 s" in line, line
    # the child's start (imports, the plan) takes a few seconds on a loaded machine
    assert took < CONNECT_TIMEOUT + 15, took


def test_the_engine_gives_up_on_a_silent_scheduler_at_its_timeout(silent_port: int) -> None:
    from aik_pin.errors import InvalidInput
    from aik_pin.sweep import DaskEngine

    def expire(_signum: int, _frame: object) -> None:
        raise TimeoutError("DaskEngine did not give up within 20 s")

    signal.signal(signal.SIGALRM, expire)
    signal.alarm(20)
    start = time.perf_counter()
    with pytest.raises(InvalidInput, match="within 1 s"):
        try:
            DaskEngine(f"tcp://127.0.0.1:{silent_port}", timeout=1.0)
        finally:
            signal.alarm(0)
    assert time.perf_counter() - start < 2.0

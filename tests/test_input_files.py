"""Tests of :mod:`aik_pin.files` through ``aik-pin run`` and ``sweep``: experiment files that are
not regular files, too large or nested too deeply are refused in one line, with exit 2.

None may read without end (``/dev/zero``), block (a FIFO) or raise a RecursionError (TOML
nested 100,000 deep).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aik_pin.cli import main
from aik_pin.errors import InvalidExperiment
from aik_pin.experiment import load_experiment
from aik_pin.sweep import load_plan

ROOT = Path(__file__).resolve().parents[1]
SHORT = (ROOT / "examples" / "three_link_eq45.toml").read_text()
TEXT_LIMIT = 8 << 20  # aik_pin.files.TEXT_LIMIT, the documented cap


def _limit() -> None:  # a child that reads /dev/zero without end stops at 8 GiB
    resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``aik-pin ARGS`` in a child that must end within 60 s."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    try:
        return subprocess.run(
            [sys.executable, "-m", "aik_pin.cli", *args],
            capture_output=True,
            text=True,
            cwd=cwd,
            timeout=60,
            env=env,
            preexec_fn=_limit,  # noqa: PLW1509
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"aik-pin {' '.join(args)} did not return within 60 s")


def _one_line_error(proc: subprocess.CompletedProcess[str], *words: str) -> str:
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aik-pin: error: "), proc.stderr[-2000:]
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def test_run_dev_zero_is_refused_at_once(tmp_path: Path) -> None:
    start = time.perf_counter()
    proc = _cli("run", "/dev/zero", cwd=tmp_path)
    _one_line_error(proc, "/dev/zero", "device", "not a regular file")
    assert time.perf_counter() - start < 30


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_fifo_as_the_experiment_file_does_not_hang(tmp_path: Path, command: str) -> None:
    os.mkfifo(tmp_path / "exp.toml")
    extra = ["--out", "out"] if command == "sweep" else []
    proc = _cli(command, "exp.toml", *extra, cwd=tmp_path)
    _one_line_error(proc, "exp.toml", "FIFO")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_directory_as_the_experiment_file(
    tmp_path: Path, command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "exp.toml").mkdir()
    extra = ["--out", str(tmp_path / "out")] if command == "sweep" else []
    assert main([command, str(tmp_path / "exp.toml"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("aik-pin: error: ") and "is a directory" in err, err
    assert len(err.splitlines()) == 1


def test_a_file_over_the_size_cap_is_refused_before_it_is_read(tmp_path: Path) -> None:
    big = tmp_path / "big.toml"
    with open(big, "w") as handle:
        handle.write(SHORT)
        handle.write(("#" * 1023 + "\n") * (TEXT_LIMIT // 1024 + 1))
    with pytest.raises(InvalidExperiment, match="larger than the 8 MiB"):
        load_experiment(big)
    with pytest.raises(InvalidExperiment, match="larger than the 8 MiB"):
        load_plan(big)


def test_a_fifo_named_without_the_toml_suffix_is_a_path_not_text(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "exp")
    with pytest.raises(InvalidExperiment, match="FIFO"):
        load_experiment(str(tmp_path / "exp"))


# ----------------------------------------------------------------------- nesting
@pytest.mark.parametrize("depth", [100_000, 2_000])
def test_deeply_nested_toml_is_an_invalid_experiment(
    tmp_path: Path, depth: int, capsys: pytest.CaptureFixture[str]
) -> None:
    text = SHORT + "\n[extra]\na = " + "[" * depth + "]" * depth + "\n"
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(InvalidExperiment, match="nested"):
        load_experiment(path)
    with pytest.raises(InvalidExperiment, match="nested"):
        load_plan(path)
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nested" in err, err


def test_a_urdf_that_is_not_a_regular_file_is_refused_at_once(tmp_path: Path) -> None:
    """A FIFO, a device or a folder given as the URDF: one InvalidURDF, no read."""
    import aik_pin

    fifo = tmp_path / "arm.urdf"
    os.mkfifo(fifo)
    for path, kind in ((fifo, "FIFO"), (Path("/dev/zero"), "device"), (tmp_path, "directory")):
        with pytest.raises(aik_pin.InvalidURDF, match=kind):
            aik_pin.load_arm(path, "ee")

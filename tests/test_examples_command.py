"""``aik-pin examples``: the listing, ``copy DIR`` and its refusal to overwrite, on the
development install, from a folder outside the checkout: in a fresh process
(``python -m aik_pin.cli``) for the listing and a whole copy, in this one (``main``) for the
rest; and :mod:`aik_pin.resources` in a checkout. The same commands from an installed wheel
are in ``tests/test_wheel_install.py``."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from aik_pin import resources
from aik_pin.cli import main
from aik_pin.experiment import load_experiment

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SHIPPED = sorted(p.name for p in EXAMPLES.iterdir() if p.suffix in (".toml", ".py"))
DATA = sorted(p.name for p in EXAMPLES.iterdir() if p.suffix in (".csv", ".npz"))


def examples(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``aik-pin examples ARGS`` in a fresh process from ``cwd``, importing this checkout."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", "examples", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )


@dataclass(frozen=True)
class Done:
    """What ``main`` returned and printed."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def here(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> Any:
    """``aik-pin examples ARGS`` in this process, from ``tmp_path``."""
    monkeypatch.chdir(tmp_path)

    def run(*args: str) -> Done:
        capsys.readouterr()
        code = main(["examples", *args])
        out, err = capsys.readouterr()
        return Done(code, out, err)

    return run


def one_error_line(proc: subprocess.CompletedProcess[str] | Done) -> str:
    """The single ``aik-pin: error: ...`` line of a refused command (exit 2)."""
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("aik-pin: error: "), proc.stderr
    return lines[0]


def test_a_checkout_reads_its_own_top_level_folders() -> None:
    assert resources.checkout() == ROOT
    assert resources.examples_dir() == EXAMPLES
    assert resources.urdf_dir() == ROOT / "urdf"
    assert resources.docs_dir("x") == ROOT / "docs"


def test_the_listing_names_every_example_once_with_a_description(tmp_path: Path) -> None:
    proc = examples(tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = [line.split(maxsplit=1) for line in proc.stdout.splitlines()]
    assert sorted(name for name, _ in rows) == SHIPPED
    for name, description in rows:
        assert len(description) >= 20, name
    by_name = dict(rows)
    # the README's table where it has a row, else the file's own description
    assert by_name["three_link_length_step_plant.toml"].endswith("on the real arm")
    assert by_name["online_loop.py"].startswith("A robot's 1 kHz control loop")
    assert list(tmp_path.iterdir()) == []  # listing writes nothing


def test_copy_writes_every_example_and_the_readme_byte_for_byte(tmp_path: Path) -> None:
    proc = examples(tmp_path, "copy", "ex")
    assert proc.returncode == 0, proc.stderr
    copied = sorted(p.name for p in (tmp_path / "ex").iterdir())
    assert copied == sorted([*SHIPPED, *DATA, "README.md"])
    for name in copied:
        assert (tmp_path / "ex" / name).read_bytes() == (EXAMPLES / name).read_bytes(), name
    assert proc.stdout.splitlines()[0] == str(Path("ex") / "three_link_eq45.toml")


def test_copied_experiment_files_load_where_they_land(tmp_path: Path, here: Any) -> None:
    """No example names another file by a relative path that the copy would break."""
    assert here("copy", "ex").returncode == 0
    for path in sorted((tmp_path / "ex").glob("*.toml")):
        exp = load_experiment(path)
        assert exp.name == path.stem


def test_copy_refuses_to_overwrite_and_copies_nothing(tmp_path: Path, here: Any) -> None:
    target = tmp_path / "ex"
    target.mkdir()
    (target / "three_link_nominal.toml").write_text("mine\n")
    line = one_error_line(here("copy", "ex"))
    assert f"1 of the {len(SHIPPED) + len(DATA) + 1} files exist already" in line
    assert "--force" in line
    assert "three_link_nominal.toml" in line
    assert sorted(p.name for p in target.iterdir()) == ["three_link_nominal.toml"]
    assert (target / "three_link_nominal.toml").read_text() == "mine\n"


def test_force_overwrites(tmp_path: Path, here: Any) -> None:
    target = tmp_path / "ex"
    target.mkdir()
    (target / "three_link_nominal.toml").write_text("mine\n")
    proc = here("copy", "ex", "--force")
    assert proc.returncode == 0, proc.stderr
    original = (EXAMPLES / "three_link_nominal.toml").read_bytes()
    assert (target / "three_link_nominal.toml").read_bytes() == original


def test_only_copies_the_named_examples_by_file_name_or_stem(tmp_path: Path, here: Any) -> None:
    proc = here("copy", "one", "--only", "three_link_nominal", "online_loop.py")
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in (tmp_path / "one").iterdir())
    assert names == ["online_loop.py", "three_link_nominal.toml"]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (("copy", "ex", "--only", "no_such_file"), "unknown example 'no_such_file'"),
        (("copy", "a_file"), "'a_file' exists and is not a folder"),
    ],
)
def test_bad_copy_requests_are_one_line_errors(
    tmp_path: Path, here: Any, args: tuple[str, ...], expected: str
) -> None:
    (tmp_path / "a_file").write_text("")
    assert expected in one_error_line(here(*args))
    assert not (tmp_path / "ex").exists()

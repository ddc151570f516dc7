"""aik_pin from a wheel: built from this checkout, installed into a fresh venv, and run with
that venv's own ``aik-pin`` from a folder outside the checkout.

The wheel must carry what the package reads at run time (``urdf/`` and ``examples/``, as
``aik_pin/urdf`` and ``aik_pin/examples``), ``aik-pin reproduce all`` must run from it, and
what writes into a source checkout's ``docs/`` must refuse in one line. The steps' times
are printed (``pytest -s`` shows them).
"""

from __future__ import annotations

import os
import re
import subprocess
import zipfile
from pathlib import Path

import pytest
from wheel_helpers import Installed

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(installed_wheel: Installed) -> Installed:
    """The session's wheel install, with its extras (:mod:`wheel_helpers`)."""
    return installed_wheel


@pytest.fixture(scope="module")
def copied(installed: Installed) -> Path:
    """``aik-pin examples copy ex`` from the wheel: the folder it wrote."""
    proc = installed.run("examples", "copy", "ex")
    assert proc.returncode == 0, proc.stderr
    return installed.user / "ex"


def test_the_wheel_carries_every_module_urdf_and_example(installed: Installed) -> None:
    names = set(zipfile.ZipFile(installed.wheel).namelist())
    modules = {p.relative_to(ROOT).as_posix() for p in (ROOT / "aik_pin").rglob("*.py")}
    assert modules - names == set(), "a package of aik_pin/ is missing from pyproject's list"
    for folder, patterns in (("urdf", ("*.urdf",)), ("examples", ("*.toml", "*.py", "*.md"))):
        files = [p for pattern in patterns for p in (ROOT / folder).glob(pattern)]
        assert files
        assert {f"aik_pin/{folder}/{p.name}" for p in files} <= names, folder
    assert not any(n.startswith(("tests/", "docs/", "urdf/", "examples/")) for n in names)


def test_the_venv_imports_the_installed_package(installed: Installed) -> None:
    script = "import aik_pin.resources as r; print(r.PACKAGE); print(r.checkout())"
    proc = installed.run("-m", "aik_pin.cli", "--version")
    assert proc.returncode == 0 and proc.stdout.startswith("aik-pin "), proc.stderr
    done = subprocess.run(
        [str(installed.venv / "bin" / "python"), "-c", script],
        cwd=installed.user,
        env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    package, checkout = done.stdout.split()
    assert Path(package).is_relative_to(installed.venv) and checkout == "None"


def test_examples_lists_what_the_wheel_ships(installed: Installed) -> None:
    proc = installed.run("examples")
    assert proc.returncode == 0, proc.stderr
    listed = sorted(line.split()[0] for line in proc.stdout.splitlines())
    shipped = sorted(p.name for p in (ROOT / "examples").iterdir() if p.suffix in (".toml", ".py"))
    assert listed == shipped


def test_examples_copy_writes_the_files_and_refuses_to_overwrite(
    installed: Installed, copied: Path
) -> None:
    for path in (ROOT / "examples").iterdir():
        if path.suffix in (".toml", ".py", ".md"):
            assert (copied / path.name).read_bytes() == path.read_bytes(), path.name
    again = installed.run("examples", "copy", "ex")
    assert again.returncode == 2
    assert again.stderr.strip().startswith("aik-pin: error: ") and "--force" in again.stderr


def test_a_copied_example_runs(installed: Installed, copied: Path) -> None:
    proc = installed.run("run", "ex/three_link_nominal.toml", "--quiet")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert re.search(r"^csosm-aik\s+csosm-aik\s+yes", proc.stdout, re.MULTILINE), proc.stdout


def test_reproduce_all_writes_the_report_and_its_figures(installed: Installed) -> None:
    proc = installed.reproduce()
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = installed.user / "r" / "REPORT.md"
    assert proc.stdout.strip() == str(Path("r") / "REPORT.md")
    text = report.read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)]+\.png)\)", text)
    assert "figures/monte_carlo.png" in links and "figures/mujoco_payload.png" in links
    for link in links:
        assert (report.parent / link).stat().st_size > 0, link
    assert "`examples/sweep_three_link.toml`" in text  # the same path as from a checkout


@pytest.mark.parametrize(
    "args",
    [
        ("reproduce", "two-link", "--update-docs", "--out", "never"),
        ("bench", "--quick", "--write-docs"),
        ("-m", "aik_pin.viewer", "docs"),
        ("-m", "aik_pin.model.urdfgen"),
    ],
)
def test_writing_into_a_checkout_is_refused_at_once(
    installed: Installed, args: tuple[str, ...]
) -> None:
    proc = installed.run(*args, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "of a source checkout of aik_pin" in lines[0], lines[0]
    assert not (installed.user / "never").exists()  # refused before any run

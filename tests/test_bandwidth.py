"""Tests of :mod:`aik_pin.controllers.tuning`: gains from one number, ``Law.matched`` and
``bandwidth`` in a ``[[controller]]`` table."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, InvalidExperiment
from aik_pin.controllers.tuning import matched_gains
from aik_pin.experiment import load_experiment, run_experiment

LAWS = ("tik", "sosmik", "csosm-aik", "clik")

CASE = """\
name = "bandwidth"
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.2
dt = 1e-3
"""


def bandwidth_file(tmp_path: Path, omega: float = 20.0) -> Path:
    tables = "".join(f'[[controller]]\nlaw = "{law}"\nbandwidth = {omega}\n' for law in LAWS)
    path = tmp_path / "bandwidth.toml"
    path.write_text(CASE + tables)
    return path


def test_a_bandwidth_gives_the_matched_gains_of_every_law(tmp_path: Path) -> None:
    results = run_experiment(load_experiment(bandwidth_file(tmp_path)))
    for result, law in zip(results, LAWS, strict=True):
        gains = {k: v for k, v in result.options["gains"].items()}
        assert gains == pytest.approx(matched_gains(law, 20.0)), law
        assert result.success


@pytest.mark.slow
def test_the_installed_command_shows_those_gains_in_its_json(tmp_path: Path) -> None:
    script = shutil.which("aik-pin", path=str(Path(sys.executable).parent))
    assert script, "the aik-pin console script is not installed next to this python"
    path = bandwidth_file(tmp_path)
    done = subprocess.run(
        [script, "run", str(path), "--json", "--quiet"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    for row, law in zip(payload["controllers"], LAWS, strict=True):
        assert row["gains"] == pytest.approx(matched_gains(law, 20.0)), law


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('law = "tik"\nbandwidth = 20.0\nKp = 1.0\n', "either bandwidth or the gains"),
        ('law = "tik"\nbandwidth = -3.0\n', "bandwidth"),
        ('law = "csosm-aik"\nbandwidth = 1.5\n', "> 2"),
        ('law = "tik"\nbandwidth = "fast"\n', "bandwidth"),
        ('law = "tik"\nKp = 1.0\n', "or bandwidth"),
    ],
)
def test_bad_bandwidth_tables_are_one_clear_error(tmp_path: Path, table: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(CASE + "[[controller]]\n" + table)
    with pytest.raises((InvalidExperiment, ValueError), match=message):
        run_experiment(load_experiment(path))


def test_matched_builds_each_law_with_its_options() -> None:
    assert TIK.matched(10.0).gains_for(1) == {"Kp": pytest.approx([100.0]), "Kd": [20.0]}
    assert CLIK.matched(7.0).options()["gains"] == {"K": 7.0}
    printed = SOSMIK.matched(20.0, form="printed")
    assert printed.form == "printed" and printed.options()["gains"]["Kr"] == pytest.approx(
        2.4 * (400.0 - 40.0)
    )
    assert CSOSMAIK.matched(20.0, adaptive_gain="eq40").adaptive_gain == "eq40"

"""Tests of the ``aik-pin`` command (:mod:`aik_pin.cli`): exit codes, tables, the ``--json``
record, bad files; and the README's Python example.

Second opinion: a case rebuilt from nothing but its ``--json`` record gives the same metrics.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_helpers import aik_pin
from experiment_helpers import nominal_toml

from aik_pin import TrackingResult
from aik_pin.cli import main

ROOT = Path(__file__).resolve().parents[1]
EQ45 = ROOT / "examples" / "three_link_eq45.toml"

SHORT = """\
name = "short"
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.1
dt = 1e-3
[[controller]]
law = "tik"
Kp = 450.0
Kd = 450.0
[[controller]]
law = "clik"
label = "clik fast"
K = 50.0
"""


def _cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


@pytest.fixture()
def short_file(tmp_path: Path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


@pytest.mark.slow
def test_run_eq45_json() -> None:
    """The real file, once: three controllers, finite metrics, all successful."""
    proc = _cli("run", str(EQ45), "--json")
    assert proc.returncode == 0, proc.stderr
    payload = json.loads(proc.stdout)  # exactly one JSON document on stdout
    assert payload["experiment"] == "three_link_eq45"
    controllers = payload["controllers"]
    assert [c["law"] for c in controllers] == ["tik", "sosmik", "csosm-aik"]
    for c in controllers:
        assert c["success"] is True and c["message"] == "ok"
        assert c["axes"] == ["x", "y", "phi"]
        for name in ("ISE", "IAE", "ITAE", "max_abs", "RMS"):
            assert len(c["metrics"][name]) == 3
            assert all(math.isfinite(v) and v >= 0.0 for v in c["metrics"][name])
        assert math.isfinite(c["metrics"]["chattering"])
        # RMS = sqrt(ISE / T) over T = 4 s, from the same run.
        rms = np.sqrt(np.array(c["metrics"]["ISE"]) / 4.0)
        np.testing.assert_allclose(c["metrics"]["RMS"], rms, rtol=1e-9)
    # one progress line per controller on stderr
    assert len(re.findall(r"\[\d/3\]", proc.stderr)) == 3


@pytest.mark.slow
def test_run_table_and_out(short_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    proc = _cli("run", str(short_file), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "short"
    assert any(line.startswith("tik ") and " yes " in line for line in lines)
    assert any(line.startswith("clik fast ") for line in lines)
    loaded = TrackingResult.load(out / "short_tik")
    assert (loaded.law, loaded.label, loaded.steps) == ("tik", "tik", 101)
    fast = TrackingResult.load(out / "short_clik-fast.npz")
    assert fast.label == "clik fast" and fast.success
    assert "saved" in proc.stderr


@pytest.mark.slow
def test_run_json_quiet_matches_the_saved_results(short_file: Path, tmp_path: Path) -> None:
    proc = _cli("run", str(short_file), "--json", "--quiet", "--out", str(tmp_path))
    assert proc.returncode == 0 and proc.stderr == ""
    (tik, clik) = json.loads(proc.stdout)["controllers"]
    saved = TrackingResult.load(tmp_path / "short_tik")
    assert tik["metrics"]["max_abs"] == pytest.approx(list(saved.metrics["max_abs"]), rel=1e-12)
    assert np.max(np.abs(saved.error), axis=0) == pytest.approx(tik["metrics"]["max_abs"])
    assert clik["label"] == "clik fast"


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (SHORT.replace("dt = 1e-3", 'dt = "fast"'), "dt"),
        (SHORT.replace("dt = 1e-3", "dt = = 1"), "line 9"),
        (SHORT.replace("Kp = 450.0", "Kp = -1.0"), "[[controller]] #1 (tik)"),
        (SHORT.replace("[robot]", "[robot]\nexample = 'ur5'"), "exactly one robot source"),
        (SHORT.replace("q0 = [3.141592653589793, ", "q0 = ["), "q0"),
    ],
)
def test_bad_files_exit_2_with_one_line(
    tmp_path: Path, text: str, needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aik-pin: error: ")
    assert needle in lines[0]
    assert out == ""


def test_bad_file_in_a_real_process(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(SHORT.replace("dt = 1e-3", 'dt = "fast"'))
    proc = _cli("run", str(path), "--json")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("aik-pin: error: [simulation]: expected dt to be a number")
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_missing_file_exits_2(tmp_path: Path) -> None:
    proc = _cli("run", str(tmp_path / "none.toml"), "--json")
    assert proc.returncode == 2
    assert (
        proc.stderr.strip()
        == f"aik-pin: error: experiment file '{tmp_path / 'none.toml'}' not found"
    )


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert main(["run"]) == 2
    assert main(["frobnicate"]) == 2
    assert main(["reproduce", "four-link"]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert main(["--help"]) == 0


def test_missing_extension_modules_are_one_line_errors(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import importlib.util

    real = importlib.util.find_spec

    def absent(name: str, *args: object) -> object:
        if name in ("aik_pin.report", "aik_pin.viewer", "aik_pin.bench.__main__"):
            return None
        return real(name, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib.util, "find_spec", absent)
    for argv in (["reproduce"], ["view", "--no-serve"], ["bench", "--quick"]):
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("aik-pin: error: module ")


def test_extension_commands_receive_their_arguments(monkeypatch: pytest.MonkeyPatch) -> None:
    import aik_pin.cli as cli

    seen: dict[str, object] = {}

    def fake(module: str, function: str) -> object:
        return lambda arg: seen.setdefault(function, arg) and 0

    monkeypatch.setattr(cli, "_lazy", fake)
    assert main(["reproduce", "two-link", "--out", "rep"]) == 0
    args = seen["reproduce_command"]
    assert (args.which, args.out) == ("two-link", "rep")  # type: ignore[attr-defined]
    assert main(["reproduce"]) == 0
    assert main(["view", "exp.toml", "--result", "a.npz", "--result", "b", "--no-serve"]) == 0
    view = seen["view_command"]
    assert view.file == "exp.toml" and view.result == ["a.npz", "b"]  # type: ignore[attr-defined]
    assert view.no_serve and view.html is None and view.port is None  # type: ignore[attr-defined]
    assert main(["bench", "--quick", "-n", "3"]) == 0
    assert seen["main"] == ["--quick", "-n", "3"]


def test_unexpected_errors_exit_1_with_a_traceback(
    monkeypatch: pytest.MonkeyPatch, short_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import aik_pin.experiment as experiment

    def boom(*args: object, **kwargs: object) -> object:
        raise RuntimeError("kaboom")

    monkeypatch.setattr(experiment, "run_experiment", boom)
    assert main(["run", str(short_file)]) == 1
    err = capsys.readouterr().err
    assert "internal error: RuntimeError: kaboom" in err and "Traceback" in err


# ----------------------------------------------------------------------- README
def _readme_python_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)


@pytest.mark.slow
def test_readme_python_example_runs() -> None:
    blocks = _readme_python_blocks()
    assert blocks, "README.md has no python code block"
    for block in blocks:
        namespace: dict[str, object] = {"__name__": "readme"}
        exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102


def test_reproduce_rejects_bad_workers_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "three-link", "--workers", "0", "--out", "unused"]) == 2
    err = capsys.readouterr().err
    assert "expected workers >= 1" in err and "Traceback" not in err


# ----------------------------------------------------------------------- a bad example file
def test_cli_prints_one_line_and_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from aik_pin.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(nominal_toml(**{"dt = 5e-4": "dt = 1e-4\nstep = 2"}), encoding="utf-8")
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "step" in err[0] and "Traceback" not in err[0]


# ------------------------------------------------ the installed command in a user's folder
@pytest.mark.slow
def test_run_exits_3_on_an_unreachable_case_with_full_json(user: Path) -> None:
    proc = aik_pin("run", "far.toml", "--json", cwd=user)
    assert proc.returncode == 3, proc.stderr
    record = json.loads(proc.stdout)
    assert [c["law"] for c in record["controllers"]] == ["tik", "clik"]
    assert record["success"] is False
    for c in record["controllers"]:
        assert c["success"] is False
        assert c["message"].startswith("unreachable: ")
        assert "beyond the arm's reach" in c["message"] and "diverged at t =" in c["message"]
        assert len(c["metrics"]["IAE"]) == 3
    # the reach warning once for the experiment, not once per law
    warnings = [line for line in proc.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and warnings[0].startswith("aik-pin: warning: 270 of 401 desired")


@pytest.mark.slow
def test_run_exits_3_and_prints_the_whole_table(user: Path) -> None:
    proc = aik_pin("run", "far.toml", cwd=user)
    assert proc.returncode == 3
    rows = [line.split()[:3] for line in proc.stdout.splitlines()[4:6]]
    assert rows == [["tik", "tik", "NO"], ["clik", "clik", "NO"]]
    assert "tik: unreachable: " in proc.stdout


def test_run_exit_codes_0_and_2_and_help(user: Path) -> None:
    assert aik_pin("run", "short.toml", cwd=user).returncode == 0
    bad = aik_pin("run", "missing.toml", cwd=user)
    assert bad.returncode == 2 and bad.stderr.startswith("aik-pin: error: ")
    usage = aik_pin("run", cwd=user)
    assert usage.returncode == 2
    for args in (["run", "--help"], ["--help"]):
        text = aik_pin(*args, cwd=user).stdout
        for code in ("0  every run", "1  internal error", "2  bad input", "3  a run failed"):
            assert code in text


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value))


def _toml_from_record(record: dict[str, Any]) -> str:
    """An experiment file rebuilt from nothing but ``aik-pin run --json``'s output."""
    robot = record["robot"]
    lines = ["[robot]", f"{robot['source']} = {_toml_value(robot['name'])}"]
    lines += [f"frame = {_toml_value(record['frame'])}", f"task = {_toml_value(record['task'])}"]
    lines += ["[trajectory]"] + [f"{k} = {_toml_value(v)}" for k, v in record["trajectory"].items()]
    sim = record["simulation"]
    lines += ["[simulation]", f"q0 = {_toml_value(sim['q0'])}"]
    lines += [f"{k} = {_toml_value(sim[k])}" for k in ("duration", "dt", "integrator")]
    for c in record["controllers"]:
        lines += ["[[controller]]", f"law = {_toml_value(c['law'])}"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in c["gains"].items()]
        rest = {k: v for k, v in c["options"].items() if k not in ("law", "gains")}
        lines += [f"{k} = {_toml_value(v)}" for k, v in rest.items()]
    for u in record["uncertainty"]:
        lines += ["[[uncertainty]]"] + [f"{k} = {_toml_value(v)}" for k, v in u.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_json_carries_units_and_enough_to_rerun_the_case(user: Path) -> None:
    proc = aik_pin("run", "short.toml", "--json", "--quiet", cwd=user)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert record["simulation"]["dt"] == 1e-3 and record["simulation"]["duration"] == 0.2
    assert record["simulation"]["integrator"] == "rk4"
    assert (record["arm"], record["frame"], record["task"]) == ("three-link", "ee", "planar")
    assert record["units"]["axes"] == ["m", "m", "rad"] and record["units"]["dt"] == "s"
    tik, csosm = record["controllers"]
    assert tik["gains"] == {"Kp": 450.0, "Kd": 450.0}
    assert csosm["gains"] == {"Kp": 450.0, "Kd": 200.0, "Ki": 400.0, "K1": 150.0}
    assert tik["metric_units"]["ISE"] == ["m^2 s", "m^2 s", "rad^2 s"]
    assert tik["metric_units"]["chattering"] == "rad/s^3"
    assert tik["units"] == ["m", "m", "rad"] and tik["dt"] == 1e-3
    # the case rebuilt from the JSON alone gives the same numbers
    (user / "rerun.toml").write_text(_toml_from_record(record))
    again = aik_pin("run", "rerun.toml", "--json", "--quiet", cwd=user)
    assert again.returncode == 0, again.stderr
    rerun = json.loads(again.stdout)["controllers"]
    for first, second in zip(record["controllers"], rerun, strict=True):
        assert first["options"] == second["options"]
        for name in ("ISE", "IAE", "max_abs"):
            np.testing.assert_allclose(second["metrics"][name], first["metrics"][name], rtol=1e-12)


@pytest.mark.slow
def test_table_headers_carry_units(user: Path) -> None:
    proc = aik_pin("run", "short.toml", "--quiet", cwd=user)
    assert proc.returncode == 0
    head = proc.stdout.splitlines()[1:4]
    assert head[0].split()[3:] == [
        "ISE", "IAE", "ITAE", "max_abs", "IAE_after", "max_abs_after", "chattering",
        "unreachable", "limits",
    ]  # fmt: skip
    assert head[1].split() == ["x", "y", "phi"] * 6
    units = head[2].split()
    assert units[:3] == ["[m^2", "s]", "[m^2"]  # "[m^2 s]" split on its space
    assert "[rad/s^3]" in units and "[rad]" in units and "[m" in units


@pytest.mark.slow
def test_outputs_are_ignored_by_git(user: Path) -> None:
    """In a checkout, ``git check-ignore`` ignores the files ``aik-pin run --out results``
    writes and those of ``aik-pin reproduce``'s default folder."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs git and a git checkout of aik_pin")
    proc = aik_pin("run", "short.toml", "--out", "results", "--quiet", cwd=user)
    assert proc.returncode == 0, proc.stderr
    written = sorted(p.relative_to(user).as_posix() for p in (user / "results").iterdir())
    assert len(written) == 4  # two laws, .npz and .json each
    for path in [*written, "reproduction/REPORT.md", "reproduction/figures/a.png"]:
        check = subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT, check=False)
        assert check.returncode == 0, f"{path} is not ignored by git"
    tracked = subprocess.run(["git", "check-ignore", "-q", "aik_pin/cli.py"], cwd=ROOT)
    assert tracked.returncode == 1  # and the sources are not

"""``import aik_pin`` is fast and lean; each optional feature names its extra when missing.

- the import time after Pinocchio's own import (and numpy's, which it brings), best of 3
  (the machine is shared);
- none of the optional packages is imported by ``import aik_pin`` or a short ``track()``;
- the extras of ``pyproject.toml``: ``all`` is every runtime extra, the core has none of
  their packages, and every :func:`aik_pin.extras.require` names an extra that installs
  its module;
- every :class:`~aik_pin.errors.MissingExtra` site, with the module made unimportable
  (``sys.modules[name] = None``), says the right ``pip install "aik_pin[EXTRA]"``; the
  CLI prints it as one line and exits 2;
- (slow) the wheel installed without extras in a fresh venv tracks a circle.
"""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest
import wheel_helpers
from sweep_helpers import small_file

import aik_pin
from aik_pin.errors import MissingExtra
from aik_pin.extras import install_command

ROOT = Path(__file__).resolve().parents[1]
#: The folder that holds the aik_pin these tests import (the checkout under test).
SOURCE = Path(aik_pin.__file__).resolve().parents[1]
#: Optional packages ``import aik_pin`` must leave alone.
HEAVY = ("matplotlib", "distributed", "dask", "meshcat", "numba", "mujoco", "playwright")
#: The budget of ``import aik_pin`` without Pinocchio's own import [s].
IMPORT_BUDGET = 0.5
#: The runtime extras that ``all`` gathers.
RUNTIME_EXTRAS = ("plot", "viewer", "dask", "fast", "mujoco", "bench", "motion", "peers", "live")
#: Python source: the paper's three-link circle for DURATION s with CSOSM-AIK (Table 1).
TRACK = """
result = aik_pin.track(
    aik_pin.robots.three_link(),
    aik_pin.trajectories.preset("paper-three-link"),
    aik_pin.CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    q0=[math.pi, -math.pi / 2, -math.pi / 2],
    duration=DURATION,
    dt=1e-3,
)
"""


def _env(tmp_path: Path) -> dict[str, str]:
    """This checkout first on the path; bytecode cached under ``tmp_path`` (as an installed
    package has it) even when the environment says not to write any."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = os.pathsep.join([str(SOURCE), str(ROOT / "tests")])
    env["PYTHONPYCACHEPREFIX"] = str(tmp_path / "pyc")
    return env


def _python(code: str, env: dict[str, str], cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
    )


def cumulative_seconds(stderr: str) -> dict[str, float]:
    """Each module's cumulative import time [s] from ``-X importtime`` output."""
    found: dict[str, float] = {}
    for line in stderr.splitlines():
        parts = line.removeprefix("import time:").split("|")
        if len(parts) == 3 and parts[1].strip().isdigit():
            found.setdefault(parts[2].strip(), int(parts[1]) * 1e-6)
    return found


def test_import_time_without_pinocchio_is_under_budget(tmp_path: Path) -> None:
    """Pinocchio (with numpy, which it imports) is imported first; ``aik_pin``'s cumulative
    time is then what aik_pin adds to it."""
    env = _env(tmp_path)
    code = "import pinocchio; import aik_pin"
    warm = _python(code, env, tmp_path)  # writes the bytecode cache
    assert warm.returncode == 0, warm.stderr
    own = []
    for _ in range(3):
        proc = _python(code, env, tmp_path, "-X", "importtime")
        assert proc.returncode == 0, proc.stderr[-2000:]
        own.append(cumulative_seconds(proc.stderr)["aik_pin"])
    assert min(own) < IMPORT_BUDGET, (
        f"import aik_pin after pinocchio took {[round(t, 3) for t in own]} s (load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)"
    )


def test_import_time_lines_are_parsed() -> None:
    stderr = (
        "import time: self [us] | cumulative | imported package\n"
        "import time:      1200 |     150000 |     pinocchio\n"
        "import time:       400 |     420000 | aik_pin\n"
    )
    assert cumulative_seconds(stderr) == pytest.approx({"pinocchio": 0.15, "aik_pin": 0.42})


@pytest.mark.slow
def test_no_optional_package_is_imported_until_a_feature_uses_it(tmp_path: Path) -> None:
    code = textwrap.dedent(
        f"""
        import json, math, sys
        heavy = {HEAVY!r}
        seen = {{}}
        import aik_pin
        seen["import aik_pin"] = [m for m in heavy if m in sys.modules]
        """
    )
    code += TRACK.replace("DURATION", "0.2")
    code += textwrap.dedent(
        """
        assert result.success
        seen["track"] = [m for m in heavy if m in sys.modules]
        import aik_pin.cli, aik_pin.experiment, aik_pin.plants, aik_pin.sweep
        seen["cli, experiment, plants, sweep"] = [m for m in heavy if m in sys.modules]
        print(json.dumps(seen))
        """
    )
    proc = _python(code, _env(tmp_path), tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    seen = json.loads(proc.stdout)
    assert seen == {
        "import aik_pin": [],
        "track": [],
        "cli, experiment, plants, sweep": [],
    }


def test_public_api() -> None:
    import aik_pin.sweep

    assert aik_pin.sweep.LocalEngine.__name__ == "LocalEngine"
    assert aik_pin.run_sweep is aik_pin.sweep.run_sweep
    assert aik_pin.MissingExtra is MissingExtra and issubclass(MissingExtra, ImportError)
    assert issubclass(aik_pin.InvalidDynamics, aik_pin.InvalidURDF)
    for name in aik_pin.__all__:
        assert getattr(aik_pin, name) is not None, name
    assert {"sweep", "run_sweep"} <= set(dir(aik_pin))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        aik_pin.nothing  # type: ignore[attr-defined]  # noqa: B018


# ----------------------------------------------------------------------- pyproject
def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[\[<>=!~; ]", r, maxsplit=1)[0].lower() for r in requirements}


def test_all_is_every_runtime_extra_and_the_core_has_none_of_them() -> None:
    project = _project()
    extras = project["optional-dependencies"]
    union = {r for name in RUNTIME_EXTRAS for r in extras[name]}
    assert set(extras["all"]) == union
    core = _names(project["dependencies"])
    assert not core & {"matplotlib", "meshcat", "distributed", "dask", "numba", "mujoco"}
    assert {"pin", "numpy", "scipy", "daqp", "yourdfpy", "example-robot-data"} <= core
    assert extras["docs"] == ["mkdocs>=1.6", "mkdocs-material>=9.5", "mkdocstrings[python]>=0.26"]


def _require_calls() -> list[tuple[str, str, str]]:
    """``(file, module, extra)`` of every ``require(...)`` in aik_pin; a module given by a
    variable is ``"?"``."""
    calls = []
    for path in sorted((ROOT / "aik_pin").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "require":
                module, extra = (getattr(a, "value", "?") for a in node.args[:2])
                calls.append((path.name, module, extra))
    return calls


def test_every_require_names_an_extra_that_installs_its_module() -> None:
    from aik_pin.bench.__main__ import NEEDS

    extras = _project()["optional-dependencies"]
    calls = _require_calls()
    assert len(calls) >= 12
    for where, module, extra in calls:
        assert extra in extras, (where, extra)
        needs = NEEDS if where == "__main__.py" and module == "?" else (module,)
        for name in needs:
            top = name.partition(".")[0]
            top = {"pink": "pin-pink"}.get(top, top)  # the module pink is the package pin-pink
            assert top in _names(extras[extra]), (where, name, extra)


# ----------------------------------------------------------------------- missing extras
def _says(extra: str) -> str:
    return re.escape(install_command(extra))


def test_run_sweep_without_matplotlib_stops_before_any_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingExtra, match=r"sweep\.png.*" + _says("plot")):
        aik_pin.run_sweep(small_file(tmp_path), tmp_path / "out", workers=1, progress=None)
    assert not (tmp_path / "out").exists()


def test_dask_sites_without_distributed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from aik_pin.sweep import DaskEngine
    from aik_pin.sweep.scheduler import connect

    monkeypatch.setitem(sys.modules, "distributed", None)
    address = "tcp://127.0.0.1:9"  # never reached: the extra is checked first
    with pytest.raises(MissingExtra, match=r"--scheduler.*" + _says("dask")):
        aik_pin.run_sweep(small_file(tmp_path), tmp_path / "out", scheduler=address)
    assert not (tmp_path / "out").exists()
    for make in (DaskEngine, connect):
        with pytest.raises(MissingExtra, match=_says("dask")):
            make(address)


def test_in_process_sites(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import numpy as np

    from aik_pin.bench import report, sweep_scaling
    from aik_pin.plants.mujoco_urdf import import_mujoco
    from aik_pin.sweep.figure import sweep_plot
    from aik_pin.viewer.browser import open_page

    blocked = ("matplotlib", "mujoco", "playwright", "psutil")
    for name in [m for m in sys.modules if m.split(".")[0] in blocked] + list(blocked):
        monkeypatch.setitem(sys.modules, name, None)  # submodules too, if imported before
    values = {"a": {k: np.ones(2) for k in ("IAE", "max_abs")} | {"success": np.ones(2, bool)}}
    with pytest.raises(MissingExtra, match=_says("plot")):
        sweep_plot(values, {"a": "tik"}, tmp_path / "s.png", title="t", units="m")
    assert not (tmp_path / "s.png").exists()
    with pytest.raises(MissingExtra, match="the MuJoCo plant .*" + _says("mujoco")):
        import_mujoco()
    page = tmp_path / "page.html"
    page.write_text("<html></html>")
    with pytest.raises(MissingExtra, match="Chromium .*" + _says("test")):
        with open_page(page):
            pass
    with pytest.raises(MissingExtra, match="benchmark's figures .*" + _says("bench")):
        report.plot_steps([], tmp_path / "steps.png")
    with pytest.raises(MissingExtra, match="sweep benchmark .*" + _says("bench")):
        sweep_scaling._cpu()


def test_bench_without_its_extra_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from aik_pin.cli import main

    monkeypatch.setitem(sys.modules, "numba", None)
    assert main(["bench", "--quick"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (
        f"aik-pin: error: aik-pin bench needs the numba package; install it with: "
        f"{install_command('bench')}\n"
    )


def test_sweep_command_without_matplotlib_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from aik_pin.cli import main

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["sweep", str(small_file(tmp_path)), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == (
        "aik-pin: error: a sweep's figure (sweep.png) needs the matplotlib package; install "
        f"it with: {install_command('plot')}\n"
    )


#: Run in a fresh interpreter where no optional package can be imported: the sites that
#: import their extra with the module itself (plotting, report, kernels) or with the
#: first name used (the viewer), and ``python -m aik_pin.viewer`` without meshcat.
MODULE_SITES = """
import contextlib, io, json, math, os, sys, importlib
for name in {heavy}:
    sys.modules[name] = None
from aik_pin.cli import main
from aik_pin.errors import MissingExtra
out = {{}}
for module, name in (("aik_pin.plotting", None), ("aik_pin.report", None),
                     ("aik_pin.viewer", "play"), ("aik_pin.sim.kernels", None)):
    try:
        found = importlib.import_module(module)
        if name is not None:
            getattr(found, name)
        out[module] = "imported"
    except MissingExtra as exc:
        out[module] = str(exc)
import runpy
sys.argv = ["aik_pin.viewer", "docs"]
err = io.StringIO()
with contextlib.redirect_stderr(err):
    try:
        runpy.run_module("aik_pin.viewer", run_name="__main__", alter_sys=True)
    except SystemExit as exc:
        out["viewer docs"] = [exc.code, err.getvalue()]
for argv in (["reproduce", "two-link", "--out", "rep"], ["view", "--no-serve", "x.toml"],
             ["run", {experiment!r}, "--view"]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    out[argv[0]] = [code, err.getvalue()]
from aik_pin.sim import compiled
os.environ[compiled.SWITCH] = "1"
import aik_pin
{track}
out["track"] = [compiled.available(), bool(result.success)]
print(json.dumps(out))
"""


@pytest.mark.slow
def test_module_level_sites_and_their_commands(tmp_path: Path) -> None:
    experiment = ROOT / "examples" / "three_link_eq45.toml"
    track = TRACK.replace("DURATION", "0.1")
    code = MODULE_SITES.format(heavy=HEAVY + ("psutil",), experiment=str(experiment), track=track)
    proc = _python(code, _env(tmp_path), tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    plot = f"needs the matplotlib package; install it with: {install_command('plot')}"
    viewer = f"needs the meshcat package; install it with: {install_command('viewer')}"
    assert out["aik_pin.plotting"] == f"drawing a figure {plot}"
    assert out["aik_pin.report"] == f"aik-pin reproduce {plot}"
    assert out["aik_pin.viewer"] == f"the meshcat viewer {viewer}"
    assert out["viewer docs"] == [
        2,
        f"python -m aik_pin.viewer: error: the meshcat viewer {viewer}\n",
    ]
    assert out["aik_pin.sim.kernels"] == (
        f"the compiled step needs the numba package; install it with: {install_command('fast')}"
    )
    assert out["reproduce"] == [2, f"aik-pin: error: aik-pin reproduce {plot}\n"]
    assert out["view"] == [2, f"aik-pin: error: the meshcat viewer {viewer}\n"]
    # run --view finds the missing viewer before running anything (no progress line)
    assert out["run"] == [2, f"aik-pin: error: the meshcat viewer {viewer}\n"]
    # without numba even AIK_PIN_COMPILED=1 runs the readable path
    assert out["track"] == [False, True]
    assert not (tmp_path / "rep").exists()


# ----------------------------------------------------------------------- a bare install
@pytest.mark.slow
def test_a_core_install_tracks_and_names_the_missing_extras(
    installed_wheel: wheel_helpers.Installed,
) -> None:
    """The wheel installed without extras (:func:`wheel_helpers.install`, checked before
    the extras are added): it tracks, brings no optional package, and names the extra."""
    out = installed_wheel.core
    assert Path(out["file"]).is_relative_to(installed_wheel.venv)
    assert out["success"] and max(out["max_abs"]) < 0.2, out
    assert out["installed"] == []
    assert out["plotting"] == (
        "drawing a figure needs the matplotlib package; install it with: "
        'pip install "aik_pin[plot]"'
    )

"""A law's structure comes from its description, and the registry of laws is read at call
time: a law registered after import, or by a module an experiment file ``imports``, runs
from TOML and in sweeps (this process, local worker processes, a Dask cluster).

Second opinions: CLIK, whose description a user's velocity-level law repeats (the same
run to the last bit); the ``aik-pin`` command in a fresh process, from a folder outside
the checkout, with nothing on ``PYTHONPATH`` but aik_pin itself.
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sweep_helpers import local_cluster

import aik_pin
from aik_pin import CLIK, InvalidExperiment, InvalidInput, LawDescription, Term, trajectories
from aik_pin.controllers.registry import LAWS
from aik_pin.experiment import load_experiment, run_experiment
from aik_pin.style import LAW_NAMES
from aik_pin.sweep import load_plan

ROOT = Path(__file__).resolve().parents[1]
Q0 = [math.pi, -math.pi / 2, -math.pi / 2]


# ----------------------------------------------------------------------- order from describe()
class Undeclared(aik_pin.Controller):
    """A velocity-level law that declares neither ``order`` nor ``state_names``."""

    law = "test-undeclared"
    gain_names = ("K",)

    def __init__(self, K: Any, **kwargs: Any):  # noqa: N803
        super().__init__(**kwargs)
        self.set_gains(K=K)

    def describe(self, gains: dict[str, np.ndarray]) -> LawDescription:
        return LawDescription(order=1, dim=gains["K"].size, command=(Term("e", gains["K"]),))


class DeclaresOrder(Undeclared):
    """The same law with a class-level ``order`` its description contradicts."""

    law = "test-declares-order"
    order = 2


class DeclaresStates(Undeclared):
    """The same law with class-level states its description does not have."""

    law = "test-declares-states"
    state_names = ("w",)


class DeclaresBoth(Undeclared):
    """The same law, declaring what its description says: accepted."""

    order = 1
    state_names: tuple[str, ...] = ()


def _run(arm: aik_pin.Arm, law: aik_pin.Controller) -> aik_pin.TrackingResult:
    circle = trajectories.preset("paper-three-link")
    return aik_pin.track(arm, circle, law, q0=Q0, duration=1.0, dt=1e-3)


def test_a_law_without_an_order_runs_at_its_described_order(three_link: aik_pin.Arm) -> None:
    law = Undeclared(K=20.0)
    assert (law.order, law.state_names) == (1, ())  # before binding: from describe_for
    result = _run(three_link, law)
    assert result.success and float(np.max(result.metrics["max_abs"])) < 1e-3
    clik = _run(three_link, CLIK(K=20.0))
    np.testing.assert_array_equal(result.q, clik.q)
    np.testing.assert_array_equal(result.error, clik.error)
    declared = _run(three_link, DeclaresBoth(K=20.0))
    np.testing.assert_array_equal(declared.q, clik.q)


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (DeclaresOrder, "declares order = 2 but its describe() gives order = 1"),
        (DeclaresStates, "declares state_names = ('w',) but its describe() gives state_names = ()"),
    ],
)
def test_a_declaration_that_contradicts_describe_is_refused(
    three_link: aik_pin.Arm, cls: type[Undeclared], message: str
) -> None:
    with pytest.raises(InvalidInput) as info:
        _run(three_link, cls(K=20.0))
    text = str(info.value)
    assert message in text and f"law {cls.law!r} ({cls.__name__})" in text
    assert "\n" not in text
    with pytest.raises(InvalidInput, match="comes from describe"):
        cls(K=20.0).bind(3)


def test_the_built_in_laws_declare_no_structure() -> None:
    for cls in (aik_pin.TIK, aik_pin.SOSMIK, aik_pin.CSOSMAIK, aik_pin.CLIK):
        assert "order" not in vars(cls) and "state_names" not in vars(cls)
    law = aik_pin.CSOSMAIK.matched(20.0)
    assert (law.order, law.state_names) == (2, ("integral", "s", "zeta_hat"))
    law.bind(3)
    assert law.state_names == law.description.states  # type: ignore[union-attr]
    assert (aik_pin.SOSMIK.matched(20.0).state_names, CLIK(K=1.0).order) == (("integral", "s"), 1)


# ----------------------------------------------------------------------- a law in a user's file
#: A velocity-level law in a user's module, registered on import; ``Kx`` is a gain no
#: built-in law has.
LAW_MODULE = """\
import aik_pin


@aik_pin.register_law
class ScaledP(aik_pin.Controller):
    law = "{law}"
    title = "scaled P"
    gain_names = ("Kx",)

    def __init__(self, Kx, **kwargs):
        super().__init__(**kwargs)
        self.set_gains(Kx=Kx)

    def describe(self, gains):
        return aik_pin.LawDescription(
            order=1, dim=gains["Kx"].size, command=(aik_pin.Term("e", gains["Kx"]),)
        )
"""

EXPERIMENT = """\
imports = ["{module}"]
name = "mine"
{sweep}
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.3
dt = 1e-3
[[controller]]
law = "{law}"
Kx = {gain}
"""
SWEEP = "[sweep]\nruns = 3\nseed = 5"
SWEPT = "{ uniform = [10.0, 30.0] }"


def _files(folder: Path, module: str, law: str, *, sweep: bool = False) -> Path:
    """``module.py`` (the law) and ``mine.toml`` (importing it) in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{module}.py").write_text(LAW_MODULE.format(law=law))
    path = folder / "mine.toml"
    text = EXPERIMENT.format(
        module=module, law=law, sweep=SWEEP if sweep else "", gain=SWEPT if sweep else "20.0"
    )
    path.write_text(text)
    return path


@pytest.fixture()
def module_name(request: pytest.FixtureRequest) -> Iterator[str]:
    """A module name of this test only; the module and its law are forgotten after it."""
    name = f"user_law_{request.node.name.split('[')[0][-24:]}_{os.getpid()}"
    before = dict(LAWS)
    try:
        yield name
    finally:
        sys.modules.pop(name, None)
        for key in set(LAWS) - set(before):
            LAWS.pop(key)


def test_imports_registers_the_law_before_the_file_is_checked(
    tmp_path: Path, module_name: str
) -> None:
    path = _files(tmp_path / "study", module_name, "scaled-p")
    search_path = list(sys.path)
    exp = load_experiment(path)
    assert exp.imports == (module_name,) and sys.path == search_path
    assert LAWS["scaled-p"].__module__ == module_name
    assert LAW_NAMES["scaled-p"] == "scaled P"  # the figures' names read the registry now
    (result,) = run_experiment(exp)
    assert result.law == "scaled-p" and result.success
    assert float(np.max(result.metrics["max_abs"])) < 1e-3
    load_experiment(path)  # a second load imports nothing again (no duplicate registration)


def test_a_sweep_over_a_registered_laws_gain(tmp_path: Path, module_name: str) -> None:
    path = _files(tmp_path / "study", module_name, "scaled-p-sweep", sweep=True)
    plan = load_plan(path)
    assert plan.imports == (module_name,) and plan.folder == str(tmp_path / "study")
    assert [d.column for d in plan.spec.distributions] == ["controller.0.Kx"]
    outcome = aik_pin.run_sweep(path, tmp_path / "out", workers=1, progress=None)
    assert outcome.success and outcome.total == 3
    table = _table(tmp_path / "out" / "runs.csv")
    assert {r["law"] for r in table} == {"scaled-p-sweep"}
    assert len({r["controller.0.Kx"] for r in table}) == 3


def test_a_sweep_over_an_unknown_laws_gain_names_the_law(tmp_path: Path) -> None:
    path = tmp_path / "unknown.toml"
    text = EXPERIMENT.format(module="x", law="nowhere-law", sweep=SWEEP, gain=SWEPT)
    path.write_text(text.split("\n", 1)[1])  # without imports
    with pytest.raises(InvalidExperiment, match=r"#1: unknown law 'nowhere-law'.*imports"):
        load_experiment(path)


@pytest.mark.parametrize(
    ("module", "found"),
    [
        ("no_such_module_for_aik_pin", "ModuleNotFoundError: No module named"),
        ("broken_law_module", "RuntimeError: no law here"),
    ],
)
def test_a_module_that_does_not_import_is_one_line(tmp_path: Path, module: str, found: str) -> None:
    (tmp_path / "broken_law_module.py").write_text('raise RuntimeError("no law here\\n!")\n')
    path = tmp_path / "bad.toml"
    path.write_text(EXPERIMENT.format(module=module, law="tik", sweep="", gain="1.0"))
    with pytest.raises(InvalidExperiment) as info:
        load_experiment(path)
    text = str(info.value)
    assert f"imports: cannot import {module!r}" in text and found in text and "\n" not in text
    assert module not in sys.modules


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ('"mylaw"', "expected imports to be a list of module names"),
        ('["my-law"]', "expected module names such as my_laws"),
        ('[".relative"]', "expected module names such as my_laws"),
        ("[3]", "expected module names such as my_laws"),
    ],
)
def test_a_bad_imports_value_is_refused(value: str, message: str) -> None:
    text = EXPERIMENT.format(module="x", law="tik", sweep="", gain="1.0")
    text = text.replace('imports = ["x"]', f"imports = {value}")
    with pytest.raises(InvalidExperiment, match=message):
        load_experiment(text)


# ----------------------------------------------------------------------- the command
def _cli(cwd: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """``python -m aik_pin.cli`` from ``cwd``, with only aik_pin's checkout importable."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
        check=False,
    )


def _table(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow
def test_the_command_runs_and_sweeps_a_law_from_imports(tmp_path: Path) -> None:
    path = _files(tmp_path / "study", "mylaw", "scaled-p")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    done = _cli(elsewhere, "run", str(path), "--json", "--quiet")
    assert done.returncode == 0, done.stderr
    (controller,) = json.loads(done.stdout)["controllers"]
    assert controller["law"] == "scaled-p" and controller["success"]

    swept = _files(tmp_path / "sweep", "mylaw", "scaled-p", sweep=True)
    done = _cli(elsewhere, "sweep", str(swept), "--out", "out", "--workers", "2", "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["runs"] == 3 and summary["controllers"]["scaled-p"]["success_rate"] == 1.0
    table = _table(elsewhere / "out" / "runs.csv")
    assert len({r["controller.0.Kx"] for r in table}) == 3


@pytest.mark.slow
def test_the_command_names_a_missing_module_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "missing.toml"
    path.write_text(EXPERIMENT.format(module="mylaw_not_here", law="tik", sweep="", gain="1.0"))
    for command in (("run", str(path)), ("sweep", str(path), "--out", "out")):
        done = _cli(tmp_path, *command)
        assert done.returncode == 2, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert "cannot import 'mylaw_not_here'" in done.stderr
        assert "ModuleNotFoundError" in done.stderr


@pytest.mark.slow
def test_dask_workers_import_the_files_modules(tmp_path: Path) -> None:
    """Workers that never saw the law (processes spawned before it existed) import it."""
    from distributed import Client

    path = _files(tmp_path / "study", "mylaw", "scaled-p", sweep=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    with local_cluster() as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        with Client(cluster) as client:
            seen = client.run(lambda: "mylaw" in sys.modules)
            assert not any(seen.values())
            relative = os.path.relpath(path, elsewhere)  # not found from the workers' folder
            done = _cli(
                elsewhere, "sweep", relative, "--out", "out", "--scheduler", address, "--json"
            )
            assert done.returncode == 0, done.stderr
            assert all(client.run(lambda: "mylaw" in sys.modules).values())
    local = _cli(elsewhere, "sweep", relative, "--out", "local", "--workers", "1", "--json")
    assert local.returncode == 0, local.stderr

    def without_times(rows: list[dict[str, str]]) -> list[dict[str, str]]:
        return sorted(
            ({k: v for k, v in r.items() if k != "wall_s"} for r in rows),
            key=lambda r: int(r["run"]),
        )

    dask_rows = without_times(_table(elsewhere / "out" / "runs.csv"))
    assert len(dask_rows) == 3 and {r["law"] for r in dask_rows} == {"scaled-p"}
    assert dask_rows == without_times(_table(elsewhere / "local" / "runs.csv"))

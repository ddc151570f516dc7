"""The public API: one order of ``Tracker``'s arguments, one meaning per name (the old
names still work, with a DeprecationWarning that names the new one), a law written with
public names only, one-line results and commands, plain ``--help`` texts."""

from __future__ import annotations

import ast
import importlib.util
import io
import json
import math
import os
import re
import subprocess
import sys
import tomllib
import warnings
from collections.abc import Callable, Iterator
from contextlib import redirect_stdout
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

import aik_pin
from aik_pin import TIK, DampedInverse, JointLimits, TrackingResult, trajectories
from aik_pin.controllers import LimitedInverse
from aik_pin.controllers.registry import LAWS
from aik_pin.experiment import build_controller, load_experiment
from aik_pin.plants import DynamicEdits

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([math.pi, -math.pi / 2, -math.pi / 2])

#: A law written as a user would, outside aik_pin, with aik_pin's public names only: TIK's
#: structure (``terms = "pd"``) or its proportional part alone (``terms = "p"``).
USER_LAW = '''\
"""A proportional-derivative law on aik_pin's public names."""

import aik_pin


@aik_pin.register_law
class UserPD(aik_pin.Controller):
    law = "user-pd"
    title = "user PD"
    order = 2
    gain_names = ("Kp", "Kd")
    option_values = {"terms": ("pd", "p")}

    def __init__(self, Kp, Kd, *, terms="pd", **kwargs):
        super().__init__(**kwargs)
        self.terms = self.check_option("terms", terms)
        self.set_gains(Kp=Kp, Kd=Kd)

    def describe(self, gains):
        command = [aik_pin.Term("e", gains["Kp"])]
        if self.terms == "pd":
            command.append(aik_pin.Term("edot", gains["Kd"]))
        return aik_pin.LawDescription(order=2, dim=gains["Kp"].size, command=tuple(command))

    @classmethod
    def matched_gains(cls, bandwidth):
        return {"Kp": bandwidth**2, "Kd": 2.0 * bandwidth}
'''

EXPERIMENT = """\
name = "user"
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.3
dt = 1e-3
[[controller]]
law = "user-pd"
label = "mine"
Kp = 400.0
Kd = 40.0
[[controller]]
law = "tik"
Kp = 400.0
Kd = 40.0
[[controller]]
law = "user-pd"
label = "p only"
bandwidth = 20.0
terms = "p"
"""
#: The experiment's case with one TIK table, for files that add a table to it.
CASE = EXPERIMENT.split("[[controller]]")[0]
TIK_TABLE = '[[controller]]\nlaw = "tik"\nKp = 400.0\nKd = 40.0\n'


@pytest.fixture(scope="module")
def circle() -> trajectories.Trajectory:
    return trajectories.preset("paper-three-link")


def _tik() -> TIK:
    return TIK(Kp=400.0, Kd=40.0)


def _short(arm: aik_pin.Arm, trajectory: Any, law: Any, **kwargs: Any) -> TrackingResult:
    return aik_pin.track(arm, trajectory, law, q0=Q0, duration=0.05, dt=1e-3, **kwargs)


def _ticks(tracker: aik_pin.Tracker, n: int = 5) -> np.ndarray:
    tracker.reset(Q0)
    return np.array([tracker.step(k * 1e-3, Q0, np.zeros(3)).qddot for k in range(n)])


# ----------------------------------------------------------------------- 1. Tracker order
def test_tracker_takes_the_order_of_track(three_link: aik_pin.Arm, circle: Any) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        new = _ticks(aik_pin.Tracker(three_link, circle, _tik(), period=1e-3, compiled=False))
        named = _ticks(
            aik_pin.Tracker(
                three_link, controller=_tik(), trajectory=circle, period=1e-3, compiled=False
            )
        )
    with pytest.warns(DeprecationWarning, match=r"use Tracker\(arm, trajectory, controller\)"):
        old = aik_pin.Tracker(three_link, _tik(), circle, period=1e-3, compiled=False)  # type: ignore[arg-type]
    np.testing.assert_array_equal(_ticks(old), new)
    np.testing.assert_array_equal(named, new)


def test_tracker_still_refuses_what_is_not_a_law(three_link: aik_pin.Arm, circle: Any) -> None:
    with pytest.raises(aik_pin.InvalidInput, match="expected an aik_pin Controller, got str"):
        aik_pin.Tracker(three_link, circle, "tik")  # type: ignore[arg-type]


# ----------------------------------------------------------------------- 2. one meaning a name
def _old_names(arm: aik_pin.Arm, circle: Any) -> list[tuple[str, Callable[[], Any], Any]]:
    """(the new name in the message, a use of the old name, what the new name gives)."""
    law = TIK(Kp=400.0, Kd=40.0, inverse=DampedInverse(threshold=0.1))
    result = _short(arm, circle, _tik(), joint_limits=True)
    tracker = aik_pin.Tracker(arm, circle, _tik(), period=1e-3, joint_limits=True)
    tracker.reset(Q0)
    command = tracker.step(0.0, Q0, np.zeros(3))
    limits = JointLimits.from_model(arm.model)
    limited = LimitedInverse(limits, 2, DampedInverse(threshold=0.2))
    edits = DynamicEdits(joint_damping=0.3)
    jac = np.array([[1.0, 0.0], [0.0, 1e-3]])
    exp = load_experiment(CASE + "[limits]\nmargin = 0.01\n" + TIK_TABLE)
    return [
        ("TIK(inverse=...)", lambda: TIK(Kp=1.0, Kd=1.0, damping=law.inverse).inverse, law.inverse),
        ("TIK.inverse", lambda: law.damping, law.inverse),
        (
            "DampedInverse.damping_factor()",
            lambda: DampedInverse().damping(jac),
            0.05 * 0.9996**0.5,
        ),
        ("Command.damping_factor", lambda: command.damping, command.damping_factor),
        ("TrackingResult.damping_factor", lambda: result.damping, result.damping_factor),
        ("TrackingResult.limit_report", lambda: result.limits, result.limit_report),
        ("track(joint_limits=...)", lambda: _short(arm, circle, _tik(), limits=True).q, result.q),
        (
            "Tracker(joint_limits=...)",
            lambda: aik_pin.Tracker(arm, circle, _tik(), limits=limits).joint_limits,
            limits,
        ),
        ("Tracker.joint_limits", lambda: tracker.limits, tracker.joint_limits),
        (
            "LimitedInverse(joint_limits=...)",
            lambda: LimitedInverse(limits=limits, order=2).joint_limits,
            limits,
        ),
        (
            "LimitedInverse(inverse=...)",
            lambda: LimitedInverse(limits, 2, damping=law.inverse).inverse,
            law.inverse,
        ),
        ("LimitedInverse.joint_limits", lambda: limited.limits, limits),
        ("LimitedInverse.inverse", lambda: limited.damping, limited.inverse),
        ("DynamicEdits(joint_damping=...)", lambda: DynamicEdits(damping=0.3), edits),
        ("DynamicEdits.joint_damping", lambda: edits.damping, 0.3),
        ("Experiment.joint_limits", lambda: exp.limits, exp.joint_limits),
        (
            "TrackingResult(damping_factor=...)",
            lambda: _rebuilt(result, damping=result.damping_factor),
            result,
        ),
    ]


def _rebuilt(result: TrackingResult, **old: Any) -> TrackingResult:
    """``result`` built again from its fields, some under their old names."""
    fields = {name: getattr(result, name) for name in result.__dataclass_fields__}
    fields.pop("damping_factor")
    return TrackingResult(**fields, **old)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, TrackingResult):
        return bool(
            np.array_equal(a.damping_factor, b.damping_factor) and a.summary() == b.summary()
        )
    if isinstance(a, np.ndarray):
        return bool(np.array_equal(a, b))
    if isinstance(a, float):
        return math.isclose(a, b, rel_tol=1e-12)
    return bool(a == b or a is b)


def test_every_old_name_warns_with_the_new_one_and_gives_the_same(
    three_link: aik_pin.Arm, circle: Any
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # the new names never warn
        cases = _old_names(three_link, circle)
    assert len(cases) == 17
    for new, use, expected in cases:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            value = use()
        deprecations = [w for w in seen if issubclass(w.category, DeprecationWarning)]
        assert deprecations, new
        assert f"use {new}" in str(deprecations[0].message), (new, str(deprecations[0].message))
        assert deprecations[0].filename == __file__, (new, deprecations[0].filename)  # the caller
        assert _same(value, expected), new


def test_the_mujoco_plant_takes_joint_damping() -> None:
    pytest.importorskip("mujoco")
    from aik_pin.plants import MuJoCoPlant

    with pytest.warns(DeprecationWarning, match=r"use MuJoCoPlant\(joint_damping=\.\.\.\)"):
        old = MuJoCoPlant(damping=(0.1, 0.2))
    assert old.edits == MuJoCoPlant(joint_damping=(0.1, 0.2)).edits
    assert old.edits.record()["damping"] == [0.1, 0.2]  # the key of result files


def test_old_methods_of_a_law_still_work(three_link: aik_pin.Arm) -> None:
    law = TIK(Kp=1.0, Kd=1.0)
    with pytest.warns(DeprecationWarning, match=r"use TIK\.set_gains\(\)"):
        law._set_gains(Kp=4.0, Kd=2.0)
    with pytest.warns(DeprecationWarning, match=r"use CSOSMAIK\.check_option\(\)"):
        assert aik_pin.CSOSMAIK(1.0, 1.0, 1.0, 1.0)._option("form", "printed") == "printed"
    assert law.gains_for(3)["Kp"].tolist() == [4.0, 4.0, 4.0]
    sosmik = aik_pin.SOSMIK(1.0, 1.0, 1.0, 1.0, 0.0)
    with pytest.warns(DeprecationWarning, match=r"use SlidingSurfaceLaw\(form=\.\.\.\)"):
        sosmik._set_form("printed")
    assert (sosmik.form, sosmik.sign, sosmik.options()["form"]) == ("printed", -1.0, "printed")


def test_an_old_and_a_new_keyword_together_are_refused(three_link: aik_pin.Arm, circle: Any):
    with pytest.raises(TypeError, match=r"Tracker\(\) got both limits= and joint_limits="):
        aik_pin.Tracker(three_link, circle, _tik(), limits=True, joint_limits=True)
    with pytest.raises(TypeError, match=r"TIK\(\) got both damping= and inverse="):
        TIK(Kp=1.0, Kd=1.0, damping=DampedInverse(), inverse=DampedInverse())


def test_result_files_keep_their_keys(three_link: aik_pin.Arm, circle: Any, tmp_path: Path):
    """Files written now read like files written before the renaming: the arrays keep
    ``damping``, the sidecar ``limits``."""
    result = _short(three_link, circle, _tik(), joint_limits=True)
    npz, sidecar = result.save(tmp_path / "run")
    assert "damping" in np.load(npz).files and '"limits": {' in sidecar.read_text()
    loaded = TrackingResult.load(npz)
    np.testing.assert_array_equal(loaded.damping_factor, result.damping_factor)
    assert loaded.limit_report == result.limit_report and loaded.limit_report["enforced"]


def test_toml_inverse_table_and_its_older_name_agree() -> None:
    table = {"law": "tik", "Kp": 1.0, "Kd": 1.0}
    new = build_controller({**table, "inverse": {"threshold": 0.2, "max_damping": 0.1}})
    old = build_controller({**table, "damping": {"threshold": 0.2, "max_damping": 0.1}})
    assert new.inverse == old.inverse == DampedInverse(0.2, 0.1)
    assert new.options() == old.options()
    with pytest.raises(aik_pin.InvalidExperiment, match="give the damped inverse's table once"):
        build_controller({**table, "inverse": {}, "damping": {}})
    with pytest.raises(aik_pin.InvalidExperiment, match=r"inverse: unknown key 'lambda'"):
        build_controller({**table, "inverse": {"lambda": 0.1}})


def test_toml_joint_damping_and_its_older_name_agree() -> None:
    pytest.importorskip("mujoco")
    base = CASE + TIK_TABLE
    plant = '[plant]\nengine = "mujoco"\n'
    new = load_experiment(base + plant + "joint_damping = [0.1, 0.2, 0.3]\n").plant
    old = load_experiment(base + plant + "damping = [0.1, 0.2, 0.3]\n").plant
    assert new == old and new.options["joint_damping"] == (0.1, 0.2, 0.3)
    with pytest.raises(aik_pin.InvalidExperiment, match="give joint_damping once"):
        load_experiment(base + plant + "damping = 0.1\njoint_damping = 0.1\n")


# ----------------------------------------------------------------------- 3. a user's law
def test_the_law_file_uses_public_names_only() -> None:
    tree = ast.parse(USER_LAW)
    used = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    from_aik = {
        n.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute)
        and isinstance(n.value, ast.Name)
        and n.value.id == "aik_pin"
    }
    assert from_aik == {"Controller", "LawDescription", "Term", "register_law"}
    assert from_aik <= set(aik_pin.__all__)
    assert not [name for name in used if name.startswith("_") and not name.endswith("__")]


@pytest.fixture()
def user_law(tmp_path: Path) -> Iterator[ModuleType]:
    """The law file imported from outside the package, registered; unregistered after."""
    path = tmp_path / "user_pd_law.py"
    path.write_text(USER_LAW)
    spec = importlib.util.spec_from_file_location("user_pd_law", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        LAWS.pop("user-pd", None)


def test_a_user_law_runs_through_track_and_tracker(
    user_law: ModuleType, three_link: aik_pin.Arm, circle: Any
) -> None:
    law = user_law.UserPD(Kp=400.0, Kd=40.0)
    assert LAWS["user-pd"] is user_law.UserPD
    mine, tik = _short(three_link, circle, law), _short(three_link, circle, _tik())
    assert mine.law == "user-pd" and mine.options["terms"] == "pd" and mine.success
    np.testing.assert_array_equal(mine.q, tik.q)  # TIK's structure, so TIK's run exactly
    proportional = _short(three_link, circle, user_law.UserPD(400.0, 40.0, terms="p"))
    assert not np.array_equal(proportional.q, tik.q)
    tracker = aik_pin.Tracker(three_link, circle, user_law.UserPD.matched(20.0), period=1e-3)
    reference = aik_pin.Tracker(three_link, circle, TIK.matched(20.0), period=1e-3)
    np.testing.assert_allclose(_ticks(tracker), _ticks(reference), rtol=1e-12, atol=1e-12)
    with pytest.raises(aik_pin.InvalidInput, match="unknown terms 'pid'"):
        user_law.UserPD(1.0, 1.0, terms="pid")


def test_a_user_law_runs_from_a_toml_file_in_process(user_law: ModuleType) -> None:
    results = aik_pin.experiment.run_experiment(load_experiment(EXPERIMENT))
    mine, tik, proportional = results
    assert (mine.law, proportional.options["terms"]) == ("user-pd", "p")
    np.testing.assert_array_equal(mine.error, tik.error)


def _installed(folder: Path, name: str, entry: str) -> None:
    """A distribution in ``folder`` (as pip writes one) whose entry point adds a law."""
    info = folder / f"{name}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[aik_pin.laws]\n{entry}\n")


def _cli(folder: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT)])}
    return subprocess.run(
        [sys.executable, "-m", "aik_pin.cli", *args],
        capture_output=True,
        text=True,
        cwd=folder,
        env=env,
        timeout=300,
    )


@pytest.mark.slow
def test_aik_pin_run_finds_an_installed_law(tmp_path: Path) -> None:
    (tmp_path / "user_pd_law.py").write_text(USER_LAW)
    (tmp_path / "user.toml").write_text(EXPERIMENT)
    _installed(tmp_path, "user_pd_law", "user-pd = user_pd_law:UserPD")
    _installed(tmp_path, "ghost_law", "ghost = no_such_module_here:Ghost")
    proc = _cli(tmp_path, "run", "user.toml", "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    mine, tik, proportional = json.loads(proc.stdout)["controllers"]
    assert (mine["law"], mine["label"], proportional["label"]) == ("user-pd", "mine", "p only")
    assert mine["success"] and mine["metrics"] == tik["metrics"]
    assert proportional["success"] and proportional["metrics"] != tik["metrics"]

    (tmp_path / "ghost.toml").write_text(EXPERIMENT.replace('law = "user-pd"', 'law = "ghost"'))
    proc = _cli(tmp_path, "run", "ghost.toml")
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "unknown law 'ghost'" in proc.stderr and "user-pd" in proc.stderr
    assert "the entry point 'ghost' did not load" in proc.stderr
    assert "No module named 'no_such_module_here'" in proc.stderr


# ----------------------------------------------------------------------- 4. one-line prints
def test_a_result_prints_as_one_line(three_link: aik_pin.Arm, circle: Any) -> None:
    result = _short(three_link, circle, _tik())
    text, short = str(result), repr(result)
    assert "\n" not in text and "\n" not in short and len(text) < 300 and len(short) < 200
    assert text.startswith("tik (tik): ok, 51 samples to t = 0.05 s; IAE x ")
    assert re.search(r"IAE x \S+ m s, y \S+ m s, phi \S+ rad s; max \|e\| x \S+ m,", text)
    assert short.startswith("TrackingResult(label='tik', law='tik', success=True, steps=51")
    failed = _short(three_link, circle, TIK(Kp=1e9, Kd=1.0), max_joint_speed=10.0)
    assert "FAILED (" in str(failed) and "\n" not in str(failed)


def test_a_command_prints_as_one_line(three_link: aik_pin.Arm, circle: Any) -> None:
    tracker = aik_pin.Tracker(three_link, circle, _tik(), period=1e-3, compiled=False)
    tracker.reset(Q0)
    command = tracker.step(0.0, Q0, np.zeros(3))
    assert "\n" not in repr(command) and len(repr(command)) < 150
    assert repr(command).startswith("Command(t=0 s, max |qddot| = ")
    assert command == tuple(command)  # still a named tuple of its fields


# ----------------------------------------------------------------------- 5., 6. texts
ROLES = re.compile(r"``|:(mod|func|class|meth|attr|data):`")


@pytest.mark.parametrize("command", ["", "run", "reproduce", "sweep", "view", "bench"])
def test_help_texts_are_plain(command: str) -> None:
    from aik_pin.cli import main

    out = io.StringIO()
    with redirect_stdout(out):
        try:
            code = main([*command.split(), "--help"])
        except SystemExit as exc:  # the bench runner's own parser
            code = exc.code
    assert code == 0
    text = out.getvalue()
    assert text.startswith(f"usage: aik-pin {command}".rstrip())
    assert not ROLES.search(text), text


def test_examples_readme_renders_as_markdown() -> None:
    text = (ROOT / "examples" / "README.md").read_text()
    lines = text.splitlines()
    table = [i for i, line in enumerate(lines) if line.startswith("|")]
    assert table == list(range(table[0], table[-1] + 1)), "a blank line breaks the table"
    listed = set(re.findall(r"^\| `([^`]+\.toml)`", text, flags=re.MULTILINE))
    assert listed == {p.name for p in (ROOT / "examples").glob("*.toml")}
    fence, headings, tables = False, [], []
    for line in lines:
        if line.startswith("```"):
            fence = not fence
        elif not fence and line.startswith("#"):  # a TOML comment here would be a heading
            headings.append(line)
        elif not fence and line.startswith("["):
            tables.append(line)
    assert not fence and headings == ["# Experiment files", "## Keys"] and not tables
    block = re.search(r"```toml\n(.*?)```", text, flags=re.DOTALL)
    assert block is not None
    keys = tomllib.loads(block[1])
    assert {"robot", "controller", "limits", "plant", "uncertainty", "sweep"} <= set(keys)
    assert "#   inverse = {" in block[1] and "# joint_damping = " in block[1]

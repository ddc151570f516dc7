"""First use, as a new user meets it (issue 13): every command as the user types it.

Commands the README shows run through the installed ``aik-pin`` console script (found
next to ``sys.executable``) in a subprocess whose working folder is a temporary directory
outside the checkout.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import psutil
import pytest

from aik_pin import TrackingResult, plotting, robots, track, trajectories
from aik_pin.controllers import TIK
from aik_pin.viewer import staging

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("aik-pin")
Q0 = [math.pi, -math.pi / 2, -math.pi / 2]

SHORT = """\
name = "short"
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.2
dt = 1e-3
integrator = "rk4"
[[controller]]
law = "tik"
Kp = 450.0
Kd = 450.0
[[controller]]
law = "csosm-aik"
Kp = 450.0
Kd = 200.0
Ki = 400.0
K1 = 150.0
[[uncertainty]]
kind = "jacobian-offset"
builtin = "paper-eq45"
at = 0.1
"""

#: A 5 m circle on the UR5 (reach 1.24 m): out of reach for every law.
FAR = """\
name = "far"
[robot]
example = "ur5"
frame = "tool0"
task = "position"
[trajectory]
type = "circle-relative"
radius = 5.0
period = 4.0
normal = [0.0, 0.0, 1.0]
[simulation]
q0 = [0.0, -1.2, 1.6, -1.9, -1.57, 0.0]
duration = 0.4
dt = 1e-3
[[controller]]
law = "tik"
Kp = 400.0
Kd = 40.0
[[controller]]
law = "clik"
K = 20.0
"""


def aik_pin(
    *args: str, cwd: Path, timeout: float = 300, umask: int | None = None
) -> subprocess.CompletedProcess[str]:
    """The installed console script, as a user runs it."""
    assert SCRIPT.is_file(), f"no console script next to {sys.executable}"
    return subprocess.run(
        [str(SCRIPT), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        preexec_fn=None if umask is None else (lambda: os.umask(umask)),  # noqa: PLW1509
    )


@pytest.fixture()
def user(tmp_path: Path) -> Path:
    """A working folder outside the checkout, with the two experiment files."""
    assert ROOT not in tmp_path.parents
    (tmp_path / "short.toml").write_text(SHORT)
    (tmp_path / "far.toml").write_text(FAR)
    return tmp_path


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A saved TIK result on the three-link arm (``results/tik.npz``)."""
    arm = robots.three_link()
    result = track(
        arm,
        trajectories.preset("paper-three-link"),
        TIK(Kp=450.0, Kd=450.0),
        q0=Q0,
        duration=0.5,
        dt=1e-3,
        label="TIK",
    )
    npz, _ = result.save(tmp_path_factory.mktemp("saved") / "results" / "tik")
    return npz


# --------------------------------------------------------------------- 1. view --html
def test_view_html_writes_the_page_and_exits(saved: Path, tmp_path: Path) -> None:
    start = time.monotonic()
    proc = aik_pin("view", "--result", str(saved), "--html", "tik.html", cwd=tmp_path, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - start < 60
    page = (tmp_path / "tik.html").read_text()
    assert "MeshCat.Viewer" in page and "aik-legend" in page
    # one line on stdout, the page; no server and no URL of one
    assert proc.stdout.splitlines() == ["aik-pin view: wrote tik.html"]
    assert "http" not in proc.stdout + proc.stderr and "7000" not in proc.stdout


def test_view_serves_only_without_html_or_with_serve() -> None:
    from aik_pin.cli import build_parser
    from aik_pin.viewer.command import serves

    parse = build_parser().parse_args
    assert not serves(parse(["view", "--result", "a.npz", "--html", "a.html"]))
    assert serves(parse(["view", "--result", "a.npz"]))
    assert serves(parse(["view", "--result", "a.npz", "--html", "a.html", "--serve"]))
    assert not serves(parse(["view", "--result", "a.npz", "--no-serve"]))


def test_view_html_leaves_no_server_behind(saved: Path, tmp_path: Path) -> None:
    """The export starts a loopback server for a moment; it is gone when the command ends."""
    before = {p.pid for p in psutil.process_iter()}
    proc = aik_pin("view", "--result", str(saved), "--html", "a.html", cwd=tmp_path, timeout=60)
    assert proc.returncode == 0, proc.stderr
    loopback = [
        p
        for p in psutil.process_iter(["cmdline"])
        if p.pid not in before and "aik_pin.viewer.loopback" in " ".join(p.info["cmdline"] or [])
    ]
    assert loopback == []


def test_view_missing_result_names_the_file_given(tmp_path: Path) -> None:
    proc = aik_pin("view", "--result", "nope.npz", "--html", "x.html", cwd=tmp_path, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == ["aik-pin: error: result file nope.npz not found"]
    proc = aik_pin("view", "--result", "nope", cwd=tmp_path, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith("aik-pin: error: result nope not found")


# --------------------------------------------------------------------- 2. bench
@pytest.mark.slow
def test_readme_names_the_extra_of_the_pink_comparison() -> None:
    readme = (ROOT / "README.md").read_text()
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert any(dep.startswith("pin-pink") for dep in extras["bench"])
    assert '".[bench]"' in readme and "pink" in readme


# --------------------------------------------------------------------- 3., 4. exit codes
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


def test_an_out_of_reach_track_says_unreachable() -> None:
    """``track()`` itself, on a circle wholly out of reach from t = 0."""
    arm = robots.two_link()  # reach 2.5 m
    far = trajectories.Circle(center=(5.0, 0.0), radius=0.2, period=2.0)
    with pytest.warns(RuntimeWarning, match="beyond the arm's reach"):
        r = track(arm, far, TIK(Kp=100.0, Kd=20.0), q0=[0.3, 1.2], duration=0.2, dt=1e-3)
    assert not r.success
    assert r.message.startswith("unreachable: 201 of 201 desired samples lie beyond")
    # a run that stops for another reason, with every sample in reach, says why it stopped
    near = trajectories.preset("paper-three-link")
    r = track(
        robots.three_link(), near, TIK(Kp=100.0, Kd=20.0), q0=Q0, duration=0.2, dt=1e-3,
        max_error=1e-9,
    )  # fmt: skip
    assert not r.success and r.message.startswith("diverged at t = ")


# --------------------------------------------------------------------- 5. units, rerun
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


def test_table_headers_carry_units(user: Path) -> None:
    proc = aik_pin("run", "short.toml", "--quiet", cwd=user)
    assert proc.returncode == 0
    head = proc.stdout.splitlines()[1:4]
    assert head[0].split()[3:] == [
        "ISE", "IAE", "ITAE", "max_abs", "chattering", "unreachable", "limits"
    ]  # fmt: skip
    assert head[1].split() == ["x", "y", "phi"] * 4
    units = head[2].split()
    assert units[:3] == ["[m^2", "s]", "[m^2"]  # "[m^2 s]" split on its space
    assert "[rad/s^3]" in units and "[rad]" in units and "[m" in units


# --------------------------------------------------------------------- 6. file modes
@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_result_files_follow_the_umask(user: Path, umask: int, mode: int) -> None:
    proc = aik_pin("run", "short.toml", "--out", "results", "--quiet", cwd=user, umask=umask)
    assert proc.returncode == 0, proc.stderr
    files = sorted((user / "results").iterdir())
    assert [f.name for f in files] == [
        "short_csosm-aik.json",
        "short_csosm-aik.npz",
        "short_tik.json",
        "short_tik.npz",
    ]
    assert {oct(stat.S_IMODE(f.stat().st_mode)) for f in files} == {oct(mode)}


def test_outputs_are_ignored_by_git() -> None:
    ignored = (ROOT / ".gitignore").read_text().split()
    assert "/results/" in ignored and "/reproduction/" in ignored


# --------------------------------------------------------------------- 8. custom_urdf.py
ARM4 = """\
<robot name="arm4">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="2"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="2"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l4"/><child link="tool"/>
    <origin xyz="0 0 0.1"/></joint>
</robot>
"""


def test_custom_urdf_on_a_new_arm_starts_well_conditioned(tmp_path: Path) -> None:
    (tmp_path / "arm4.urdf").write_text(ARM4)
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "custom_urdf.py"), "arm4.urdf"]
        + ["--frame", "tool", "--headless", "--duration", "1.0"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "beyond the arm's reach" not in proc.stderr  # the circle is inside reach
    head, _, *rows = proc.stdout.splitlines()
    assert head.startswith("arm4: 4 joints, frame 'tool', 5 cm circle")
    q0 = np.array(json.loads(head.split("q0 = ")[1]))
    arm = robots.load_arm(tmp_path / "arm4.urdf", "tool", "position")
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    assert np.all(q0 >= lo + 0.1 * (hi - lo) - 1e-3) and np.all(q0 <= hi - 0.1 * (hi - lo) + 1e-3)
    sigma = np.linalg.svd(arm.jacobian(q0), compute_uv=False)[-1]
    assert sigma > 5 * np.linalg.svd(arm.jacobian(arm.neutral()), compute_uv=False)[-1]
    errors = {row.split()[0]: [float(v) for v in row.split()[1:]] for row in rows}
    assert set(errors) == {"tik", "sosmik", "csosm-aik", "clik"}
    assert all(0.0 <= e < 1.0 for pair in errors.values() for e in pair)  # [mm]


# --------------------------------------------------------------------- 9. viewer framing
def _projected(view: staging.View, pts: np.ndarray) -> np.ndarray:
    """Points in view coordinates: x and y over the half width and half height."""
    right, up, back = staging.camera_axes(view)
    rel = pts - (view.target + view.offset)
    depth = -rel @ back
    assert np.all(depth > 0)
    tan = math.tan(staging._HALF_FOV)
    return np.column_stack(
        [rel @ right / (depth * tan * staging._ASPECT), rel @ up / (depth * tan)]
    )


def test_camera_frames_a_small_circle_at_the_tip_of_a_long_arm() -> None:
    """The anthropomorphic case: 10 m of arm, a circle of 0.2 m radius at its tip."""
    arm = np.linspace([0.0, 0.0, 0.0], [6.2, 3.8, 4.2], 50)
    s = np.linspace(0.0, 2 * np.pi, 100)
    circle = np.column_stack([6.2 + 0.2 * np.cos(s), 3.8 + 0.2 * np.sin(s) * 0.6, 4.2 + 0.16 * s])
    view = staging.view(np.vstack([arm, circle]), circle)
    seen = _projected(view, np.vstack([arm, circle]))
    assert np.all(np.abs(seen) <= 1.0)  # everything in view
    ring = _projected(view, circle)
    assert np.ptp(ring[:, 1]) > 0.25 or np.ptp(ring[:, 0]) > 0.25  # and the circle is large
    # with the whole arm in the frame but the camera placed as for a big task, it was a dot
    wide = staging.View(view.target, np.array([1.0, -1.2, 0.7]) * 12.0, False, 1.0)
    assert np.ptp(_projected(wide, circle)[:, 1]) < 0.1


def test_docs_show_a_screenshot_of_each_arm() -> None:
    text = (ROOT / "README.md").read_text() + (ROOT / "docs" / "VIEWER.md").read_text()
    for name in ("three_link", "anthropomorphic", "two_link", "ur5", "panda"):
        png = ROOT / "docs" / f"viewer_{name}.png"
        assert png.stat().st_size > 10_000
        assert f"viewer_{name}.png" in text


# --------------------------------------------------------------------- 10. repr
def test_print_arm_is_one_line() -> None:
    code = "from aik_pin import robots; print(robots.example('ur5')); print([robots.two_link()])"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout.splitlines()
    assert out[0] == "Arm('ur5', 6 joints, frame 'tool0', task 'position' (x, y, z), reach 1.24 m)"
    assert out[1].startswith("[Arm('two-link', 2 joints, frame 'ee', task 'planar-position'")
    assert len(out) == 2


# --------------------------------------------------------------------- 12. figures
def _results(laws: list[str]) -> list[TrackingResult]:
    from aik_pin.experiment import build_controller

    gains = {"tik": {"Kp": 400.0, "Kd": 40.0}, "sosmik": {"Kp": 400.0, "Kd": 40.0, "Ki": 1.0,
             "K1": 20.0, "Kr": 1.0}, "csosm-aik": {"Kp": 400.0, "Kd": 40.0, "Ki": 1.0, "K1": 20.0},
             "clik": {"K": 20.0}}  # fmt: skip
    return [
        track(
            robots.three_link(),
            trajectories.preset("paper-three-link"),
            build_controller({"law": law, **gains[law]}),
            q0=Q0,
            duration=0.3,
            dt=1e-3,
        )
        for law in laws
    ]


def test_every_figure_has_one_legend_order() -> None:
    results = _results(["csosm-aik", "clik", "tik", "sosmik"])
    want = ["desired", "TIK", "SOSMIK", "CSOSM-AIK", "CLIK"]
    for fig in (
        plotting.time_series(results, "x", "x"),
        plotting.time_series(results, "error", "e"),
        plotting.path_figure(results, "path"),
    ):
        labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert [lab for lab in labels if lab in want] == [w for w in want if w in labels]
        assert labels.index("TIK") < labels.index("CSOSM-AIK")
    curves = {law: (np.array([1.0, 2.0]), np.array([1.0, 2.0])) for law in ("csosm-aik", "tik")}
    fig = plotting.sweep_figure({"a": curves}, "IAE")
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["TIK", "CSOSM-AIK"]


def test_path_figure_shows_the_desired_path_under_a_close_tracker() -> None:
    results = _results(["tik"])
    for r in results:
        for fig in (plotting.path_figure(results, "p"), plotting.time_series(results, "x", "x")):
            desired, tik = fig.axes[0].get_lines()[:2]
            assert desired.get_label() == "desired"
            assert desired.get_linewidth() > 2 * tik.get_linewidth()  # a band around the law
            assert desired.get_zorder() < tik.get_zorder()
        assert r.success


def test_spatial_path_figure_keeps_its_labels_inside() -> None:
    arm = robots.anthropomorphic()
    q0 = np.array([0.5286, -0.0166, 1.12])
    circle = trajectories.Circle(
        center=tuple(arm.task_pose(q0) - [0.2, 0.0, 0.0]),
        radius=0.2,
        period=1.0,
        u=(1.0, 0.0, 0.0),
        v=(0.0, 1.0, 0.0),
    )
    result = track(arm, circle, TIK(Kp=400.0, Kd=40.0), q0=q0, duration=0.3, dt=1e-3)
    fig = plotting.path_figure([result], "4.2 anthropomorphic, eq. (50) at 4 s: end-effector path")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    box, frame = fig.get_tightbbox(renderer), fig.bbox_inches
    assert box.x0 >= frame.x0 and box.y0 >= frame.y0
    assert box.x1 <= frame.x1 and box.y1 <= frame.y1
    ax = fig.axes[0]
    for label in (ax.xaxis.label, ax.yaxis.label, ax.zaxis.label):  # type: ignore[attr-defined]
        ext = label.get_window_extent(renderer)
        assert ext.x0 >= 0 and ext.y0 >= 0 and ext.x1 <= fig.bbox.x1 and ext.y1 <= fig.bbox.y1


def test_sweep_titles_say_the_gains_are_matched() -> None:
    from aik_pin.report.cases import SWEEPS

    text = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    for title, sweep in SWEEPS.items():
        assert ":" not in title and title[0].isupper()
        assert sweep.xlabel and title in text
    assert "every law at matched gains" in text or "matched gains" in text


# --------------------------------------------------------------------- 13. small things
def test_pytest_reports_skip_reasons() -> None:
    options = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]
    assert "-rs" in options["ini_options"]["addopts"].split()


def test_q0_as_printed_section_says_what_its_maximum_is() -> None:
    text = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    section = text[text.index("q0 as printed\n") :].split("\n## ")[0]
    assert "| start offset max abs(e(0)) [m] |" in section
    assert re.search(r"largest error is its start offset", section)
    rows = [line.split("|")[1:-1] for line in section.splitlines() if "Table 3 gains" in line]
    for row in rows:  # the whole-run maximum is the start offset; the band is far smaller
        assert float(row[3]) == float(row[4]) > max(float(row[1]), float(row[2]))

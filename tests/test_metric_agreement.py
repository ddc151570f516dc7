"""``aik-pin run``, ``aik-pin sweep`` and the report's helpers give the same metrics for the
same case: one definition (:mod:`aik_pin.sim.metrics`), read three ways."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from aik_pin import cli, run_sweep
from aik_pin.report.format import position_iae, position_max
from aik_pin.sim.metrics import AFTER_T, SWEEP_METRICS, after_transient, by_unit
from aik_pin.sweep.command import summary_table
from aik_pin.sweep.summary import controller_values

#: One case, as a plain experiment ({factor} = 1.1) and as a one-run sweep of it.
CASE = """\
name = "agree"
{sweep}
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = 0.9
dt = 1e-3
[[controller]]
law = "tik"
Kp = 400.0
Kd = 40.0
[[controller]]
law = "clik"
K = 20.0
[[uncertainty]]
kind = "link-scale"
factor = {factor}
[[uncertainty]]
kind = "jacobian-offset"
builtin = "paper-eq45"
at = 0.6
[[uncertainty]]
kind = "delay"
measure_ticks = 1
"""


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    folder = tmp_path_factory.mktemp("agree")
    plain = folder / "run.toml"
    plain.write_text(CASE.format(sweep="", factor="1.1"))
    swept = folder / "sweep.toml"
    swept.write_text(CASE.format(sweep="[sweep]\nruns = 1\nseed = 1", factor="{ grid = [1.1] }"))
    outcome = run_sweep(swept, folder / "out", workers=1, progress=None)
    with open(folder / "out" / "runs.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {"plain": plain, "rows": rows, "summary": outcome.summary, "folder": folder}


@pytest.fixture(scope="module")
def run_json(outputs: dict) -> dict:
    """What ``aik-pin run FILE --json`` prints."""
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(io.StringIO()):
        code = cli.main(["run", str(outputs["plain"]), "--json"])
    assert code == 0
    return json.loads(buffer.getvalue())


def _controllers(record: dict) -> dict[str, dict]:
    return {c["label"]: c for c in record["controllers"]}


@pytest.mark.slow  # a sweep and a run (about 15 s together)
def test_sweep_rows_hold_the_run_metrics_exactly(outputs: dict, run_json: dict):
    runs = _controllers(run_json)
    assert {r["label"] for r in outputs["rows"]} == set(runs)
    for row in outputs["rows"]:
        run = runs[row["label"]]
        for name in SWEEP_METRICS:
            for axis, value in zip(run["axes"], run["metrics"][name], strict=True):
                assert float(row[f"{name}_{axis}"]) == value, (row["label"], name, axis)
        assert float(row["chattering"]) == run["metrics"]["chattering"]
        assert row["within_limits"] == "true"  # the three-link arm has no joint limits
        assert run["limits"]["within"] is True


@pytest.mark.slow  # a sweep and a run (about 15 s together)
def test_summary_sums_only_axes_of_one_unit(outputs: dict, run_json: dict):
    summary = outputs["summary"]
    assert summary["units"] == ["m", "m", "rad"]
    assert summary["after_t"] == AFTER_T
    for label, run in _controllers(run_json).items():
        entry = summary["controllers"][label]
        metrics, units = run["metrics"], run["units"]
        for name, how in (("IAE", "sum"), ("IAE_after", "sum"), ("max_abs", "max"),
                          ("max_abs_after", "max"), ("max_abs_band", "max")):  # fmt: skip
            expected = by_unit(metrics[name], units, how=how)
            for unit, value in expected.items():
                stats = entry["by_unit"][unit][name]
                assert stats["median"] == pytest.approx(value, rel=1e-15)
                assert stats["median"] == stats["p95"] == stats["max"]  # one run
            for axis, value in zip(run["axes"], metrics[name], strict=True):
                assert entry["axes"][axis][name]["median"] == value
        # the key older readers use: still every axis
        assert entry["IAE"]["median"] == pytest.approx(sum(metrics["IAE"]), rel=1e-15)
        assert entry["max_abs"]["median"] == max(metrics["max_abs"])


@pytest.mark.slow  # a sweep and a run (about 15 s together)
def test_report_helpers_read_the_same_numbers(outputs: dict):
    """The report's position IAE and maxima (its tables, its Monte Carlo section) against
    the run's metrics and the sweep's rows."""
    from aik_pin.experiment import load_experiment, run_experiment

    results = {r.label: r for r in run_experiment(load_experiment(outputs["plain"]))}
    values = controller_values(outputs["rows"], ("x", "y"))
    for label, r in results.items():
        iae = float(np.sum(r.metrics["IAE"][:2]))
        assert position_iae(r) == pytest.approx(iae, rel=1e-15)
        assert values[label]["IAE"][0] == pytest.approx(position_iae(r), rel=1e-15)
        assert values[label]["max_abs"][0] == position_max(r)
        assert values[label]["max_abs_after"][0] == position_max(r, after=True)
        late = r.t >= AFTER_T
        assert position_max(r, after=True) == float(np.abs(r.error[late][:, :2]).max())
        assert position_max(r) == float(np.abs(r.error[:, :2]).max())


@pytest.mark.slow  # a sweep and a run (about 15 s together)
def test_the_sweep_table_prints_each_unit_with_its_unit(outputs: dict):
    text = summary_table(outputs["summary"])
    lines = text.splitlines()
    assert "IAE [unit s]" in lines[0] and f"after {AFTER_T:g} s [unit]" in lines[0]
    assert [line.split()[4] for line in lines[1:]] == ["m", "rad", "m", "rad"]


def test_after_transient_metrics_against_hand_sums():
    t = np.linspace(0.0, 2.0, 2001)
    e = np.stack([0.02 * np.exp(-5 * t), 0.001 * np.sin(3 * t) + 0.0005], axis=1)
    got = after_transient(t, e, after=0.5, band=1e-3)
    late = t >= 0.5
    np.testing.assert_allclose(got["IAE_after"], np.trapezoid(np.abs(e[late]), t[late], axis=0))
    np.testing.assert_allclose(got["ISE_after"], np.trapezoid(e[late] ** 2, t[late], axis=0))
    np.testing.assert_array_equal(got["max_abs_after"], np.abs(e[late]).max(axis=0))
    # axis 0 leaves the band at once and comes back when 0.02 exp(-5 t) <= 1e-3
    assert got["band_entry"][0] == pytest.approx(math.log(20) / 5, abs=1e-3)
    # axis 1 leaves it (|e| > 1e-3 near t = 0.52 s) and comes back
    first_out = t[np.argmax(np.abs(e[:, 1]) > 1e-3)]
    back = t[(t > first_out) & (np.abs(e[:, 1]) <= 1e-3)][0]
    assert got["band_entry"][1] == back
    assert got["max_abs_band"][1] == np.abs(e[t >= back, 1]).max()
    assert float(got["after_t"]) == 0.5


def test_an_error_that_never_leaves_the_band_enters_it_at_the_start():
    t = np.linspace(0.0, 1.0, 11)
    got = after_transient(t, np.full((11, 1), 1e-4))
    assert got["band_entry"][0] == 0.0 and got["max_abs_band"][0] == 1e-4

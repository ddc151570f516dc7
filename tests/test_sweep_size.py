"""Tests of a sweep's size: its table is checked once and each run's experiment is built when
the run runs, so a large sweep starts at once; absurd sizes are refused within a second.

Absurd: over ``MAX_RUNS``, or a table the machine's memory or disk cannot hold.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

import pytest
from sweep_helpers import SMALL, rows, small_file

import aik_pin as ap
from aik_pin.cli import main
from aik_pin.errors import InvalidExperiment, InvalidInput
from aik_pin.sweep import load_plan


@pytest.fixture()
def deadline() -> Iterator[None]:
    """Fail a test that takes more than 20 s (the eager plan built 8 ms per run)."""

    def expire(_signum: int, _frame: FrameType | None) -> None:
        raise TimeoutError("the sweep did not answer within 20 s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(20)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _sweep_file(directory: Path, runs: int) -> Path:
    path = directory / "big.toml"
    path.write_text(SMALL.format(runs=runs, seed=7, duration=0.05))
    return path


def test_a_billion_runs_are_refused_within_a_second(
    tmp_path: Path, deadline: None, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _sweep_file(tmp_path, 1_000_000_000)
    start = time.perf_counter()
    with pytest.raises(InvalidExperiment, match=r"2,000,000,000 runs .*at most 1,000,000"):
        load_plan(path)
    assert time.perf_counter() - start < 2.0
    start = time.perf_counter()
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert time.perf_counter() - start < 2.0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "at most 1,000,000" in err, err
    assert not (tmp_path / "out").exists()


def test_a_large_sweep_is_planned_at_once(tmp_path: Path, deadline: None) -> None:
    """400,000 runs: the plan is ready in well under a second (eagerly: about an hour)."""
    start = time.perf_counter()
    plan = load_plan(_sweep_file(tmp_path, 200_000))
    assert plan.spec.total == 400_000
    assert time.perf_counter() - start < 2.0
    exp = plan.experiment(399_999)  # built on demand, for any run
    assert exp.controllers[0].table["Kd"] == plan.sample(399_999)["controller.0.Kd"]


def test_a_table_larger_than_memory_is_refused_with_the_figure(
    tmp_path: Path, deadline: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    from aik_pin.sweep import table

    monkeypatch.setattr(table, "available_memory", lambda: 64 << 20)
    with pytest.raises(InvalidInput, match=r"400,000 runs .* about [\d.]+ GiB in memory"):
        ap.run_sweep(_sweep_file(tmp_path, 200_000), tmp_path / "out", workers=1, progress=None)
    assert not (tmp_path / "out").exists()


def test_a_late_run_the_experiment_refuses_stops_the_sweep_naming_it(
    tmp_path: Path, deadline: None
) -> None:
    """Runs past the first 16 are checked when they run: a refused one names its index,
    and the runs finished before it stay in the table (the grid key Kd, the slowest of
    the two grids, is -1 from run 32)."""
    text = SMALL.format(runs=16, seed=7, duration=0.02)
    text = text.replace("Kd = { normal = [40.0, 2.0] }", "Kd = { grid = [40.0, -1.0] }")
    path = tmp_path / "late.toml"
    path.write_text(text)
    plan = load_plan(path)  # runs 0..31 (Kd = 40, both scales) are fine; 32.. draw Kd = -1
    assert plan.spec.total == 64
    with pytest.raises(ap.InvalidGain, match=r"run 32 \(controller.0.Kd = -1"):
        ap.run_sweep(path, tmp_path / "out", workers=1, progress=None)
    kept = {r["run"] for r in rows(tmp_path / "out" / "runs.csv")}
    assert kept == {str(i) for i in range(32)}


def test_a_normal_sweep_gives_the_rows_it_gave_before(tmp_path: Path, deadline: None) -> None:
    """The sampled columns and the outcome of the small sweep (seed 7, 2 runs per grid
    point) are the values a plan built run by run gives: sampling depends on the seed and
    the run index only."""
    path = small_file(tmp_path, runs=2, duration=0.05)
    ap.run_sweep(path, tmp_path / "out", workers=1, progress=None)
    table = rows(tmp_path / "out" / "runs.csv")
    sampled = [
        (r["run"], r["label"], r["controller.0.Kd"], r["uncertainty.0.factor.0"],
         r["uncertainty.0.factor.2"], r["uncertainty.2.scale"], r["uncertainty.1.seed"],
         r["success"])
        for r in table
    ]  # fmt: skip
    expected = [
        ("0", "40.002460306714966", "1.15888552038783", "1.1", "0.5", "2028854884"),
        ("1", "40.69472353732086", "0.8447708977270738", "0.9", "0.5", "582607262"),
        ("2", "40.35023940881343", "0.9780612495870196", "0.9", "1.5", "1060258595"),
        ("3", "36.665441996659645", "1.1538268948475083", "0.9", "1.5", "1060801321"),
    ]
    assert sampled == [
        (run, label, *values, "true") for run, *values in expected for label in ("tik", "csosm-aik")
    ]
    iae = {(r["run"], r["label"]): float(r["IAE_x"]) for r in table}
    assert iae[("0", "tik")] == pytest.approx(3.20979114921291e-06, rel=1e-6)
    assert iae[("3", "csosm-aik")] == pytest.approx(1.2320836846401455e-06, rel=1e-6)

"""Tests of the sweep engines (:mod:`aik_pin.sweep.engines`): each gives the same table; resume,
kills, dead workers, the outputs."""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import time
from pathlib import Path

import psutil
import pytest
from sweep_helpers import ROOT, aik_pin, console_script, local_cluster, rows, small_file

import aik_pin as ap
from aik_pin.errors import InvalidInput
from aik_pin.sweep import DaskEngine, LocalEngine, load_plan
from aik_pin.sweep.engines import batches
from aik_pin.sweep.runs import run_batch
from aik_pin.sweep.table import SweepDirError


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, str]]]:
    """The small sweep (6 runs, 2 laws) on one worker, in this process."""
    directory = tmp_path_factory.mktemp("reference")
    path = small_file(directory)
    outcome = ap.run_sweep(path, directory / "out", workers=1, progress=None)
    assert outcome.total == 6 and outcome.resumed == 0
    return path, rows(directory / "out" / "runs.csv")


def test_one_row_per_run_and_controller(reference: tuple[Path, list[dict[str, str]]]) -> None:
    _, table = reference
    assert [(r["run"], r["label"]) for r in table] == [
        (str(i), label) for i in range(6) for label in ("tik", "csosm-aik")
    ]
    plan = load_plan(reference[0])
    assert table[4]["controller.0.Kd"] == repr(plan.sample(2)["controller.0.Kd"])
    assert all(r["success"] == "true" for r in table)
    expected = load_plan(reference[0]).experiment(0)
    from aik_pin.experiment import run_experiment

    first = run_experiment(expected)[0]
    limits = {None: "", True: "true", False: "false"}[first.within_limits]
    assert table[0]["within_limits"] == limits


def test_two_local_workers_give_the_same_rows(
    reference: tuple[Path, list[dict[str, str]]], tmp_path: Path
) -> None:
    path, table = reference
    ap.run_sweep(path, tmp_path / "out", workers=2, progress=None)
    assert rows(tmp_path / "out" / "runs.csv") == table


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_same_rows(
    reference: tuple[Path, list[dict[str, str]]], tmp_path: Path
) -> None:
    """A real LocalCluster (2 worker processes on 127.0.0.1): from Python and from the CLI."""
    path, table = reference
    with local_cluster() as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        outcome = ap.run_sweep(path, tmp_path / "python", scheduler=address, progress=None)
        done = aik_pin(
            "sweep", str(path), "--out", "cli", "--scheduler", address, "--json", cwd=tmp_path
        )
    assert done.returncode == 0, done.stderr
    assert rows(tmp_path / "python" / "runs.csv") == table
    assert rows(tmp_path / "cli" / "runs.csv") == table
    assert json.loads(done.stdout) == outcome.summary


def test_a_dead_local_worker_has_its_runs_rerun(
    reference: tuple[Path, list[dict[str, str]]],
) -> None:
    """SIGKILL one pool process after the first batch: a new pool runs what was lost."""
    path, table = reference
    plan = load_plan(path)
    got: dict[int, list[dict[str, object]]] = {}
    killed: list[int] = []

    def done(batch: tuple[int, ...], batch_rows: list[dict[str, object]]) -> None:
        for row in batch_rows:
            got.setdefault(int(row["run"]), []).append(row)  # type: ignore[call-overload]
        if not killed:
            me = psutil.Process()  # pool workers are forks: same command line, not a helper
            workers = [c for c in me.children() if c.cmdline() == me.cmdline()]
            assert workers
            killed.append(workers[0].pid)
            os.kill(workers[0].pid, signal.SIGKILL)

    engine = LocalEngine(2)
    engine.run(plan, [(i,) for i in range(6)], done)
    assert killed and engine.restarts == 1
    assert sorted(got) == list(range(6))
    for i in range(6):
        assert len(got[i]) == 2
    fresh = run_batch(plan, [3])
    assert [r["IAE_x"] for r in got[3]] == [r["IAE_x"] for r in fresh]
    assert any(r["run"] == "3" for r in table)


@pytest.mark.slow
def test_a_dead_dask_worker_has_its_runs_rerun(
    reference: tuple[Path, list[dict[str, str]]],
) -> None:
    """SIGKILL a Dask worker process after the first batch; its tasks run elsewhere."""
    path, _ = reference
    plan = load_plan(path)
    got: dict[int, list[dict[str, object]]] = {}
    with local_cluster() as cluster:
        engine = DaskEngine(cluster.scheduler_address)
        pids = list(engine.client.run(os.getpid).values())
        killed: list[int] = []

        def done(batch: tuple[int, ...], batch_rows: list[dict[str, object]]) -> None:
            for row in batch_rows:
                got.setdefault(int(row["run"]), []).append(row)  # type: ignore[call-overload]
            if not killed:
                killed.append(pids[0])
                os.kill(pids[0], signal.SIGKILL)

        try:
            engine.run(plan, [(i,) for i in range(6)], done)
        finally:
            engine.close()
    assert killed and sorted(got) == list(range(6))
    fresh = run_batch(plan, [5])
    assert [r["IAE_y"] for r in got[5]] == [r["IAE_y"] for r in fresh]


@pytest.mark.slow
def test_a_torn_table_resumes_without_duplicates(
    reference: tuple[Path, list[dict[str, str]]], tmp_path: Path
) -> None:
    path, table = reference
    out = tmp_path / "out"
    ap.run_sweep(path, out, workers=1, progress=None)
    csv_path = out / "runs.csv"
    lines = csv_path.read_text().splitlines(keepends=True)
    # keep runs 0-1, the first controller of run 2, and half of the next line
    csv_path.write_text("".join(lines[:6]) + lines[6][:25])
    outcome = ap.run_sweep(path, out, workers=1, progress=None)
    assert outcome.resumed == 2
    assert rows(csv_path) == table


@pytest.mark.slow
def test_out_refuses_another_file_or_seed_unless_force(
    reference: tuple[Path, list[dict[str, str]]], tmp_path: Path
) -> None:
    path, _ = reference
    out = tmp_path / "out"
    ap.run_sweep(path, out, workers=1, progress=None)
    other = small_file(tmp_path, seed=8, name="other")
    with pytest.raises(SweepDirError, match="--force"):
        ap.run_sweep(other, out, workers=1, progress=None)
    done = aik_pin("sweep", str(other), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2 and "seed 7" in done.stderr, done.stderr
    outcome = ap.run_sweep(other, out, workers=1, force=True, progress=None)
    assert outcome.resumed == 0 and outcome.summary["seed"] == 8


def test_a_foreign_runs_csv_is_refused(tmp_path: Path) -> None:
    path = small_file(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "runs.csv").write_text("a,b\n1,2\n")
    with pytest.raises(SweepDirError, match="did not write"):
        ap.run_sweep(path, tmp_path / "out", progress=None)


def test_summary_from_the_table(reference: tuple[Path, list[dict[str, str]]]) -> None:
    """summary.json against a second computation with the statistics module."""
    path, table = reference
    out = path.parent / "out"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 6 and summary["seed"] == 7
    for label in ("tik", "csosm-aik"):
        mine = [r for r in table if r["label"] == label]
        iae = sorted(sum(float(r[f"IAE_{a}"]) for a in ("x", "y", "phi")) for r in mine)
        worst = [max(float(r[f"max_abs_{a}"]) for a in ("x", "y", "phi")) for r in mine]
        entry = summary["controllers"][label]
        assert entry["runs"] == 6 and entry["success_rate"] == 1.0
        assert entry["IAE"]["median"] == pytest.approx(statistics.median(iae), rel=1e-12)
        # p95, linear between order statistics: rank 0.95 (n - 1)
        rank = 0.95 * (len(iae) - 1)
        lo = int(rank)
        p95 = iae[lo] + (rank - lo) * (iae[lo + 1] - iae[lo])
        assert entry["IAE"]["p95"] == pytest.approx(p95, rel=1e-12)
        assert entry["max_abs"]["max"] == max(worst)
    assert (out / "sweep.png").stat().st_size > 10_000


@pytest.mark.slow
def test_failed_runs_exit_3_with_every_output(tmp_path: Path) -> None:
    path = small_file(tmp_path)
    path.write_text(path.read_text().replace("dt = 1e-3", "dt = 1e-3\nmax_error = 0.001"))
    done = aik_pin("sweep", str(path), "--out", "out", "--json", "--workers", "1", cwd=tmp_path)
    assert done.returncode == 3, done.stderr
    summary = json.loads(done.stdout)
    assert summary["controllers"]["tik"]["success_rate"] < 1.0
    assert "success = false" in done.stderr
    assert {p.name for p in (tmp_path / "out").iterdir()} >= {"runs.csv", "summary.json",
                                                              "sweep.png"}  # fmt: skip


def test_batches_cover_every_pending_run_once(tmp_path: Path) -> None:
    plan = load_plan(small_file(tmp_path, runs=50))
    pending = [i for i in range(plan.spec.total) if i % 3]
    split = batches(plan, pending, workers=2)
    assert [i for b in split for i in b] == pending
    assert len(split) >= 8  # at least four batches per worker


@pytest.mark.slow
def test_sigkill_midway_then_rerun_equals_a_clean_run(
    reference: tuple[Path, list[dict[str, str]]], tmp_path: Path
) -> None:
    """The installed command from a temporary folder, killed with its workers, resumed."""
    path = small_file(tmp_path, runs=30, duration=0.5)
    clean = tmp_path / "clean"
    assert ap.run_sweep(path, clean, workers=1, progress=None).success
    out = tmp_path / "out"
    args = [console_script(), "sweep", str(path), "--out", str(out), "--workers", "2"]
    process = subprocess.Popen(
        args, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    csv_path = out / "runs.csv"
    while time.monotonic() < deadline and process.poll() is None:
        if csv_path.exists() and csv_path.read_text().count("\n") > 1 + 2 * 8:
            break
        time.sleep(0.02)
    assert process.poll() is None, "the sweep finished before it could be killed"
    os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=30)
    partial = rows(csv_path) if csv_path.exists() else []
    assert 0 < len({r["run"] for r in partial}) < 60
    done = subprocess.run(
        [*args, "--json"], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "already in" in done.stderr
    assert rows(csv_path) == rows(clean / "runs.csv")
    assert json.loads(done.stdout) == json.loads((clean / "summary.json").read_text())


@pytest.mark.slow
def test_a_local_sweep_resumed_on_a_dask_cluster_gives_the_same_table(tmp_path: Path) -> None:
    """``aik-pin sweep`` on two local workers, then on a Dask cluster after half of its
    table was cut: the second resumes the first and gives the same rows and summary."""
    example = "examples/sweep_three_link.toml"
    done = aik_pin("sweep", str(ROOT / example), "--out", "sweep", "--workers", "2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "200/200 runs" in done.stderr and "ETA" in done.stderr
    assert "csosm-aik" in done.stdout and "100.0%" in done.stdout
    first = rows(tmp_path / "sweep" / "runs.csv")
    assert len(first) == 600
    summary = json.loads((tmp_path / "sweep" / "summary.json").read_text())
    csv_path = tmp_path / "sweep" / "runs.csv"
    lines = csv_path.read_text().splitlines(keepends=True)
    csv_path.write_text("".join(lines[: 1 + 300]))  # the first 100 runs of 200
    with local_cluster() as cluster:
        address = cluster.scheduler_address
        done = aik_pin(
            "sweep", str(ROOT / example), "--out", "sweep", "--scheduler", address, "--json",
            cwd=tmp_path,
        )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "100 of 200 runs already in sweep" in done.stderr
    assert rows(csv_path) == first
    assert json.loads(done.stdout) == summary


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--workers", "0"), "expected workers as an integer >= 1"),
        (("--scheduler", "tcp://127.0.0.1:9"), "cannot reach the scheduler"),
        (("--scheduler", "tcp://127.0.0.1:9", "--workers", "2"), "has its own"),
    ],
)
@pytest.mark.slow
def test_bad_engine_options_are_refused_before_any_work(
    tmp_path: Path, extra: tuple[str, ...], message: str
) -> None:
    path = small_file(tmp_path)
    done = aik_pin("sweep", str(path), "--out", "out", *extra, cwd=tmp_path, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aik-pin: error: ") and message in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("workers", [2.7, "2", True, 0, -1])
def test_sweep_refuses_workers_that_are_not_a_positive_integer(
    tmp_path: Path, workers: object
) -> None:
    with pytest.raises(InvalidInput, match=r"expected workers as an integer >= 1"):
        ap.run_sweep(ROOT / "examples" / "sweep_three_link.toml", tmp_path, workers=workers)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []

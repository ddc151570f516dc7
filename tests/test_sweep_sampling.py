"""Tests of the ``[sweep]`` table (:mod:`aik_pin.sweep.sampling`,
:mod:`aik_pin.experiment.sweep_table`): distributions, per-run samples, the nominal case, bad
input.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from sweep_helpers import SMALL, aik_pin, small_file

from aik_pin import AikPinError, InvalidExperiment
from aik_pin.experiment import load_experiment
from aik_pin.sweep import draw, load_plan

ROOT = Path(__file__).resolve().parents[1]


def test_columns_are_toml_paths(tmp_path: Path) -> None:
    plan = load_plan(small_file(tmp_path))
    assert plan.spec.columns == (
        "controller.0.Kd",
        "uncertainty.0.factor.0",
        "uncertainty.0.factor.2",
        "uncertainty.2.scale",
        "uncertainty.1.seed",
    )
    assert plan.columns()[:3] == ("run", "label", "law")
    assert "IAE_phi" in plan.columns() and plan.columns()[-2:] == ("chattering", "wall_s")


def test_a_run_depends_on_the_seed_and_its_index_only(tmp_path: Path) -> None:
    plan = load_plan(small_file(tmp_path))
    assert plan.sample(4) == plan.sample(4) == load_plan(small_file(tmp_path)).sample(4)
    assert plan.sample(4) != plan.sample(5)
    other = load_plan(small_file(tmp_path, seed=8, name="other"))
    assert other.sample(4) != plan.sample(4)
    # the draw of run r is the r-th generator of SeedSequence([S, r]), in file order
    rng = np.random.default_rng(np.random.SeedSequence([7, 4]))
    kd, factor0 = rng.normal(40.0, 2.0), rng.uniform(0.8, 1.2)
    choice = (0.9, 1.1)[int(rng.integers(2))]
    assert plan.sample(4)["controller.0.Kd"] == kd
    assert plan.sample(4)["uncertainty.0.factor.0"] == factor0
    assert plan.sample(4)["uncertainty.0.factor.2"] == choice
    seed = int(np.random.SeedSequence([7, 4, 1]).generate_state(1)[0])
    assert plan.sample(4)["uncertainty.1.seed"] == seed


def test_the_sample_reaches_the_run_experiment(tmp_path: Path) -> None:
    plan = load_plan(small_file(tmp_path))
    sample = plan.sample(2)
    exp = plan.experiment(2)
    assert exp.sweep is None
    assert exp.controllers[0].table["Kd"] == sample["controller.0.Kd"]
    factor = exp.uncertainty[0].factor  # type: ignore[attr-defined]
    assert list(factor) == [sample["uncertainty.0.factor.0"], 1.0, sample["uncertainty.0.factor.2"]]
    assert exp.uncertainty[1].seed == sample["uncertainty.1.seed"]  # type: ignore[attr-defined]
    assert exp.uncertainty[2].scale == sample["uncertainty.2.scale"]  # type: ignore[attr-defined]


def test_grid_is_full_factorial_times_runs(tmp_path: Path) -> None:
    text = SMALL.format(runs=2, seed=0, duration=0.3).replace(
        "at = 0.1", "at = { grid = [0.1, 0.2, 0.3] }"
    )
    path = tmp_path / "grid.toml"
    path.write_text(text)
    spec = load_plan(path).spec
    assert spec.total == 2 * 2 * 3
    points = Counter(
        (s["uncertainty.2.at"], s["uncertainty.2.scale"])
        for s in (draw(spec, r) for r in range(spec.total))
    )
    assert set(points) == {(a, k) for a in (0.1, 0.2, 0.3) for k in (0.5, 1.5)}
    assert set(points.values()) == {2}


def test_distributions_have_their_moments(tmp_path: Path) -> None:
    """Over 4000 runs: uniform mean and range, normal mean and std, choice frequencies."""
    spec = load_plan(small_file(tmp_path, runs=2000)).spec
    samples = [draw(spec, r) for r in range(spec.total)]
    n = len(samples)
    u = np.array([s["uncertainty.0.factor.0"] for s in samples])
    g = np.array([s["controller.0.Kd"] for s in samples])
    c = np.array([s["uncertainty.0.factor.2"] for s in samples])
    assert u.min() >= 0.8 and u.max() <= 1.2
    assert abs(u.mean() - 1.0) < 4 * (0.4 / math.sqrt(12)) / math.sqrt(n)
    assert abs(g.mean() - 40.0) < 4 * 2.0 / math.sqrt(n)
    assert abs(g.std() - 2.0) < 0.1
    assert set(c) == {0.9, 1.1} and abs((c == 0.9).mean() - 0.5) < 4 * 0.5 / math.sqrt(n)


def test_load_experiment_gives_the_nominal_case(tmp_path: Path) -> None:
    exp = load_experiment(small_file(tmp_path))
    assert exp.sweep is not None and exp.sweep.total == 6
    assert exp.controllers[0].table["Kd"] == 40.0  # the normal's mean
    assert list(exp.uncertainty[0].factor) == [1.0, 1.0, 0.9]  # type: ignore[attr-defined]
    assert exp.uncertainty[2].scale == 0.5  # type: ignore[attr-defined]  # the grid's first


@pytest.mark.slow
def test_aik_pin_run_runs_the_nominal_case(tmp_path: Path) -> None:
    path = small_file(tmp_path)
    done = aik_pin("run", str(path), "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert '"label": "tik"' in done.stdout


BAD = [
    ("Kd = { normal = [40.0, 2.0] }", "Kd = { normal = [40.0, -1.0] }", "std >= 0"),
    ("uniform = [0.8, 1.2] }, 1.0", "uniform = [1.2, 0.8] }, 1.0", "a <= b"),
    ("{ choice = [0.9, 1.1] }", "{ choice = [] }", "non-empty choice"),
    ("{ grid = [0.5, 1.5] }", "{ grid = [0.5, true] }", "finite numbers"),
    ('builtin = "paper-eq45"', 'builtin = { choice = ["paper-eq45"] }', "finite numbers"),
    ('builtin = "paper-eq45"', "builtin = { choice = [1.0] }", "numeric key only"),
    ('builtin = "three-link"', 'builtin = "three-link"\nlengths = [{ uniform = [0.4, 0.6] }, '
     "0.5, 0.5]", "numeric key only"),
    ("std_rotation = 0.01", "std_rotation = 0.01\nseed = { choice = [1, 2] }", "seed comes from"),
    ('law = "tik"', 'law = "tik"\nposture_gain = 1.0\nlabel = { choice = [1.0] }',
     "numeric key only"),
    ("Kd = { normal", "Kd = { uniform = [1, 2], normal", "one kind"),
    ("runs = 3", "runs = 0", "runs to be an integer >= 1"),
    ("runs = 3", "runs = -2", "runs to be an integer >= 1"),
    ("runs = 3", "runs = 2.5", "runs to be an integer >= 1"),
    ("runs = 3", "runs = 3\nworkers = 2", "unknown key 'workers'"),
    ("runs = 3\n", "", "missing key 'runs'"),
    ("[sweep]\nruns = 3\nseed = 7\n", "", "needs a [sweep] table"),
    ("Kd = { normal = [40.0, 2.0] }", "Kd = { normal = [40.0, 100.0] }", "run "),
]  # fmt: skip


def _bad_file(tmp_path: Path, old: str, new: str) -> Path:
    text = SMALL.format(runs=3, seed=7, duration=0.3)
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "message"), BAD, ids=[b[2] for b in BAD])
def test_bad_input_is_refused(tmp_path: Path, old: str, new: str, message: str) -> None:
    with pytest.raises(AikPinError) as info:
        load_plan(_bad_file(tmp_path, old, new))
    assert isinstance(info.value, ValueError)
    assert message in str(info.value)


@pytest.mark.parametrize("case", [0, 2, 5, 10, 15, 16])
@pytest.mark.slow
def test_the_command_refuses_bad_input_before_any_work(tmp_path: Path, case: int) -> None:
    old, new, message = BAD[case]
    path = _bad_file(tmp_path, old, new)
    done = aik_pin("sweep", str(path), "--out", "out", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aik-pin: error: ") and message in lines[0]
    assert not (tmp_path / "out").exists()  # refused before any work


def test_a_file_without_sweep_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidExperiment, match=r"no \[sweep\] table"):
        load_plan(ROOT / "examples" / "three_link_eq45.toml")


def test_a_table_with_a_normal_key_is_not_a_distribution() -> None:
    """circle-relative trajectories have a ``normal`` vector: not a normal distribution."""
    exp = load_experiment(ROOT / "examples" / "ur5_circle.toml")
    assert exp.sweep is None and "normal" in exp.trajectory


def test_a_controller_bandwidth_can_be_sampled(tmp_path: Path) -> None:
    text = SMALL.format(runs=2, seed=3, duration=0.3).replace(
        "Kp = 14400.0\nKd = 360.0\nKi = 144000.0\nK1 = 40.0", "bandwidth = { uniform = [15, 25] }"
    )
    path = tmp_path / "bw.toml"
    path.write_text(text)
    plan = load_plan(path)
    value = plan.sample(1)["controller.1.bandwidth"]
    assert 15 <= value <= 25
    assert plan.experiment(1).controllers[1].table["bandwidth"] == value


def test_an_uncertainty_kind_that_is_a_list_is_refused() -> None:
    """Found by the TOML fuzzer on examples/sweep_three_link.toml (kind = [1.0, 2.0])."""
    from aik_pin.uncertainty import from_table

    with pytest.raises(InvalidExperiment, match="unknown or missing kind"):
        from_table({"kind": [1.0, 2.0]})


# ----------------------------------------------------------------------- a misspelled distribution
SWEEP = (ROOT / "examples" / "sweep_three_link.toml").read_text()


@pytest.mark.parametrize(
    ("written", "hint"),
    [
        ("gaussian", "normal"),
        ("unifrom", "uniform"),
        ("grids", "grid"),
        ("lognormal", "normal"),
        ("poisson", None),
    ],
)
def test_a_misspelled_distribution_lists_the_known_ones(
    tmp_path: Path, written: str, hint: str | None
) -> None:
    text = SWEEP.replace("Kd = 40.0", f"Kd = {{ {written} = [40, 2] }}", 1)
    assert text != SWEEP
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(InvalidExperiment) as info:
        load_experiment(tmp_path / "s.toml")
    message = str(info.value)
    assert f"controller.0.Kd: unknown distribution {written!r}" in message
    assert "distributions: uniform, normal, choice, grid" in message
    if hint:
        assert message.endswith(f"did you mean {hint!r}?")
    else:
        assert "did you mean" not in message

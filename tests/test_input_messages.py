"""Messages that name what the user wrote: a misspelled distribution, a circle's defaults,
the online loop's bad arguments, the sweep's ``workers``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import aik_pin
from aik_pin import trajectories as tr
from aik_pin.errors import InvalidExperiment, InvalidInput
from aik_pin.experiment import load_experiment

ROOT = Path(__file__).resolve().parents[1]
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


def test_a_3d_circle_needs_no_plane_vectors() -> None:
    circle = tr.Circle(center=(0.4, 0.1, 0.5), radius=0.1, period=2.0)
    assert circle.u == (1.0, 0.0, 0.0) and circle.v == (0.0, 1.0, 0.0)
    x, _, _ = circle.sample([0.0])
    assert x.tolist() == [[0.5, 0.1, 0.5]]
    assert tr.Circle(center=(1.0, 1.0), radius=0.6, period=10.0).u == (1.0, 0.0)


def test_a_circle_blames_the_vector_the_user_passed() -> None:
    with pytest.raises(InvalidInput, match=r"circle v of 3 coordinates like its center"):
        tr.Circle(center=(0.4, 0.1, 0.5), radius=0.1, period=2.0, u=(1, 0, 0), v=(0, 1))


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["--mujoco", "--payload", "-1"], "expected payload >= 0"),
        (["--bandwidth", "-1"], "expected bandwidth > 0"),
        (["--duration", "-1"], "--duration: expected a finite number > 0"),
    ],
)
def test_the_online_loop_refuses_bad_arguments_in_one_line(args: list[str], said: str) -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "online_loop.py"), *args]
        + ([] if "--duration" in args else ["--duration", "0.01"]),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert said in proc.stderr.splitlines()[-1]
    assert proc.stderr.splitlines()[-1].startswith("online_loop.py: error: ")


@pytest.mark.parametrize("workers", [2.7, "2", True, 0, -1])
def test_sweep_refuses_workers_that_are_not_a_positive_integer(
    tmp_path: Path, workers: object
) -> None:
    with pytest.raises(InvalidInput, match=r"expected workers as an integer >= 1"):
        aik_pin.run_sweep(ROOT / "examples" / "sweep_three_link.toml", tmp_path, workers=workers)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []

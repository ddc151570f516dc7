"""Tests of a run's size check in ``track()`` (:mod:`aik_pin.sim.simulate`): more samples than
the available memory, or a step count that overflows the time grid, is refused at once.

The ``InvalidInput`` carries the figure (exit 2 from ``aik-pin run``) and comes within a
second, before anything is allocated.
"""

from __future__ import annotations

import resource
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import THREE_LINK_Q0

from aik_pin import TIK, Arm, InvalidInput, track
from aik_pin import trajectories as tr
from aik_pin.cli import main
from aik_pin.sim.simulate import time_grid

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def address_space_guard() -> Iterator[None]:
    """At most 4 GiB more address space while a test runs: a code path that allocates the
    huge run instead of refusing it fails with MemoryError instead of swapping the host."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as handle:
        mapped = int(handle.read().split()[0]) * resource.getpagesize()
    cap = mapped + (4 << 30)
    resource.setrlimit(resource.RLIMIT_AS, (cap if hard < 0 else min(cap, hard), hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _track(arm: Arm, duration: float, dt: float) -> None:
    track(
        arm,
        tr.preset("paper-three-link"),
        TIK(Kp=450.0, Kd=450.0),
        q0=THREE_LINK_Q0,
        duration=duration,
        dt=dt,
    )


def test_a_run_larger_than_memory_is_refused_with_the_figure(three_link: Arm) -> None:
    """duration = 1e6 s at dt = 5e-4 s: 2e9 steps, 15 GiB for t alone, ~0.6 TiB in all."""
    start = time.perf_counter()
    with pytest.raises(InvalidInput, match=r"2,000,000,000 steps .* needs about [\d.,]+ GiB"):
        _track(three_link, 1e6, 5e-4)
    assert time.perf_counter() - start < 2.0


@pytest.mark.parametrize(("duration", "dt"), [(1.0, 1e-320), (1e308, 1e-3), (1e300, 1e-300)])
def test_an_overflowing_step_count_is_invalid_input(
    three_link: Arm, duration: float, dt: float
) -> None:
    with pytest.raises(InvalidInput, match="steps"):
        time_grid(duration, dt)
    with pytest.raises(InvalidInput, match="steps"):
        _track(three_link, duration, dt)


def test_a_normal_grid_is_unchanged() -> None:
    np.testing.assert_array_equal(time_grid(0.01, 1e-3), np.arange(11) * 1e-3)
    with pytest.raises(InvalidInput, match="shorter than one step"):
        time_grid(1e-4, 1e-3)


def test_aik_pin_run_refuses_a_huge_run_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (ROOT / "examples" / "three_link_eq45.toml").read_text()
    lines = [
        "duration = 1e6" if line.startswith("duration") else line for line in text.splitlines()
    ]
    lines = ["dt = 5e-4" if line.startswith("dt ") else line for line in lines]
    assert "duration = 1e6" in lines and "dt = 5e-4" in lines
    (tmp_path / "huge.toml").write_text("\n".join(lines) + "\n")
    start = time.perf_counter()
    assert main(["run", str(tmp_path / "huge.toml"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "GiB" in err and "available" in err, err
    assert time.perf_counter() - start < 5.0

"""Scaling: step cost against the number of joints, run time against steps, memory."""

from __future__ import annotations

import statistics
import tracemalloc
from collections.abc import Sequence
from dataclasses import dataclass

from .cases import Case, chain_case, ur5_case
from .timing import _timed, aik_step_us, floor_step_us, track_case


@dataclass(frozen=True)
class JointRow:
    """Step cost of one generated chain (position task)."""

    joints: int
    floor_us: float
    aik_us: float

    @property
    def ratio(self) -> float:
        return self.aik_us / self.floor_us


@dataclass(frozen=True)
class StepsRow:
    """Whole ``track()`` time for one number of steps."""

    steps: int
    seconds: float

    @property
    def us_per_step(self) -> float:
        return self.seconds / (self.steps + 1) * 1e6


@dataclass(frozen=True)
class MemoryRow:
    """Peak traced memory of one ``track()`` call."""

    steps: int
    peak_bytes: int
    result_bytes: int

    @property
    def per_step(self) -> float:
        return self.peak_bytes / (self.steps + 1)


def joints_table(counts: Sequence[int], law: str, steps: int, repeats: int) -> list[JointRow]:
    """Median floor and ``track()`` step cost for chains of ``counts`` joints."""
    rows = []
    for n in counts:
        case = chain_case(n)
        floors, aiks = [], []
        for _ in range(repeats):
            us, result = aik_step_us(case, law, steps)
            aiks.append(us)
            floors.append(floor_step_us(case, result))
        rows.append(JointRow(n, statistics.median(floors), statistics.median(aiks)))
    return rows


def steps_table(counts: Sequence[int], law: str, case: Case | None = None) -> list[StepsRow]:
    """Whole-run time of ``law`` on the ur5 circle (periodic, so any length tracks)."""
    case = case or ur5_case()
    rows = []
    for steps in counts:
        seconds, result = _timed(track_case, case, law, steps)
        if not result.success:  # type: ignore[attr-defined]
            raise RuntimeError(f"{case.name}/{law}, {steps} steps: {result.message}")  # type: ignore[attr-defined]
        rows.append(StepsRow(steps, seconds))
    return rows


def result_bytes(result: object) -> int:
    """Bytes of every array a :class:`~aik_pin.TrackingResult` holds."""
    from aik_pin.sim.results import ARRAYS

    total = sum(getattr(result, name).nbytes for name in ARRAYS)
    total += sum(v.nbytes for v in result.states.values())  # type: ignore[attr-defined]
    return int(total)


def memory_table(counts: Sequence[int], law: str) -> list[MemoryRow]:
    """tracemalloc peak of one ur5 ``track()`` run for each number of steps."""
    case = ur5_case()
    track_case(case, law, 10)  # imports and caches outside the measurement
    rows = []
    for steps in counts:
        tracemalloc.start()
        try:
            tracemalloc.reset_peak()
            result = track_case(case, law, steps)
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        if not result.success:
            raise RuntimeError(f"{case.name}/{law}, {steps} steps: {result.message}")
        rows.append(MemoryRow(steps, int(peak), result_bytes(result)))
    return rows


def linear_fit(xs: Sequence[float], ys: Sequence[float]) -> tuple[float, float]:
    """Least-squares ``y = a x + b``; returns ``(a, b)``."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    a = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx
    return a, my - a * mx

"""Step cost with joint limits enforced: aik_pin with and without, and pink with its limits.

On the ur5 circle of :func:`~benchmarks.cases.ur5_case`: ``track(..., joint_limits=True)``
enforces the URDF's position and velocity limits and the default acceleration limits
(:mod:`aik_pin.model.limits`); pink's ``solve_ik`` keeps its default configuration and
velocity limits (its DAQP QP runs every step).
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Any, TextIO

from .cases import LAWS, ur5_case
from .report import _opt, _table
from .timing import aik_step_us, pink_available, pink_step_us

#: With limits on, aik_pin should stay at least this many times faster per step than pink.
LIMITS_TARGET = 5.0


@dataclass(frozen=True)
class LimitsRow:
    """Medians for one law on the ur5 circle [us per step]."""

    law: str
    free_us: float
    limited_us: float
    pink_us: float | None


def limits_rows(cfg: dict[str, Any], log: TextIO) -> list[LimitsRow]:
    """Medians over repeats, the three timers interleaved per repeat."""
    case, steps = ur5_case(), cfg["steps"]["ur5"]
    with_pink = pink_available()
    rows = []
    for law in LAWS:
        free, limited, pinks = [], [], []
        for _ in range(cfg["repeats"]):
            free.append(aik_step_us(case, law, steps)[0])
            limited.append(aik_step_us(case, law, steps, joint_limits=True)[0])
            if with_pink:
                pinks.append(pink_step_us(case, cfg["pink_steps"]))
        row = LimitsRow(
            law,
            statistics.median(free),
            statistics.median(limited),
            statistics.median(pinks) if pinks else None,
        )
        print(
            f"  ur5 {law:10s} aik_pin {row.free_us:6.2f} us  with limits {row.limited_us:6.2f} us",
            file=log,
            flush=True,
        )
        rows.append(row)
    return rows


def limits_table(rows: list[LimitsRow]) -> str:
    """The Markdown table of :func:`limits_rows`."""
    body = [
        [
            "ur5",
            r.law,
            f"{r.free_us:.2f}",
            f"{r.limited_us:.2f}",
            f"{r.limited_us / r.free_us:.2f}",
            _opt(r.pink_us),
            _opt(None if r.pink_us is None else r.pink_us / r.limited_us),
        ]
        for r in rows
    ]
    header = [
        "arm",
        "law",
        "aik_pin [us]",
        "aik_pin, limits [us]",
        "limits / no limits",
        "pink, limits [us]",
        f"pink / aik_pin, both with limits (target >= {LIMITS_TARGET:g})",
    ]
    return _table(header, body)

"""Tables (Markdown, also printed) and plots of a benchmark run."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..extras import require
from .scaling import JointRow, MemoryRow, StepsRow, linear_fit

FLOOR_TARGET, PINK_TARGET, RUN_TARGET = 3.0, 10.0, 1.0


@dataclass(frozen=True)
class RatioRow:
    """Medians for one arm and law [us per step]."""

    arm: str
    law: str
    floor_us: float
    aik_us: float
    pink_us: float | None = None
    pink_bare_us: float | None = None
    readable_us: float | None = None

    @property
    def ratio(self) -> float:
        return self.aik_us / self.floor_us


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _opt(value: float | None, fmt: str = "{:.1f}") -> str:
    return "n/a" if value is None else fmt.format(value)


def ratio_table(rows: Sequence[RatioRow]) -> str:
    """The main table: floor, aik_pin, its readable path, pink and the targets' ratios."""
    body = []
    for r in rows:
        pink_ratio = None if r.pink_us is None else r.pink_us / r.aik_us
        bare_ratio = None if r.pink_bare_us is None else r.pink_bare_us / r.aik_us
        body.append(
            [
                r.arm,
                r.law,
                f"{r.floor_us:.2f}",
                f"{r.aik_us:.2f}",
                f"{r.ratio:.2f}",
                _opt(r.readable_us, "{:.2f}"),
                _opt(pink_ratio),
                _opt(bare_ratio),
            ]
        )
    header = [
        "arm",
        "law",
        "floor [us]",
        "aik_pin [us]",
        f"aik_pin / floor (target <= {FLOOR_TARGET:g})",
        "readable path [us]",
        "pink / aik_pin",
        f"pink, no limits / aik_pin (target >= {PINK_TARGET:g})",
    ]
    return _table(header, body)


def runs_table(runs: dict[str, tuple[int, float]]) -> str:
    """Whole-run seconds of named runs: ``{label: (steps, seconds)}``."""
    body = [[label, str(steps), f"{sec:.3f}"] for label, (steps, sec) in runs.items()]
    return _table(["run", "steps", f"seconds (target < {RUN_TARGET:g} s)"], body)


def joints_table(rows: Sequence[JointRow]) -> str:
    body = [[str(r.joints), f"{r.floor_us:.2f}", f"{r.aik_us:.2f}", f"{r.ratio:.2f}"] for r in rows]
    return _table(["joints", "floor [us]", "aik_pin [us]", "aik_pin / floor"], body)


def steps_table(rows: Sequence[StepsRow]) -> str:
    body = [[str(r.steps), f"{r.seconds:.3f}", f"{r.us_per_step:.2f}"] for r in rows]
    return _table(["steps", "track() [s]", "[us / step]"], body)


def memory_table(rows: Sequence[MemoryRow]) -> str:
    body = [
        [
            str(r.steps),
            f"{r.peak_bytes / 1e6:.2f}",
            f"{r.result_bytes / 1e6:.2f}",
            f"{r.per_step:.0f}",
        ]
        for r in rows
    ]
    text = _table(["steps", "peak [MB]", "result arrays [MB]", "peak / sample [B]"], body)
    if len(rows) >= 2:
        slope, intercept = linear_fit(
            [float(r.steps + 1) for r in rows], [float(r.peak_bytes) for r in rows]
        )
        per_sample = rows[-1].result_bytes / (rows[-1].steps + 1)
        text += (
            f"\n\nFit: peak = {slope:.0f} B x samples + {intercept / 1e3:.0f} kB; the result "
            f"arrays alone are {per_sample:.0f} B per sample."
        )
    return text


def primitives_table(costs: dict[str, float]) -> str:
    body = [[name, f"{us:.2f}"] for name, us in costs.items()]
    return _table(["call", "[us]"], body)


def _pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend, or MissingExtra (the ``bench`` extra)."""
    require("matplotlib", "bench", "the benchmark's figures").use("Agg")
    return require("matplotlib.pyplot", "bench", "the benchmark's figures")


def plot_joints(rows: Sequence[JointRow], path: Path) -> None:
    """Step cost against joints: floor and aik_pin, and their ratio."""
    plt = _pyplot()

    n = [r.joints for r in rows]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(9, 3.5))
    ax.plot(n, [r.floor_us for r in rows], "o-", label="Pinocchio floor")
    ax.plot(n, [r.aik_us for r in rows], "s-", label="aik_pin track()")
    ax.set(xlabel="joints", ylabel="step cost [us]", title="Step cost, position task")
    ax.legend()
    ax.grid(alpha=0.3)
    ax2.plot(n, [r.ratio for r in rows], "d-", color="C2")
    ax2.axhline(FLOOR_TARGET, color="gray", ls="--", label="target")
    ax2.set(xlabel="joints", ylabel="aik_pin / floor", title="Overhead ratio")
    ax2.legend()
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_steps(rows: Sequence[StepsRow], path: Path) -> None:
    """Whole-run time against the number of steps (log-log)."""
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(4.5, 3.5))
    ax.loglog([r.steps for r in rows], [r.seconds for r in rows], "o-")
    ax.set(xlabel="steps", ylabel="track() [s]", title="Whole run, ur5 CSOSM-AIK")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: Goals of the online core: a tick against a step, an RK4 evaluation against a step; a
#: tick against the floor (the bare Pinocchio calls of a step).
TRACKER_TARGET, RK4_TARGET, TRACKER_FLOOR_TARGET = 1.3, 1.5, 3.5


def online_targets(
    online: Sequence[dict[str, Any]], baseline: Sequence[dict[str, Any]] | None
) -> list[str]:
    """Target lines for the online API, the RK4 evaluation and the previous loop."""
    if not online:
        return []
    tick = max(online, key=lambda r: r["tracker_us"] / r["track_us"])
    rk4 = max(online, key=lambda r: r["rk4_eval_us"] / r["track_us"])
    t_ratio, r_ratio = tick["tracker_us"] / tick["track_us"], rk4["rk4_eval_us"] / rk4["track_us"]
    floor = max(online, key=lambda r: r["tracker_us"] / r["floor_us"])
    f_ratio = floor["tracker_us"] / floor["floor_us"]
    lines = [
        f"- `Tracker.step` <= {TRACKER_FLOOR_TARGET:g}x the floor: worst {f_ratio:.2f} "
        f"({floor['case']}, {floor['law']}); " + _verdict(f_ratio <= TRACKER_FLOOR_TARGET),
        f"- `Tracker.step` <= {TRACKER_TARGET:g}x a `track()` step: worst {t_ratio:.2f} "
        f"({tick['case']}, {tick['law']}); " + _verdict(t_ratio <= TRACKER_TARGET),
        f"- RK4 per evaluation <= {RK4_TARGET:g}x a semi-implicit Euler step: worst "
        f"{r_ratio:.2f} ({rk4['case']}, {rk4['law']}); " + _verdict(r_ratio <= RK4_TARGET),
    ]
    if baseline:
        worst = max(baseline, key=lambda r: r["current_us"] / r["baseline_us"])
        ratio = worst["current_us"] / worst["baseline_us"]
        lines.append(
            f"- `track()` no slower than before the online core: worst {ratio:.2f} x "
            f"({worst['law']}); " + _verdict(ratio <= 1.0, "within 10 %" if ratio <= 1.1 else "")
        )
    return lines


def _verdict(ok: bool, partial: str = "") -> str:
    return (
        "reached." if ok else (f"**not reached** ({partial})." if partial else "**not reached**.")
    )


def online_section(
    online: Sequence[dict[str, Any]], baseline: Sequence[dict[str, Any]] | None
) -> list[str]:
    """The tables of the online API and of the step loop before it."""
    if not online:
        return []
    out = [
        "## The online tick and the integrators [us]",
        "",
        "*track()* is the whole `track()` call per sample, semi-implicit Euler. *Tracker* is",
        "a user's loop around `Tracker.step` whose ideal joints take the command's reference",
        "(`q, qdot = cmd.q_ref, cmd.qdot_ref`), per tick. *RK4 eval* is",
        '`track(integrator="rk4")` per step divided by its four evaluations.',
        "",
        "| arm | law | floor | track() | Tracker | Tracker / floor | Tracker / track() "
        "| RK4 eval | RK4 eval / track() |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in online:
        out.append(
            f"| {r['case']} | {r['law']} | {r['floor_us']:.2f} | {r['track_us']:.2f} | "
            f"{r['tracker_us']:.2f} | {r['tracker_us'] / r['floor_us']:.2f} | "
            f"{r['tracker_us'] / r['track_us']:.2f} | {r['rk4_eval_us']:.2f} | "
            f"{r['rk4_eval_us'] / r['track_us']:.2f} |"
        )
    out.append("")
    if baseline:
        from .online import BASELINE

        out += [
            f"## track() against the step loop before the online core (commit {BASELINE})",
            "",
            "The paper's three-link case, nominal, semi-implicit Euler at dt = 1e-4 s; each",
            "version in its own child process (the old package extracted with `git archive`),",
            "alternately, medians of the repeats [us per sample].",
            "",
            "| law | before | now | now / before |",
            "| --- | ---: | ---: | ---: |",
        ]
        for r in baseline:
            out.append(
                f"| {r['law']} | {r['baseline_us']:.2f} | {r['current_us']:.2f} | "
                f"{r['current_us'] / r['baseline_us']:.2f} |"
            )
        out.append("")
    return out

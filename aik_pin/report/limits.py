"""The joint-limits section of the reproduction report: the Panda near joint 1's limit.

``examples/panda_joint_limits.toml`` runs every law twice, as written (its ``[limits]``
table enforces the URDF's position and velocity limits) and without the table. The section
tabulates, per law and run, the task error, joint 1's largest value and excursion, and the
time at a bound, and plots joint 1 with its limit shaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plotting
from ..sim.results import TrackingResult
from .cases import Case, case
from .format import Runs, fmt, rel, table

EXPERIMENT = "panda_joint_limits"
#: Case keys of the run without and with the limits.
KEYS = {"without limits": f"limits:{EXPERIMENT}:off", "with limits": f"limits:{EXPERIMENT}:on"}
#: Start of the window that leaves out the start transient (the trajectory starts moving
#: at 0.31 m/s while the arm is at rest) [s].
SETTLED = 0.5


def limits_cases() -> list[Case]:
    """The Panda case as written (limits on) and with its ``[limits]`` table removed."""
    return [
        case(EXPERIMENT, KEYS["without limits"], limits=False),
        case(EXPERIMENT, KEYS["with limits"]),
    ]


def _row(run: str, r: TrackingResult) -> list[str]:
    error = np.linalg.norm(r.error, axis=1)
    settled = error[r.t >= SETTLED]
    report = r.limit_report
    return [
        r.label,
        run,
        f"{1e3 * float(error.max()):.3g}",
        f"{1e3 * float(settled.max()):.3g}",
        fmt(float(r.q[:, 0].max())),
        fmt(float(report["position_violation"][0])),
        fmt(float(report["max_velocity_violation"])),
        "yes" if r.within_limits else "no",
        f"{100 * float(report['saturated_fraction'][0]):.3g} %",
        "yes" if r.success else "no",
    ]


def limits_section(runs: Runs, figures: Path, out: Path) -> str:
    """The section's text, with its figure written to ``figures``."""
    groups = {name: runs[key] for name, key in KEYS.items()}
    rows = [
        _row(run, r)
        for i in range(len(groups["with limits"]))
        for run, results in groups.items()
        for r in results[i : i + 1]
    ]
    upper = groups["with limits"][0].limit_report["limits"]["upper"][0]
    path = plotting.save(
        plotting.joint_panels(groups, 0, "Panda joint 1, 15 cm circle from q1 = 2.8 rad"),
        figures / f"{EXPERIMENT}_q1.png",
    )
    worst_on = max(
        float(np.linalg.norm(r.error, axis=1)[r.t >= SETTLED].max()) for r in groups["with limits"]
    )
    worst_off = max(
        float(np.linalg.norm(r.error, axis=1)[r.t >= SETTLED].max())
        for r in groups["without limits"]
    )
    head = (
        "law",
        "run",
        "max abs(e) [mm]",
        f"max abs(e), t >= {SETTLED:g} s [mm]",
        "max q1 [rad]",
        "q1 excursion [rad]",
        "velocity excursion [rad/s]",
        "within limits",
        "q1 at or past a bound",
        "success",
    )
    return "\n\n".join(
        [
            "## Joint limits: the Panda near joint 1's upper limit",
            f"`examples/{EXPERIMENT}.toml`: example-robot-data's Panda, position task on "
            "`panda_hand_tcp`, a 15 cm horizontal circle (period 3 s) from the ready pose with "
            f"joint 1 at 2.8 rad; joint 1's upper limit is {fmt(upper)} rad. Each law runs "
            "without limits and with the file's `[limits]` table (the URDF's position and "
            "velocity limits, accelerations at the default velocity / 0.2 s). The error is "
            "the norm of the position error; the excursions and the time at a bound are the "
            "report every result carries (`TrackingResult.limit_report`).",
            table(head, rows),
            f"After the start transient (t >= {SETTLED:g} s) the largest error of any law is "
            f"{1e3 * worst_on:.3g} mm with limits and {1e3 * worst_off:.3g} mm without: the "
            "seven joints leave four directions of redundancy for a three-row task, and the "
            "limited solve spends them on keeping joint 1 at its bound.",
            f"![{EXPERIMENT} joint 1]({rel(path, out)})",
        ]
    )

"""The collision section of the reproduction report: the Panda's circle across a box.

``examples/panda_obstacle.toml`` runs every law without and with its ``[collision]`` table
(:func:`aik_pin.bench.collision.obstacle_rows`). The section tabulates, per law and run, the
closest approach, the tracking error and MuJoCo's own contact count on a replay of the run
(:mod:`aik_pin.collision.mujoco_check`), and plots the distance to the box over time.
"""

from __future__ import annotations

from pathlib import Path

from ..bench.collision import ObstacleRow, figure, obstacle_case
from .format import rel, table

EXPERIMENT = "panda_obstacle"
HEAD = (
    "law",
    "avoidance",
    "finished",
    "collision-free",
    "closest pair",
    "min distance [mm]",
    "max error [mm]",
    "error < 0.1 mm from [s]",
    "MuJoCo contact samples",
)


def _row(r: ObstacleRow) -> list[str]:
    """One run's cells (no wall-clock time: the report's numbers must reproduce)."""
    return [
        r.law,
        "on" if r.avoiding else "off",
        "yes" if r.success else "NO",
        "yes" if r.free else "NO",
        "-" if r.pair is None else f"{r.pair[0]} / {r.pair[1]}",
        "-" if r.min_distance is None else f"{1e3 * r.min_distance:.2f}",
        f"{1e3 * r.max_error:.2f}",
        "never" if r.settled is None else f"{r.settled:.3f}",
        "-" if r.mujoco_contacts is None else str(r.mujoco_contacts),
    ]


def collision_section(rows: list[ObstacleRow], figures: Path, out: Path) -> str:
    """The section's text from the case's rows, with its figure written to ``figures``."""
    exp = obstacle_case()
    assert exp.collision is not None
    margin = exp.collision.margin
    figures.mkdir(parents=True, exist_ok=True)
    path = figures / f"{EXPERIMENT}_distance.png"
    figure(rows, str(path), margin)
    on = [r for r in rows if r.avoiding]
    off = [r for r in rows if not r.avoiding]
    closest_on = min((r.min_distance for r in on if r.min_distance is not None), default=None)
    deepest_off = min((r.min_distance for r in off if r.min_distance is not None), default=None)
    lines = [
        "## Collision avoidance: the Panda's circle across a box",
        "",
        f"`examples/{EXPERIMENT}.toml`: the 15 cm circle of the joint-limits case with a box "
        "across its far part, every law without and with the file's `[collision]` table "
        f"(margin {1e3 * margin:g} mm). MuJoCo's column counts the samples at which MuJoCo's "
        "own collision detection, on a replay of the run in the MuJoCo plant's world, finds "
        "a contact between the arm and the box.",
        "",
        table(HEAD, [_row(r) for r in rows]),
        "",
    ]
    if closest_on is not None and deepest_off is not None:
        lines += [
            f"Without avoidance the deepest penetration is {-1e3 * deepest_off:.1f} mm; with it "
            f"the closest approach of any law is {1e3 * closest_on:.2f} mm.",
            "",
        ]
    lines.append(f"![{path.stem}]({rel(path, out)})")
    return "\n".join(lines)

"""The obstacle case of ``docs/guide/collision.md``: every law, with and without avoidance.

``python -m aik_pin.bench.collision`` runs ``examples/panda_obstacle.toml`` twice per law,
as written (``[collision]`` on) and without its ``[collision]`` table (the box only
reported on), and prints one Markdown table: whether the run finished, the closest pair
and its distance, the verdict, the largest tracking error, when the hand left the box's
influence distance, when the tracking error was back under 0.1 mm for good, and in how
many samples MuJoCo's own collision detection found the arm touching the box
(:func:`aik_pin.collision.mujoco_check.mujoco_contacts`; "-" without the ``[mujoco]``
extra).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..collision.mujoco_check import mujoco_contacts
from ..collision.scene import CollisionScene
from ..experiment import build_arm, load_experiment, run_task_experiment
from ..experiment.loader import Experiment
from ..resources import examples_dir

#: The tracking error the hand must return under after the box [m].
SETTLED = 1e-4


@dataclass(frozen=True)
class ObstacleRow:
    """One run of the obstacle case (distances [m], times [s])."""

    law: str
    avoiding: bool
    success: bool
    free: bool
    min_distance: float | None
    pair: tuple[str, str] | None
    max_error: float
    left: float | None
    settled: float | None
    relaxed_steps: int
    seconds: float
    mujoco_contacts: int | None
    t: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros(0))
    distance: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros(0))


def obstacle_case() -> Experiment:
    """``examples/panda_obstacle.toml``, parsed."""
    return load_experiment(examples_dir() / "panda_obstacle.toml")


def obstacle_distance(exp: Experiment, run: Any, reach: float = 0.5) -> np.ndarray:
    """Per sample the distance [m] from the arm to the nearest obstacle (``inf`` beyond
    ``reach``), shape (N,)."""
    scene = CollisionScene(build_arm(exp), exp.obstacles, self_collision=False)
    data = scene.model.createData()
    out = np.full(run.t.size, np.inf)
    for k in range(run.t.size):
        pin.forwardKinematics(scene.model, data, run.q[k])
        scene.place(data, float(run.t[k]))
        near = scene.near(reach)
        if near:
            out[k] = min(p.distance for p in near)
    return out


def left_influence(run: Any, distance: np.ndarray, influence: float) -> float | None:
    """The last sample time [s] at which ``distance`` was within ``influence`` [m]
    (``None``: never)."""
    inside = np.flatnonzero(distance < influence)
    return None if inside.size == 0 else float(run.t[inside[-1]])


def settle_time(run: Any, after: float | None, bound: float = SETTLED) -> float | None:
    """The first time [s] from which the first task's error norm stays under ``bound``
    [m], counted from ``after`` (``None``: it does not before the run ends)."""
    error = np.linalg.norm(run.tasks[0].error, axis=1)
    start = 0.0 if after is None else after
    late = (run.t >= start) & (error >= bound)
    if not late.any():
        return start
    k = int(np.flatnonzero(late)[-1])
    return None if k + 1 >= run.t.size else float(run.t[k + 1])


def obstacle_rows(laws: tuple[str, ...] | None = None) -> list[ObstacleRow]:
    """Run the case per law, with and without avoidance."""
    exp = obstacle_case()
    assert exp.collision is not None
    influence = exp.collision.influence
    specs = [c for c in exp.controllers if laws is None or c.law in laws]
    rows = []
    for avoiding in (False, True):
        case = dataclasses.replace(
            exp, controllers=tuple(specs), collision=exp.collision if avoiding else None
        )
        for spec in specs:
            one = dataclasses.replace(case, controllers=(spec,))
            start = time.perf_counter()
            (run,) = run_task_experiment(one)
            seconds = time.perf_counter() - start
            report = run.collision_report
            distance = obstacle_distance(exp, run)
            left = left_influence(run, distance, influence)
            pair = report["pair"]
            contacts = None
            if importlib.util.find_spec("mujoco") is not None:
                contacts = int(np.sum(mujoco_contacts(build_arm(exp), exp.obstacles, run.q) > 0))
            rows.append(
                ObstacleRow(
                    law=spec.label,
                    avoiding=avoiding,
                    success=run.success,
                    free=run.collision_free,
                    min_distance=report["min_distance"],
                    pair=None if pair is None else (pair[0], pair[1]),
                    max_error=float(np.max(np.linalg.norm(run.tasks[0].error, axis=1))),
                    left=left,
                    settled=settle_time(run, left),
                    relaxed_steps=int(report.get("relaxed_steps", 0)),
                    seconds=seconds,
                    mujoco_contacts=contacts,
                    t=run.t,
                    distance=distance,
                )
            )
    return rows


def _time(value: float | None) -> str:
    return "never" if value is None else f"{value:.3f}"


def markdown(rows: list[ObstacleRow]) -> str:
    """The rows as a Markdown table."""
    lines = [
        "| law | avoidance | finished | collision-free | closest pair | min distance [mm] "
        "| max error [mm] | leaves influence [s] | error < 0.1 mm from [s] | relaxed steps "
        "| MuJoCo contact samples | run [s] |",
        "| --- | --- | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        distance = "-" if r.min_distance is None else f"{1e3 * r.min_distance:.2f}"
        pair = "-" if r.pair is None else f"{r.pair[0]} / {r.pair[1]}"
        lines.append(
            f"| {r.law} | {'on' if r.avoiding else 'off'} | {'yes' if r.success else 'NO'} "
            f"| {'yes' if r.free else 'NO'} | {pair} | {distance} | {1e3 * r.max_error:.2f} "
            f"| {_time(r.left)} | {_time(r.settled)} | {r.relaxed_steps} "
            f"| {'-' if r.mujoco_contacts is None else r.mujoco_contacts} | {r.seconds:.1f} |"
        )
    return "\n".join(lines)


def figure(rows: list[ObstacleRow], path: str, margin: float) -> None:
    """The distance from the arm to the box over time, per law, without avoidance (dashed)
    and with it (solid), and the margin; written to ``path`` (the ``plot`` extra)."""
    from ..extras import require
    from ..style import LAW_COLOURS, LAW_NAMES

    require("matplotlib", "plot", "the collision figure")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 3.6), layout="constrained")
    for r in rows:
        shown = np.where(np.isfinite(r.distance), 1e3 * r.distance, np.nan)
        ax.plot(
            r.t,
            shown,
            color=LAW_COLOURS.get(r.law, "#7f7f7f"),
            linestyle="-" if r.avoiding else "--",
            linewidth=1.2,
            label=f"{LAW_NAMES.get(r.law, r.law)}, {'avoiding' if r.avoiding else 'not avoiding'}",
        )
    ax.axhline(1e3 * margin, color="black", linewidth=0.8, linestyle=":", label="margin")
    ax.axhline(0.0, color="#7f7f7f", linewidth=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance from the arm to the box [mm]")
    ax.legend(fontsize=7, ncol=2)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Print the table (``--law`` to run some laws only, ``--figure`` to draw it)."""
    parser = argparse.ArgumentParser(prog="python -m aik_pin.bench.collision")
    parser.add_argument("--law", action="append", help="a law to run (repeatable)")
    parser.add_argument("--figure", metavar="PNG", help="draw the distances over time")
    args = parser.parse_args(argv)
    rows = obstacle_rows(tuple(args.law) if args.law else None)
    print(markdown(rows))
    if args.figure:
        exp = obstacle_case()
        figure(rows, args.figure, exp.collision.margin if exp.collision else 0.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())

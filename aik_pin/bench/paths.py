"""The compiled step against the readable Python path: per step, per path, and in a sweep.

- :func:`path_rows`: ``track()`` per step on the default (compiled) path and on the
  readable one (``AIK_PIN_COMPILED=0``), interleaved, for the cases whose steps keep some
  Python: an uncertainty's hooks, the joint-limit QP, the ``pose`` task (readable only).
- :func:`sweep_rows`: a sweep of many runs of the paper's 4 s three-link case at
  dt = 1e-4 s on a pool of worker processes, with either path, in alternating blocks.
- :func:`first_call`: a fresh process's first ``track()`` with an empty numba cache (the
  compile), then with the cache written (what every later process pays).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from aik_pin.sim.compiled import SWITCH

from .cases import LAWS, Case, three_link_case, ur5_case
from .report import _table
from .timing import aik_step_us, track_case


@contextmanager
def readable_path(on: bool) -> Iterator[None]:
    """Select the readable path (``AIK_PIN_COMPILED=0``) inside the block when ``on``."""
    old = os.environ.get(SWITCH)
    os.environ[SWITCH] = "0" if on else "1"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(SWITCH, None)
        else:
            os.environ[SWITCH] = old


@dataclass(frozen=True)
class PathRow:
    """Medians for one case [us per step]; ``compiled_us`` is ``None`` off the compiled path."""

    case: str
    python_part: str
    compiled_us: float | None
    readable_us: float


def _path_cases() -> list[tuple[str, str, Any, str, dict[str, Any], bool]]:
    from aik_pin.model import robots
    from aik_pin.trajectories import PoseTrajectory
    from aik_pin.uncertainty import JacobianOffset, SinusoidLinks

    three, ur5 = three_link_case(), ur5_case()
    pose_arm = robots.example("ur5", task="pose")
    pose = Case("ur5-pose", pose_arm, PoseTrajectory(ur5.trajectory), ur5.q0, ur5.dt, "")
    return [
        ("three-link csosm-aik", "none", three, "csosm-aik", {}, True),
        (
            "three-link csosm-aik + eq. (45)",
            "the offset's J and Jdot v edits, a second kinematics pass",
            three,
            "csosm-aik",
            {"uncertainty": JacobianOffset(builtin="paper-eq45", at=0.0)},
            True,
        ),
        (
            "three-link csosm-aik + sinusoidal links (plant)",
            "the link update, a second kinematics pass",
            three,
            "csosm-aik",
            {"uncertainty": SinusoidLinks(amplitude=0.05, frequency=1.0, target="plant")},
            True,
        ),
        (
            "ur5 csosm-aik, URDF limits",
            "the limited solve's box test, DAQP when a bound holds",
            ur5,
            "csosm-aik",
            {"joint_limits": True},
            True,
        ),
        ("ur5 csosm-aik, pose task", "all (the log map)", pose, "csosm-aik", {}, False),
    ]


def path_rows(steps: int, repeats: int) -> list[PathRow]:
    """Both paths per case, interleaved per repeat, medians [us per step]."""
    rows = []
    for label, python_part, case, law, kwargs, compiled in _path_cases():
        fast, slow = [], []
        for _ in range(repeats):
            if compiled:
                fast.append(aik_step_us(case, law, steps, **kwargs)[0])
            with readable_path(True):
                slow.append(aik_step_us(case, law, steps, **kwargs)[0])
        rows.append(
            PathRow(
                label,
                python_part,
                statistics.median(fast) if fast else None,
                statistics.median(slow),
            )
        )
    return rows


def path_table(rows: list[PathRow]) -> str:
    """The Markdown table of :func:`path_rows`."""
    body = [
        [
            r.case,
            r.python_part,
            "n/a" if r.compiled_us is None else f"{r.compiled_us:.2f}",
            f"{r.readable_us:.2f}",
            "n/a" if r.compiled_us is None else f"{r.readable_us / r.compiled_us:.1f}",
        ]
        for r in rows
    ]
    header = ["case", "left in Python per step", "compiled [us]", "readable [us]", "speed-up"]
    return _table(header, body)


# ----------------------------------------------------------------------- the sweep
def _sweep_worker_init(readable: bool) -> None:
    os.environ[SWITCH] = "0" if readable else "1"


@functools.lru_cache(maxsize=1)
def _sweep_case() -> Case:
    return three_link_case()


def _sweep_run(i: int) -> float:
    """Run i of the sweep: law i mod 4, the start turned by a small angle; its ISE sum."""
    case = _sweep_case()
    law = list(LAWS)[i % len(LAWS)]
    q0 = case.q0 + 0.01 * np.sin(np.arange(1, case.arm.nq + 1) * (i + 1))
    shifted = dataclasses.replace(case, q0=q0)
    result = track_case(shifted, law, 40_000, dt=1e-4)
    return float(np.sum(result.metrics["ISE"]))


def _sweep_block(indices: list[int], workers: int, readable: bool) -> tuple[float, list[float]]:
    start = time.perf_counter()
    with ProcessPoolExecutor(workers, initializer=_sweep_worker_init, initargs=(readable,)) as pool:
        values = list(pool.map(_sweep_run, indices, chunksize=4))
    return time.perf_counter() - start, values


def sweep_rows(runs: int, workers: int, blocks: int) -> dict[str, Any]:
    """Wall time of ``runs`` runs on ``workers`` processes, readable and compiled paths in
    ``blocks`` alternating blocks each (pool start-up included) [s]; and the largest
    relative difference of the runs' ISE between the paths."""
    indices = list(range(runs))
    per = [indices[b::blocks] for b in range(blocks)]
    wall = {"readable": 0.0, "compiled": 0.0}
    results: dict[str, dict[int, float]] = {"readable": {}, "compiled": {}}
    for block in per:
        for name in ("readable", "compiled"):
            seconds, values = _sweep_block(block, workers, name == "readable")
            wall[name] += seconds
            results[name].update(zip(block, values, strict=True))
    diff = max(
        abs(results["readable"][i] - results["compiled"][i])
        / max(abs(results["readable"][i]), 1e-300)
        for i in indices
    )
    return {"runs": runs, "workers": workers, "steps": 40_000, **wall, "max_rel_ise_diff": diff}


def sweep_lines(sweep: dict[str, Any]) -> list[str]:
    """The sweep's Markdown lines."""
    return [
        "| path | wall time [s] | per run [s] |",
        "| --- | ---: | ---: |",
        *(
            f"| {name} | {sweep[name]:.1f} | {sweep[name] / sweep['runs']:.3f} |"
            for name in ("readable", "compiled")
        ),
        "",
        f"Speed-up {sweep['readable'] / sweep['compiled']:.1f}x; the runs' ISE agree between "
        f"the paths to {sweep['max_rel_ise_diff']:.1e} (relative).",
    ]


# ----------------------------------------------------------------------- first call
_FIRST = """
import time, warnings
start = time.perf_counter()
import numpy as np, aik_pin
from aik_pin.model import robots
from aik_pin.trajectories import preset
imported = time.perf_counter()
arm, q0 = robots.three_link(), np.array([np.pi, -np.pi / 2, -np.pi / 2])
for integrator in ("semi-implicit-euler", "rk4"):
    aik_pin.track(arm, preset("paper-three-link"), aik_pin.TIK(Kp=450.0, Kd=450.0), q0=q0,
                  duration=0.01, dt=1e-3, integrator=integrator)
tracker = aik_pin.Tracker(arm, preset("paper-three-link"), aik_pin.TIK(Kp=450.0, Kd=450.0))
tracker.reset(q0)
tracker.step(0.0, q0, np.zeros(3))
print(imported - start, time.perf_counter() - imported)
"""


def first_call(fresh: bool = True) -> dict[str, float]:
    """Import and first runs (Euler, RK4, one tick) in fresh processes [s]: with an empty
    numba cache (when ``fresh``: the compile), with the cache it wrote (else the one in
    place), and on the readable path."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        base = {**os.environ, "NUMBA_CACHE_DIR": cache} if fresh else dict(os.environ)
        cases = [("empty cache", {SWITCH: "1"})] if fresh else []
        for name, extra in (
            *cases,
            ("cache written" if fresh else "cache in place", {SWITCH: "1"}),
            ("readable path", {SWITCH: "0"}),
        ):
            done = subprocess.run(
                [sys.executable, "-c", _FIRST],
                capture_output=True,
                text=True,
                env={**base, **extra},
                timeout=600,
                check=True,
            )
            imported, runs = (float(x) for x in done.stdout.split())
            out[name] = imported + runs
    return out


def first_call_lines(first: dict[str, float]) -> list[str]:
    """The Markdown table of :func:`first_call`."""
    return [
        "| process | import + first runs [s] |",
        "| --- | ---: |",
        *(f"| {name} | {seconds:.2f} |" for name, seconds in first.items()),
    ]


def warm_up() -> None:
    """Load the compiled kernels in this process before anything is timed."""
    case = three_link_case()
    with readable_path(False):
        for integrator in ("semi-implicit-euler", "rk4"):
            track_case(case, "tik", 10, integrator=integrator)


def section(
    rows: Sequence[PathRow], sweep: dict[str, Any] | None, first: dict[str, float] | None
) -> list[str]:
    """The page's lines on the two paths, the sweep and the first call."""
    out: list[str] = []
    if rows:
        out += [
            "## Compiled and readable paths [us per step]",
            "",
            "`track()` per step on the compiled path and with `AIK_PIN_COMPILED=0`,",
            "interleaved, for the cases that keep part of a step in Python.",
            "",
            path_table(list(rows)),
            "",
        ]
    if sweep:
        out += [
            f"## A sweep: {sweep['runs']:,} runs of the paper's 4 s three-link case",
            "",
            f"dt = 1e-4 s ({sweep['steps']:,} steps a run), the four laws in turn, each run's",
            "start turned by up to 0.01 rad; a `ProcessPoolExecutor` of "
            f"{sweep['workers']} workers,",
            "the two paths in alternating blocks (pool start-up included).",
            "",
            *sweep_lines(sweep),
            "",
        ]
    if first:
        out += [
            "## First call",
            "",
            "A fresh process imports aik_pin and runs `track()` (semi-implicit Euler, RK4) and",
            "one `Tracker.step` on the three-link arm with `AIK_PIN_COMPILED=1` (so the",
            "kernels load): first with an empty numba cache (the compile), then with the",
            "cache that run wrote, then on the readable path.",
            "",
            *first_call_lines(first),
            "",
        ]
    return out

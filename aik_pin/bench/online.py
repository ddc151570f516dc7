"""The online API and the integrators, timed against ``track()`` in one run.

- ``Tracker.step``: a user's loop whose ideal joints reach the command's reference
  (``q, v = cmd.q_ref, cmd.qdot_ref``: semi-implicit Euler, the tracker computes the
  reference) per tick, against ``track()`` per step (set-up and metrics included).
- RK4: ``track(integrator="rk4")`` per step divided by its four evaluations, against a
  semi-implicit Euler step.
- The previous release of the step loop: ``track()`` of the commit before the online core
  (:data:`BASELINE`), extracted with ``git archive`` and timed in a child process next to
  the current code in another child process, alternately, on the same cases. It needs the
  git history of a source checkout; from a wheel the comparison is left out.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

import aik_pin
from aik_pin import resources
from aik_pin.sim.compiled import SWITCH

from .cases import LAWS, Case
from .timing import _timed, aik_step_us, floor_step_us, track_case

#: The last commit of the step loop before ``Tracker`` (``aik_pin/loop.py``).
BASELINE = "5aa85d1"
#: The source checkout whose git history holds :data:`BASELINE`; ``None`` from a wheel.
ROOT = resources.checkout()


def tracker_loop_us(case: Case, law: str, steps: int) -> float:
    """A user's loop around ``Tracker.step`` with a double-integrator plant [us per tick]."""
    dt = case.dt
    tracker = aik_pin.Tracker(case.arm, case.trajectory, LAWS[law](), period=dt)

    def loop() -> None:
        q, v = case.q0.copy(), np.zeros(case.arm.nv)
        tracker.reset(q, v)
        step = tracker.step
        for k in range(steps + 1):
            cmd = step(k * dt, q, v)
            q, v = cmd.q_ref, cmd.qdot_ref

    seconds, _ = _timed(loop)
    return seconds / (steps + 1) * 1e6


def rk4_eval_us(case: Case, law: str, steps: int) -> float:
    """``track(integrator="rk4")`` per step, divided by its 4 evaluations [us]."""
    seconds, result = _timed(track_case, case, law, steps, integrator="rk4")
    return seconds / result.steps / 4.0 * 1e6  # type: ignore[attr-defined]


def online_rows(cases: list[Case], steps: dict[str, int], repeats: int) -> list[dict[str, Any]]:
    """Medians over interleaved repeats: track() step, Tracker tick, RK4 evaluation [us]."""
    rows = []
    for case in cases:
        n = steps[case.name]
        for law in LAWS:
            tracks, ticks, evals, floors = [], [], [], []
            for _ in range(repeats):
                us, result = aik_step_us(case, law, n)
                tracks.append(us)
                floors.append(floor_step_us(case, result))
                ticks.append(tracker_loop_us(case, law, n))
                evals.append(rk4_eval_us(case, law, max(n // 4, 100)))
            rows.append(
                {
                    "case": case.name,
                    "law": law,
                    "floor_us": statistics.median(floors),
                    "track_us": statistics.median(tracks),
                    "tracker_us": statistics.median(ticks),
                    "rk4_eval_us": statistics.median(evals),
                }
            )
    return rows


# ----------------------------------------------------------------------- the previous loop
_CHILD = """
import json, sys, time, warnings, gc
import numpy as np
sys.path.insert(0, sys.argv[1])
import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, robots, trajectories
laws = {"tik": lambda: TIK(Kp=450.0, Kd=450.0),
        "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
        "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
        "clik": lambda: CLIK(K=20.0)}
arm, steps, dt = robots.three_link(), int(sys.argv[2]), 1e-4
circle = trajectories.preset("paper-three-link")
q0 = np.array([np.pi, -np.pi / 2, -np.pi / 2])
for make in laws.values():  # warm-up: imports, and the compiled kernels where they exist
    aik_pin.track(arm, circle, make(), q0=q0, duration=10 * dt, dt=dt)
out = {}
for law, make in laws.items():
    gc.collect(); gc.disable()
    start = time.perf_counter()
    r = aik_pin.track(arm, circle, make(), q0=q0, duration=steps * dt, dt=dt)
    out[law] = (time.perf_counter() - start) / r.steps * 1e6
    gc.enable()
    assert r.success, r.message
print(json.dumps({"file": aik_pin.__file__, "us": out}))
"""


def _extract(rev: str, into: Path) -> bool:
    """Write the ``aik_pin/`` package of commit ``rev`` into ``into``; False without git."""
    if ROOT is None:
        return False
    try:
        blob = subprocess.run(
            ["git", "-C", str(ROOT), "archive", "--format=tar", rev, "aik_pin"],
            capture_output=True,
            check=True,
            timeout=60,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return False
    tar_path = into / "baseline.tar"
    tar_path.write_bytes(blob)
    with tarfile.open(tar_path) as tar:
        tar.extractall(into, filter="data")
    return (into / "aik_pin" / "__init__.py").is_file()


def baseline_rows(steps: int, repeats: int) -> list[dict[str, Any]] | None:
    """``track()`` per step of :data:`BASELINE` and of this checkout, alternately [us].

    Both run in fresh child processes with one BLAS thread; ``None`` without a checkout
    (a wheel) or when the checkout has no git history to extract the baseline from.
    """
    if ROOT is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        base.mkdir()
        if not _extract(BASELINE, base):
            return None
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
        env[SWITCH] = "1"  # the current code's compiled path from the warm-up on
        runs: dict[str, list[dict[str, float]]] = {"baseline": [], "current": []}
        for _ in range(repeats):
            for name, path in (("baseline", base), ("current", ROOT)):
                done = subprocess.run(
                    [sys.executable, "-c", _CHILD, str(path), str(steps)],
                    capture_output=True,
                    text=True,
                    env=env,
                    timeout=600,
                    check=True,
                )
                payload = json.loads(done.stdout.strip().splitlines()[-1])
                if not payload["file"].startswith(str(path)):
                    raise RuntimeError(f"{name} run imported {payload['file']}")
                runs[name].append(payload["us"])
    return [
        {
            "law": law,
            "baseline_us": statistics.median(r[law] for r in runs["baseline"]),
            "current_us": statistics.median(r[law] for r in runs["current"]),
        }
        for law in LAWS
    ]

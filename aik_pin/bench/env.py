"""The machine, versions and BLAS threads; costs of single calls; a profile excerpt."""

from __future__ import annotations

import contextlib
import importlib.metadata
import os
import platform
import timeit
from collections.abc import Iterator
from typing import Any

import numpy as np
import pinocchio as pin

from ..extras import installed

PACKAGES = ("aik_pin", "pin", "numpy", "scipy", "pin-pink", "daqp", "threadpoolctl")


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Limit BLAS/OpenMP pools to one thread (threadpoolctl when installed)."""
    if not installed("threadpoolctl"):
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        yield


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def environment() -> dict[str, Any]:
    """Machine, Python, package versions and the BLAS thread pools."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    pools: list[str] = []
    try:
        from threadpoolctl import threadpool_info

        pools = [
            f"{p.get('internal_api')} ({p.get('user_api')}): {p.get('num_threads')} thread(s)"
            for p in threadpool_info()
        ]
    except ImportError:
        pools = ["threadpoolctl not installed"]
    threads = {v: os.environ.get(v, "") for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    return {
        "cpu": _cpu(),
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "versions": versions,
        "blas": pools,
        "env": threads,
        "load": os.getloadavg() if hasattr(os, "getloadavg") else None,
    }


def environment_text(info: dict[str, Any]) -> str:
    lines = [
        f"machine: {info['cpu']}, {info['cores']} logical cores, {info['platform']}",
        f"python {info['python']}; " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()),
        "BLAS: " + "; ".join(info["blas"]) + f" (env {info['env']})",
    ]
    if info["load"] is not None:
        lines.append("load average at start: " + ", ".join(f"{x:.2f}" for x in info["load"]))
    return "\n".join(lines)


def primitive_costs() -> dict[str, float]:
    """Median cost [us] of the single calls a step is made of (ur5 model, 3-vectors)."""
    from scipy.linalg.lapack import dgesv

    from aik_pin import robots

    arm = robots.example("ur5")
    model, data, fid = arm.model, arm.data, arm.frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q, v = np.full(model.nq, 0.3), np.full(model.nv, 0.1)
    a, b, out = np.ones(3), np.full(3, 2.0), np.empty(3)
    gram = np.eye(3) * 2.0 + 0.1
    big = np.ones((12, 18))
    z, y = np.ones(18), np.empty(12)
    calls = {
        "pin.computeJointJacobiansTimeVariation": lambda: pin.computeJointJacobiansTimeVariation(
            model, data, q, v
        ),
        "pin.forwardKinematics (q, v)": lambda: pin.forwardKinematics(model, data, q, v),
        "pin.getFrameJacobian": lambda: pin.getFrameJacobian(model, data, fid, lwa),
        "pin.getFrameVelocity": lambda: pin.getFrameVelocity(model, data, fid, lwa),
        "pin.integrate": lambda: pin.integrate(model, q, v),
        "numpy 3-vector subtract (out=)": lambda: np.subtract(a, b, out=out),
        "numpy row store out[k] = x": lambda: big.__setitem__(0, z[:18]),
        "numpy (12, 18) @ (18,) (out=)": lambda: np.dot(big, z, out=y),
        "LAPACK gesv 3x3 (scipy)": lambda: dgesv(gram, a),
        "numpy.linalg.solve 3x3": lambda: np.linalg.solve(gram, a),
        "numpy.linalg.det 3x3": lambda: np.linalg.det(gram),
    }
    costs = {}
    for name, fn in calls.items():
        number = 20_000
        best = sorted(timeit.repeat(fn, number=number, repeat=5))
        costs[name] = best[2] / number * 1e6
    return costs


def profile_excerpt(case_name: str = "ur5", steps: int = 5_000, lines: int = 40) -> str:
    """Line profile of the step loop (line_profiler), costliest lines first, or ``""``.

    Each row: microseconds per step, share of the loop time, and the source line.
    """
    try:
        from line_profiler import LineProfiler
    except ImportError:
        return ""
    import io
    import linecache

    from aik_pin.sim import closed_loop, compiled, compiled_loops

    from .cases import three_link_case, ur5_case
    from .timing import track_case

    case = ur5_case() if case_name == "ur5" else three_link_case()
    profiler = LineProfiler()
    profiler.add_function(compiled_loops.euler_compiled)
    make = closed_loop.ClosedLoop._build_measure

    def make_profiled(self: closed_loop.ClosedLoop):  # type: ignore[no-untyped-def]
        kinematics = make(self)
        profiler.add_function(kinematics)  # the Pinocchio calls: a closure made per run
        return kinematics

    closed_loop.ClosedLoop._build_measure = make_profiled  # type: ignore[method-assign]
    old = os.environ.get(compiled.SWITCH)
    os.environ[compiled.SWITCH] = "1"
    try:
        profiler.runcall(track_case, case, "csosm-aik", steps)
    finally:
        closed_loop.ClosedLoop._build_measure = make  # type: ignore[method-assign]
        if old is None:
            os.environ.pop(compiled.SWITCH)
        else:
            os.environ[compiled.SWITCH] = old
    stats = profiler.get_stats()
    rows = []
    total = 0.0
    for (filename, _first, _name), timings in stats.timings.items():
        for lineno, _hits, t in timings:
            rows.append((t, filename, lineno))
            total += t
    total = total or 1.0
    rows.sort(key=lambda r: -r[0])
    out = io.StringIO()
    print(f"{'us/step':>8} {'share':>6}  line", file=out)
    for t, filename, lineno in rows[:lines]:
        per_step = t * stats.unit / (steps + 1) * 1e6
        if per_step < 0.05:
            continue
        code = linecache.getline(filename, lineno).strip()
        if "= kinematics(" in code:  # the call's time is the closure's lines below
            continue
        print(f"{per_step:8.2f} {100 * t / total:5.1f}%  {code[:80]}", file=out)
    return out.getvalue().rstrip()

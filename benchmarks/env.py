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

PACKAGES = ("aik_pin", "pin", "numpy", "scipy", "pin-pink", "daqp", "threadpoolctl")


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Limit BLAS/OpenMP pools to one thread (threadpoolctl when installed)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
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


def profile_excerpt(lines: int = 28) -> str:
    """pyinstrument's call tree of one ur5 CSOSM-AIK run, or ``""`` without pyinstrument."""
    try:
        from pyinstrument import Profiler
    except ImportError:
        return ""
    from .cases import ur5_case
    from .timing import track_case

    case = ur5_case()
    profiler = Profiler(interval=0.0002)
    profiler.start()
    track_case(case, "csosm-aik", 20_000)
    profiler.stop()
    text = profiler.output_text(unicode=False, color=False, show_all=False)
    body = [ln for ln in text.splitlines() if ln.strip()]
    start = next((i for i, ln in enumerate(body) if "track" in ln), 0)
    return "\n".join(body[start : start + lines])

"""Shared pieces of the sweep tests: a small sweep file, CSV reading, and the console script
of :mod:`cli_helpers` (re-exported)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from cli_helpers import aik_pin, console_script

__all__ = ["ROOT", "SMALL", "aik_pin", "console_script", "local_cluster", "rows", "small_file"]

ROOT = Path(__file__).resolve().parents[1]

#: Two laws, a sampled calibration error, a seeded random placement error, a grid on
#: eq. (45)'s scale: 2 grid points x runs.
SMALL = """\
name = "small"
[sweep]
runs = {runs}
seed = {seed}
[robot]
builtin = "three-link"
[trajectory]
builtin = "paper-three-link"
[simulation]
q0 = [3.141592653589793, -1.5707963267948966, -1.5707963267948966]
duration = {duration}
dt = 1e-3
[[controller]]
law = "tik"
Kp = 400.0
Kd = {{ normal = [40.0, 2.0] }}
[[controller]]
law = "csosm-aik"
Kp = 14400.0
Kd = 360.0
Ki = 144000.0
K1 = 40.0
[[uncertainty]]
kind = "link-scale"
factor = [{{ uniform = [0.8, 1.2] }}, 1.0, {{ choice = [0.9, 1.1] }}]
[[uncertainty]]
kind = "random"
std_translation = 0.01
std_rotation = 0.01
[[uncertainty]]
kind = "jacobian-offset"
builtin = "paper-eq45"
at = 0.1
scale = {{ grid = [0.5, 1.5] }}
"""


def small_file(
    directory: Path, *, runs: int = 3, seed: int = 7, duration: float = 0.3, name: str = "s"
) -> Path:
    """Write the small sweep into ``directory`` and return its path."""
    path = directory / f"{name}.toml"
    path.write_text(SMALL.format(runs=runs, seed=seed, duration=duration))
    return path


def rows(path: Path) -> list[dict[str, str]]:
    """The rows of a ``runs.csv`` without the wall-time column (the one that varies)."""
    with open(path, newline="") as handle:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(handle)]


def local_cluster() -> Any:
    """A real Dask ``LocalCluster``: 2 worker processes of one thread each, on 127.0.0.1,
    no dashboard (use it as a context manager)."""
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )

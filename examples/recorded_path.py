"""The UR5's tool along a recorded path: ``recorded_path.csv``, next to this script.

Usage (from the repository root)::

    python examples/recorded_path.py                  # every law, the default cut-off
    python examples/recorded_path.py --cutoff 2       # smoother derivatives [Hz]

The CSV holds ``t, x, y, z`` (4 s at 100 Hz, [s] and [m]) of a stroke like one recorded
from a demonstration: a synthetic one, made for this example as a 10 cm stroke in x with a
6 cm bow in y and a 4 cm wave in z, from the UR5's tool position at ``Q0`` and back to
rest, plus 0.3 mm of Gaussian noise (seed 22) on every sample but the first.
:class:`~aik_pin.trajectories.Recorded` smooths it with splines (a cut-off of sample rate /
20 = 5 Hz by default) for consistent velocity and acceleration. The script prints, per
law, the largest error against the smoothed path and against the raw samples; exit 0
when every law stays within 2 mm of the smoothed path.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import aik_pin
from aik_pin import robots, trajectories
from aik_pin.controllers import LAWS
from aik_pin.errors import AikPinError

#: aik_pin's own laws (pink and mink, also registered, need the peers extra).
OWN_LAWS = ("tik", "sosmik", "csosm-aik", "clik")

CSV = Path(__file__).resolve().parent / "recorded_path.csv"
Q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cutoff", type=float, default=None, help="smoothing cut-off [Hz]")
    parser.add_argument("--file", type=Path, default=CSV, help="a CSV of t, x, y, z")
    args = parser.parse_args(argv)
    try:
        path = trajectories.Recorded.from_file(args.file, cutoff=args.cutoff)
    except AikPinError as exc:
        print(f"recorded_path.py: error: {exc}", file=sys.stderr)
        return 2
    raw = np.loadtxt(args.file, delimiter=",", skiprows=1)
    print(
        f"{path.t.size} samples at {path.sample_rate:.4g} Hz, cut-off {path.cutoff:.3g} Hz "
        f"(lambda = {path.lam:.3g})"
    )
    arm = robots.example("ur5")
    worst = 0.0
    for name in OWN_LAWS:
        law = LAWS[name]
        result = aik_pin.track(arm, path, law.matched(20.0), q0=Q0, duration=path.duration, dt=1e-3)
        error = 1e3 * float(np.max(np.linalg.norm(result.error, axis=1)))
        on_samples = np.rint(raw[:, 0] / 1e-3).astype(int)
        off_raw = 1e3 * float(np.max(np.linalg.norm(result.x[on_samples] - raw[:, 1:], axis=1)))
        worst = max(worst, error)
        print(f"{name:10s} max |e| {error:6.3f} mm   max |x - raw sample| {off_raw:6.3f} mm")
    return 0 if worst < 2.0 else 3


if __name__ == "__main__":
    sys.exit(main())

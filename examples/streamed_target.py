"""The UR5 following a target streamed at 50 Hz, with noise and dropouts (like hand tracking).

Usage (from the repository root)::

    python examples/streamed_target.py               # CSOSM-AIK, 3 s, the Ruckig filter
    python examples/streamed_target.py --raw         # the raw target (no velocity, no filter)

A hand-tracking device sends the tool position at 50 Hz: a 6 cm figure of eight, with 1 mm
of noise and one sample in ten lost. The control loop ticks at 1 kHz; each tick calls
``Tracker.step``, and each received sample calls ``Tracker.set_target``. The tracker's
:class:`~aik_pin.trajectories.Stream` filters the samples into a jerk-limited motion.
It prints the error every 0.25 s and the peak joint acceleration at the end (``--table``:
every law, filter and raw, as in ``docs/guide/motions.md``); exit 0 when
the error's RMS is under 2 cm. Needs the ``motion`` extra (``pip install
"aik_pin[motion]"``).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import aik_pin
from aik_pin import robots, trajectories
from aik_pin.controllers import LAWS
from aik_pin.errors import AikPinError

RATE = 1000.0  # control ticks [Hz]
STREAM_RATE = 50.0  # device samples [Hz]
Q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])


def hand(t: float, start: np.ndarray) -> np.ndarray:
    """The hand's true position [m] at ``t`` [s]: a figure of eight in the x-z plane."""
    w = 2.0 * np.pi / 2.0
    return start + 0.06 * np.array([np.sin(w * t), 0.0, 0.5 * np.sin(2 * w * t)])


def run_stream(
    law_name: str, duration: float, raw: bool, seed: int = 3, verbose: bool = True
) -> dict[str, float]:
    """The loop; returns the error's RMS and peak [m] and the peak joint acceleration."""
    arm = robots.example("ur5")
    start = arm.task_pose(Q0)
    if raw:  # no limits: x_d jumps to each sample, with zero velocity and acceleration
        stream = trajectories.Stream(start)
    else:
        stream = trajectories.Stream(start, max_velocity=0.5, max_acceleration=4.0, max_jerk=80.0)
    law = LAWS[law_name].matched(20.0)
    tracker = aik_pin.Tracker(arm, stream, law, period=1.0 / RATE)
    q, qdot = Q0.copy(), np.zeros(arm.nv)
    tracker.reset(q, qdot)
    rng = np.random.default_rng(seed)
    every = int(round(RATE / STREAM_RATE))
    errors, peak_qddot = [], 0.0
    for k in range(int(round(duration * RATE)) + 1):
        t = k / RATE
        if k % every == 0 and rng.random() > 0.1:  # one sample in ten is lost
            tracker.set_target(hand(t, start) + rng.normal(0.0, 1e-3, 3))
        cmd = tracker.step(t, q, qdot)
        q, qdot = cmd.q_ref, cmd.qdot_ref
        true_error = float(np.linalg.norm(hand(t, start) - cmd.x))
        errors.append(true_error)
        peak_qddot = max(peak_qddot, float(np.max(np.abs(cmd.qddot))))
        if verbose and k % 250 == 0:
            print(f"t = {t:4.2f} s  |hand - tool| = {1e3 * true_error:6.2f} mm")
    err = np.array(errors)
    return {
        "rms": float(np.sqrt(np.mean(err**2))),
        "peak": float(err.max()),
        "peak_qddot": peak_qddot,
    }


def table(duration: float) -> str:
    """Every law with the filter and with the raw target: RMS and peak error, peak joint
    acceleration, and the ratio of the peaks (raw / filter)."""
    lines = [
        "| law | RMS error, filter / raw [mm] | peak error, filter / raw [mm] | "
        "peak max_j abs(qddot_j), filter / raw [rad/s^2] | raw / filter |",
        "|---|---|---|---|---|",
    ]
    for name in LAWS:
        f = run_stream(name, duration, raw=False, verbose=False)
        r = run_stream(name, duration, raw=True, verbose=False)
        lines.append(
            f"| {name} | {1e3 * f['rms']:.2f} / {1e3 * r['rms']:.2f} | "
            f"{1e3 * f['peak']:.2f} / {1e3 * r['peak']:.2f} | "
            f"{f['peak_qddot']:.3g} / {r['peak_qddot']:.3g} | "
            f"{r['peak_qddot'] / f['peak_qddot']:.3g} |"
        )
    return "\n".join(lines)


def _positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (np.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--law", default="csosm-aik", choices=sorted(LAWS))
    parser.add_argument("--duration", type=_positive, default=3.0, help="[s] (default 3)")
    parser.add_argument("--raw", action="store_true", help="feed the raw target")
    parser.add_argument(
        "--table", action="store_true", help="every law, filter and raw: a Markdown table"
    )
    args = parser.parse_args(argv)
    if args.table:
        print(table(args.duration))
        return 0
    try:
        out = run_stream(args.law, args.duration, args.raw)
    except AikPinError as exc:
        print(f"streamed_target.py: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"{args.law} ({'raw target' if args.raw else 'Ruckig filter'}): RMS error "
        f"{1e3 * out['rms']:.2f} mm, peak {1e3 * out['peak']:.2f} mm, "
        f"peak |qddot| {out['peak_qddot']:.3g} rad/s^2"
    )
    return 0 if out["rms"] < 2e-2 else 3


if __name__ == "__main__":
    sys.exit(main())

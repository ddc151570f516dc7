"""The UR5 following a target streamed at 50 Hz, with noise and dropouts (like hand tracking).

Usage (from the repository root)::

    python examples/streamed_target.py               # CSOSM-AIK, 3 s, the Ruckig filter
    python examples/streamed_target.py --raw         # the raw target (no velocity, no filter)
    python examples/streamed_target.py --table --limits 0.5 2 20   # every law, other limits
    python examples/streamed_target.py --velocity-window 0.06   # velocity from the samples
    python examples/streamed_target.py --velocity-hint   # the hand's true velocity sent too
    python examples/streamed_target.py --table --horizon 0.1 --velocity-window 0.1

A hand-tracking device sends the tool position at 50 Hz: a 6 cm figure of eight, with 1 mm
of noise and one sample in ten lost. The control loop ticks at 1 kHz; each tick calls
``Tracker.step``, and each received sample calls ``Tracker.set_target``. The tracker's
:class:`~aik_pin.trajectories.Stream` filters the samples into a jerk-limited motion.
It prints the error every 0.25 s and, at the end, the peak joint acceleration and when it
happened, over the run and from ``SETTLE`` = 0.5 s on (``--table``: aik_pin's own four
laws, filter and raw, and what following the true hand takes, as in
``docs/guide/motions.md``); exit 0 when the error's RMS is under 2 cm. Needs the
``motion`` extra (``pip install "aik_pin[motion]"``).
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
OWN_LAWS = ("tik", "sosmik", "csosm-aik", "clik")  # aik_pin's own (LAWS also holds peers)


W = np.pi  # the figure of eight's angular frequency [rad/s] (a 2 s period)


def hand(t: float, start: np.ndarray) -> np.ndarray:
    """The hand's true position [m] at ``t`` [s]: a figure of eight in the x-z plane."""
    return start + 0.06 * np.array([np.sin(W * t), 0.0, 0.5 * np.sin(2 * W * t)])


class TrueHand:
    """The hand's exact position, velocity and acceleration, as a trajectory (the reference
    for what following the hand itself asks of the joints)."""

    dim = 3
    axes = ("x", "y", "z")
    units = ("m", "m", "m")

    def __init__(self, start: np.ndarray):
        self.start = start

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows of ``x``, ``xdot``, ``xddot`` at ``t`` [s], each (N, 3)."""
        t = np.asarray(t, dtype=float).reshape(-1, 1)
        zero = np.zeros_like(t)
        x = np.hstack([np.sin(W * t), zero, 0.5 * np.sin(2 * W * t)])
        v = W * np.hstack([np.cos(W * t), zero, np.cos(2 * W * t)])
        a = -(W**2) * np.hstack([np.sin(W * t), zero, 2.0 * np.sin(2 * W * t)])
        return self.start + 0.06 * x, 0.06 * v, 0.06 * a


LIMITS = (0.5, 4.0, 80.0)  # the filter's [m/s, m/s^2, m/s^3] per axis
SETTLE = 0.5  # [s]: peaks are also taken from here on (the start left out)


def run_stream(
    law_name: str,
    duration: float,
    raw: bool,
    seed: int = 3,
    verbose: bool = True,
    limits: tuple[float, float, float] = LIMITS,
    velocity_hint: bool = False,
    velocity_window: float = 0.0,
    horizon: float = 0.0,
) -> dict[str, float]:
    """The loop; returns the error's RMS and peak [m], the peak joint acceleration
    [rad/s^2] and its time [s], and the peak of ``xddot_d`` over the axes [m/s^2] (the two
    peaks also from ``SETTLE`` s on: ``*_after``). ``velocity_hint``: each sample also sends
    the hand's true velocity (a device that reports it); ``velocity_window`` [s]: the stream
    estimates the velocity from the samples of that window (0: none); ``horizon`` [s]: the
    stream's re-plans take that long, at the least limits that make it (0: time-optimal)."""
    arm = robots.example("ur5")
    start = arm.task_pose(Q0)
    if raw:  # no limits: x_d jumps to each sample, with zero velocity and acceleration
        stream = trajectories.Stream(start)
    else:
        v_max, a_max, j_max = limits
        stream = trajectories.Stream(
            start,
            max_velocity=v_max,
            max_acceleration=a_max,
            max_jerk=j_max,
            velocity_window=velocity_window,
            horizon=horizon,
        )
    law = LAWS[law_name].matched(20.0)
    tracker = aik_pin.Tracker(arm, stream, law, period=1.0 / RATE)
    q, qdot = Q0.copy(), np.zeros(arm.nv)
    tracker.reset(q, qdot)
    rng = np.random.default_rng(seed)
    every = int(round(RATE / STREAM_RATE))
    errors, peak_qddot, peak_time, peak_xddot_d, peak_after = [], 0.0, 0.0, 0.0, 0.0
    peak_xddot_d_after = 0.0
    for k in range(int(round(duration * RATE)) + 1):
        t = k / RATE
        if k % every == 0 and rng.random() > 0.1:  # one sample in ten is lost
            sample = hand(t, start) + rng.normal(0.0, 1e-3, 3)
            hint = TrueHand(start).sample(np.array([t]))[1][0] if velocity_hint else None
            tracker.set_target(sample, velocity=hint)
        cmd = tracker.step(t, q, qdot)
        q, qdot = cmd.q_ref, cmd.qdot_ref
        true_error = float(np.linalg.norm(hand(t, start) - cmd.x))
        errors.append(true_error)
        xddot_d = float(np.max(np.abs(stream.at(t)[2])))
        peak_xddot_d = max(peak_xddot_d, xddot_d)
        if t >= SETTLE:
            peak_xddot_d_after = max(peak_xddot_d_after, xddot_d)
        qddot = float(np.max(np.abs(cmd.qddot)))
        if qddot > peak_qddot:
            peak_qddot, peak_time = qddot, t
        if t >= SETTLE:
            peak_after = max(peak_after, qddot)
        if verbose and k % 250 == 0:
            print(f"t = {t:4.2f} s  |hand - tool| = {1e3 * true_error:6.2f} mm")
    err = np.array(errors)
    return {
        "rms": float(np.sqrt(np.mean(err**2))),
        "peak": float(err.max()),
        "peak_qddot": peak_qddot,
        "peak_qddot_after": peak_after,
        "peak_time": peak_time,
        "peak_xddot_d": peak_xddot_d,
        "peak_xddot_d_after": peak_xddot_d_after,
    }


def true_hand_peak(law_name: str, duration: float) -> tuple[float, float]:
    """The peak joint acceleration [rad/s^2] of the law fed the true hand (exact ``x_d``,
    ``xdot_d``, ``xddot_d``, no noise), the arm started on the hand's velocity, over the
    whole run and from ``SETTLE`` s on: what following the hand asks of the joints, the
    least any filter that follows it can reach."""
    arm = robots.example("ur5")
    hand_motion = TrueHand(arm.task_pose(Q0))
    tracker = aik_pin.Tracker(arm, hand_motion, LAWS[law_name].matched(20.0), period=1.0 / RATE)
    q = Q0.copy()
    qdot = np.linalg.pinv(arm.jacobian(q)) @ hand_motion.sample(np.zeros(1))[1][0]
    tracker.reset(q, qdot)
    peak = peak_after = 0.0
    for k in range(int(round(duration * RATE)) + 1):
        cmd = tracker.step(k / RATE, q, qdot)
        q, qdot = cmd.q_ref, cmd.qdot_ref
        peak = max(peak, float(np.max(np.abs(cmd.qddot))))
        if k / RATE >= SETTLE:
            peak_after = max(peak_after, float(np.max(np.abs(cmd.qddot))))
    return peak, peak_after


def table(
    duration: float,
    limits: tuple[float, float, float] = LIMITS,
    velocity_window: float = 0.0,
    horizon: float = 0.0,
) -> str:
    """aik_pin's own laws with the filter and with the raw target: RMS and peak error, peak
    joint acceleration and when it happens, the ratio of the peaks (raw / filter), and the
    peak with the true hand (:func:`true_hand_peak`) with the ratio raw / true hand, the most
    any filter that follows the hand can cut; the peaks over the whole run, then from
    ``SETTLE`` s on (the start left out, all three measured the same way)."""
    lines = [
        "| law | RMS error, filter / raw [mm] | peak error, filter / raw [mm] | "
        "peak max_j abs(qddot_j), filter / raw / true hand [rad/s^2] | "
        "at t, filter / raw [s] | raw / filter | raw / true hand | "
        f"from {SETTLE:g} s: filter / raw / true hand [rad/s^2] | "
        f"from {SETTLE:g} s: raw / filter | from {SETTLE:g} s: raw / true hand |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in OWN_LAWS:
        f = run_stream(
            name,
            duration,
            raw=False,
            verbose=False,
            limits=limits,
            velocity_window=velocity_window,
            horizon=horizon,
        )
        r = run_stream(name, duration, raw=True, verbose=False)
        exact, exact_after = true_hand_peak(name, duration)
        lines.append(
            f"| {name} | {1e3 * f['rms']:.2f} / {1e3 * r['rms']:.2f} | "
            f"{1e3 * f['peak']:.2f} / {1e3 * r['peak']:.2f} | "
            f"{f['peak_qddot']:.3g} / {r['peak_qddot']:.3g} / {exact:.3g} | "
            f"{f['peak_time']:.3f} / {r['peak_time']:.3f} | "
            f"{r['peak_qddot'] / f['peak_qddot']:.3g} | {r['peak_qddot'] / exact:.3g} | "
            f"{f['peak_qddot_after']:.3g} / {r['peak_qddot_after']:.3g} / {exact_after:.3g} | "
            f"{r['peak_qddot_after'] / f['peak_qddot_after']:.3g} | "
            f"{r['peak_qddot_after'] / exact_after:.3g} |"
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


def _non_negative(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (np.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--law", default="csosm-aik", choices=OWN_LAWS)
    parser.add_argument("--duration", type=_positive, default=3.0, help="[s] (default 3)")
    parser.add_argument("--raw", action="store_true", help="feed the raw target")
    parser.add_argument(
        "--table", action="store_true", help="every law, filter and raw: a Markdown table"
    )
    parser.add_argument(
        "--velocity-hint",
        action="store_true",
        help="send the hand's true velocity with each sample (a device that reports it)",
    )
    parser.add_argument(
        "--velocity-window",
        type=_non_negative,
        default=0.0,
        metavar="S",
        help="estimate the velocity from the samples of the last S seconds (default 0: none)",
    )
    parser.add_argument(
        "--horizon",
        type=_non_negative,
        default=0.0,
        metavar="S",
        help="each re-plan takes S seconds at the least limits that make it (default 0: "
        "time-optimal)",
    )
    parser.add_argument(
        "--limits",
        type=_positive,
        nargs=3,
        default=list(LIMITS),
        metavar=("V", "A", "J"),
        help="the filter's limits per axis [m/s, m/s^2, m/s^3] (default 0.5 4 80)",
    )
    args = parser.parse_args(argv)
    limits = tuple(args.limits)
    if args.table:
        print(table(args.duration, limits, args.velocity_window, args.horizon))
        return 0
    try:
        out = run_stream(
            args.law,
            args.duration,
            args.raw,
            limits=limits,
            velocity_hint=args.velocity_hint,
            velocity_window=args.velocity_window,
            horizon=args.horizon,
        )
    except AikPinError as exc:
        print(f"streamed_target.py: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"{args.law} ({'raw target' if args.raw else 'Ruckig filter'}): RMS error "
        f"{1e3 * out['rms']:.2f} mm, peak {1e3 * out['peak']:.2f} mm, "
        f"peak |qddot| {out['peak_qddot']:.3g} rad/s^2 at t = {out['peak_time']:.3f} s "
        f"({out['peak_qddot_after']:.3g} from {SETTLE:g} s), "
        f"peak |xddot_d| {out['peak_xddot_d']:.3g} m/s^2 ({out['peak_xddot_d_after']:.3g})"
    )
    return 0 if out["rms"] < 2e-2 else 3


if __name__ == "__main__":
    sys.exit(main())

"""How much a real robot's signal errors hurt each law: ``python -m aik_pin.report.signal_errors``.

The three-link circle at matched gains (every law's nominal poles at -20 1/s, as the
report's fair comparison), 4 s at dt = 1 ms (semi-implicit Euler), under each error of
:mod:`aik_pin.uncertainty.signals` in turn. Prints a Markdown table: per law, the largest
position error after :data:`aik_pin.sim.metrics.AFTER_T` [mm] and the chattering index
[rad/s^3], with the time the study took, the machine and the load average.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

from ..controllers.tuning import matched_controller
from ..model import robots
from ..sim.simulate import track
from ..style import LAW_NAMES
from ..trajectories import preset
from ..uncertainty import Delay, MeasurementNoise, Quantization, ServoLag, Uncertainty
from .cases import FAIR_OMEGA
from .format import fmt, position_max, table
from .machine import load, timing

LAWS = ("clik", "tik", "sosmik", "csosm-aik")
Q0 = (3.141592653589793, -1.5707963267948966, -1.5707963267948966)
#: 16-bit encoder counts [rad].
ENCODER = 2 * 3.141592653589793 / 2**16

#: The conditions, by their label in the table.
CONDITIONS: dict[str, list[Uncertainty]] = {
    "nominal": [],
    "task noise 0.1 mm / 0.1 mrad": [MeasurementNoise(std=1e-4, on="task", seed=1)],
    "joint noise 0.1 mrad": [MeasurementNoise(std=1e-4, on="joints", seed=1)],
    "16-bit encoders": [Quantization(resolution=ENCODER)],
    "measurement 1 tick late": [Delay(measure_ticks=1)],
    "measurement 2 ticks late": [Delay(measure_ticks=2)],
    "measurement 5 ticks late": [Delay(measure_ticks=5)],
    "command 2 ticks late": [Delay(command_ticks=2)],
    "servo lag 50 rad/s": [ServoLag(bandwidth=50.0)],
}


def study(duration: float = 4.0, dt: float = 1e-3) -> str:
    """Run every law under every condition; return the Markdown table and its caption."""
    arm = robots.three_link()
    circle = preset("paper-three-link")
    start, start_load = time.perf_counter(), load()
    rows = []
    for label, errors in CONDITIONS.items():
        row = [label]
        for law in LAWS:
            r = track(
                arm, circle, matched_controller(law, FAIR_OMEGA), q0=Q0, duration=duration,
                dt=dt, uncertainty=errors,
            )  # fmt: skip
            if r.success:
                row.append(
                    f"{fmt(1e3 * position_max(r, after=True))} / {r.metrics['chattering']:.3g}"
                )
            else:
                row.append(f"diverged at {fmt(float(r.t[-1]))} s")
        rows.append(row)
    head = ["condition"] + [LAW_NAMES.get(law, law) for law in LAWS]
    return "\n\n".join(
        [
            table(head, rows),
            "Each cell: the largest position error after 0.5 s [mm] / the chattering index "
            f"[rad/s^3]. Three-link circle, matched poles at -{FAIR_OMEGA:g} 1/s, {duration:g} "
            f"s at dt = {dt:g} s; {len(rows) * len(LAWS)} runs in "
            f"{timing(time.perf_counter() - start, start_load)}.",
        ]
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aik_pin.report.signal_errors")
    parser.add_argument("--duration", type=float, default=4.0, help="run length [s]")
    args = parser.parse_args(argv)
    print(study(args.duration))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``aik-pin view`` and the regeneration of the viewer screenshots in ``docs/``.

Regenerate the screenshots ``docs/viewer_*.png`` (the three paper arms, the UR5 and the
Panda) of the source checkout with::

    python -m aik_pin.viewer docs            # needs chromium on PATH

From a wheel there is no ``docs/`` to write into: ``--out DIR`` writes them into ``DIR``.
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import resources
from ..collision.obstacle import Obstacle
from ..errors import AikPinError, InvalidInput
from ..ik.loop import TaskRun
from ..model.arm import Arm
from ..sim.results import TrackingResult
from .playback import Results, html_target, play, to_html

#: The shipped experiment files (the checkout's ``examples/`` or the wheel's copy).
EXAMPLES = resources.examples_dir()
DOCS_COMMAND = "python -m aik_pin.viewer docs"


def serve(
    results: Results,
    arm: Arm | Sequence[Arm] | None = None,
    *,
    port: int | None = None,
    poll: float = 0.5,
    notes: list[warnings.WarningMessage] | None = None,
    obstacles: Sequence[Obstacle] | None = None,
) -> None:
    """Play results (or multi-task runs) on a loopback meshcat server until Ctrl-C (or
    SIGTERM), then stop it.

    ``notes``: warnings recorded while the scene is built, printed before the URL;
    ``obstacles``: drawn as by :func:`~aik_pin.viewer.play`.
    """

    def interrupt(*_: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even if started ignoring it
    try:
        with play(results, arm, port=port, obstacles=obstacles) as player:
            if notes is not None:
                _print_notes(notes)
            print(f"aik-pin view: serving {player.url} (Ctrl-C to stop)", flush=True)
            while player.server is None or player.server.process.poll() is None:
                time.sleep(poll)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)


def _load(
    args: Any,
) -> tuple[list[TrackingResult | TaskRun], Arm | list[Arm] | None, list[Obstacle]]:
    """The results to play, their arms (``None``: rebuilt from the results) and the
    obstacles: an experiment file's runs (a file with ``[[task]]`` tables runs its tasks,
    its ``[[obstacle]]`` tables drawn) and the ``--result`` files."""
    results: list[TrackingResult | TaskRun] = []
    arms: list[Arm] = []
    obstacles: list[Obstacle] = []
    if getattr(args, "file", None):
        from ..experiment.loader import (
            build_arm,
            load_experiment,
            run_experiment,
            run_task_experiment,
        )

        exp = load_experiment(args.file)
        runs = run_task_experiment(exp) if exp.multi_task else run_experiment(exp)
        results += runs
        arms += [build_arm(exp)] * len(runs)
        obstacles += exp.obstacles
    for path in getattr(args, "result", None) or []:
        res = TrackingResult.load(path)
        results.append(res)
        if arms:
            from .playback import arm_for

            arms.append(arm_for(res))
    if not results:
        raise InvalidInput("expected an experiment file or --result NPZ, got neither")
    return results, (arms or None), obstacles


def serves(args: Any) -> bool:
    """Whether ``aik-pin view`` starts a server: without ``--html`` (unless ``--no-serve``),
    or with ``--serve``."""
    if getattr(args, "serve", False):
        return True
    return not getattr(args, "html", None) and not getattr(args, "no_serve", False)


def view_command(args: Any) -> int:
    """``aik-pin view [FILE] [--result NPZ]... [--html OUT] [--serve] [--port N]``.

    ``--html OUT`` writes the page and returns; the server runs when no ``--html`` is
    given, or with ``--serve``. A file with ``[[task]]`` tables plays every controller's
    run with its ``[[obstacle]]`` tables.

    Raises:
        AikPinError: Bad input (no results, a missing or broken result file, a bad
            experiment); ``aik-pin`` prints it as one ``aik-pin: error: ...`` line.
    """
    if getattr(args, "html", None):
        html_target(args.html)  # before any work: a missing folder is not created
    results, arms, obstacles = _load(args)
    with warnings.catch_warnings(record=True) as notes:
        warnings.simplefilter("always", UserWarning)
        if getattr(args, "html", None):
            out = to_html(results, args.html, arms, obstacles=obstacles)
            _print_notes(notes)
            print(f"aik-pin view: wrote {out}")
        if serves(args):
            port = getattr(args, "port", None)
            serve(results, arms, port=port, notes=notes, obstacles=obstacles)
    return 0


def _print_notes(notes: list[warnings.WarningMessage]) -> None:
    """Print each recorded warning once as ``aik-pin: warning: ...`` on stderr, and forget it."""
    for message in dict.fromkeys(str(n.message) for n in notes):
        print(f"aik-pin: warning: {message}", file=sys.stderr, flush=True)
    notes.clear()


# --------------------------------------------------------------------- docs screenshots
def three_link_results(duration: float = 4.0, dt: float = 1e-3) -> list[TrackingResult]:
    """The paper's three-link case with eq. (45) from t = 2 s: TIK, SOSMIK, CSOSM-AIK
    with Table 1's gains (K1 = 150 for CSOSM-AIK, as in Table 3)."""
    from .. import CSOSMAIK, SOSMIK, TIK, robots, track, trajectories, uncertainty

    laws = {
        "TIK": TIK(Kp=450, Kd=450),
        "SOSMIK": SOSMIK(Kp=450, Kd=250, Ki=300, K1=150, Kr=600),
        "CSOSM-AIK": CSOSMAIK(Kp=450, Kd=200, Ki=400, K1=150),
    }
    arm, traj = robots.three_link(), trajectories.preset("paper-three-link")
    offset = [uncertainty.JacobianOffset(builtin="paper-eq45", at=2.0)]
    q0 = (np.pi, -np.pi / 2, -np.pi / 2)
    return [
        track(arm, traj, law, q0=q0, duration=duration, dt=dt, uncertainty=offset, label=name)
        for name, law in laws.items()
    ]


def ur5_result(duration: float = 4.0, dt: float = 1e-3) -> TrackingResult:
    """CSOSM-AIK on example-robot-data's ur5: a 10 cm horizontal circle from its start."""
    from .. import CSOSMAIK, robots, track, trajectories

    arm = robots.example("ur5")
    q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    start = arm.placement(q0).translation
    circle = trajectories.Circle(
        center=tuple(start - [0.1, 0.0, 0.0]), radius=0.1, period=4.0, u=(1, 0, 0), v=(0, 1, 0)
    )
    law = CSOSMAIK(Kp=16000, Kd=400, Ki=160000, K1=40)
    return track(arm, circle, law, q0=q0, duration=duration, dt=dt, label="CSOSM-AIK")


def experiment_results(name: str, dt: float | None = None) -> list[TrackingResult]:
    """Every controller of ``examples/<name>.toml`` (with step ``dt`` [s] when given)."""
    from ..experiment.loader import load_experiment, run_experiment, with_simulation

    exp = load_experiment(EXAMPLES / f"{name}.toml")
    return run_experiment(exp if dt is None else with_simulation(exp, dt=dt))


def docs_cases() -> list[tuple[str, Callable[[], list[TrackingResult]], str | None, float]]:
    """The screenshots of the docs: (file stem, results, opaque arm, time [s])."""
    return [
        ("viewer_three_link", three_link_results, "CSOSM-AIK", 3.1),
        ("viewer_anthropomorphic", lambda: experiment_results("anthropomorphic_eq50", 2e-3),
         "CSOSM-AIK", 6.0),
        ("viewer_two_link", lambda: experiment_results("two_link_sinusoid_on_circle", 2e-3),
         "CSOSM-AIK", 7.0),
        ("viewer_ur5", lambda: [ur5_result()], None, 1.3),
        ("viewer_panda", lambda: experiment_results("panda_circle"), "CSOSM-AIK", 2.5),
    ]  # fmt: skip


def docs(out_dir: str | Path | None = None, only: Sequence[str] = ()) -> list[Path]:
    """Write the viewer screenshots of the docs (those named in ``only``, or all) into
    ``out_dir``, by default the checkout's ``docs/`` (:class:`~aik_pin.resources.NeedsCheckout`
    from a wheel)."""
    from .browser import screenshot

    out = resources.docs_dir(DOCS_COMMAND, "pass --out DIR") if out_dir is None else Path(out_dir)
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, results, focus, at in docs_cases():
            if only and name not in only:
                continue
            page = to_html(results(), Path(tmp) / f"{name}.html", focus=focus)
            written.append(screenshot(page, out / f"{name}.png", time=at))
    return written


def main(argv: list[str] | None = None) -> int:
    """``python -m aik_pin.viewer docs [--out DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m aik_pin.viewer")
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("docs", help="regenerate the viewer screenshots")
    p.add_argument("--out", help="output folder (default: docs/ of the source checkout)")
    p.add_argument("only", nargs="*", help="file stems to write (default: every one)")
    args = parser.parse_args(argv)
    try:
        out = resources.docs_dir(DOCS_COMMAND, "pass --out DIR") if args.out is None else args.out
        for path in docs(out, args.only):
            print(f"wrote {path}")
    except AikPinError as exc:
        print(f"{parser.prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    return 0

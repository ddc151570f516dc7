"""Start a live session, serve its page on 127.0.0.1, stop it cleanly on Ctrl-C or SIGTERM."""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import signal
import threading
from pathlib import Path
from types import FrameType
from typing import Any

from ..errors import InvalidExperiment, InvalidInput
from ..experiment.limits import build_limits
from ..experiment.loader import build_arm, initial_configuration, load_experiment
from ..extras import require
from .loop import ControlLoop

LOOPBACK = "127.0.0.1"
#: The port when ``--port`` is not given.
DEFAULT_PORT = 8090


class LiveApp:
    """A live session of one experiment file: its control loop, its page and the server.

    Args:
        path: A single-task experiment file (TOML) with a position or pose task.
        port: The page's port on 127.0.0.1 (viser takes the next free one when it is
            taken; :attr:`url` is where it serves).
        out_dir: Where ``record`` writes result files.

    Raises:
        MissingExtra: viser is not installed. InvalidExperiment: a file ``live`` cannot run.
        InvalidInput: The port cannot be used.
    """

    def __init__(self, path: str | os.PathLike[str], port: int = DEFAULT_PORT, out_dir: str = "."):
        viser = require("viser", "live", "aik-pin live")
        if not 0 < int(port) < 65536:
            raise InvalidInput(f"expected a port in 1-65535, got {port}")
        if not Path(out_dir).is_dir():
            raise InvalidInput(f"expected a folder for recordings, got {str(out_dir)!r}")
        exp = load_experiment(path)
        if exp.multi_task:
            raise InvalidExperiment(
                f"{exp.name}: aik-pin live drives the [[controller]] laws of a single-task "
                "file; this one has [[task]] tables"
            )
        arm = build_arm(exp)
        q0 = initial_configuration(exp, arm)
        limits = None if exp.joint_limits is None else build_limits(exp.joint_limits, arm)
        self.loop = ControlLoop(exp, arm, q0, limits, out_dir)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # viser's banner; we print the URL
                self.server = viser.ViserServer(host=LOOPBACK, port=int(port), verbose=False)
        except OSError as exc:
            raise InvalidInput(f"expected a free port {port} on {LOOPBACK}, got: {exc}") from None
        from .page import LivePage

        self.server.scene.set_up_direction("+z")
        self.page = LivePage(self.server, self.loop)
        self.url = f"http://{LOOPBACK}:{self.server.get_port()}"

    def start(self) -> None:
        """Start the control loop and the drawing thread."""
        self.loop.start()
        self.page.start()

    def close(self) -> None:
        """Stop the loop (saving a recording in progress), the drawing and the server."""
        self.page.stop()
        self.loop.stop()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()


def live_command(args: argparse.Namespace) -> int:
    """``aik-pin live FILE [--port N] [--out DIR]``: serve until Ctrl-C or SIGTERM."""
    port = DEFAULT_PORT if args.port is None else args.port
    app = LiveApp(args.file, port, args.out or ".")
    done = threading.Event()

    def stop(signum: int, frame: FrameType | None) -> Any:
        done.set()

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        app.start()
        print(f"aik-pin live: {app.url} (Ctrl-C stops)", flush=True)
        while not done.wait(0.2):
            pass
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        app.close()
    if app.loop.saved:
        print(f"aik-pin live: last recording {app.loop.saved}", flush=True)
    return 0

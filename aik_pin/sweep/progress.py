"""A progress bar on stderr: runs done out of the total, the rate and the ETA."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Draws ``sweep NAME [#####-----] 120/600 runs  8.1 runs/s  ETA 0:59``.

    On a terminal the bar redraws in place; otherwise it prints a line at most every
    ``every`` seconds, and always the last one.

    Args:
        name: What is running.
        total: Runs in the sweep.
        done: Runs already finished (a resumed sweep).
        stream: Where to draw (stderr by default); ``None`` draws nothing.
        every: Seconds between lines when the stream is not a terminal.
    """

    def __init__(
        self,
        name: str,
        total: int,
        done: int = 0,
        *,
        stream: TextIO | None = sys.stderr,
        every: float = 5.0,
    ):
        self.name, self.total, self.done, self.stream = name, total, done, stream
        self.every = every
        self._resumed = done
        self._start = time.perf_counter()
        self._last = -float("inf")
        self._tty = bool(stream is not None and stream.isatty())

    def line(self) -> str:
        """The current bar as text."""
        width = 24
        filled = round(width * self.done / self.total) if self.total else width
        elapsed = time.perf_counter() - self._start
        new = self.done - self._resumed
        rate = new / elapsed if elapsed > 0 and new > 0 else 0.0
        if self.done >= self.total:
            eta = f"done in {_clock(elapsed)}"
        else:
            eta = f"ETA {_clock((self.total - self.done) / rate)}" if rate > 0 else "ETA --:--"
        bar = "#" * filled + "-" * (width - filled)
        return f"sweep {self.name} [{bar}] {self.done}/{self.total} runs  {rate:.3g} runs/s  {eta}"

    def update(self, runs: int) -> None:
        """Count ``runs`` more finished runs and redraw."""
        self.done += runs
        if self.stream is None:
            return
        now = time.perf_counter()
        final = self.done >= self.total
        if self._tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
        elif final or now - self._last >= self.every:
            self.stream.write(self.line() + "\n")
            self._last = now
        self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"

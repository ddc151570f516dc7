"""The machine a timing was measured on, and how busy it was: printed with each timing."""

from __future__ import annotations

import os
import platform


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what :mod:`platform` says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def machine() -> str:
    """``"<CPU>, <n> logical cores"``."""
    return f"{cpu_name()}, {os.cpu_count() or '?'} logical cores"


def load() -> tuple[float, float, float] | None:
    """The load average over 1, 5 and 15 min; ``None`` where the system has none."""
    try:
        return os.getloadavg()
    except (AttributeError, OSError):
        return None


def _load_text(value: tuple[float, float, float] | None) -> str:
    return "unknown" if value is None else ", ".join(f"{v:.2f}" for v in value)


def timing(seconds: float, start_load: tuple[float, float, float] | None) -> str:
    """A wall time with the machine and the load average (1, 5, 15 min) at start and end.

    >>> timing(3.0, (0.5, 0.25, 0.125)).startswith("3 s on ")
    True
    """
    return (
        f"{seconds:.0f} s on {machine()}; load average (1, 5, 15 min) "
        f"{_load_text(start_load)} at start, {_load_text(load())} at end"
    )

"""Child processes that die with their parent: sweep pool workers, the meshcat server.

A parent killed with ``kill -9`` runs no cleanup, so its children must notice by
themselves. :func:`die_with_parent` does both of:

- on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the child as soon as
  the parent exits;
- everywhere, a daemon thread that polls ``os.getppid()`` every :data:`POLL` seconds and
  ends the process once the parent is gone (re-parented children see another parent id).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

#: Seconds between two checks of the parent's pid by the watchdog thread.
POLL = 0.5
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int, ignore_sigint: bool = False) -> None:
    """Make this process end when process ``parent`` does.

    Args:
        parent: The parent's pid, as the parent saw it (``os.getpid()`` before the start).
        ignore_sigint: Ignore Ctrl-C here: the parent stops its children itself (a pool
            worker would otherwise print a traceback for each interrupted run).
    """
    if ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still ends it
    if os.getppid() != parent:  # the parent died before the death signal was armed
        os._exit(1)
    threading.Thread(target=_watch, args=(parent,), name="aik-pin-watchdog", daemon=True).start()


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(POLL)
    os._exit(1)

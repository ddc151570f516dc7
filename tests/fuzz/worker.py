"""Child process of :mod:`fuzz.isolate`: ``python -m tests.fuzz.worker MODE MANIFEST START``.

Runs the check of ``MODE`` (a key of :data:`fuzz.checks.CHECKS`) on every case of the
manifest from ``START`` on and prints ``{"i", "outcome", "detail"}`` as one JSON line after
each, so a crash or hang points at the case that caused it.

In ``pinocchio`` mode (raw parser, known to crash) each case runs in a forked grandchild
with an alarm, so a segmentation fault costs a fork, not a new interpreter.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import sys
from collections.abc import Callable
from pathlib import Path

FORK_TIMEOUT = 20  # [s] per case in pinocchio mode


Check = Callable[[bytes, str], tuple[str, str]]


def _forked(check: Check, payload: bytes, frame: str) -> tuple[str, str]:
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # grandchild: run the case, report through the pipe, never return
        os.close(read_end)
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # a crash writes no core file
        signal.alarm(FORK_TIMEOUT)
        outcome = check(payload, frame)
        os.write(write_end, json.dumps(outcome).encode())
        os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:
        answer = pipe.read()
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        return (
            ("hang", f"no answer in {FORK_TIMEOUT} s")
            if sig == signal.SIGALRM
            else (
                f"crash:{signal.Signals(sig).name}",
                "child killed",
            )
        )
    outcome, detail = json.loads(answer)
    return str(outcome), str(detail)


def main(argv: list[str]) -> int:
    mode, manifest, start = argv[0], Path(argv[1]), int(argv[2])
    check: Check
    if mode == "pinocchio":
        from .raw import check_pinocchio as check
    else:
        from .checks import CHECKS

        check = CHECKS[mode]
    cases = json.loads(manifest.read_text(encoding="utf-8"))
    for i in range(start, len(cases)):
        payload = Path(cases[i]["file"]).read_bytes()
        if mode == "pinocchio":
            outcome, detail = _forked(check, payload, cases[i]["frame"])
        else:
            outcome, detail = check(payload, cases[i]["frame"])
        print(json.dumps({"i": i, "outcome": outcome, "detail": detail}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

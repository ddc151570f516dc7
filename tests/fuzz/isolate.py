"""Run fuzz cases in a child process that may crash or hang, and resume after it.

The parent writes every payload to a temporary folder and starts
``python -m tests.fuzz.worker MODE MANIFEST START``. The child prints one JSON line per
case, *after* the case has run. If the child dies by a signal or stops answering for
``timeout`` seconds, the case it was on is recorded as ``crash:SIG...`` or ``hang``, and a
new child resumes at the next case. One child handles a whole batch, so the cost of starting
Python and importing Pinocchio is paid once per crash, not once per case.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from .mutate import REPO, Case


def run_isolated(cases: Sequence[Case], mode: str, timeout: float = 30.0) -> list[dict[str, str]]:
    """Run ``cases`` in ``mode`` (see :mod:`tests.fuzz.worker`); one record per case.

    Each record has ``outcome`` (``ok``, ``aikpin:<Class>``, ``error:<Class>``, ``nan``,
    ``crash:<SIGNAL>`` or ``hang``) and ``detail`` (a message, at most 200 characters).
    """
    records: list[dict[str, str] | None] = [None] * len(cases)
    with tempfile.TemporaryDirectory(prefix="aik_pin_fuzz_") as tmp:
        manifest = []
        for i, case in enumerate(cases):
            path = Path(tmp) / f"{i:05d}.bin"
            path.write_bytes(case.payload)
            manifest.append({"file": str(path), "frame": case.frame})
        manifest_path = Path(tmp) / "manifest.json"
        manifest_path.write_text(json.dumps(manifest), encoding="utf-8")
        start = 0
        while start < len(cases):
            start = _one_child(mode, manifest_path, start, records, timeout)
    return [r if r is not None else {"outcome": "hang", "detail": ""} for r in records]


def _one_child(
    mode: str, manifest: Path, start: int, records: list[dict[str, str] | None], timeout: float
) -> int:
    """Run one child from case ``start``; return the index at which the next must resume."""
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "tests.fuzz.worker", mode, str(manifest), str(start)]
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
    )
    assert proc.stdout is not None  # noqa: S101 - Popen(stdout=PIPE) always sets it
    current, deadline = start, time.monotonic() + timeout + 30.0  # first case pays the imports
    try:
        while current < len(records):
            ready, _, _ = select.select([proc.stdout], [], [], max(deadline - time.monotonic(), 0))
            if not ready:
                records[current] = {"outcome": "hang", "detail": f"no answer in {timeout:g} s"}
                return current + 1
            line = proc.stdout.readline()
            if not line:
                code = proc.wait()
                if code < 0:
                    sig = signal.Signals(-code).name
                    records[current] = {"outcome": f"crash:{sig}", "detail": "child killed"}
                else:
                    records[current] = {"outcome": "crash:exit", "detail": f"exit code {code}"}
                return current + 1
            rec = json.loads(line)
            current = int(rec.pop("i"))
            records[current] = rec
            current += 1
            deadline = time.monotonic() + timeout
        return current
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        proc.stdout.close()

"""The installed ``aik-pin`` console script, run as a user runs it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path


def console_script() -> str:
    """The installed ``aik-pin`` of the interpreter running the tests."""
    beside = Path(sys.executable).with_name("aik-pin")
    found = str(beside) if beside.exists() else shutil.which("aik-pin")
    if found is None:
        raise RuntimeError("the aik-pin console script is not installed")
    return found


def aik_pin(
    *args: str, cwd: Path, timeout: float = 300, umask: int | None = None
) -> subprocess.CompletedProcess[str]:
    """Run the console script from ``cwd`` (with the file mode mask ``umask`` if given)."""
    return subprocess.run(
        [console_script(), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        preexec_fn=None if umask is None else (lambda: os.umask(umask)),  # noqa: PLW1509
    )

"""aik_pin installed from its wheel into a fresh venv, shared by the slow install tests.

One venv serves them all, in two stages: the wheel alone (the core install), checked at
once by :data:`CORE_CHECK`, then the extras ``aik-pin reproduce all`` needs added to the
same venv. ``aik-pin reproduce all`` runs there once, from a folder outside the checkout;
``test_wheel_install.py`` checks what it wrote and ``test_reproduction.py`` compares it with
the committed ``docs/REPRODUCTION.md``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
#: Added after the core checks: every runtime extra, as the README's set-up installs them
#: (``docs/REPRODUCTION.md`` was written with them: the compiled step, the MuJoCo study).
EXTRAS = "[all]"
#: Not copied into the build folder: history, environments, caches and earlier builds.
NOT_SOURCES = shutil.ignore_patterns(
    ".git", ".venv", "venv", "build", "dist", "site", "*.egg-info", "__pycache__", ".*_cache",
    ".hypothesis", "reproduction", "results", "out",
)  # fmt: skip
#: Optional packages a core install must not bring.
OPTIONAL = ("matplotlib", "numba", "meshcat", "distributed", "mujoco")

#: Run by the core install's python, from outside the checkout: a short tracked circle,
#: what is importable, and what a feature of the ``plot`` extra says without it.
CORE_CHECK = """
import importlib.util, json, math
import aik_pin
from aik_pin import MissingExtra
out = {"file": aik_pin.__file__}
result = aik_pin.track(
    aik_pin.robots.three_link(),
    aik_pin.trajectories.preset("paper-three-link"),
    aik_pin.CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    q0=[math.pi, -math.pi / 2, -math.pi / 2],
    duration=0.5,
    dt=1e-3,
)
out["success"] = bool(result.success)
out["max_abs"] = [float(v) for v in result.metrics["max_abs"]]
out["installed"] = [m for m in OPTIONAL if importlib.util.find_spec(m) is not None]
try:
    import aik_pin.plotting
    out["plotting"] = "imported"
except MissingExtra as exc:
    out["plotting"] = str(exc)
print(json.dumps(out))
""".replace("OPTIONAL", repr(OPTIONAL))


def clean_env(bin_dir: Path | None = None) -> dict[str, str]:
    """The environment without this checkout's Python settings (a user's shell)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    if bin_dir is not None:
        env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    return env


def step(what: str, command: list[str], cwd: Path, timeout: float) -> None:
    """Run ``command``; fail with its output, else print how long it took."""
    started = time.perf_counter()
    proc = subprocess.run(
        command, cwd=cwd, env=clean_env(), capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, f"{what} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    print(f"wheel: {what} took {time.perf_counter() - started:.1f} s")


@dataclass
class Installed:
    """The wheel, the venv it is installed in, and a folder outside the checkout.

    Attributes:
        core: What :data:`CORE_CHECK` printed before any extra was installed.
        report: ``aik-pin reproduce all --out r`` of this venv, once run (:meth:`reproduce`).
    """

    wheel: Path
    venv: Path
    user: Path
    core: dict[str, Any]
    report: subprocess.CompletedProcess[str] | None = field(default=None, repr=False)

    def run(self, *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
        """``aik-pin ARGS`` (or ``python ARGS`` when the first is ``-m``) of the venv, in
        :attr:`user`, with nothing of the checkout on the import path."""
        bin_dir = self.venv / "bin"
        command = [str(bin_dir / "python")] if args[0] == "-m" else [str(bin_dir / "aik-pin")]
        started = time.perf_counter()
        proc = subprocess.run(
            [*command, *args],
            cwd=self.user,
            env=clean_env(bin_dir),
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
        print(f"wheel: {' '.join(args)} took {time.perf_counter() - started:.1f} s")
        return proc

    def reproduce(self) -> subprocess.CompletedProcess[str]:
        """``aik-pin reproduce all --out r``, run once and kept."""
        if self.report is None:
            self.report = self.run("reproduce", "all", "--out", "r", timeout=3600)
        return self.report


def install(base: Path) -> Installed:
    """Build the wheel from a copy of the checkout (so no ``build/`` lands in it, and none
    left there is packed), install it alone into a fresh venv, run :data:`CORE_CHECK`, then
    add :data:`EXTRAS`."""
    source, dist, venv, user = base / "source", base / "dist", base / "venv", base / "user"
    shutil.copytree(ROOT, source, ignore=NOT_SOURCES)
    user.mkdir()
    pip_wheel = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), "."]
    step("pip wheel", pip_wheel, source, 900)
    (wheel,) = dist.glob("aik_pin-*.whl")
    step("venv", [sys.executable, "-m", "venv", str(venv)], base, 300)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    step("pip install (core)", [*pip, str(wheel)], base, 1800)
    check = subprocess.run(
        [str(venv / "bin" / "python"), "-c", CORE_CHECK],
        cwd=user,
        env=clean_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert check.returncode == 0, check.stderr[-3000:]
    core = json.loads(check.stdout)
    step(f"pip install {EXTRAS}", [*pip, f"{wheel}{EXTRAS}"], base, 1800)
    return Installed(wheel, venv, user, core)

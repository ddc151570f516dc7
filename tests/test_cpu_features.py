"""The numerical tests on any x86-64 CPU: rerun without AVX2 and FMA in numba, numpy and BLAS.

Their tolerances must not depend on the instructions the machine has: a sum that numba,
numpy's SIMD loops or OpenBLAS's kernels evaluate in another order, or with fused
multiply-adds, rounds differently. ``NUMBA_CPU_NAME=generic`` compiles the kernels for a
baseline x86-64 (numba recompiles them, in a cache of its own), ``NPY_DISABLE_CPU_FEATURES``
turns off numpy's AVX2/FMA loops (``X86_V3``) and ``OPENBLAS_CORETYPE=Nehalem`` selects
OpenBLAS's SSE kernels.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import aik_pin

ROOT = Path(__file__).resolve().parents[1]
#: The tests that compare two computations of the same numbers: the compiled and the
#: readable path, the tracker against track(), the damped inverse against numpy's SVD, the
#: kinematics against finite differences and a second Pinocchio pass.
NUMERICS = (
    "tests/test_compiled.py",
    "tests/test_compiled_coverage.py",
    "tests/test_tracker.py",
    "tests/test_tracker_inputs.py",
    "tests/test_tracker_properties.py",
    "tests/test_damped_inverse.py",
    "tests/test_kinematics.py",
    "tests/test_laws.py::test_kernel_equals_task_command_and_advance",
    "tests/test_track.py::test_track_equals_plain_loop",
)
BASELINE_CPU = {
    "NUMBA_CPU_NAME": "generic",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3",
    "OPENBLAS_CORETYPE": "Nehalem",
}


@pytest.mark.slow
def test_numerical_tests_pass_without_avx2_and_fma(tmp_path: Path) -> None:
    source = str(Path(aik_pin.__file__).resolve().parents[1])
    path = os.pathsep.join(p for p in (source, os.environ.get("PYTHONPATH")) if p)
    env = {
        **os.environ,
        **BASELINE_CPU,
        "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
        "PYTHONPATH": path,
    }
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *NUMERICS],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout.splitlines()[-1]

"""``python -m benchmarks``: ``aik-pin bench`` with BLAS pinned to one thread from the start.

The benchmarks live in :mod:`aik_pin.bench` (installed with the package, so ``aik-pin bench``
runs from any folder); this entry point sets the thread variables before numpy is imported.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from aik_pin.bench.__main__ import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())

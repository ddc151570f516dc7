"""Benchmarks of aik_pin against the bare Pinocchio kinematics and against pink.

Run ``python -m benchmarks`` (``--quick`` for a short check, ``--write-docs`` to
regenerate ``docs/PERFORMANCE.md``). This package imports nothing here, so that the
BLAS thread limits set by ``benchmarks.__main__`` come before numpy's import.
"""

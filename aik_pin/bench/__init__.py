"""Benchmarks of aik_pin against the bare Pinocchio kinematics and against pink.

Run ``aik-pin bench`` from any folder, or ``python -m benchmarks`` from a checkout
(``--quick`` for a short check, ``--write-docs`` to regenerate ``docs/PERFORMANCE.md``).
The pink comparison needs the ``bench`` extra (``pip install -e ".[bench]"``); without it
those columns are left empty. This package imports nothing here, so that the BLAS thread
limits set by ``python -m benchmarks`` come before numpy's import.
"""

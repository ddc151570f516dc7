"""``python -m benchmarks`` in a checkout: the benchmarks of :mod:`aik_pin.bench`."""

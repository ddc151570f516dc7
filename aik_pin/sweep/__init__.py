"""Monte Carlo robustness studies: ``aik-pin sweep`` and :func:`run_sweep`.

- :mod:`.sampling` — a ``[sweep]`` file's runs: each run's sample and experiment;
- :mod:`.runs` — one batch of runs in a worker: samples in, table rows out;
- :mod:`.engines` — this process, a local process pool, or a Dask cluster;
- :mod:`.table` — ``runs.csv``: atomic appends, resume, the manifest;
- :mod:`.summary`, :mod:`.figure` — ``summary.json`` and ``sweep.png``;
- :mod:`.progress` — the progress bar; :mod:`.api` — :func:`run_sweep`;
- :mod:`.command` — the ``aik-pin sweep`` command.

The ``[sweep]`` table itself is checked by :mod:`aik_pin.experiment.sweep_table`.
``sweep.png`` needs the ``plot`` extra, a Dask cluster the ``dask`` extra; importing this
package needs neither.
"""

from .api import SweepOutcome, run_sweep
from .engines import DaskEngine, LocalEngine
from .sampling import SweepPlan, draw, load_plan

__all__ = [
    "DaskEngine",
    "LocalEngine",
    "SweepOutcome",
    "SweepPlan",
    "draw",
    "load_plan",
    "run_sweep",
]

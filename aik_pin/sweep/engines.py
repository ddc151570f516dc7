"""Where a sweep's batches run: this process, a local process pool, or a Dask cluster.

Every engine takes batches (lists of run indices) and calls ``done(batch, rows)`` in the
calling process as each finishes, in completion order. Rows do not depend on the engine:
each run is computed from the plan and its index alone (:mod:`.runs`).

- :class:`LocalEngine`: ``workers == 1`` runs in this process; more workers use a
  :class:`~concurrent.futures.ProcessPoolExecutor`. When a worker process dies the pool
  breaks; the engine starts a new pool and submits the batches that had not come back.
  Workers die with the parent (:func:`aik_pin.lifetime.die_with_parent`, even after
  ``kill -9``) and ignore Ctrl-C: on an interrupt or an error the parent ends them at once.
- :class:`DaskEngine`: an existing ``dask.distributed`` scheduler. Its workers import
  aik_pin and receive the file's text, not its path, with the modules of its ``imports``
  and the file's folder, which each batch imports first (a module installed on the worker
  or a folder the worker can read). The scheduler reschedules the tasks
  of a worker that dies (``distributed.scheduler.allowed-failures`` times).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from ..errors import AikPinError, InvalidInput
from ..extras import require
from ..lifetime import die_with_parent
from .runs import Row, run_batch
from .sampling import SweepPlan
from .scheduler import CONNECT_TIMEOUT, FEATURE, connect

Batch = tuple[int, ...]
Done = Callable[[Batch, list[Row]], None]

#: Work a batch should hold [s]: large against the scheduler's cost per task (~1 ms).
BATCH_SECONDS = 2.0
#: A rough cost of one integration step of one law [s], for sizing batches only.
STEP_SECONDS = 2e-5


class WorkerCrash(AikPinError, RuntimeError):
    """Worker processes kept dying on the same batches."""


class Engine(Protocol):
    """Runs batches of a sweep."""

    workers: int

    def run(self, plan: SweepPlan, batches: Sequence[Batch], done: Done) -> None:
        """Run every batch; call ``done`` for each as it finishes."""


def batches(plan: SweepPlan, pending: Sequence[int], workers: int) -> list[Batch]:
    """Split pending run indices into batches of about :data:`BATCH_SECONDS` of work.

    A batch never holds more than a quarter of a worker's share, so every worker gets
    several batches (load balance) and a kill loses little.
    """
    nominal = plan.nominal
    sim = nominal.simulation
    evaluations = 4 if sim.integrator == "rk4" else 1
    per_run = sim.duration / sim.dt * evaluations * len(nominal.controllers) * STEP_SECONDS
    size = max(1, min(round(BATCH_SECONDS / per_run), math.ceil(len(pending) / (4 * workers))))
    return [tuple(pending[i : i + size]) for i in range(0, len(pending), size)]


class LocalEngine:
    """This process (``workers == 1``) or a pool of ``workers`` processes.

    Args:
        workers: Processes; ``None`` for one per core.
        max_restarts: New pools to start after worker deaths before giving up.
    """

    def __init__(self, workers: int | None = None, *, max_restarts: int = 3):
        if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
            raise InvalidInput(f"expected --workers >= 1, got {workers!r}")
        self.workers = int(workers) if workers is not None else (os.cpu_count() or 1)
        self.max_restarts = max_restarts
        self.restarts = 0  # pools started again after a worker died

    def run(self, plan: SweepPlan, batches: Sequence[Batch], done: Done) -> None:
        if self.workers == 1:
            for batch in batches:
                done(batch, run_batch(plan, batch))
            return
        left = list(batches)
        for attempt in range(self.max_restarts + 1):
            self.restarts = attempt
            left = self._pool(plan, left, done)
            if not left:
                return
        raise WorkerCrash(
            f"worker processes died {self.max_restarts + 1} times; {len(left)} batches "
            f"(runs {left[0][0]}..) did not finish; the finished runs are kept, rerun to resume"
        )

    def _pool(self, plan: SweepPlan, batches: list[Batch], done: Done) -> list[Batch]:
        """Run batches in one pool; return those lost to a dead worker."""
        pool = ProcessPoolExecutor(
            max_workers=min(self.workers, len(batches)),
            initializer=die_with_parent,
            initargs=(os.getpid(), True),
        )
        try:
            futures: dict[Future[list[Row]], Batch] = {
                pool.submit(run_batch, plan, b): b for b in batches
            }
            lost: list[Batch] = []
            while futures:
                finished, _ = wait(futures, return_when=FIRST_COMPLETED)
                for future in finished:
                    batch = futures.pop(future)
                    try:
                        rows = future.result()
                    except BrokenProcessPool:
                        lost.append(batch)
                        continue
                    done(batch, rows)
        except BaseException:  # an error, or Ctrl-C: stop now, not after the running batches
            _stop(pool)
            raise
        pool.shutdown()
        return sorted(lost)


def _stop(pool: ProcessPoolExecutor, timeout: float = 1.0) -> None:
    """Cancel the queued batches and end the workers (SIGTERM, then SIGKILL after
    ``timeout`` [s]): the finished batches are in the table already."""
    processes = list(getattr(pool, "_processes", {}).values())  # the executor's own record
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    deadline = time.monotonic() + timeout
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(timeout)


class DaskEngine:
    """Batches as tasks on a running ``dask.distributed`` scheduler.

    Args:
        address: The scheduler, ``tcp://HOST:PORT`` (see :mod:`.scheduler`).
        timeout: Seconds to reach it (:data:`~.scheduler.CONNECT_TIMEOUT` by default).

    Raises:
        InvalidInput: A malformed address (at once) or no scheduler within ``timeout``.
        MissingExtra: ``distributed`` is not installed (the ``dask`` extra).
    """

    def __init__(self, address: str, *, timeout: float = CONNECT_TIMEOUT):
        self.client: Any = connect(address, timeout)
        self.workers = max(1, sum(self.client.nthreads().values()))

    def close(self) -> None:
        """Disconnect from the scheduler (the cluster keeps running)."""
        self.client.close()

    def run(self, plan: SweepPlan, batches: Sequence[Batch], done: Done) -> None:
        distributed = require("distributed", "dask", FEATURE)
        KilledWorker, as_completed = distributed.KilledWorker, distributed.as_completed
        [shared] = self.client.scatter([plan], broadcast=True, hash=False)
        futures = {self.client.submit(run_batch, shared, b, pure=False): b for b in batches}
        try:
            for future in as_completed(futures, loop=self.client.loop):
                done(futures[future], future.result())
        except KilledWorker as exc:
            raise WorkerCrash(
                f"Dask workers died running a batch too often ({exc}); the finished runs are "
                "kept, rerun to resume"
            ) from None
        finally:
            self.client.cancel(list(futures))

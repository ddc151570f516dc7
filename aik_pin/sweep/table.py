"""``DIR/runs.csv``, written so that a sweep survives being killed and resumes.

- ``DIR/sweep.json`` (the manifest, written first and atomically) names the file (its
  SHA-256), the seed, the number of runs and the columns. A DIR from another file or seed
  is refused unless ``force``, which clears it.
- Each finished batch is appended by the parent process alone, in one ``write`` on a
  descriptor opened with ``O_APPEND``, then ``fsync``: a kill leaves at most a torn tail.
- On resume the table keeps the runs that have a complete line for every controller and
  drops the rest (a torn last line, a run with missing controllers), so those run again
  and no run appears twice.
- :meth:`RunTable.finish` rewrites the table sorted by run and controller, atomically, so
  the final file does not depend on the order batches finished in.
- A lock file keeps two sweeps from writing the same DIR at once. It holds the pid of
  the sweep that has it and is released by the kernel when that process dies, so a
  sweep killed with ``kill -9`` leaves a folder the same command resumes.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import math
import os
import shutil
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import IO, Any

from ..checks import available_memory, gib
from ..errors import InvalidInput
from ..files import ARRAY_LIMIT, read_bytes, read_text
from .sampling import SweepPlan

RUNS = "runs.csv"
MANIFEST = "sweep.json"
LOCK = ".sweep.lock"
OUTPUTS = (RUNS, MANIFEST, "summary.json", "sweep.png")


#: Memory one cell of the table takes while a sweep runs [bytes]: the parsed cell (~80)
#: and its share of the rows :meth:`RunTable.finish` returns (measured with tracemalloc).
CELL_MEMORY = 160
#: Disk one cell of ``runs.csv`` takes [bytes], for the free-space check (a float's repr
#: and its comma; the table is written twice while :meth:`RunTable.finish` renames it).
CELL_DISK = 24


class SweepDirError(InvalidInput):
    """An output folder that holds another sweep, or is in use."""


def check_size(plan: SweepPlan, directory: Path) -> None:
    """Refuse a sweep whose table does not fit this machine's memory or ``directory``'s disk.

    Raises:
        SweepDirError: With the estimate and what is available.
    """
    cells = plan.spec.total * len(plan.nominal.controllers) * len(plan.columns())
    memory, have = cells * CELL_MEMORY, available_memory()
    if memory > have:
        raise SweepDirError(
            f"a sweep of {plan.spec.total:,} runs holds a table of about {gib(memory)} in "
            f"memory; this machine has {gib(have)} available: split the sweep"
        )
    existing = next((p for p in (directory, *directory.parents) if p.is_dir()), Path.cwd())
    disk, free = 2 * cells * CELL_DISK, shutil.disk_usage(existing).free
    if disk > free:
        raise SweepDirError(
            f"a sweep of {plan.spec.total:,} runs writes about {gib(disk)} of runs.csv; "
            f"{directory} has {gib(free)} free"
        )


def cell(value: Any) -> str:
    """One CSV cell: ``true``/``false``, empty for ``None``, floats round-tripping."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a synced temporary file and a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    _sync_dir(path.parent)


class RunTable:
    """The table of one sweep in ``directory``; a context manager that holds its lock.

    Args:
        directory: The output folder (created if missing).
        plan: The sweep.
        force: Clear a folder that holds another sweep instead of refusing it.

    Raises:
        SweepDirError: The folder holds another file's or seed's sweep (and not ``force``),
            holds a ``runs.csv`` that aik-pin sweep did not write, or is in use.
    """

    def __init__(self, directory: str | os.PathLike[str], plan: SweepPlan, *, force: bool = False):
        self.directory = Path(directory)
        self.plan = plan
        self.columns = plan.columns()
        self.labels = tuple(c.label for c in plan.nominal.controllers)
        check_size(plan, self.directory)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SweepDirError(f"cannot create --out {str(self.directory)!r}: {exc}") from None
        self._lock, self.previous_pid = self._take_lock()
        self._manifest = {
            "file": plan.source,
            "sha256": plan.fingerprint,
            "seed": plan.spec.seed,
            "runs": plan.spec.total,
            "columns": list(self.columns),
            "labels": list(self.labels),
        }
        self.rows: dict[int, list[list[str]]] = {}
        self._check_or_clear(force)
        self._fd = os.open(self.directory / RUNS, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def _take_lock(self) -> tuple[IO[str], int | None]:
        """Lock ``.sweep.lock`` for this process and write its pid there.

        The lock is a POSIX record lock (``lockf``): it belongs to this process alone, not
        to the pool workers it forks, and the kernel releases it when the process dies,
        even by ``kill -9``. Returns the lock file and the pid of a previous sweep that
        died holding the folder (``None`` when it was released cleanly).
        """
        path = self.directory / LOCK
        try:
            handle = open(path, "a+", encoding="ascii")  # noqa: SIM115 - held until close()
        except OSError as exc:
            raise SweepDirError(f"cannot lock --out {str(self.directory)!r}: {exc}") from None
        handle.seek(0)
        text = handle.read(64).strip()
        previous = int(text) if text.isdigit() else None
        try:
            fcntl.lockf(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            who = f" (pid {previous})" if previous is not None else ""
            raise SweepDirError(
                f"{self.directory} is in use by another aik-pin sweep{who}"
            ) from None
        handle.truncate(0)
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        return handle, previous if previous != os.getpid() else None

    def __enter__(self) -> RunTable:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the file and the lock."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
        if not self._lock.closed:
            self._lock.truncate(0)  # a clean end leaves no pid behind
            self._lock.close()

    @property
    def finished(self) -> set[int]:
        """Runs whose rows are all in the table."""
        return set(self.rows)

    def append(self, rows: Sequence[dict[str, Any]]) -> None:
        """Append one finished batch: one write, then fsync."""
        lines: dict[int, list[list[str]]] = {}
        for row in rows:
            lines.setdefault(int(row["run"]), []).append([cell(row[c]) for c in self.columns])
        fresh = {run: cells for run, cells in lines.items() if run not in self.rows}
        data = _csv([line for cells in fresh.values() for line in cells]).encode("utf-8")
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view) :]
        os.fsync(self._fd)
        self.rows.update(fresh)

    def finish(self) -> list[dict[str, str]]:
        """Rewrite the table sorted by run and controller; return its rows as dicts."""
        ordered = [line for run in sorted(self.rows) for line in self.rows[run]]
        atomic_write(self.directory / RUNS, _csv([list(self.columns), *ordered]))
        return [dict(zip(self.columns, line, strict=True)) for line in ordered]

    # ------------------------------------------------------------------- resume
    def _check_or_clear(self, force: bool) -> None:
        manifest_path = self.directory / MANIFEST
        runs_path = self.directory / RUNS
        old = _read_manifest(manifest_path)
        same = old is not None and all(
            old.get(k) == self._manifest[k] for k in ("sha256", "seed", "runs", "columns")
        )
        if not same and not force and (old is not None or runs_path.exists()):
            what = (
                f"a sweep of {old.get('file')!r} (seed {old.get('seed')})"
                if old is not None
                else "a runs.csv that aik-pin sweep did not write"
            )
            raise SweepDirError(
                f"--out {self.directory} holds {what}, not of {self.plan.source!r} "
                f"(seed {self.plan.spec.seed}); use --force to replace it, or another --out"
            )
        if not same:
            for name in OUTPUTS:
                (self.directory / name).unlink(missing_ok=True)
            atomic_write(manifest_path, json.dumps(self._manifest, indent=2) + "\n")
            atomic_write(runs_path, _csv([list(self.columns)]))
            return
        kept, clean = self._read_runs(runs_path)
        self.rows = kept
        if not clean:
            ordered = [line for run in sorted(kept) for line in kept[run]]
            atomic_write(runs_path, _csv([list(self.columns), *ordered]))

    def _read_runs(self, path: Path) -> tuple[dict[int, list[list[str]]], bool]:
        """Complete runs of an existing table, and whether nothing had to be dropped."""
        if not os.path.lexists(path):
            return {}, False
        text = read_bytes(path, "sweep table", limit=ARRAY_LIMIT, error=SweepDirError).decode(
            "utf-8", errors="replace"
        )
        lines = text.split("\n")
        clean = lines[-1] == ""
        body = list(csv.reader(lines[:-1]))
        if not body or body[0] != list(self.columns):
            return {}, False
        by_run: dict[int, list[list[str]]] = {}
        for line in body[1:]:
            if len(line) == len(self.columns) and line[0].isdigit():
                by_run.setdefault(int(line[0]), []).append(line)
            else:
                clean = False
        kept = {
            run: cells
            for run, cells in by_run.items()
            if run < self.plan.spec.total and tuple(c[1] for c in cells) == self.labels
        }
        return kept, clean and len(kept) == len(by_run)


def _csv(lines: Iterable[list[str]]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows(lines)
    return buffer.getvalue()


def _read_manifest(path: Path) -> dict[str, Any] | None:
    if not os.path.lexists(path):
        return None
    try:
        data = json.loads(read_text(path, "sweep manifest", error=SweepDirError))
    except (SweepDirError, ValueError, RecursionError):
        return {"file": "an unreadable sweep.json"}
    return data if isinstance(data, dict) else {"file": "an unreadable sweep.json"}


def _sync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)

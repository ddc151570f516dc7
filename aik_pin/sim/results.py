"""``TrackingResult``: the read-only record of one tracking run, and its files.

A result is saved as two files side by side: ``NAME.npz`` with the arrays and
``NAME.json`` with everything else (law, gains, uncertainty, metrics, messages). Both are
written to a temporary file first and renamed, so an interrupted save never leaves a
half-written file; the files get the mode ``open()`` would give them (0644 under umask 022).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import ResultFileError
from ..renames import RenamedAttribute, renamed_keywords
from .limits_report import summary as limits_summary
from .metrics import metric_units
from .result_file import (
    ARRAY_FIELDS,
    FORMAT,
    check_arrays,
    check_limits,
    check_meta,
    check_metrics,
    read_arrays,
    read_sidecar,
)

#: Fields stored on disk under their older names (npz arrays and sidecar keys), so that
#: files written before and after the renaming read alike.
DISK_NAMES = {"damping_factor": "damping", "limit_report": "limits"}
#: The result's array fields, in the order of the files'
#: (:data:`~aik_pin.sim.result_file.ARRAY_FIELDS`, which names them as on disk).
ARRAYS = tuple({v: k for k, v in DISK_NAMES.items()}.get(n, n) for n in ARRAY_FIELDS)


def _frozen(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, copy=True)
    out.setflags(write=False)
    return out


def deep_freeze(value: Any) -> Any:
    """A read-only copy of nested JSON-like data.

    Mappings become :class:`types.MappingProxyType` of frozen values, lists and tuples
    become tuples, arrays read-only copies; other values are returned as they are.
    :func:`jsonable` turns the result back into plain dicts and lists.
    """
    if isinstance(value, Mapping):
        return MappingProxyType({k: deep_freeze(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(deep_freeze(v) for v in value)
    if isinstance(value, np.ndarray):
        return _frozen(value)
    return value


@renamed_keywords(damping="damping_factor", limits="limit_report")
@dataclass(frozen=True, repr=False)
class TrackingResult:
    """What one ``track()`` run produced. Every array is read-only.

    ``print(result)`` and ``repr(result)`` give one line each (label, law, outcome and the
    headline metrics); the fields below hold the rest.

    Attributes:
        t: Sample times [s], shape (N,).
        q: Joint positions, shape (N, nq).
        qdot: Joint velocities, shape (N, nv). For velocity-level laws (CLIK) ``qdot[k]``
            is the command of step k - 1, the velocity used over the step into ``t[k]``
            (``qdot[0]`` is ``qdot0``).
        qddot: Joint accelerations, shape (N, nv): the command of step k (order 2), or
            ``(qdot[k + 1] - qdot[k]) / dt`` (order 1).
        x, x_d: Measured and desired task coordinates, shape (N, m).
        xdot, xdot_d: Measured and desired task velocities, shape (N, m).
        error: Task error ``x_d (-) x`` (log map for orientations), shape (N, m).
        damping_factor: Damping factor ``lambda`` of the inverse at each step (0: an exact
            solve), shape (N,).
        unreachable: True where the desired position lies beyond the arm's reach, shape (N,).
        states: Controller states by name (``s``, ``integral``, ``zeta_hat``), shape (N, m).
        axes, units: Name and unit of each task coordinate.
        joint_names: Moving joints, in chain order.
        law: Law name (``tik``, ``sosmik``, ``csosm-aik``, ``clik``).
        options: Gains and options of the controller, read-only at every level (nested
            mappings are ``MappingProxyType``, lists are tuples; :func:`jsonable` gives
            plain JSON-ready dicts and lists).
        uncertainty: Records of the applied uncertainty, enough to re-run it (read-only
            like ``options``).
        integrator: Name of the fixed-step integrator (the kinematic plant's), or the
            plant's own for another engine.
        dt: Control step [s].
        success: False when the run stopped early on divergence.
        message: Why the run stopped, or ``"ok"``.
        metrics: ``ISE``, ``IAE``, ``ITAE``, ``max_abs``, ``RMS`` (one value per axis) and
            ``chattering`` (see :mod:`aik_pin.sim.metrics`).
        arm: Arm name; ``frame``, ``task``: end-effector frame and task name.
        label: Free label (the experiment's controller label).
        warnings: Notes made before the run (e.g. desired samples beyond reach).
        plant: What moved the joints: ``{"engine": "kinematic"}`` (the double integrator
            of :func:`aik_pin.track`) or another plant's record (engine, rates, joint
            controller, dynamic edits), read-only like ``options``.
        limit_report: The joint-limit report (:func:`aik_pin.sim.limits_report.limits_report`):
            per joint the largest excursion beyond the position [rad or m] and velocity
            [rad/s or m/s] limits, the fraction of time at a bound, ``within``,
            ``enforced`` and the limits used; empty for a result that was not checked.
        at_bound: True where a joint sat at a bound, shape (N, nv), or ``None`` when not
            checked.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    xdot: np.ndarray
    xdot_d: np.ndarray
    error: np.ndarray
    damping_factor: np.ndarray
    unreachable: np.ndarray
    states: Mapping[str, np.ndarray]
    axes: tuple[str, ...]
    units: tuple[str, ...]
    joint_names: tuple[str, ...]
    law: str
    options: Mapping[str, Any]
    uncertainty: tuple[Mapping[str, Any], ...]
    integrator: str
    dt: float
    success: bool
    message: str
    metrics: Mapping[str, np.ndarray]
    arm: str = ""
    frame: str = ""
    task: str = ""
    label: str = ""
    warnings: tuple[str, ...] = field(default_factory=tuple)
    plant: Mapping[str, Any] = field(default_factory=lambda: {"engine": "kinematic"})
    limit_report: Mapping[str, Any] = field(default_factory=dict)
    at_bound: np.ndarray | None = None

    #: Deprecated names of :attr:`damping_factor` and :attr:`limit_report`.
    damping = RenamedAttribute("damping", "damping_factor")
    limits = RenamedAttribute("limits", "limit_report")

    def __post_init__(self) -> None:
        for name in ARRAYS:
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.at_bound is not None:
            mask = np.asarray(self.at_bound, dtype=bool)
            if mask.shape != self.qdot.shape:
                raise ValueError(f"expected at_bound of shape {self.qdot.shape}, got {mask.shape}")
            object.__setattr__(self, "at_bound", _frozen(mask))
        object.__setattr__(self, "limit_report", deep_freeze(self.limit_report))
        object.__setattr__(
            self, "states", MappingProxyType({k: _frozen(v) for k, v in self.states.items()})
        )
        object.__setattr__(
            self, "metrics", MappingProxyType({k: _frozen(v) for k, v in self.metrics.items()})
        )
        object.__setattr__(self, "options", deep_freeze(self.options))
        object.__setattr__(self, "uncertainty", deep_freeze(tuple(self.uncertainty)))
        object.__setattr__(self, "plant", deep_freeze(self.plant))

    @property
    def steps(self) -> int:
        """Number of recorded samples N."""
        return int(self.t.size)

    @property
    def within_limits(self) -> bool | None:
        """False when any joint left its position or velocity limits; ``None``: not checked.

        Independent of :attr:`success`, which says only whether the run diverged.
        """
        return bool(self.limit_report["within"]) if self.limit_report else None

    def __str__(self) -> str:
        """One line: label, law, outcome, and IAE and max |e| per axis with their units."""
        units = metric_units(self.units)

        def per_axis(name: str) -> str:
            values = np.atleast_1d(np.asarray(self.metrics.get(name, ()), dtype=float))
            unit = units.get(name, ())
            return ", ".join(
                f"{axis} {value:.3g} {u}"
                for axis, value, u in zip(self.axes, values, unit, strict=False)
            )

        outcome = "ok" if self.success else f"FAILED ({self.message})"
        end = float(self.t[-1]) if self.steps else 0.0
        return (
            f"{self.label or self.law} ({self.law}): {outcome}, {self.steps} samples to "
            f"t = {end:.4g} s; IAE {per_axis('IAE')}; max |e| {per_axis('max_abs')}"
        )

    def __repr__(self) -> str:
        """One line: ``TrackingResult(label=..., law=..., success=..., steps=..., dt=...)``."""
        return (
            f"TrackingResult(label={self.label!r}, law={self.law!r}, success={self.success}, "
            f"steps={self.steps}, dt={self.dt!r}, arm={self.arm!r}, task={self.task!r})"
        )

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: what ran (arm, frame, task, integrator, dt [s], last time t_end
        [s], gains and options, uncertainty) and how well (success, metrics with units, the
        joint-limit summary)."""
        options = jsonable(self.options)
        return {
            "law": self.law,
            "label": self.label or self.law,
            "arm": self.arm,
            "frame": self.frame,
            "task": self.task,
            "axes": list(self.axes),
            "units": list(self.units),
            "integrator": self.integrator,
            "dt": self.dt,
            "t_end": float(self.t[-1]) if self.steps else 0.0,
            "gains": options.get("gains", {}),
            "options": options,
            "uncertainty": jsonable(self.uncertainty),
            "success": self.success,
            "message": self.message,
            "metrics": {k: np.asarray(v).tolist() for k, v in self.metrics.items()},
            "metric_units": metric_units(self.units),
            "limits": limits_summary(self.limit_report),
        }

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write ``PATH.npz`` and ``PATH.json`` atomically; returns both paths.

        Non-finite numbers in the sidecar (a diverged run's metrics) are written as
        ``null`` and read back as nan by :meth:`load`.

        Raises:
            ResultFileError: A file cannot be written (the message names it).
        """
        npz_path, json_path = result_paths(path)
        arrays = {DISK_NAMES.get(name, name): getattr(self, name) for name in ARRAYS}
        arrays.update({f"state.{k}": v for k, v in self.states.items()})
        if self.at_bound is not None:
            arrays["at_bound"] = self.at_bound
        meta = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in (*ARRAYS, "states", "at_bound"):
            meta.pop(name)
        meta = {DISK_NAMES.get(name, name): value for name, value in jsonable(meta).items()}
        meta["format"] = FORMAT
        meta["state_names"] = list(self.states)
        text = json.dumps(meta, indent=1, allow_nan=False)
        _atomic_write(npz_path, lambda fh: np.savez_compressed(fh, **arrays))
        _atomic_write(json_path, lambda fh: fh.write(text.encode()))
        return npz_path, json_path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TrackingResult:
        """Read a result written by :meth:`save` (give either file or the common stem).

        Both files are read as regular files under a size cap, and every field is checked
        (types, shapes, finiteness; see :mod:`aik_pin.sim.result_file`).

        Raises:
            ResultFileError: A file is missing, not a regular file, too large, truncated,
                not an aik_pin result, or has a malformed field (the message names it).
        """
        npz_path, json_path = result_paths(path)
        named = Path(path)
        if named.suffix in (".npz", ".json") and not os.path.lexists(named):
            raise ResultFileError(f"result file {named} not found")
        if not os.path.lexists(npz_path) and not os.path.lexists(json_path):
            raise ResultFileError(f"result {named} not found (looked for {npz_path.name})")
        try:
            return cls._from_files(npz_path, json_path)
        except ResultFileError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError, IndexError, OverflowError,
                RecursionError, MemoryError) as exc:  # fmt: skip
            raise ResultFileError(f"{json_path} is incomplete or malformed: {exc!r}") from None

    @classmethod
    def _from_files(cls, npz_path: Path, json_path: Path) -> TrackingResult:
        meta = read_sidecar(json_path)
        check_meta(meta, json_path)
        arrays = check_arrays(meta, read_arrays(npz_path), npz_path)
        nv = arrays["qdot"].shape[1]
        metrics = check_metrics(meta, len(meta["axes"]), json_path)
        check_limits(meta.get("limits") or {}, nv, json_path)
        states = {k: arrays[f"state.{k}"] for k in meta.pop("state_names")}
        meta.pop("format")
        kwargs: dict[str, Any] = {name: arrays[DISK_NAMES.get(name, name)] for name in ARRAYS}
        kwargs["at_bound"] = arrays.get("at_bound")
        kwargs["limit_report"] = meta.pop("limits", None) or {}
        for key in ("axes", "units", "joint_names", "warnings"):
            meta[key] = tuple(meta.get(key, ()))
        meta["uncertainty"] = tuple(meta.get("uncertainty", ()))
        meta["metrics"] = metrics
        return cls(states=states, **kwargs, **meta)


def result_paths(path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """The ``.npz`` and ``.json`` files of a result, given either file or their stem.

    Dots inside the stem are kept (``run_dt0.5`` -> ``run_dt0.5.npz``).
    """
    base = Path(path)
    if base.suffix in (".npz", ".json"):
        base = base.with_suffix("")
    return base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")


def jsonable(value: Any) -> Any:
    """Plain JSON data from nested mappings, sequences, arrays and numpy scalars.

    Mappings become dicts, tuples and arrays lists; non-finite floats become ``None``
    (JSON ``null``), so ``json.dumps(..., allow_nan=False)`` accepts the result.
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def current_umask() -> int:
    """The process's file-mode creation mask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _atomic_write(path: Path, write: Any) -> None:
    """Write through a temporary file in the same folder, then rename over ``path``.

    Raises:
        ResultFileError: The folder or the file cannot be written.
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise ResultFileError(f"cannot write result file {path}: {exc}") from exc
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp makes 0600; use open()'s mode
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise ResultFileError(f"cannot write result file {path}: {exc}") from exc
        raise

"""Reading a saved result back: both files bounded, every field checked before use.

:meth:`~aik_pin.sim.results.TrackingResult.load` reads the sidecar and the arrays here.
A file that another program wrote, or that was cut or edited, gives a
:class:`~aik_pin.errors.ResultFileError` naming the field, never a result that reports
what it does not hold:

- both files are read as regular files under a size cap (:mod:`aik_pin.files`); the
  sidecar nests at most :data:`MAX_DEPTH` levels; each array's header is read before its
  data, so a header that announces more than :data:`~aik_pin.files.ARRAY_LIMIT` bytes is
  refused before anything is allocated;
- every sidecar field has its JSON type (``"success": "false"`` is a string, refused);
- every array has ``N = len(t)`` rows and the columns the sidecar's axes say;
- ``t``, ``q``, ``x`` and ``x_d`` are finite (the viewer draws them); a result with
  ``success = true`` is finite everywhere, metrics included.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ResultFileError
from ..files import ARRAY_LIMIT, TEXT_LIMIT, open_regular, read_text

FORMAT = "aik_pin.result/2"
#: Older formats :meth:`TrackingResult.load` still reads: ``/1`` predates the joint-limit
#: report, so its results load with ``limits`` empty (``within_limits`` is ``None``).
OLD_FORMATS = ("aik_pin.result/1",)

#: Array fields, each with time along axis 0.
ARRAY_FIELDS = (
    "t",
    "q",
    "qdot",
    "qddot",
    "x",
    "x_d",
    "xdot",
    "xdot_d",
    "error",
    "damping",
    "unreachable",
)
#: Arrays that are finite even in a diverged run (its samples stop before the divergence).
ALWAYS_FINITE = ("t", "q", "x", "x_d")
#: Deepest nesting of the sidecar's JSON (a saved result nests about 5 levels).
MAX_DEPTH = 32
#: Most arrays an ``.npz`` may hold (11 fields, ``at_bound`` and a few states).
MAX_ARRAYS = 256
#: Per-axis metrics (shape (m,)); ``chattering`` is one number.
AXIS_METRICS = ("ISE", "IAE", "ITAE", "max_abs", "RMS")

_TEXT = ("law", "integrator", "message", "arm", "frame", "task", "label", "format")
_TEXT_LISTS = ("axes", "units", "joint_names", "warnings", "state_names")
_TABLES = ("options", "plant", "limits", "metrics")
_REQUIRED: tuple[str, ...] = ("law", "options", "integrator", "dt", "success", "message")
_REQUIRED += ("metrics", "axes", "units", "state_names", "format")
_KNOWN = (*_TEXT, *_TEXT_LISTS, *_TABLES, "uncertainty", "dt", "success")


def read_sidecar(path: os.PathLike[str]) -> dict[str, Any]:
    """The sidecar's JSON object, checked for its format and nesting depth.

    Raises:
        ResultFileError: Missing, not a regular file, too large, not JSON, too deep, or
            not an aik_pin result.
    """
    text = read_text(path, "result sidecar", limit=TEXT_LIMIT, error=ResultFileError)
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"{path} is not valid JSON: {exc}") from None
    except RecursionError:
        raise ResultFileError(f"{path}: JSON nested more than {MAX_DEPTH} levels deep") from None
    if not isinstance(meta, dict) or meta.get("format") not in (FORMAT, *OLD_FORMATS):
        raise ResultFileError(f"{path} is not an aik_pin result (format {FORMAT})")
    stack: list[tuple[Any, int]] = [(meta, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ResultFileError(f"{path}: JSON nested more than {MAX_DEPTH} levels deep")
        items = value.values() if isinstance(value, dict) else value
        stack += [(v, depth + 1) for v in items if isinstance(v, (dict, list))]
    return meta


def read_arrays(path: os.PathLike[str]) -> dict[str, np.ndarray]:
    """The arrays of a result's ``.npz``, each checked from its header before it is read.

    Raises:
        ResultFileError: Missing, not a regular file, larger than
            :data:`~aik_pin.files.ARRAY_LIMIT` (on disk or decompressed), not an npz, or
            holding an array that is not plain numbers.
    """
    fd = open_regular(path, "result arrays", limit=ARRAY_LIMIT, error=ResultFileError)
    try:
        with os.fdopen(fd, "rb") as handle, zipfile.ZipFile(handle) as archive:
            return _members(archive, path)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, NotImplementedError) as exc:
        raise ResultFileError(f"{path} is truncated or not an npz file: {exc}") from None


def _members(archive: zipfile.ZipFile, path: os.PathLike[str]) -> dict[str, np.ndarray]:
    infos = archive.infolist()
    if len(infos) > MAX_ARRAYS:
        raise ResultFileError(f"{path} holds {len(infos)} arrays, more than {MAX_ARRAYS}")
    total = 0
    arrays: dict[str, np.ndarray] = {}
    for info in infos:
        if not info.filename.endswith(".npy"):
            raise ResultFileError(f"{path}: member {info.filename!r} is not an array (.npy)")
        name = info.filename[:-4]
        with archive.open(info) as member:
            version = np.lib.format.read_magic(member)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(member)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(member)
            else:
                raise ResultFileError(f"{path}: array {name!r} has npy version {version}")
            if dtype.kind not in "biuf" or dtype.hasobject or dtype.fields is not None:
                raise ResultFileError(f"{path}: array {name!r} holds {dtype}, not plain numbers")
            size = math.prod(shape) * dtype.itemsize
            total += size
            if total > ARRAY_LIMIT:
                raise ResultFileError(
                    f"{path}: arrays of more than {ARRAY_LIMIT >> 20} MiB (array {name!r})"
                )
        with archive.open(info) as member:
            arrays[name] = np.lib.format.read_array(member, allow_pickle=False)
    return arrays


# ----------------------------------------------------------------------- fields
def _fail(where: os.PathLike[str], field: str, expected: str, got: Any) -> ResultFileError:
    shown = repr(got)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return ResultFileError(f"{where}: field {field!r}: expected {expected}, got {shown}")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _numbers(value: Any, size: int | None, finite: bool) -> bool:
    """Whether ``value`` is a JSON list of numbers (``null`` for non-finite unless ``finite``)."""
    if not isinstance(value, list) or (size is not None and len(value) != size):
        return False
    return all(_number_or_null(v, finite) for v in value)


def _number_or_null(value: Any, finite: bool) -> bool:
    if value is None:
        return not finite
    if not _is_number(value):
        return False
    try:
        return not finite or math.isfinite(float(value))
    except OverflowError:  # an integer beyond float's range
        return False


def check_meta(meta: dict[str, Any], where: os.PathLike[str]) -> None:
    """Check the sidecar's keys and JSON types (shapes come with the arrays).

    Raises:
        ResultFileError: The first wrong field, by name.
    """
    unknown = sorted(set(meta) - set(_KNOWN))
    if unknown:
        raise ResultFileError(f"{where}: unknown fields {', '.join(map(repr, unknown))}")
    for key in _REQUIRED:
        if key not in meta:
            raise ResultFileError(f"{where}: missing field {key!r}")
    checks: list[tuple[tuple[str, ...], Callable[[Any], bool], str]] = [
        (_TEXT, lambda v: isinstance(v, str), "a string"),
        (
            _TEXT_LISTS,
            lambda v: isinstance(v, list) and all(isinstance(s, str) for s in v),
            "a list of strings",
        ),
        (_TABLES, lambda v: isinstance(v, dict), "an object"),
        (
            ("uncertainty",),
            lambda v: isinstance(v, list) and all(isinstance(u, dict) for u in v),
            "a list of objects",
        ),
        (("success",), lambda v: isinstance(v, bool), "true or false"),
        (
            ("dt",),
            lambda v: _number_or_null(v, finite=True) and float(v) > 0,
            "a number > 0",
        ),
    ]
    for keys, ok, expected in checks:
        for key in keys:
            if key in meta and not ok(meta[key]):
                raise _fail(where, key, expected, meta[key])
    for i, record in enumerate(meta.get("uncertainty", ())):
        if "at" in record and not _number_or_null(record["at"], finite=True):
            raise _fail(where, f"uncertainty[{i}].at", "a finite number [s]", record["at"])
    if "engine" in meta.get("plant", {}) and not isinstance(meta["plant"]["engine"], str):
        raise _fail(where, "plant.engine", "a string", meta["plant"]["engine"])


def check_metrics(meta: dict[str, Any], m: int, where: os.PathLike[str]) -> dict[str, np.ndarray]:
    """The metrics as float arrays: ``m`` values per axis metric, one ``chattering``.

    Non-finite values (``null``) are allowed only in a result with ``success = false``.
    """
    finite = bool(meta["success"])
    metrics = meta["metrics"]
    out: dict[str, np.ndarray] = {}
    for key in (*AXIS_METRICS, "chattering"):
        if key not in metrics:
            raise ResultFileError(f"{where}: missing field 'metrics.{key}'")
    for key, value in metrics.items():
        axis = key in AXIS_METRICS
        good = (
            _numbers(value, m if axis else None, finite)
            if axis or isinstance(value, list)
            else _number_or_null(value, finite)
        )
        if not good:
            what = f"{m} numbers" if axis else "a number"
            expected = what if finite else f"{what} (or null)"
            if finite:
                expected += " that are finite, as success is true"
            raise _fail(where, f"metrics.{key}", expected, value)
        out[key] = np.asarray(value, dtype=float)  # null -> nan
    return out


def check_limits(limits: dict[str, Any], nv: int, where: os.PathLike[str]) -> None:
    """The joint-limit report: empty (not checked) or the fields its readers use."""
    if not limits:
        return
    for key in ("within", "enforced"):
        if not isinstance(limits.get(key), bool):
            raise _fail(where, f"limits.{key}", "true or false", limits.get(key))
    for key in ("max_position_violation", "max_velocity_violation"):
        if not _number_or_null(limits.get(key, "missing"), finite=False):
            raise _fail(where, f"limits.{key}", "a number (or null)", limits.get(key))
    for key in ("position_violation", "velocity_violation", "saturated_fraction"):
        if not _numbers(limits.get(key), nv, finite=False):
            raise _fail(where, f"limits.{key}", f"{nv} numbers (one per joint)", limits.get(key))
    if not isinstance(limits.get("limits", {}), dict):
        raise _fail(where, "limits.limits", "an object", limits.get("limits"))


def check_arrays(
    meta: dict[str, Any], arrays: dict[str, np.ndarray], where: os.PathLike[str]
) -> dict[str, np.ndarray]:
    """The array fields, ``state.<name>`` and ``at_bound``, checked against each other.

    Returns:
        The arrays by field (``at_bound`` may be ``None``) and ``states`` by name.
    """
    missing = [n for n in ARRAY_FIELDS if n not in arrays]
    if missing:
        raise ResultFileError(f"{where} lacks arrays {missing}")
    names = list(meta["state_names"])
    known = {*ARRAY_FIELDS, "at_bound", *(f"state.{k}" for k in names)}
    extra = sorted(set(arrays) - known)
    if extra:
        raise ResultFileError(f"{where}: unknown arrays {extra} (states: {names})")
    t = arrays["t"]
    if t.ndim != 1 or t.size < 1 or t.dtype.kind != "f":
        raise ResultFileError(
            f"{where}: array 't': expected shape (N,) of floats, N >= 1, got {t.dtype} {t.shape}"
        )
    n, m = t.size, len(meta["axes"])
    if len(meta["units"]) != m:
        raise _fail(where, "units", f"{m} units (one per axis)", meta["units"])
    q, qdot = arrays["q"], arrays["qdot"]
    nq = q.shape[1] if q.ndim == 2 else -1
    nv = qdot.shape[1] if qdot.ndim == 2 else -1
    shapes: dict[str, tuple[int, ...]] = {"t": (n,), "q": (n, nq), "qdot": (n, nv)}
    shapes.update({"qddot": (n, nv), "damping": (n,), "unreachable": (n,)})
    shapes.update({k: (n, m) for k in ("x", "x_d", "xdot", "xdot_d", "error")})
    shapes.update({f"state.{k}": (n, m) for k in names})
    if "at_bound" in arrays:
        shapes["at_bound"] = (n, nv)
    finite_all = bool(meta["success"])
    for name, shape in shapes.items():
        arr = arrays.get(name)
        if arr is None:
            raise ResultFileError(f"{where} lacks array {name!r} (state {name[6:]!r})")
        if arr.shape != shape or min(shape) < 1:
            raise ResultFileError(
                f"{where}: array {name!r}: expected shape {shape} (N = {n} samples of t, "
                f"{m} axes), got {arr.shape}"
            )
        boolean = name in ("unreachable", "at_bound")
        if (arr.dtype.kind == "b") != boolean:
            kind = "booleans" if boolean else "numbers"
            raise ResultFileError(f"{where}: array {name!r}: expected {kind}, got {arr.dtype}")
        if not boolean and (finite_all or name in ALWAYS_FINITE):
            if not np.all(np.isfinite(arr)):
                why = "success is true" if name not in ALWAYS_FINITE else "it is drawn"
                raise ResultFileError(f"{where}: array {name!r} holds non-finite values ({why})")
        if not boolean:
            arrays[name] = arr.astype(float)  # integers of a hand-made file, as a result holds
    if np.any(np.diff(t) <= 0.0):
        raise ResultFileError(f"{where}: array 't': expected increasing sample times")
    return arrays

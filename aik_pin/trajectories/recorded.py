"""``Recorded``: a path recorded as samples, with velocity and acceleration from splines.

Each coordinate gets a cubic smoothing spline (``scipy.interpolate.make_smoothing_spline``)
that minimises ``sum (y_k - f(t_k))^2 + lam * integral f''(t)^2 dt``; the velocity and
acceleration are its first two derivatives, so the three agree exactly.

The smoothing is given as a cut-off frequency ``cutoff`` [Hz]: on samples spaced ``h``
[s], the spline's gain at frequency ``f`` is about ``1 / (1 + h lam (2 pi f)^4)``, one half
at ``f = cutoff`` for ``lam = 1 / (h (2 pi cutoff)^4)`` (``tests/test_motions.py`` measures
it). Rule: ``cutoff = sample rate / 20`` by default (50 Hz for a 1 kHz recording, 5 Hz at
100 Hz): far below the Nyquist frequency, where sensor noise lives, and above the few
hertz of a hand or a planner's path. Lower it for noisier data.

Orientations (``rx, ry, rz`` columns, rotation vectors [rad]) are smoothed as the rotation
vector ``phi`` of ``R_k R_0^T`` (:mod:`.rotations`), so they must stay within 3 rad of the
first sample's orientation. Before the first sample and after the last the path holds
still.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from pinocchio import exp3, log3

from ..checks import positive_number
from ..errors import InvalidInput
from ..files import ARRAY_LIMIT, read_bytes, read_text
from .motion import POSE_AXES, POSE_UNITS, POSITION_AXES, PositionPart
from .rotations import world_rates

#: A time step longer than this many times the median step is a gap.
GAP_FACTOR = 3.0
#: Largest angle [rad] of a recorded orientation from the first one.
MAX_TURN = 3.0
DEFAULT_COLUMNS = ("t", "x", "y", "z")


class Recorded:
    """A recorded path: times ``t`` (N,) [s] and ``values`` (N, 3) positions [m] or (N, 6)
    poses ``[x, y, z, rx, ry, rz]`` (see the module docstring).

    Args:
        t: Sample times [s], increasing, without gaps.
        values: Samples, shape (N, 3) or (N, 6).
        cutoff: Smoothing cut-off [Hz]; ``None``: sample rate / 20.
        rows: Names of the samples in messages (file line numbers); index ``k`` by default.

    Raises:
        InvalidInput: Fewer than 5 samples, NaN, time not increasing or with a gap (the
            message names the row), or a turn beyond 3 rad from the first orientation.
    """

    def __init__(
        self,
        t: Any,
        values: Any,
        *,
        cutoff: float | None = None,
        rows: Sequence[str] | None = None,
    ):
        t = np.asarray(t, dtype=float).reshape(-1)
        values = np.asarray(values, dtype=float)
        names = list(rows) if rows is not None else [f"sample {k}" for k in range(t.size)]
        if values.ndim != 2 or values.shape[0] != t.size or values.shape[1] not in (3, 6):
            raise InvalidInput(
                f"expected recorded values of shape ({t.size}, 3) or ({t.size}, 6), "
                f"got {values.shape}"
            )
        if t.size < 5:
            raise InvalidInput(f"expected at least 5 recorded samples, got {t.size}")
        for k in range(t.size):
            if not (math.isfinite(t[k]) and np.all(np.isfinite(values[k]))):
                raise InvalidInput(f"recorded path: {names[k]} has a NaN or infinite value")
        steps = np.diff(t)
        for k in range(steps.size):
            if not steps[k] > 0.0:
                raise InvalidInput(
                    f"recorded path: time does not increase at {names[k + 1]} "
                    f"({t[k + 1]} s after {t[k]} s)"
                )
        h = float(np.median(steps))
        for k in range(steps.size):
            if steps[k] > GAP_FACTOR * h:
                raise InvalidInput(
                    f"recorded path: a gap of {steps[k]:.6g} s before {names[k + 1]} "
                    f"(more than {GAP_FACTOR:g} times the median step {h:.6g} s)"
                )
        self.sample_rate = 1.0 / h
        self.cutoff = (
            self.sample_rate / 20.0 if cutoff is None else positive_number(cutoff, "cutoff [Hz]")
        )
        self.lam = 1.0 / (h * (2.0 * math.pi * self.cutoff) ** 4)
        self.t = t
        self.source: dict[str, Any] = {}
        self.dim = values.shape[1]
        self.pose = self.dim == 6
        self.axes = POSE_AXES if self.pose else POSITION_AXES
        self.units = POSE_UNITS if self.pose else ("m", "m", "m")
        chart = values.copy()
        self.rotation0 = np.eye(3)
        if self.pose:
            self.rotation0 = exp3(values[0, 3:])
            for k in range(t.size):
                chart[k, 3:] = log3(exp3(values[k, 3:]) @ self.rotation0.T)
                if np.linalg.norm(chart[k, 3:]) > MAX_TURN:
                    raise InvalidInput(
                        f"recorded path: {names[k]} turns more than {MAX_TURN:g} rad from the "
                        "first orientation; split the recording"
                    )
        from scipy.interpolate import make_smoothing_spline  # 0.2 s or more: when used

        self.splines = [
            make_smoothing_spline(t, chart[:, j], lam=self.lam) for j in range(self.dim)
        ]
        self.rates = [(s.derivative(1), s.derivative(2)) for s in self.splines]

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        columns: Sequence[str] = DEFAULT_COLUMNS,
        *,
        cutoff: float | None = None,
    ) -> Recorded:
        """Read a ``.csv`` (a header line of names, then one sample per line) or a ``.npz``
        (one 1-D array per name).

        Args:
            path: The file.
            columns: The time's name, then 3 position names or 6 pose names (position and
                rotation vector), e.g. ``("t", "x", "y", "z")``.
            cutoff: See the class.

        Raises:
            InvalidInput: Unreadable file, missing columns, bad samples (naming the line).
        """
        names = list(columns)
        if len(names) not in (4, 7) or not all(isinstance(n, str) and n for n in names):
            raise InvalidInput(
                f"expected columns as the time's name then 3 or 6 coordinate names, got {columns!r}"
            )
        suffix = os.fspath(path).lower().rsplit(".", 1)[-1]
        if suffix == "npz":
            data, rows = _read_npz(path, names)
        elif suffix == "csv":
            data, rows = _read_csv(path, names)
        else:
            raise InvalidInput(f"expected a .csv or .npz recorded path, got {os.fspath(path)!r}")
        recorded = cls(data[:, 0], data[:, 1:], cutoff=cutoff, rows=rows)
        recorded.source = {"path": os.fspath(path), "columns": names}
        return recorded

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, velocity, acceleration at ``t`` [s], each (N, dim)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        tc = np.clip(t, self.t[0], self.t[-1])
        x = np.column_stack([s(tc) for s in self.splines])
        v = np.column_stack([d1(tc) for d1, _ in self.rates]) * inside[:, None]
        a = np.column_stack([d2(tc) for _, d2 in self.rates]) * inside[:, None]
        if self.pose:
            for k in range(t.size):
                phi = x[k, 3:].copy()
                v[k, 3:], a[k, 3:] = world_rates(phi, v[k, 3:], a[k, 3:])
                x[k, 3:] = log3(exp3(phi) @ self.rotation0)
        return x, v, a

    def sample_orientation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rotation vectors, angular velocities and accelerations (each (N, 3))."""
        if not self.pose:
            raise InvalidInput("this recorded path has positions only: no orientation")
        x, v, a = self.sample(t)
        return x[:, 3:], v[:, 3:], a[:, 3:]

    @property
    def position(self) -> PositionPart:
        """The position rows (dim 3), for ``FrameTask(..., position=...)``."""
        return PositionPart(self)

    @property
    def duration(self) -> float:
        """Recorded span [s]."""
        return float(self.t[-1] - self.t[0])

    def record(self) -> dict[str, Any]:
        """What was used, for a result's JSON record."""
        return {
            "type": "file",
            **self.source,
            "samples": int(self.t.size),
            "sample_rate": self.sample_rate,
            "cutoff": self.cutoff,
            "smoothing_lambda": self.lam,
            "duration": self.duration,
        }


def _read_csv(path: str | os.PathLike[str], names: list[str]) -> tuple[np.ndarray, list[str]]:
    text = read_text(path, "recorded path")
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not lines:
        raise InvalidInput(f"recorded path {os.fspath(path)!r} is empty")
    header = [h.strip() for h in lines[0][1].split(",")]
    missing = [n for n in names if n not in header]
    if missing:
        raise InvalidInput(
            f"recorded path {os.fspath(path)!r} has no column {', '.join(missing)}; "
            f"its header: {', '.join(header)}"
        )
    index = [header.index(n) for n in names]
    data = np.empty((len(lines) - 1, len(names)))
    rows = []
    for r, (number, line) in enumerate(lines[1:]):
        cells = line.split(",")
        if len(cells) != len(header):
            raise InvalidInput(
                f"recorded path line {number}: expected {len(header)} values, got {len(cells)}"
            )
        try:
            data[r] = [float(cells[i]) for i in index]
        except ValueError:
            raise InvalidInput(
                f"recorded path line {number}: not a number: {line!r:.100}"
            ) from None
        rows.append(f"line {number}")
    return data, rows


def _read_npz(path: str | os.PathLike[str], names: list[str]) -> tuple[np.ndarray, list[str]]:
    raw = read_bytes(path, "recorded path", limit=ARRAY_LIMIT)
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as archive:
            missing = [n for n in names if n not in archive.files]
            if missing:
                raise InvalidInput(
                    f"recorded path {os.fspath(path)!r} has no array {', '.join(missing)}; "
                    f"it has: {', '.join(archive.files)}"
                )
            arrays = [finite_or_nan(archive[n], n) for n in names]
    except (OSError, ValueError) as exc:
        if isinstance(exc, InvalidInput):
            raise
        raise InvalidInput(f"cannot read recorded path {os.fspath(path)!r}: {exc}") from None
    sizes = {a.size for a in arrays}
    if len(sizes) != 1:
        raise InvalidInput(f"recorded path arrays {names} differ in length: {sorted(sizes)}")
    return np.column_stack(arrays), [f"sample {k}" for k in range(arrays[0].size)]


def finite_or_nan(array: np.ndarray, name: str) -> np.ndarray:
    """A 1-D float array of a recorded column (NaNs are named later, by row)."""
    if array.ndim != 1 or array.dtype.kind not in "fiu":
        raise InvalidInput(f"expected recorded array {name!r} as 1-D numbers, got {array.dtype}")
    return array.astype(float)

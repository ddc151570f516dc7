"""The desired signals ``[x_d, xdot_d, ff]`` at a control tick, sampled in blocks.

A trajectory is vectorised (:class:`~aik_pin.trajectories.Trajectory`): sampling one time
costs as much numpy overhead as sampling hundreds. A fixed-rate loop therefore samples a
block of future ticks at once and reads one row per tick; a tick off that grid (a variable
rate) is sampled on its own.
"""

from __future__ import annotations

import numpy as np

from ..checks import real_array
from ..errors import InvalidInput
from ..trajectories import Trajectory
from .closed_loop import stack_desired

#: Ticks sampled at once on a fixed-rate grid.
BLOCK = 256

#: Ticks this far from the origin are sampled on their own (their index overflows numpy's
#: integers, and ``origin + k * period`` no longer resolves one period).
MAX_GRID_TICKS = 2.0**52

#: A tick within this fraction of the period from a grid time is read from the block; the
#: desired pose then differs from the exact one by at most ``|xdot_d| * GRID_TOLERANCE * period``.
GRID_TOLERANCE = 1e-9


def sample_trajectory(trajectory: Trajectory, t: np.ndarray, dim: int) -> tuple[np.ndarray, ...]:
    """Sample a trajectory at the times ``t`` [s] and check its shape and values.

    Raises:
        InvalidInput: Wrong dimension or shape, or a non-finite sample.
    """
    if getattr(trajectory, "dim", None) != dim:
        raise InvalidInput(
            f"expected a trajectory of dimension {dim} for this task, "
            f"got {getattr(trajectory, 'dim', None)}"
        )
    names = ("x_d", "xdot_d", "xddot_d")
    expected = f"(x_d, xdot_d, xddot_d), each of shape {(t.size, dim)}"
    sample = getattr(trajectory, "sample", None)
    if not callable(sample):
        raise InvalidInput(
            f"expected a trajectory with a method sample(t) -> {expected}, "
            f"got {type(trajectory).__name__}"
        )
    samples = sample(t)
    if not isinstance(samples, (tuple, list)) or len(samples) != 3:
        got = f"{len(samples)} items" if isinstance(samples, (tuple, list)) else repr(samples)
        raise InvalidInput(f"expected trajectory.sample(t) to return {expected}, got {got:.200}")
    out = []
    for name, arr in zip(names, samples, strict=True):
        try:
            values = real_array(arr)
        except (TypeError, ValueError):
            raise InvalidInput(
                f"trajectory {name} is not an array of real numbers, got "
                f"{getattr(arr, 'dtype', type(arr).__name__)}; "
                f"expected shape {(t.size, dim)}"
            ) from None
        if values.shape != (t.size, dim):
            raise InvalidInput(
                f"trajectory {name} has shape {values.shape}, expected {(t.size, dim)}"
            )
        if not np.all(np.isfinite(values)):
            bad = float(t[np.argmax(~np.all(np.isfinite(values), axis=1))])
            raise InvalidInput(f"trajectory {name} is not finite (first at t = {bad:.6g} s)")
        out.append(np.ascontiguousarray(values))
    return tuple(out)


class DesiredSignals:
    """``[x_d, xdot_d, ff]`` at any time, from a grid of pre-sampled ticks when it can.

    Args:
        trajectory: The desired trajectory.
        dim: Task dimension m.
        order: The law's order (``ff`` is ``xddot_d`` for 2, ``xdot_d`` for 1).
        period: Tick period [s] of a fixed-rate loop, or ``None``.
    """

    def __init__(self, trajectory: Trajectory, dim: int, order: int, period: float | None):
        self.trajectory, self.dim, self.order, self.period = trajectory, dim, order, period
        self._origin: float | None = None
        self._first, self._rows = 0, np.empty((0, 3 * dim))
        #: The rows are the grid of :meth:`use_grid` (not a block sampled by :meth:`at`).
        self._grid = False

    def use_grid(self, t: np.ndarray, rows: np.ndarray) -> None:
        """Serve the ticks ``t = t[0] + k * period`` from ``rows`` (shape (N, 3m)), also
        after a :meth:`reset` at ``t[0]``."""
        self._origin, self._first, self._rows = float(t[0]), 0, rows
        self._grid = True

    def reset(self, t0: float) -> None:
        """Start the grid of ticks at ``t0`` [s]; a grid given to :meth:`use_grid` that
        starts at ``t0`` is kept (a tracker is reset after :func:`aik_pin.track` gave it)."""
        if self._grid and self._origin == float(t0):
            return
        self._origin, self._first, self._rows = float(t0), 0, np.empty((0, 3 * self.dim))
        self._grid = False

    def sample(self, t: np.ndarray) -> np.ndarray:
        """``[x_d, xdot_d, ff]`` at the times ``t``, shape (N, 3m)."""
        return stack_desired(self.order, *sample_trajectory(self.trajectory, t, self.dim))

    def at(self, t: float) -> np.ndarray:
        """``[x_d, xdot_d, ff]`` at ``t`` [s], shape (3m,) (a row of a block: do not write)."""
        period, origin = self.period, self._origin
        if period is not None and origin is not None:
            ticks = (t - origin) / period
            k = round(ticks) if 0.0 <= ticks < MAX_GRID_TICKS else -1  # else sampled alone
            if k >= 0 and abs(origin + k * period - t) <= GRID_TOLERANCE * period:
                i = k - self._first
                if not 0 <= i < self._rows.shape[0]:
                    self._first, i, self._grid = k, 0, False
                    self._rows = self.sample(origin + (k + np.arange(BLOCK)) * period)
                return self._rows[i]  # type: ignore[no-any-return]
        return self.sample(np.array([float(t)]))[0]  # type: ignore[no-any-return]

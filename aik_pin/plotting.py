"""Matplotlib figures of finished results (the paper's Figs. 6-13, 15-19, 22-31, 37-39).

Plotting reads :class:`~aik_pin.sim.results.TrackingResult` objects (and, for the distance
figure, multi-task runs); nothing here runs a simulation. Every figure has labelled axes
with units, a legend, one colour per controller, and a dashed vertical line at the
uncertainty onset. Importing this module needs the
``plot`` extra (matplotlib); without it the import raises
:class:`~aik_pin.errors.MissingExtra`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .extras import require
from .sim.results import TrackingResult
from .style import LAW_COLOURS, LAW_NAMES, law_rank

require("matplotlib", "plot", "drawing a figure")  # MissingExtra, not a bare ImportError
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

_EXTRA = ["#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]
#: The desired trajectory: a wide light band under the laws' lines, so a law that tracks
#: it closely does not hide it.
_DESIRED: dict[str, Any] = {
    "color": "0.55",
    "lw": 4.5,
    "alpha": 0.45,
    "solid_capstyle": "round",
    "zorder": 1,
}


def ordered(results: Sequence[TrackingResult]) -> list[TrackingResult]:
    """Results in the legend order of :data:`~aik_pin.style.LAW_ORDER` (stable)."""
    return sorted(results, key=lambda r: law_rank(r.law))


def colours(results: Sequence[TrackingResult]) -> list[str]:
    """One colour per result: the law's colour, or a distinct extra one for repeats."""
    out, used, extra = [], set(), iter(_EXTRA)
    for r in results:
        colour = LAW_COLOURS.get(r.law, "")
        if not colour or colour in used:
            colour = next(extra, "#000000")
        used.add(colour)
        out.append(colour)
    return out


def onset_times(results: Sequence[TrackingResult]) -> list[float]:
    """Start times [s] of the uncertainties applied in any of the results (t > 0 only)."""
    times = {float(u.get("at", 0.0)) for r in results for u in r.uncertainty}
    return sorted(t for t in times if t > 0.0)


def _mark_onsets(ax: plt.Axes, onsets: Sequence[float]) -> None:
    for i, t0 in enumerate(onsets):
        ax.axvline(t0, color="0.35", ls="--", lw=0.9, label="uncertainty onset" if i == 0 else None)


def _label(r: TrackingResult) -> str:
    """The result's label, with the law's display name when the label is the law's id."""
    label = r.label or r.law
    return LAW_NAMES.get(label, label)


def time_series(
    results: Sequence[TrackingResult], what: str, title: str, *, axes_names: Sequence[str] = ()
) -> Figure:
    """One subplot per coordinate of ``what`` (``"q"``, ``"error"``, ``"x"``), all laws overlaid.

    For ``"x"`` the desired trajectory is drawn as a grey band under the laws.
    """
    results = ordered(results)
    first = results[0]
    data0 = getattr(first, what)
    n = data0.shape[1]
    if what == "q":
        names = [f"$q_{i + 1}$" for i in range(n)]
        units = ["rad"] * n
    else:
        names = list(axes_names or first.axes)
        units = list(first.units)
    fig, axs = plt.subplots(n, 1, figsize=(7.0, 1.9 * n + 0.6), sharex=True, squeeze=False)
    onsets = onset_times(results)
    for i, ax in enumerate(axs[:, 0]):
        if what == "x":
            ax.plot(first.t, first.x_d[:, i], label="desired", **_DESIRED)
        for r, colour in zip(results, colours(results), strict=True):
            ax.plot(r.t, getattr(r, what)[:, i], color=colour, lw=1.1, label=_label(r), zorder=2)
        if what == "q":
            _limit_bands(ax, first, i)
        _mark_onsets(ax, onsets)
        prefix = "error " if what == "error" else ""
        ax.set_ylabel(f"{prefix}{names[i]} [{units[i]}]")
        ax.grid(alpha=0.3)
    axs[-1, 0].set_xlabel("time [s]")
    axs[0, 0].legend(loc="best", fontsize=8, ncol=2)
    axs[0, 0].set_title(title)
    fig.tight_layout()
    return fig


def _limit_bands(ax: plt.Axes, result: TrackingResult, joint: int) -> None:
    """Shade what lies beyond a joint's position limits (from the result's limit report).

    Only for a joint whose configuration entry is its coordinate (not a continuous joint)
    and whose plotted range comes near a limit, so that the band does not flatten the curve.
    """
    record = result.limit_report.get("limits") if result.limit_report else None
    if not record or joint >= len(record["lower"]):
        return
    lower, upper = record["lower"][joint], record["upper"][joint]
    low, high = ax.get_ylim()
    span = high - low
    new_low, new_high = low, high
    label: str | None = "beyond limit"
    if upper is not None and upper < high + 0.25 * span:
        new_high = max(high, upper + 0.1 * span)
        ax.axhspan(upper, new_high, color="0.6", alpha=0.3, lw=0, label=label)
        label = None
    if lower is not None and lower > low - 0.25 * span:
        new_low = min(low, lower - 0.1 * span)
        ax.axhspan(new_low, lower, color="0.6", alpha=0.3, lw=0, label=label)
    ax.set_ylim(new_low, new_high)


def joint_figure(results: Sequence[TrackingResult], joint: int, title: str) -> Figure:
    """One joint's position against time for every result, with its limits shaded [rad]."""
    fig, ax = plt.subplots(figsize=(7.0, 3.0))
    for r, colour in zip(results, colours(results), strict=True):
        ax.plot(r.t, r.q[:, joint], color=colour, lw=1.1, label=_label(r))
    _limit_bands(ax, results[0], joint)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"$q_{joint + 1}$ [rad]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, ncol=2)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def joint_panels(groups: Mapping[str, Sequence[TrackingResult]], joint: int, title: str) -> Figure:
    """One joint's position [rad] with its limits shaded, one panel per group of results."""
    fig, axs = plt.subplots(
        1, len(groups), figsize=(5.0 * len(groups), 3.2), sharey=True, squeeze=False
    )
    for ax, (name, results) in zip(axs[0], groups.items(), strict=True):
        for r, colour in zip(results, colours(results), strict=True):
            ax.plot(r.t, r.q[:, joint], color=colour, lw=1.1, label=_label(r))
        ax.set_title(name)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    for ax, results in zip(axs[0], groups.values(), strict=True):
        _limit_bands(ax, results[0], joint)  # after every panel is drawn (shared y)
    axs[0, 0].set_ylabel(f"$q_{joint + 1}$ [rad]")
    axs[0, 0].legend(loc="best", fontsize=8, ncol=2)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def path_figure(results: Sequence[TrackingResult], title: str) -> Figure:
    """End-effector path against the desired circle (x-y plane; 3-D for spatial tasks)."""
    results = ordered(results)
    first = results[0]
    spatial = first.task in ("position", "pose")
    fig = plt.figure(figsize=(5.6, 5.2))
    ax = fig.add_subplot(projection="3d") if spatial else fig.add_subplot()
    coords = (0, 1, 2) if spatial else (0, 1)
    ax.plot(*(first.x_d[:, c] for c in coords), label="desired", **_DESIRED)
    for r, colour in zip(results, colours(results), strict=True):
        ax.plot(*(r.x[:, c] for c in coords), color=colour, lw=1.1, label=_label(r), zorder=2)
        for t0 in onset_times([r]):
            k = int(np.searchsorted(r.t, t0))
            if k < r.t.size:
                ax.plot(*(r.x[k : k + 1, c] for c in coords), "o", color=colour, ms=5, mfc="none")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if spatial:
        ax.set_zlabel("z [m]", labelpad=12)  # type: ignore[union-attr]
        # a smaller box keeps the tick and axis labels of the 3-D axes inside the figure
        ax.set_box_aspect(None, zoom=0.85)  # type: ignore[call-arg]
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    ax.set_title(title + ("\n(circles: uncertainty onset)" if onset_times(results) else ""))
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def sweep_figure(
    sweeps: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]],
    metric_label: str,
    *,
    xlabels: Sequence[str] = (),
    title: str = "",
    columns: int | None = None,
) -> Figure:
    """Robustness sweeps: ``{panel title: {law: (sizes, metric)}}``, one panel per sweep,
    ``xlabels`` naming each panel's size, ``title`` above all panels, ``columns`` panels
    per row (all in one row by default)."""
    cols = columns or len(sweeps)
    rows = -(-len(sweeps) // cols)
    fig, axs = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.2 * rows), squeeze=False)
    labels = list(xlabels) or ["size"] * len(sweeps)
    for ax, (name, curves), xlabel in zip(axs.flat, sweeps.items(), labels, strict=False):
        for law in sorted(curves, key=law_rank):
            sizes, values = curves[law]
            colour, shown = LAW_COLOURS.get(law, "k"), LAW_NAMES.get(law, law)
            ax.semilogy(sizes, values, "o-", color=colour, label=shown, ms=4)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(metric_label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    for ax in list(axs.flat)[len(sweeps) :]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write a figure as PNG (150 dpi) and close it."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out


def experiment_figures(
    results: Sequence[TrackingResult], stem: str, directory: str | Path, title: str
) -> list[Path]:
    """The standard set for one experiment: joints, errors, task positions, path."""
    directory = Path(directory)
    return [
        save(time_series(results, "q", f"{title}: joint positions"), directory / f"{stem}_q.png"),
        save(
            time_series(results, "error", f"{title}: tracking error"),
            directory / f"{stem}_error.png",
        ),
        save(time_series(results, "x", f"{title}: task coordinates"), directory / f"{stem}_x.png"),
        save(path_figure(results, f"{title}: end-effector path"), directory / f"{stem}_path.png"),
    ]


def distance_figure(runs: Sequence[Any], title: str, margin: float | None = None) -> Figure:
    """The smallest distance of any collision pair [mm] over time, one line per run, and
    the collision margin.

    ``runs`` are multi-task runs (:class:`aik_pin.TaskRun`: ``t``, ``collision_distance``,
    ``law``, ``label``); samples where no pair was within the report's reach (``inf``) are
    left blank. ``margin`` [m] defaults to the first run's report's.

    Raises:
        InvalidInput: A run without a collision report (no obstacles and no self pairs).
    """
    from .errors import InvalidInput

    fig, ax = plt.subplots(figsize=(7.0, 3.6), layout="constrained")
    for k, run in enumerate(runs):
        distance = getattr(run, "collision_distance", None)
        if distance is None:
            raise InvalidInput(f"run {k + 1} has no collision report (no obstacle, no self pair)")
        shown = np.where(np.isfinite(distance), 1e3 * np.asarray(distance), np.nan)
        name = run.label or LAW_NAMES.get(run.law, run.law)
        colour = LAW_COLOURS.get(run.law, _EXTRA[k % len(_EXTRA)])
        ax.plot(run.t, shown, color=colour, lw=1.2, label=name)
    if margin is None and runs:
        margin = runs[0].collision_report.get("margin")
    if margin:
        ax.axhline(1e3 * margin, color="black", lw=0.8, ls=":", label="margin")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("smallest pair distance [mm]")
    ax.set_title(title)
    ax.legend(fontsize=7)
    return fig

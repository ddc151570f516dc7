"""``DIR/sweep.png``: the distribution of each controller's error over a sweep's runs.

One row of box plots per unit of the task's axes (m, rad), never mixing them: IAE summed
over that unit's axes, the largest error over the whole run (the transient from rest), and
the largest error after :data:`aik_pin.sim.metrics.AFTER_T`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..extras import require
from ..sim.metrics import AFTER_T
from ..style import LAW_COLOURS, LAW_NAMES

#: The feature that needs the ``plot`` extra (:func:`aik_pin.extras.require`).
FEATURE = "a sweep's figure (sweep.png)"

Values = Mapping[str, Mapping[str, np.ndarray]]


def sweep_plot(
    values: Values, laws: Mapping[str, str], path: str | Path, *, title: str, units: str
) -> Path:
    """:func:`sweep_plot_by_unit` for axes of the one unit ``units``."""
    return sweep_plot_by_unit({units: values}, laws, path, title=title)


def _panels(unit: str) -> tuple[tuple[str, str], ...]:
    return (
        ("IAE", f"IAE [{unit} s]"),
        ("max_abs", f"max |e|, whole run [{unit}]"),
        ("max_abs_after", f"max |e| after {AFTER_T:g} s [{unit}]"),
    )


def sweep_plot_by_unit(
    groups: Mapping[str, Values], laws: Mapping[str, str], path: str | Path, *, title: str
) -> Path:
    """Box plots per controller, successful runs, one row per unit.

    Args:
        groups: Per unit, per label, ``success``, ``IAE``, ``max_abs`` and (optionally)
            ``max_abs_after`` arrays over the runs, over the axes of that unit
            (:func:`aik_pin.sweep.summary.controller_values`).
        laws: The law of each label, in the order to draw them.
        path: The PNG to write.
        title: The figure's title.

    Returns:
        The written path.

    Raises:
        MissingExtra: matplotlib is not installed (the ``plot`` extra).
    """
    require("matplotlib", "plot", FEATURE)
    from ..plotting import plt, save

    labels = list(laws)
    rows = max(1, len(groups))
    fig, axs = plt.subplots(rows, 3, figsize=(5.0 + 2.4 * len(labels), 3.8 * rows), squeeze=False)
    for ax_row, (unit, values) in zip(axs, groups.items(), strict=False):
        for ax, (metric, name) in zip(ax_row, _panels(unit), strict=True):
            _box(ax, values, laws, labels, metric, name)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def _box(ax, values: Values, laws: Mapping[str, str], labels: list[str], metric: str, name: str):
    data = []
    for label in labels:
        ok = values[label]["success"]
        column = values[label].get(metric)
        finite = column[ok] if column is not None else np.zeros(0)
        data.append(finite[np.isfinite(finite) & (finite > 0)])
    box = ax.boxplot(
        [d if d.size else np.array([np.nan]) for d in data],
        patch_artist=True,
        widths=0.6,
        showfliers=True,
        medianprops={"color": "black"},
    )
    for patch, label in zip(box["boxes"], labels, strict=True):
        patch.set_facecolor(LAW_COLOURS.get(laws[label], "#7f7f7f"))
        patch.set_alpha(0.6)
    ax.set_xticks(range(1, len(labels) + 1))
    ax.set_xticklabels(
        [
            f"{LAW_NAMES.get(laws[label], label)}\n{100 * values[label]['success'].mean():.0f} % ok"
            for label in labels
        ]
    )
    if any(d.size for d in data):
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "no successful run", ha="center", transform=ax.transAxes)
    ax.set_ylabel(name)
    ax.grid(alpha=0.3, which="both", axis="y")

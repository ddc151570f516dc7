"""``DIR/sweep.png``: the distribution of each controller's error over a sweep's runs."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..extras import require
from ..style import LAW_COLOURS, LAW_NAMES

#: The feature that needs the ``plot`` extra (:func:`aik_pin.extras.require`).
FEATURE = "a sweep's figure (sweep.png)"


def sweep_plot(
    values: Mapping[str, Mapping[str, np.ndarray]],
    laws: Mapping[str, str],
    path: str | Path,
    *,
    title: str,
    units: str,
) -> Path:
    """Box plots of IAE (summed over the axes) and max |e| per controller, successful runs.

    Args:
        values: Per label, ``success``, ``IAE`` and ``max_abs`` arrays over the runs
            (:func:`aik_pin.sweep.summary.controller_values`).
        laws: The law of each label, in the order to draw them.
        path: The PNG to write.
        title: The figure's title.
        units: The task's units, for the axis labels.

    Returns:
        The written path.

    Raises:
        MissingExtra: matplotlib is not installed (the ``plot`` extra).
    """
    require("matplotlib", "plot", FEATURE)
    from ..plotting import plt, save

    labels = list(laws)
    fig, axs = plt.subplots(1, 2, figsize=(4.0 + 1.6 * len(labels), 4.2), squeeze=False)
    for ax, metric, name in zip(
        axs[0], ("IAE", "max_abs"), (f"IAE summed over axes [{units} s]", f"max |e| [{units}]"),
        strict=True,
    ):  # fmt: skip
        data = []
        for label in labels:
            ok = values[label]["success"]
            finite = values[label][metric][ok]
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
                f"{LAW_NAMES.get(laws[label], label)}\n"
                f"{100 * values[label]['success'].mean():.0f} % ok"
                for label in labels
            ]
        )
        if any(d.size for d in data):
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no successful run", ha="center", transform=ax.transAxes)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3, which="both", axis="y")
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)

"""Presentation constants shared by the figures and the viewer."""

from __future__ import annotations

#: Colour of each law, as ``#rrggbb``: the same in every figure and in the viewer.
LAW_COLOURS = {
    "tik": "#1f77b4",
    "sosmik": "#d62728",
    "csosm-aik": "#2ca02c",
    "clik": "#9467bd",
}

#: How each law is named in figures and legends.
LAW_NAMES = {"tik": "TIK", "sosmik": "SOSMIK", "csosm-aik": "CSOSM-AIK", "clik": "CLIK"}

#: The order of the laws in every legend, table of figures and viewer legend.
LAW_ORDER = ("tik", "sosmik", "csosm-aik", "clik")


def law_rank(law: str) -> int:
    """Position of ``law`` in :data:`LAW_ORDER`; other laws come after, in their order."""
    return LAW_ORDER.index(law) if law in LAW_ORDER else len(LAW_ORDER)

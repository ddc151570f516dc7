"""Presentation constants shared by the figures and the viewer."""

from __future__ import annotations

from .controllers.registry import LAWS

#: Colour of each law, as ``#rrggbb``: the same in every figure and in the viewer.
LAW_COLOURS = {
    "tik": "#1f77b4",
    "sosmik": "#d62728",
    "csosm-aik": "#2ca02c",
    "clik": "#9467bd",
}

#: How each law is named in figures and legends: its ``title`` in the registry of laws.
LAW_NAMES = {law: cls.title or law for law, cls in LAWS.items()}


def law_rank(law: str) -> int:
    """Position of ``law`` in the legends of every figure and of the viewer: the order of
    the registry of laws (TIK, SOSMIK, CSOSM-AIK, CLIK, then registered ones)."""
    order = list(LAWS)
    return order.index(law) if law in order else len(order)

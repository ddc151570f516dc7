"""Presentation constants shared by the figures and the viewer."""

from __future__ import annotations

from collections.abc import Iterator, Mapping

from .controllers.registry import LAWS

#: Colour of each law, as ``#rrggbb``: the same in every figure and in the viewer.
LAW_COLOURS = {
    "tik": "#1f77b4",
    "sosmik": "#d62728",
    "csosm-aik": "#2ca02c",
    "clik": "#9467bd",
    "pink": "#ff7f0e",
    "mink": "#8c564b",
}


class _LawNames(Mapping[str, str]):
    """Each registered law's ``title`` by key, read from the registry at each lookup (so a
    law registered after import is named too; no entry point is scanned for a label)."""

    def __getitem__(self, law: str) -> str:
        return LAWS[law].title or law

    def __iter__(self) -> Iterator[str]:
        return iter(list(LAWS))

    def __len__(self) -> int:
        return len(LAWS)


#: How each law is named in figures and legends: its ``title`` in the registry of laws.
LAW_NAMES: Mapping[str, str] = _LawNames()


def law_rank(law: str) -> int:
    """Position of ``law`` in the legends of every figure and of the viewer: the order of
    the registry of laws (TIK, SOSMIK, CSOSM-AIK, CLIK, then registered ones)."""
    order = list(LAWS)
    return order.index(law) if law in order else len(order)

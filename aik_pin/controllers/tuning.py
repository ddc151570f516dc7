"""Gains that give every law the same nominal closed-loop poles.

Table 1 of the paper gives the three laws very different closed loops (TIK's slow pole is
near ``-Kp/Kd``; the sliding laws' slow poles are the roots of ``Kd s^2 + Kp s + Ki``), so a
comparison at those gains compares tunings as much as methods. Each law states its own
rule in its ``matched_gains`` classmethod, next to its description; this module looks the
law up in the registry. ``tests/test_analysis.py`` checks every rule against the poles of
:mod:`aik_pin.controllers.analysis`.
"""

from __future__ import annotations

from typing import Any

from .base import Controller
from .gains import check_bandwidth
from .registry import law_class


def matched_gains(law: str, omega: float, **rule: Any) -> dict[str, float]:
    """Gains placing the nominal poles of ``law`` at ``-omega`` [1/s].

    Args:
        law: A registered law key, e.g. ``"tik"``, ``"sosmik"``, ``"csosm-aik"``, ``"clik"``.
        omega: Pole magnitude [1/s]; the sliding laws need ``omega > 2``.
        **rule: Extra arguments of the law's rule (SOSMIK: ``robust_acceleration``).

    Raises:
        UnknownName: Unknown law.
        InvalidGain: ``omega`` out of range.
    """
    return law_class(law).matched_gains(check_bandwidth(omega), **rule)


def matched_controller(law: str, omega: float, **options: Any) -> Controller:
    """A law built with :func:`matched_gains`; ``options`` go to its constructor."""
    return law_class(law).matched(omega, **options)

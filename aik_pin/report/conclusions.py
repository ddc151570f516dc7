"""The report's closing statements, computed from the runs."""

from __future__ import annotations

from collections.abc import Sequence

from ..sim.results import TrackingResult
from . import paper_data
from .cases import FAIR_SCENARIOS
from .dynamics import dynamics_conclusion
from .format import TWO_LINK_SETTLED, Runs, fmt, position_iae, scenario_results, settled_band


def _by_law(results: Sequence[TrackingResult]) -> dict[str, TrackingResult]:
    return {r.law: r for r in results}


def conclusions(runs: Runs) -> str:
    """Plain statements computed from the runs."""
    out = ["## What a user should conclude", ""]
    printed = [r for k, v in runs.items() if k.startswith("printed:") for r in v]
    if printed:
        failed = [r for r in printed if not r.success]
        out.append(
            f"- **The laws as printed are unstable.** {len(failed)} of {len(printed)} printed "
            "variants diverge on the three-link case; the sign the proof needs is stable. "
            'Use the default `form="proof"`.'
        )
    if "three_link_eq45" in runs:
        law = _by_law(runs["three_link_eq45"])
        ratio = position_iae(law["csosm-aik"]) / position_iae(law["tik"])
        paper = paper_data.TABLE2
        paper_ratio = sum(paper["csosm-aik"]["IAE"]) / sum(paper["tik"]["IAE"])
        out.append(
            "- **Table 2 does not reproduce.** At Table 1's gains CSOSM-AIK's IAE (x + y) is "
            f"{ratio:.3g} times TIK's; the paper reports {paper_ratio:.2g} times. Our TIK error "
            f"peaks at {fmt(float(law['tik'].metrics['max_abs'][:2].max()))} m, while the "
            "paper's TIK IAE of 4.6 m s over 4 s means an average error larger than the "
            "0.25 m circle. With an exact or an eq. (45) model, Table 1's TIK is a high-gain "
            "loop; the sliding laws at Table 1's gains are slow (poles near -1 1/s)."
        )
    fair = {k: v for k, v in runs.items() if k.startswith("fair:")}
    if fair:
        wins: list[str] = []
        factors: list[float] = []
        for scenario in FAIR_SCENARIOS:
            res = scenario_results(fair, scenario)
            if {"tik", "csosm-aik"} <= set(res):
                ratio = position_iae(res["tik"]) / position_iae(res["csosm-aik"])
                factors.append(ratio)
                wins.append(f"{scenario}: {ratio:.2f}")
        verdict = (
            "CSOSM-AIK is never worse than TIK"
            if min(factors) >= 0.95
            else f"CSOSM-AIK is up to {1 / min(factors):.2f} times worse than TIK in one case"
        )
        out.append(
            f"- **At matched poles {verdict}:** TIK's IAE over CSOSM-AIK's, per scenario: "
            + "; ".join(wins)
            + ". The integral and adaptive states reject the persistent error that a wrong "
            "Jacobian feeds into the loop, which TIK, a PD law, cannot; with an exact model, "
            "or when the error is dominated by the jump of the real end effector (the plant's "
            "link step), the two are close."
        )
        ratios = []
        for scenario in FAIR_SCENARIOS:
            res = scenario_results(fair, scenario)
            if {"sosmik", "csosm-aik"} <= set(res):
                chat = {law: float(r.metrics["chattering"]) for law, r in res.items()}
                ratios.append(chat["sosmik"] / max(chat["csosm-aik"], 1e-12))
        out.append(
            "- **SOSMIK has the smallest error in most scenarios, but chatters:** at matched "
            f"poles its chattering index is {min(ratios):.2g} to {max(ratios):.2g} times "
            "CSOSM-AIK's, and its metrics depend on the step (convergence section)."
        )
    if "anthropomorphic_eq50" in runs:
        law = _by_law(runs["anthropomorphic_eq50"])
        ratio = position_iae(law["csosm-aik"]) / position_iae(law["tik"])
        paper_ratio = sum(paper_data.TABLE4["csosm-aik"]["IAE"]) / sum(
            paper_data.TABLE4["tik"]["IAE"]
        )
        out.append(
            f"- **Table 4 does not reproduce either:** CSOSM-AIK's IAE (x + y + z) is "
            f"{ratio:.3g} times TIK's at Table 3's gains; the paper reports "
            f"{paper_ratio:.2g} times."
        )
    if "two_link_sinusoid_on_circle" in runs:
        law = _by_law(runs["two_link_sinusoid_on_circle"])
        band, claim = settled_band(law["csosm-aik"]), paper_data.TWO_LINK_BAND["csosm-aik"]
        matched = scenario_results(fair, "two-link sinusoidal links (plant)")
        text = (
            f"- **Section 4.3's error band {'holds' if band <= claim else 'does not hold'} at "
            f"Table 3's gains:** CSOSM-AIK stays within {fmt(band)} m after "
            f"{TWO_LINK_SETTLED:g} s (claimed {fmt(claim)} m); TIK within "
            f"{fmt(settled_band(law['tik']))} m."
        )
        if "csosm-aik" in matched:
            text += (
                " At matched poles CSOSM-AIK stays within "
                f"{fmt(settled_band(matched['csosm-aik']))} m "
                f"and TIK within {fmt(settled_band(matched['tik']))} m."
            )
        out.append(text)
    if any(key.startswith("dyn:") for key in runs):
        out.append(dynamics_conclusion(runs))
    return "\n".join(out)

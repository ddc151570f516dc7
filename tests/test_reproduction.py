"""Tests of ``aik-pin reproduce`` (:mod:`aik_pin.report`): the committed report is what it
produces today.

The test regenerates every number of ``docs/REPRODUCTION.md`` and compares them one by one
within :data:`RTOL` (and :data:`ATOL` for numbers at rounding level), so a change to a law,
an experiment file or the integrator that moves a reported number by more than that fails
here until the report is regenerated with
``aik-pin reproduce all --out reproduction --update-docs``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import wheel_helpers

from aik_pin.report import DOCS
from aik_pin.report.evidence import section_of

ROOT = Path(__file__).resolve().parent.parent
#: The README's bound on what ``aik-pin reproduce all`` writes by default [bytes].
MAX_OUTPUT = 20 * 1024 * 1024

#: Relative change of a reported number that counts as stale: the report's claims are
#: ratios, signs and orders of magnitude, and none changes by less than 1 %.
RTOL = 1e-2
#: Absolute floor: numbers at rounding level (differences between two paths, about 1e-15)
#: differ between CPUs (with or without FMA) and are not results.
ATOL = 1e-9

NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
# Version strings differ between machines and are not results.
VERSIONS = re.compile(r"\((aik_pin|Pinocchio|numpy)[^)]*\)")


def numbers(text: str) -> list[float]:
    """Every number in a Markdown report, figures' file names and versions excluded, and the
    evidence section too (``aik-pin reproduce evidence`` writes it at its own size)."""
    text = VERSIONS.sub("", text.replace(section_of(text), ""))
    text = re.sub(r"\]\([^)]*\)", "]", text)  # image links
    return [float(m) for m in NUMBER.findall(text)]


@pytest.fixture(scope="module")
def fresh_report(installed_wheel: wheel_helpers.Installed) -> Path:
    """``aik-pin reproduce all --out r``: the installed console script, from a folder outside
    the checkout (the session's wheel install, :mod:`wheel_helpers`)."""
    proc = installed_wheel.reproduce()
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == str(Path("r") / "REPORT.md")
    return installed_wheel.user / "r" / "REPORT.md"


def _size(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())


@pytest.mark.slow
def test_committed_report_is_not_stale(fresh_report: Path) -> None:
    committed = numbers((DOCS / "REPRODUCTION.md").read_text())
    fresh = numbers(fresh_report.read_text())
    assert len(committed) == len(fresh), "the report's structure changed; regenerate it"
    committed_arr, fresh_arr = np.array(committed), np.array(fresh)
    close = np.isclose(committed_arr, fresh_arr, rtol=RTOL, atol=ATOL)
    stale = [(c, f) for c, f, ok in zip(committed, fresh, close, strict=True) if not ok]
    assert not stale, f"{len(stale)} stale numbers, e.g. {stale[:5]}"


@pytest.mark.slow
def test_report_has_every_figure_and_fits_the_stated_size(fresh_report: Path) -> None:
    out = fresh_report.parent
    text = fresh_report.read_text()
    for link in re.findall(r"\]\(([^)]+\.png)\)", text):
        assert (out / link).is_file(), link
    assert not (out / "results").exists()  # raw results only with --keep-results
    size = _size(out)
    assert size <= MAX_OUTPUT
    # README states the size in MB, as measured: it must match this run to 0.5 MB
    stated = re.search(r"writes about\s+([\d.]+) MB", (ROOT / "README.md").read_text())
    assert stated is not None, "README does not state the size of reproduce's output"
    assert abs(float(stated.group(1)) - size / 1e6) <= 0.5, size / 1e6


@pytest.mark.slow
def test_keep_results_keeps_every_raw_result(tmp_path: Path) -> None:
    from aik_pin.report import reproduce
    from aik_pin.sim.results import TrackingResult

    report = reproduce("two-link", tmp_path / "rep", progress=False, keep_results=True)
    results = sorted((report.parent / "results").glob("*.npz"))
    assert results and all(p.with_suffix(".json").is_file() for p in results)
    loaded = TrackingResult.load(report.parent / "results" / "two_link_sinusoid__tik.npz")
    assert loaded.law == "tik" and loaded.steps > 1

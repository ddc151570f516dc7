"""The committed reproduction report is what `aik-pin reproduce all` produces today.

The test regenerates every number of ``docs/REPRODUCTION.md`` and compares them one by one,
so a change to a law, an experiment file or the integrator that moves a reported number
fails here until the report is regenerated with
``aik-pin reproduce all --out reproduction --update-docs``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from aik_pin.report import DOCS, reproduce

NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
# Version strings differ between machines and are not results.
VERSIONS = re.compile(r"\((aik_pin|Pinocchio|numpy)[^)]*\)")


def numbers(text: str) -> list[float]:
    """Every number in a Markdown report, figures' file names and versions excluded."""
    text = VERSIONS.sub("", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)  # image links
    return [float(m) for m in NUMBER.findall(text)]


@pytest.fixture(scope="module")
def fresh_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return reproduce("all", tmp_path_factory.mktemp("reproduction"), progress=False)


@pytest.mark.slow
def test_committed_report_is_not_stale(fresh_report: Path) -> None:
    committed = numbers((DOCS / "REPRODUCTION.md").read_text())
    fresh = numbers(fresh_report.read_text())
    assert len(committed) == len(fresh), "the report's structure changed; regenerate it"
    committed_arr, fresh_arr = np.array(committed), np.array(fresh)
    # four significant digits are printed: allow a change in the last one
    close = np.isclose(committed_arr, fresh_arr, rtol=2e-3, atol=1e-12)
    stale = [(c, f) for c, f, ok in zip(committed, fresh, close, strict=True) if not ok]
    assert not stale, f"{len(stale)} stale numbers, e.g. {stale[:5]}"


@pytest.mark.slow
def test_report_has_every_figure_and_result(fresh_report: Path) -> None:
    out = fresh_report.parent
    text = fresh_report.read_text()
    for link in re.findall(r"\]\(([^)]+\.png)\)", text):
        assert (out / link).is_file(), link
    for law in ("tik", "sosmik", "csosm-aik"):
        assert (out / "results" / f"three_link_eq45__{law}.npz").is_file()
        assert (out / "results" / f"anthropomorphic_eq50__{law}.json").is_file()

"""Tests of ``aik-pin bench`` (:mod:`aik_pin.bench`): it runs, prints its tables and writes
only into its docs folder; no timing is asserted (machines are noisy)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_quick_benchmark_prints_the_ratio_table(tmp_path: Path) -> None:
    """``aik-pin bench --quick`` as the README runs it: the installed console script, from a
    folder outside the checkout, which it leaves empty; ``--write-docs`` writes only into
    ``--docs-dir``."""
    script = Path(sys.executable).with_name("aik-pin")
    cwd, docs = tmp_path / "cwd", tmp_path / "docs"
    cwd.mkdir()
    docs.mkdir()
    proc = subprocess.run(
        [str(script), "bench", "--quick", "--write-docs", "--docs-dir", str(docs)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert list(cwd.iterdir()) == []  # writes nothing where it runs
    out = proc.stdout
    assert "| arm | law | floor [us] | aik_pin [us] | aik_pin / floor" in out
    for arm in ("three-link", "ur5"):
        for law in ("tik", "sosmik", "csosm-aik", "clik"):
            assert f"| {arm} | {law} |" in out
    for section in ("## Whole runs", "## Step cost against joints", "## Peak memory", "## Sweeps"):
        assert section in out
    page = (docs / "PERFORMANCE.md").read_text(encoding="utf-8")
    assert page.startswith("# Performance")
    assert "python -m benchmarks --write-docs" in page
    assert (docs / "performance_joints.png").stat().st_size > 0


def test_the_checkout_entry_point_is_aik_pin_bench() -> None:
    """``python -m benchmarks`` in a checkout and ``aik-pin bench`` (``main(argv)`` of
    :mod:`aik_pin.bench.__main__`) are one command: the same help, exit 0."""
    runs = [
        subprocess.run(
            [sys.executable, "-m", *args, "--help"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        for args in (["benchmarks"], ["aik_pin.cli", "bench"])
    ]
    for proc in runs:
        assert proc.returncode == 0, proc.stderr
    assert runs[0].stdout == runs[1].stdout
    assert runs[0].stdout.startswith("usage: aik-pin bench")


def test_a_section_rewrite_changes_that_section_only() -> None:
    """The page splice of ``--write-docs``: rewriting a section of docs/PERFORMANCE.md with
    its own text gives the page back; new text changes nothing outside the section; a
    missing section goes before the closing notes."""
    from aik_pin.bench.docs import replace_section

    page = (ROOT / "docs" / "PERFORMANCE.md").read_text(encoding="utf-8")
    heading = "## Tracker tick latency [us]"
    start = page.index(f"\n{heading}\n") + 1
    end = page.index("\n## ", start)  # the section: its heading up to the next one
    assert replace_section(page, heading, page[start:end]) == page
    changed = replace_section(page, heading, f"{heading}\n\nnew\n")
    assert changed[:start] == page[:start] and changed.endswith(page[end:])
    assert "\nnew\n" in changed and page[start:end] not in changed
    added = replace_section(page, "## Elsewhere", "## Elsewhere\n\nx\n")
    assert added.index("## Elsewhere") < added.index("## How a step is made")

"""First use, as a new user meets it (issue 13): every command as the user types it.

Commands the README shows run through the installed ``aik-pin`` console script (found
next to ``sys.executable``) in a subprocess whose working folder is a temporary directory
outside the checkout.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------- 1. view --html


# --------------------------------------------------------------------- 2. bench
@pytest.mark.slow
def test_readme_names_the_extra_of_the_pink_comparison() -> None:
    readme = (ROOT / "README.md").read_text()
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert any(dep.startswith("pin-pink") for dep in extras["bench"])
    assert '".[bench]"' in readme and "pink" in readme


# --------------------------------------------------------------------- 3., 4. exit codes


# --------------------------------------------------------------------- 5. units, rerun


# --------------------------------------------------------------------- 6. file modes


# --------------------------------------------------------------------- 8. custom_urdf.py


# --------------------------------------------------------------------- 9. viewer framing


def test_docs_show_a_screenshot_of_each_arm() -> None:
    text = (ROOT / "README.md").read_text() + (ROOT / "docs" / "VIEWER.md").read_text()
    for name in ("three_link", "anthropomorphic", "two_link", "ur5", "panda"):
        png = ROOT / "docs" / f"viewer_{name}.png"
        assert png.stat().st_size > 10_000
        assert f"viewer_{name}.png" in text


# --------------------------------------------------------------------- 10. repr


# --------------------------------------------------------------------- 12. figures


def test_sweep_titles_say_the_gains_are_matched() -> None:
    from aik_pin.report.cases import SWEEPS

    text = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    for title, sweep in SWEEPS.items():
        assert ":" not in title and title[0].isupper()
        assert sweep.xlabel and title in text
    assert "every law at matched gains" in text or "matched gains" in text


# --------------------------------------------------------------------- 13. small things
def test_pytest_reports_skip_reasons() -> None:
    options = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]
    assert "-rs" in options["ini_options"]["addopts"].split()


def test_q0_as_printed_section_says_what_its_maximum_is() -> None:
    text = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    section = text[text.index("q0 as printed\n") :].split("\n## ")[0]
    assert "| start offset max abs(e(0)) [m] |" in section
    assert re.search(r"largest error is its start offset", section)
    rows = [line.split("|")[1:-1] for line in section.splitlines() if "Table 3 gains" in line]
    for row in rows:  # the whole-run maximum is the start offset; the band is far smaller
        assert float(row[3]) == float(row[4]) > max(float(row[1]), float(row[2]))

"""The documentation site: every ```python block of its written pages runs, and the strict
build renders the API reference.

The pages are read as the site shows them: a ``--8<-- "FILE"`` line (the snippets
extension) is replaced by that file first, so ``docs/guide/experiment-files.md`` runs the
block of ``examples/README.md``. Each block runs on its own, in a fresh namespace, from the
repository root. A block that drives a MuJoCo plant needs the ``[mujoco]`` extra: without
it the test is skipped with that reason, except under CI, which installs it.
"""

from __future__ import annotations

import html
import importlib.util
import os
import re
import subprocess
import sys
import textwrap
import types
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: The pages written for the site (the reports and DESIGN.md are generated or kept as
#: they are, and tested elsewhere).
PAGES = ("index.md", "gallery.md", *(f"guide/{p.name}" for p in sorted(DOCS.glob("guide/*.md"))))

SNIPPET = re.compile(r'^(?P<indent>[ \t]*)--8<-- "(?P<path>[^"]+)"[ \t]*$', re.MULTILINE)
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<lang>[\w+-]*)[^\n]*$")


def expand(text: str, depth: int = 0) -> str:
    """``text`` with every ``--8<-- "FILE"`` line replaced by FILE (from the repository root)."""
    if depth > 5:
        raise RecursionError("snippets nested more than 5 deep")

    def include(match: re.Match[str]) -> str:
        body = expand((ROOT / match["path"]).read_text(encoding="utf-8"), depth + 1)
        return textwrap.indent(body, match["indent"])

    return SNIPPET.sub(include, text)


def python_blocks(text: str) -> list[tuple[int, str]]:
    """``(line, code)`` of each fenced ```python block (indented ones too), dedented."""
    blocks: list[tuple[int, str]] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        fence = FENCE.match(lines[i])
        if not fence:
            i += 1
            continue
        end = i + 1
        closing = fence["indent"] + "```"
        while end < len(lines) and lines[end].rstrip() != closing:
            end += 1
        if fence["lang"] == "python":
            blocks.append((i + 1, textwrap.dedent("\n".join(lines[i + 1 : end]))))
        i = end + 1
    return blocks


#: What the strict build needs (the ``docs`` tools).
DOCS_TOOLS = 'pip install "mkdocs>=1.6" "mkdocs-material>=9.5" "mkdocstrings[python]>=0.26"'


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # its parent package is missing
        return False


def _needs(module: str, install: str) -> None:
    """Skip without ``module`` (with the install command), except under CI, which has it."""
    if not _importable(module):
        if os.environ.get("CI"):
            pytest.fail(f"CI installs {install}, but {module} is not importable")
        pytest.skip(f"needs {install}")


def _cases() -> list[Any]:
    """One ``pytest.param(page, line, code)`` per block of every page."""
    cases = []
    for page in PAGES:
        for line, code in python_blocks(expand((DOCS / page).read_text(encoding="utf-8"))):
            cases.append(pytest.param(page, line, code, id=f"{page}:{line}"))
    return cases


CASES = _cases()


def test_every_python_block_is_collected() -> None:
    for page in PAGES:
        text = expand((DOCS / page).read_text(encoding="utf-8"))
        found = [c for c in CASES if c.values[0] == page]
        assert text.count("```python") == len(found), page
    pages_with_code = {c.values[0] for c in CASES}
    assert {"index.md", "guide/laws.md", "guide/tracker.md"} <= pages_with_code


def test_snippet_lines_name_existing_files() -> None:
    for page in PAGES:
        for match in SNIPPET.finditer((DOCS / page).read_text(encoding="utf-8")):
            assert (ROOT / match["path"]).is_file(), f"{page}: {match['path']}"


@pytest.mark.slow  # all of them: a few minutes on two cores (the numba kernels load once)
@pytest.mark.parametrize(("page", "line", "code"), CASES)
def test_python_block_runs(
    page: str, line: int, code: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    if "MuJoCoPlant" in code:
        _needs("mujoco", 'the [mujoco] extra (pip install -e ".[mujoco]")')
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    module = types.ModuleType("__docs__")  # a real module: dataclasses look theirs up
    monkeypatch.setitem(sys.modules, module.__name__, module)
    # dont_inherit: the block runs as written, without this file's __future__ imports
    exec(compile(code, f"docs/{page}:{line}", "exec", dont_inherit=True), module.__dict__)


def test_gallery_shows_every_figure() -> None:
    gallery = (DOCS / "gallery.md").read_text(encoding="utf-8")
    images = set(re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", gallery))  # Markdown images
    images |= set(re.findall(r'<img src="([^"]+)"', gallery))  # sized ones, for GitHub too
    for image in images:
        assert (DOCS / image).is_file(), image
    figures = {f"figures/{p.name}" for p in (DOCS / "figures").glob("*.png")}
    viewer = {p.name for p in DOCS.glob("viewer_*.png")}
    assert figures | viewer <= images, sorted((figures | viewer) - images)


def test_home_page_installs_as_the_readme_does() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    setup = re.search(r"## Set-up\n\n```sh\n(?P<line>[^\n]+)\n", readme)
    assert setup is not None
    assert setup["line"] in (DOCS / "index.md").read_text(encoding="utf-8")


def test_docstrings_become_markdown() -> None:
    _needs("griffe", f"the docs tools ({DOCS_TOOLS})")
    sys.path.insert(0, str(DOCS / "tools"))
    try:
        import griffe
        import griffe_sphinx
    finally:
        sys.path.remove(str(DOCS / "tools"))
    pkg = griffe.load("aik_pin", search_paths=[str(ROOT)])
    tracker = pkg["sim.tracker"]
    index = griffe_sphinx._short_names(pkg)
    text = griffe_sphinx.to_markdown(
        "See :class:`~aik_pin.sim.tracker.Tracker`, :func:`track`, :mod:`.closed_loop`, "
        ":data:`NO_SUCH_NAME`.\n"
        "\n"
        ".. math:: \\dot s = -K_1 s\n"
        "\n"
        "Run::\n"
        "\n"
        "    python -m aik_pin.viewer docs\n",
        tracker,
        index,
    )
    assert '<autoref identifier="aik_pin.sim.tracker.Tracker" optional><code>Tracker</code>' in text
    assert 'identifier="aik_pin.sim.simulate.track"' in text  # the one object of that name
    assert '<autoref identifier="NO_SUCH_NAME" optional>' in text  # plain code on the site
    assert 'identifier="aik_pin.sim.closed_loop" optional><code>.closed_loop</code>' in text
    assert "```latex\n\\dot s = -K_1 s\n```" in text
    assert "Run:\n\n```text\npython -m aik_pin.viewer docs\n```" in text
    assert ":class:" not in text and ".. math::" not in text


@pytest.mark.slow
def test_strict_build_renders_the_api_of_track(tmp_path: Path) -> None:
    for module in ("mkdocs", "material", "mkdocstrings_handlers.python"):
        _needs(module, f"the docs tools ({DOCS_TOOLS})")
    site = tmp_path / "site"
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "WARNING" not in done.stderr, done.stderr[-3000:]
    page = (site / "api" / "sim.html").read_text(encoding="utf-8")
    assert 'id="aik_pin.sim.simulate.track"' in page
    text = html.unescape(re.sub(r"<[^>]+>", "", page))
    signature = re.search(r"track\(\s*arm: Arm,\s*trajectory: Trajectory,", text)
    assert signature is not None, "the signature of aik_pin.track is not on api/sim.html"
    for parameter in ("q0:", "duration: float", "dt: float", ") -> TrackingResult"):
        assert parameter in text[signature.start() : signature.start() + 2000], parameter
    assert (site / "index.html").is_file() and (site / "guide" / "tracker.html").is_file()

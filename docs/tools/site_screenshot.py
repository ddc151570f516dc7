"""Screenshot of the documentation site's home page: ``docs/site_home.png``.

Run from the repository root::

    python docs/tools/site_screenshot.py

It builds the site with ``mkdocs build --strict`` into a temporary folder (or reads the one
given with ``--site``), opens a page in Debian's headless ``chromium`` through Playwright
(never Playwright's own browser download; every request other than ``file:`` is refused,
so the page shows what an offline reader sees) and saves a PNG.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def build_site(out: Path) -> Path:
    """``mkdocs build --strict`` of the repository into ``out``; returns ``out``."""
    subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(out)],
        cwd=ROOT,
        check=True,
    )
    return out


def screenshot(page_file: Path, png: Path, width: int = 1280, height: int = 800) -> Path:
    """Save a PNG of ``page_file`` (an HTML file of the built site) at ``width`` x ``height``."""
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium")
    if chromium is None:
        raise SystemExit("site_screenshot: error: no chromium on PATH (apt-get install chromium)")
    with (
        tempfile.TemporaryDirectory(prefix="aik-site-profile-") as profile,
        sync_playwright() as pw,
    ):
        context = pw.chromium.launch_persistent_context(
            profile,  # a fresh --user-data-dir
            executable_path=chromium,
            headless=True,
            args=["--no-sandbox", "--disable-gpu", "--no-first-run"],
            viewport={"width": width, "height": height},
        )
        try:
            context.route(
                "**/*",
                lambda r: r.continue_() if r.request.url.startswith("file:") else r.abort(),
            )
            page = context.pages[0] if context.pages else context.new_page()
            page.goto(page_file.resolve().as_uri())
            page.wait_for_load_state("load")
            page.wait_for_timeout(300)
            png.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(png))
        finally:
            context.close()
    return png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--site", type=Path, help="a built site (default: build one now)")
    parser.add_argument("--page", default="index.html", help="page of the site [index.html]")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "site_home.png")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=800)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="aik-site-") as tmp:
        site = args.site if args.site is not None else build_site(Path(tmp) / "site")
        page = site / args.page
        if not page.is_file():
            parser.error(f"no page {str(page)!r}: build the site first")
        print(screenshot(page, args.out, args.width, args.height))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

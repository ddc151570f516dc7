"""Headless Chromium for exported pages: screenshots for the docs, and the browser test.

Chromium is the system binary (Debian's ``chromium``), driven by Playwright; Playwright's
own browser download is never used (playwright comes with the ``test`` extra). WebGL runs on
SwiftShader, the CPU renderer.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import InvalidInput
from ..extras import require

#: The feature that needs playwright (:func:`aik_pin.extras.require`).
SCREENSHOTS = "rendering a page in headless Chromium"

#: Flags every launch uses; the user data folder is added per launch.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)

#: JavaScript that resolves once the page's meshcat viewer has drawn ``aik`` objects.
READY_JS = """() => typeof viewer !== 'undefined' && viewer.scene_tree !== undefined &&
  viewer.animator.actions.length > 0 &&
  viewer.scene_tree.find(['meshcat', 'aik', 'desired']).object.children.length > 0"""


def chromium_path() -> str:
    """The system Chromium binary (``$AIK_PIN_CHROMIUM``, else ``chromium`` on PATH)."""
    found = os.environ.get("AIK_PIN_CHROMIUM") or shutil.which("chromium")
    if not found:
        raise InvalidInput(
            "expected a chromium binary on PATH (apt-get install chromium), got none"
        )
    return found


@contextlib.contextmanager
def open_page(
    html_path: str | os.PathLike[str], *, width: int = 1280, height: int = 800, offline: bool = True
) -> Iterator[Any]:
    """Open an exported page in headless Chromium and yield the Playwright page.

    With ``offline`` every request other than ``file:`` and ``data:`` is aborted and
    recorded in ``page.blocked_requests``.
    """
    sync_playwright = require("playwright.sync_api", "test", SCREENSHOTS).sync_playwright
    path = Path(html_path).resolve()
    if not path.is_file():
        raise InvalidInput(f"expected an HTML file, got {str(path)!r}")
    with tempfile.TemporaryDirectory(prefix="aik-chromium-") as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile,
            executable_path=chromium_path(),
            headless=True,
            args=list(CHROMIUM_FLAGS),
            viewport={"width": width, "height": height},
            offline=offline,
        )
        try:
            page = context.pages[0] if context.pages else context.new_page()
            blocked: list[str] = []
            page.blocked_requests = blocked  # type: ignore[attr-defined]
            if offline:

                def route(r: Any) -> None:
                    if r.request.url.startswith(("file:", "data:")):
                        r.continue_()
                    else:
                        blocked.append(r.request.url)
                        r.abort()

                context.route("**/*", route)
            page.goto(path.as_uri())
            page.wait_for_function(READY_JS, timeout=60_000)
            yield page
        finally:
            context.close()


def seek(page: Any, time: float) -> None:
    """Pause the page's animation at ``time`` [s] and draw that frame."""
    page.evaluate(
        "t => { viewer.animator.pause(); viewer.animator.seek(t); viewer.render(); }", time
    )


def screenshot(
    html_path: str | os.PathLike[str],
    png_path: str | os.PathLike[str],
    *,
    time: float | None = None,
    width: int = 1280,
    height: int = 800,
) -> Path:
    """Save a PNG of an exported page, paused at ``time`` [s] (default: the end)."""
    out = Path(png_path)
    with open_page(html_path, width=width, height=height) as page:
        seek(page, page.evaluate("() => viewer.animator.duration") if time is None else time)
        page.wait_for_timeout(300)
        out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(out))
    return out

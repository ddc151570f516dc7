"""Meshcat playback of tracking results, live on 127.0.0.1 or as an offline HTML page.

- :func:`play` loads results into a meshcat server bound to 127.0.0.1 and returns a
  :class:`Player`; :func:`to_html` writes a self-contained page; :func:`serve` plays until
  Ctrl-C; :func:`view_command` is ``aik-pin view`` (a file with ``[[task]]`` tables plays
  its runs with its ``[[obstacle]]`` tables).
- Each takes :class:`~aik_pin.TrackingResult` objects or multi-task runs
  (:class:`~aik_pin.TaskRun`, shown through :mod:`aik_pin.viewer.task_runs`: the path of
  the first frame task with position rows).
- The scene: each result's arm (URDF meshes or primitive shapes), the desired path, the
  traced end-effector path (light before the uncertainty onset, full colour after, a
  sphere at the onset) and a legend; several results play in sync, one translucent arm
  each (see :mod:`aik_pin.viewer.scene`).
- :func:`screenshot` renders an exported page in headless Chromium (system ``chromium``
  and playwright, of the ``test`` extra).

These names need the ``viewer`` extra (meshcat): the first one used imports it, or raises
:class:`~aik_pin.errors.MissingExtra` with the ``pip install`` command.

Regenerate the screenshots ``docs/viewer_*.png`` (three-link, anthropomorphic, two-link,
UR5, Panda)::

    python -m aik_pin.viewer docs
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ..extras import require

if TYPE_CHECKING:
    from .browser import screenshot
    from .command import main, serve, view_command
    from .playback import Player, arm_for, play, to_html

#: Each public name and the module that defines it.
_WHERE = {
    "Player": "playback",
    "arm_for": "playback",
    "play": "playback",
    "to_html": "playback",
    "screenshot": "browser",
    "main": "command",
    "serve": "command",
    "view_command": "command",
}

__all__ = ["Player", "arm_for", "main", "play", "screenshot", "serve", "to_html", "view_command"]


def __getattr__(name: str) -> Any:
    """Import the viewer (and meshcat) on first use of one of its names."""
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    require("meshcat", "viewer", "the meshcat viewer")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)

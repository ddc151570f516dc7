"""Meshcat playback of tracking results, live on 127.0.0.1 or as an offline HTML page.

- :func:`play` loads results into a meshcat server bound to 127.0.0.1 and returns a
  :class:`Player`; :func:`to_html` writes a self-contained page; :func:`serve` plays until
  Ctrl-C; :func:`view_command` is ``aik-pin view``.
- The scene: each result's arm (URDF meshes or primitive shapes), the desired path, the
  traced end-effector path (light before the uncertainty onset, full colour after, a
  sphere at the onset) and a legend; several results play in sync, one translucent arm
  each (see :mod:`aik_pin.viewer.scene`).
- :func:`screenshot` renders an exported page in headless Chromium (system ``chromium``
  and playwright, of the ``test`` extra).

Importing this package needs the ``viewer`` extra (meshcat).

Regenerate the screenshots ``docs/viewer_*.png`` (three-link, anthropomorphic, two-link,
UR5, Panda)::

    python -m aik_pin.viewer docs
"""

from ..extras import require

require("meshcat", "viewer", "the meshcat viewer")
from .browser import screenshot  # noqa: E402
from .command import main, serve, view_command  # noqa: E402
from .playback import Player, arm_for, play, to_html  # noqa: E402

__all__ = ["Player", "arm_for", "main", "play", "screenshot", "serve", "to_html", "view_command"]

"""``aik-pin live``: drag a target in the browser and watch the laws follow it in real time.

- :mod:`aik_pin.live.loop` — the control loop (a :class:`~aik_pin.Tracker` per shown law on
  a streamed target), paced to real time on its own thread;
- :mod:`aik_pin.live.page` — the viser page: the scene, the gizmo, the panel, the plots;
- :mod:`aik_pin.live.scene` — the arm's meshes in a viser scene;
- :mod:`aik_pin.live.recording` — a recorded law as an ordinary result file;
- :mod:`aik_pin.live.app` — start, serve on 127.0.0.1, stop on Ctrl-C or SIGTERM.

Needs the ``live`` extra (viser): ``pip install "aik_pin[live]"``.
"""

from __future__ import annotations

from .app import LiveApp, live_command

__all__ = ["LiveApp", "live_command"]

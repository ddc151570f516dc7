"""``play`` and ``to_html``: meshcat playback of tracking results and multi-task runs."""

from __future__ import annotations

import base64
import contextlib
import html
import io
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import meshcat
import numpy as np
import umsgpack

from ..collision.obstacle import Obstacle
from ..errors import InvalidInput, UnknownName
from ..ik.loop import TaskRun
from ..model import robots
from ..model.arm import Arm
from ..sim.results import TrackingResult
from . import scene, shapes
from .obstacles import NEAR, check_obstacles
from .server import Server, probe, start_server
from .task_runs import TaskRunView, view_of

#: What :func:`play` and :func:`to_html` take: one result or run, or a sequence of them.
Results = TrackingResult | TaskRun | Sequence[TrackingResult | TaskRun]


def arm_for(result: TrackingResult | TaskRun | TaskRunView) -> Arm:
    """Rebuild the arm a result (or a multi-task run) was tracked on from ``result.arm``.

    Raises:
        UnknownName: The name is neither a builtin arm nor an example-robot-data robot;
            pass ``arm=`` to :func:`play` or :func:`to_html` for such results.
    """
    if isinstance(result, TaskRun):
        result = view_of(result)
    if result.arm in robots.BUILTINS:
        return robots.builtin(result.arm)
    try:
        return robots.example(
            result.arm, frame=result.frame or None, task=result.task or "position"
        )
    except UnknownName:
        raise UnknownName(
            f"cannot rebuild arm {result.arm!r} of this result; expected a builtin "
            f"({', '.join(robots.BUILTINS)}) or an example-robot-data name, or pass arm="
        ) from None


def _results(results: Results) -> list[scene.Played]:
    """The results as the scene plays them: each :class:`~aik_pin.TaskRun` as its view."""
    items = [results] if isinstance(results, (TrackingResult, TaskRun)) else list(results)
    out: list[scene.Played] = []
    for r in items:
        if not isinstance(r, (TrackingResult, TaskRun)):
            raise InvalidInput(f"expected one or more TrackingResult or TaskRun, got {results!r}")
        out.append(view_of(r) if isinstance(r, TaskRun) else r)
    if not out:
        raise InvalidInput(f"expected one or more TrackingResult or TaskRun, got {results!r}")
    return out


def _arms(results: list[scene.Played], arm: Arm | Sequence[Arm] | None) -> list[Arm]:
    if arm is None:
        arms = [arm_for(r) for r in results]
    elif isinstance(arm, Arm):
        arms = [arm] * len(results)
    else:
        arms = list(arm)
    if len(arms) != len(results):
        raise InvalidInput(f"expected {len(results)} arms (one per result), got {len(arms)}")
    # a multi-task run's arm has the drawn task's frame as its end effector
    arms = [
        r.fit(a) if isinstance(r, TaskRunView) else a for r, a in zip(results, arms, strict=True)
    ]
    for res, a in zip(results, arms, strict=True):
        if res.q.ndim != 2 or res.q.shape[1] != a.nq:
            raise InvalidInput(
                f"expected results with nq = {a.nq} for arm {a.name!r}, "
                f"got q of shape {res.q.shape}"
            )
        if isinstance(res, TrackingResult) and res.task and res.task != a.task.name:
            raise InvalidInput(f"expected a result of task {a.task.name!r}, got {res.task!r}")
    return arms


@dataclass
class Player:
    """A scene loaded in a meshcat server. Close it (or use ``with``) to stop our server.

    Attributes:
        viewer: The meshcat visualizer (root ``/meshcat``).
        url: Web address of the viewer page.
        entries: The results in the scene, with their labels and colours.
        server: The server this player started, or ``None`` when it connected to one.
    """

    viewer: meshcat.Visualizer
    url: str
    entries: list[scene.Entry]
    server: Server | None = None
    _closed: bool = field(default=False, repr=False)

    def static_html(self) -> str:
        """The scene as one self-contained HTML page; an HTML legend replaces the labels."""
        labels = self.viewer["aik/labels"]
        labels.set_property("visible", False)
        try:
            page = self.viewer.static_html()
        finally:
            labels.set_property("visible", True)
        return add_legend(in_order(page), self.entries)

    def close(self) -> None:
        """Disconnect, and stop the server if this player started it."""
        if self._closed:
            return
        self._closed = True
        self.viewer.window.zmq_socket.close(linger=0)
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> Player:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def play(
    results: Results,
    arm: Arm | Sequence[Arm] | None = None,
    *,
    open_browser: bool = False,
    zmq_url: str | None = None,
    rate: float = 30.0,
    port: int | None = None,
    focus: str | None = None,
    obstacles: Sequence[Obstacle] | Obstacle | None = None,
    near: float = NEAR,
) -> Player:
    """Load results into a meshcat viewer served on 127.0.0.1 (its URL is ``Player.url``).

    Args:
        results: One result or several (:class:`~aik_pin.TrackingResult` or
            :class:`~aik_pin.TaskRun`); several play in sync, one translucent arm each. A
            run's path is that of its first frame task with position rows (none without).
        arm: The arm (or one per result); rebuilt from ``result.arm`` by default.
        open_browser: Open the page in the default web browser.
        zmq_url: Connect to this running meshcat server instead of starting one.
        rate: Display rate of the animation [frames/s]; playback runs in real time.
        port: Web port of the started server (default: the first free from 7000).
        focus: Label of the result whose arm is drawn opaque.
        obstacles: :class:`aik_pin.Obstacle` objects to draw (moving ones move); each
            turns red, and a red rod joins the nearest pair, while a link is within
            ``near`` [m] of it.
        near: Distance [m] under which a link and an obstacle are drawn near contact.

    Raises:
        InvalidInput: No result, a result that does not fit its arm (its joints, or a run's
            task frame), a bad rate, a bad obstacle or ``near``, or no server answering.
        UnknownName: An arm that cannot be rebuilt from its name.
    """
    res = _results(results)
    arms = _arms(res, arm)
    if not (isinstance(rate, (int, float)) and np.isfinite(rate) and rate > 0):
        raise InvalidInput(f"expected a display rate > 0 [frames/s], got {rate!r}")
    items = check_obstacles(obstacles)
    if isinstance(near, bool) or not (isinstance(near, (int, float)) and np.isfinite(near)):
        raise InvalidInput(f"expected the near-contact distance as a number [m], got {near!r}")
    server = None
    if zmq_url is None:
        server = start_server(port)
        zmq_url = server.zmq_url
    else:
        probe(zmq_url)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
            viewer = meshcat.Visualizer(zmq_url=zmq_url)
        entries = scene.make_entries(res, arms)
        scene.build(
            viewer, entries, rate=float(rate), focus=focus, obstacles=items, near=float(near)
        )
    except BaseException:
        if server is not None:
            server.close()
        raise
    player = Player(viewer, viewer.url(), entries, server)
    if open_browser:
        viewer.open()
    return player


def to_html(
    results: Results,
    path: str | os.PathLike[str],
    arm: Arm | Sequence[Arm] | None = None,
    *,
    rate: float = 30.0,
    focus: str | None = None,
    obstacles: Sequence[Obstacle] | Obstacle | None = None,
    near: float = NEAR,
) -> Path:
    """Write the playback as a self-contained HTML page that works offline.

    The page inlines meshcat's viewer script and every mesh; it loads nothing from the
    network. Arguments are those of :func:`play`. Returns the written path.

    Raises:
        InvalidInput: The page's folder does not exist (it is not created), or the page
            cannot be written; and as :func:`play`.
    """
    out = html_target(path)
    with play(results, arm, rate=rate, focus=focus, obstacles=obstacles, near=near) as player:
        text = player.static_html()
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InvalidInput(f"cannot write the page {str(out)!r}: {exc.strerror or exc}") from None
    return out


def html_target(path: str | os.PathLike[str]) -> Path:
    """``path`` as the page to write, in a folder that exists (none is created).

    Raises:
        InvalidInput: The folder is missing or not a folder, or ``path`` is a folder.
    """
    out = Path(path)
    folder = out.parent
    if not folder.is_dir():
        raise InvalidInput(f"cannot write the page {str(out)!r}: folder {str(folder)!r} does not "
                           "exist (create it first)")  # fmt: skip
    if out.is_dir():
        raise InvalidInput(f"cannot write the page {str(out)!r}: it is a folder")
    return out


_FETCH = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)
_RUN = """
var aikCommands = [%s];
for (const b64 of aikCommands) {
  const text = atob(b64), bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}
"""


def in_order(page: str) -> str:
    """Run the page's scene commands one after another, the animation last.

    meshcat's static page starts every command as its own ``fetch``; their order is then
    up to the browser, and an animation loaded before the poses it animates can leave a
    joint that does not move in the run at a wrong pose.
    """
    found = _FETCH.findall(page)
    if not found:
        return page

    def is_animation(b64: str) -> bool:
        return bool(umsgpack.unpackb(base64.b64decode(b64)).get("type") == "set_animation")

    ordered = [b for b in found if not is_animation(b)] + [b for b in found if is_animation(b)]
    first = _FETCH.search(page)
    head, tail = page[: first.start()], _FETCH.sub("", page[first.start() :])  # type: ignore[union-attr]
    return head + _RUN % ",".join(f'"{b}"' for b in ordered) + tail


def add_legend(page: str, entries: list[scene.Entry]) -> str:
    """Insert an HTML legend (labels, colours, uncertainty onset) before ``</body>``."""
    rows = [
        f'<div><span style="background:{shapes.css(shapes.DESIRED_COLOR)}"></span>desired</div>'
    ]
    for e in entries:
        onset = scene.onset_time(e.result)
        note = f" (light before t = {onset:g} s)" if onset is not None else ""
        rows.append(
            f'<div><span style="background:{shapes.css(e.color)}"></span>'
            f"{html.escape(e.label)}{html.escape(note)}</div>"
        )
    box = (
        '<div id="aik-legend" style="position:fixed;left:12px;top:12px;z-index:10;'
        "font:15px sans-serif;background:rgba(255,255,255,0.85);padding:8px 12px;"
        'border-radius:4px">'
        "<style>#aik-legend span{display:inline-block;width:22px;height:6px;"
        "margin-right:8px;vertical-align:middle}</style>" + "".join(rows) + "</div>"
    )
    head, sep, tail = page.rpartition("</body>")
    return head + box + sep + tail if sep else page + box


__all__ = ["Player", "add_legend", "arm_for", "html_target", "play", "to_html"]

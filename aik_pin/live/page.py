"""The live page: a viser scene and panel wired to a :class:`~aik_pin.live.loop.ControlLoop`.

The page's callbacks only put requests on the loop's queue; a drawing thread reads the
loop's latest snapshot at :data:`FRAME_RATE` and poses the arms, the status line and the
plots. Neither waits for the other.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any

import numpy as np
import pinocchio as pin

from ..style import LAW_COLOURS
from .loop import ControlLoop, Snapshot
from .scene import ArmCopy, quaternion_wxyz

#: Scene updates per second.
FRAME_RATE = 30.0
#: Plot updates per second, and the seconds of history they show.
PLOT_RATE, PLOT_SECONDS = 10.0, 5.0
#: Colours of laws without one in :data:`aik_pin.style.LAW_COLOURS`.
OTHER_COLOURS = ("#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


def rgb(law: str, index: int) -> tuple[int, int, int]:
    """The law's colour, RGB 0-255."""
    hex_colour = LAW_COLOURS.get(law, OTHER_COLOURS[index % len(OTHER_COLOURS)])
    return tuple(int(hex_colour[k : k + 2], 16) for k in (1, 3, 5))  # type: ignore[return-value]


class LivePage:
    """The panel, the scene and the drawing thread of one live session.

    Args:
        server: A running ``viser.ViserServer``.
        loop: The control loop the page drives.
    """

    def __init__(self, server: Any, loop: ControlLoop):
        self.server, self.loop = server, loop
        arm = loop.arm
        self.pose_task = arm.task.dim == 6
        lower, upper = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
        finite = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
        self.limits = (np.where(finite, lower, -np.pi), np.where(finite, upper, np.pi))
        self.limits_finite = finite
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.history: deque[tuple[float, float, np.ndarray]] = deque()
        scene, gui = server.scene, server.gui
        scene.add_grid("/ground", width=2.0, height=2.0, cell_size=0.1)
        reach, middle = max(arm.reach(), 0.3), 0.5 * loop.start_pose[:3]
        server.initial_camera.position = middle + reach * np.array([0.5, -1.1, 0.6])
        server.initial_camera.look_at = middle
        labels = loop.labels
        self.solid = ArmCopy(scene, arm, "/arm", rgb(loop.laws[0], 0), 1.0)
        self.ghosts: dict[int, ArmCopy] = {}
        self.solid.pose(loop.q0)
        start = loop.start_pose
        rotation = pin.exp3(start[3:]) if self.pose_task else np.eye(3)
        self.gizmo = scene.add_transform_controls(
            "/target",
            scale=0.15,
            disable_rotations=not self.pose_task,
            position=start[:3],
            wxyz=quaternion_wxyz(rotation),
        )
        scene.add_icosphere("/target/ball", radius=0.012, color=(255, 140, 0))
        self.gizmo.on_update(lambda _: self._dragged())

        self.status = gui.add_markdown("starting")
        self.law = gui.add_dropdown("law", labels, initial_value=labels[0])
        self.law.on_update(lambda _: loop.request("law", labels.index(self.law.value)))
        self.matched = gui.add_checkbox("gains from bandwidth", False)
        self.bandwidth = gui.add_slider("bandwidth [1/s]", 3.0, 60.0, 1.0, 20.0)
        self.matched.on_update(lambda _: self._gains())
        self.bandwidth.on_update(lambda _: self._gains() if self.matched.value else None)
        self.target = gui.add_vector3("target [m]", tuple(float(v) for v in start[:3]), step=0.001)
        self.target.on_update(lambda _: self._typed())
        with gui.add_folder("ghosts"):
            self.ghost_boxes = []
            for i, label in enumerate(labels):
                box = gui.add_checkbox(f"ghost {label}", False)
                box.on_update(lambda _, i=i, box=box: loop.request("ghost", (i, box.value)))
                self.ghost_boxes.append(box)
        with gui.add_folder("uncertainty"):
            self.switches = []
            for i, u in enumerate(loop.uncertainty):
                box = gui.add_checkbox(f"{u.kind} ({u.target})", True)
                box.on_update(lambda _, i=i, box=box: loop.request("uncertainty", (i, box.value)))
                self.switches.append(box)
            if not loop.uncertainty:
                gui.add_markdown("the file has no [[uncertainty]]")
        self.pause = gui.add_button("pause")
        self.pause.on_click(lambda _: self._toggle_pause())
        self.reset = gui.add_button("reset")
        self.reset.on_click(lambda _: self._reset())
        self.record = gui.add_button("record")
        self.record.on_click(lambda _: self._toggle_record())
        empty = (np.zeros(1), np.zeros(1))
        self.error_plot = gui.add_uplot(
            data=empty,
            series=({"label": "t [s]"}, {"label": "|e| [mm]", "stroke": "#d62728", "width": 2}),
            title="task error",
            aspect=2.0,
            scales={"x": {"time": False}},
        )
        joint_series = tuple(
            {"label": name, "stroke": OTHER_COLOURS[j % len(OTHER_COLOURS)], "width": 1}
            for j, name in enumerate(arm.joint_names)
        )
        self.joint_plot = gui.add_uplot(
            data=(np.zeros(1), *[np.zeros(1)] * arm.nv, np.ones(1), -np.ones(1)),
            series=(
                {"label": "t [s]"},
                *joint_series,
                {"label": "upper", "stroke": "#000000", "dash": [4, 4]},
                {"label": "lower", "stroke": "#000000", "dash": [4, 4]},
            ),
            title="joints, -1 at the lower limit, +1 at the upper",
            aspect=2.0,
            scales={"x": {"time": False}, "y": {"auto": False, "range": (-1.1, 1.1)}},
        )
        self._paused = False
        self._recording = False

    # ------------------------------------------------------------------ callbacks
    def _dragged(self) -> None:
        position = np.asarray(self.gizmo.position, dtype=float)
        target = position
        if self.pose_task:
            w, x, y, z = (float(v) for v in self.gizmo.wxyz)
            rotation = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
            target = np.concatenate([position, pin.log3(rotation)])
        self.loop.request("target", target)
        shown = tuple(round(float(v), 4) for v in position)
        if tuple(round(float(v), 4) for v in self.target.value) != shown:
            self.target.value = shown

    def _typed(self) -> None:
        position = np.asarray(self.target.value, dtype=float)
        if np.allclose(position, np.asarray(self.gizmo.position), atol=5e-5):
            return
        self.gizmo.position = position
        self._dragged()

    def _gains(self) -> None:
        self.loop.request("bandwidth", float(self.bandwidth.value) if self.matched.value else None)

    def _toggle_pause(self) -> None:
        self._paused = not self._paused
        self.loop.request("pause", self._paused)
        self.pause.label = "resume" if self._paused else "pause"

    def _reset(self) -> None:
        start = self.loop.start_pose
        self.gizmo.position = start[:3]
        if self.pose_task:
            self.gizmo.wxyz = quaternion_wxyz(pin.exp3(start[3:]))
        self.target.value = tuple(float(v) for v in start[:3])
        self.history.clear()
        self._recording = False
        self.record.label = "record"
        self.loop.request("reset")

    def _toggle_record(self) -> None:
        self._recording = not self._recording
        self.loop.request("record", self._recording)
        self.record.label = "stop recording" if self._recording else "record"

    # ------------------------------------------------------------------ drawing
    def draw(self, snap: Snapshot) -> None:
        """Pose the arms and write the status line from one snapshot."""
        loop = self.loop
        active = snap.active
        if active in snap.q:
            self.solid.pose(snap.q[active])
        for i in range(len(loop.labels)):
            shown = i in snap.q and i != active
            if shown and i not in self.ghosts:
                self.ghosts[i] = ArmCopy(
                    self.server.scene, loop.arm, f"/ghosts/{i}", rgb(loop.laws[i], i), 0.35
                )
            if i in self.ghosts:
                self.ghosts[i].show(shown)
                if shown:
                    self.ghosts[i].pose(snap.q[i])
        error = snap.error.get(active, float("nan"))
        lines = [
            f"**{loop.labels[active]}** · t = {snap.t:.2f} s · "
            f"real time x{snap.rtf:.2f}" + (" (paused)" if snap.paused else ""),
            f"|e| = {1e3 * error:.2f} mm" if np.isfinite(error) else "|e| = -",
        ]
        if snap.rtf < 0.95 and not snap.paused:
            lines.append("the machine cannot keep real time: simulated time runs slower")
        if snap.recording:
            lines.append("recording")
        elif snap.saved:
            lines.append(f"saved {snap.saved}")
        for i, message in snap.failed.items():
            lines.append(f"{loop.labels[i]} stopped: {message}")
        self.status.content = "  \n".join(lines)
        q = snap.q.get(active)
        if q is not None and np.isfinite(error):
            if not self.history or snap.t > self.history[-1][0]:
                self.history.append((snap.t, error, q))
            while self.history and self.history[0][0] < snap.t - PLOT_SECONDS:
                self.history.popleft()

    def plot(self) -> None:
        """Redraw both plots from the history."""
        if len(self.history) < 2 or self.loop.arm.nq != self.loop.arm.nv:
            return
        t = np.array([h[0] for h in self.history])
        self.error_plot.data = (t, 1e3 * np.array([h[1] for h in self.history]))
        lower, upper = self.limits
        q = np.array([h[2][: len(lower)] for h in self.history])
        scaled = 2.0 * (q - lower) / (upper - lower) - 1.0
        ones = np.ones_like(t)
        self.joint_plot.data = (t, *scaled.T[: self.loop.arm.nv], ones, -ones)

    def run(self) -> None:
        """Draw at :data:`FRAME_RATE` until :meth:`stop`."""
        period, last_plot = 1.0 / FRAME_RATE, 0.0
        while not self._stop.is_set():
            begin = time.perf_counter()
            with self.server.atomic():
                self.draw(self.loop.snapshot())
            if begin - last_plot >= 1.0 / PLOT_RATE:
                self.plot()
                last_plot = begin
            self._stop.wait(max(0.0, period - (time.perf_counter() - begin)))

    def start(self) -> None:
        """Run :meth:`run` on a daemon thread."""
        self._thread = threading.Thread(target=self.run, name="aik-pin-live-page", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop drawing and wait for the thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

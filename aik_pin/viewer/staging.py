"""Camera, background, floor and in-scene labels of the playback scene.

meshcat 0.3.2's orbit controls always look at the world origin, so the scene (node
``aik``) is shifted to put the middle of everything drawn there; positions under ``aik``
stay those of the robot's world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import meshcat
import meshcat.geometry as mg
import numpy as np

from . import shapes

_HALF_FOV = math.radians(37.5)  # meshcat's default camera: 75 deg vertical field of view
_ASPECT = 1.6  # assumed width / height of the page


@dataclass(frozen=True)
class View:
    """Where the camera looks: scene middle and camera offset from it, world frame [m].

    Attributes:
        target: Middle of everything drawn, shape (3,).
        offset: Camera position minus ``target``, shape (3,).
        planar: True when everything lies in one plane z = const (seen from above).
        half_height: Half the visible height at the target's distance [m].
    """

    target: np.ndarray
    offset: np.ndarray
    planar: bool
    half_height: float


#: Below this ratio of the task's size to the whole scene's, the camera looks from beyond
#: the task back at the arm, so that a small circle at the tip of a long arm is seen large.
SMALL_TASK = 0.1
#: Share of the view's half width and half height that the scene may fill, and that
#: the task fills at most (so the camera never sits inside a small circle).
_FILL, _TASK_FILL = 0.8, 0.45


def view(points: np.ndarray, task: np.ndarray | None = None) -> View:
    """A camera that frames ``points``, shape (n, 3): from above for a planar scene.

    ``task`` (shape (k, 3), the desired and traced paths) is what the view is about: when
    it is small beside everything else (the circle of a long arm) the camera is centred on
    it and looks from beyond it back at the arm, as close as keeps every point in view and
    the task within :data:`_TASK_FILL` of it. Otherwise the view frames everything.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = (lo + hi) / 2
    planar = bool(hi[2] - lo[2] < 1e-6 * max(float(np.max(hi - lo)), 1e-3))
    extent = np.maximum(hi - lo, 1e-3)
    if planar:
        half = 0.62 * max(extent[1], extent[0] / _ASPECT)
        direction = np.array([0.0, -0.03, 1.0])
        direction /= np.linalg.norm(direction)
        return View(target, direction * half / math.tan(_HALF_FOV), planar, half)
    direction = np.array([1.0, -1.2, 0.7])
    direction /= np.linalg.norm(direction)
    half = 0.55 * float(np.linalg.norm(extent))
    distance = half / math.tan(_HALF_FOV)
    if task is not None and len(task):
        t_lo, t_hi = task.min(axis=0), task.max(axis=0)
        middle = (t_lo + t_hi) / 2
        out = (middle - target) * np.array([1.0, 1.0, 0.0])
        small = float(np.linalg.norm(t_hi - t_lo)) < SMALL_TASK * float(np.linalg.norm(extent))
        if small and np.linalg.norm(out) > 1e-9:
            out /= np.linalg.norm(out)
            side = np.cross([0.0, 0.0, 1.0], out)
            direction = 0.7 * out + side + np.array([0.0, 0.0, 0.7])
            direction /= np.linalg.norm(direction)
            target = middle
            distance = max(
                fit_distance(points, target, direction),
                fit_distance(task, target, direction, _TASK_FILL),
            )
    return View(target, direction * distance, planar, distance * math.tan(_HALF_FOV))


def fit_distance(
    points: np.ndarray, target: np.ndarray, direction: np.ndarray, fill: float = _FILL
) -> float:
    """The smallest camera distance from ``target`` along ``direction`` (world frame) that
    keeps every point in front of the camera and within ``fill`` of the view.

    With the camera at ``target + d * direction`` a point at depth ``d - b`` and offsets
    ``x`` (right), ``y`` (up) is in view when ``|y| <= fill (d - b) tan(fov / 2)`` and
    ``|x| <= fill (d - b) tan(fov / 2) aspect``: a bound on ``d`` per point.
    """
    back = direction / np.linalg.norm(direction)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    rel = points - target
    b, x, y = rel @ back, np.abs(rel @ right), np.abs(rel @ up)
    tan = fill * math.tan(_HALF_FOV)
    need = b + np.maximum(y / tan, x / (tan * _ASPECT))
    return float(max(np.max(need), 1e-3))


def camera_axes(v: View) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right, up and backward unit vectors of the camera, world frame."""
    back = v.offset / np.linalg.norm(v.offset)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    return right, np.cross(back, right), back


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def stage(vis: meshcat.Visualizer, v: View) -> None:
    """Background, floor grid, scene shift and camera."""
    vis["/Background"].set_property("top_color", [0.98, 0.98, 1.0])
    vis["/Background"].set_property("bottom_color", [0.80, 0.84, 0.90])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["aik"].set_transform(_translation(-v.target))
    if not v.planar:
        vis["aik/floor"].set_object(_floor(v))
    x, y, z = v.offset  # the camera node is y-up: (x, y, z) of the world is (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])


def _floor(v: View) -> mg.LineSegments:
    """Grid lines on z = 0 around the scene, at a round spacing."""
    span = 1.6 * v.half_height
    step = 10.0 ** math.floor(math.log10(span / 2))
    xs = np.arange(
        math.floor((v.target[0] - span) / step), math.ceil((v.target[0] + span) / step) + 1
    )
    ys = np.arange(
        math.floor((v.target[1] - span) / step), math.ceil((v.target[1] + span) / step) + 1
    )
    xs, ys = xs * step, ys * step
    segs = [[(x, ys[0], 0.0), (x, ys[-1], 0.0)] for x in xs]
    segs += [[(xs[0], y, 0.0), (xs[-1], y, 0.0)] for y in ys]
    position = np.asarray(segs, dtype=np.float32).reshape(-1, 3).T
    return mg.LineSegments(mg.PointsGeometry(position), mg.LineBasicMaterial(color=0x9AA3AD))


def labels(vis: meshcat.Visualizer, items: list[tuple[str, int]], v: View) -> None:
    """One legend entry (colour swatch and text) per ``(label, colour)``, facing the
    camera in the lower left of the view."""
    right, up, back = camera_axes(v)
    rot = np.eye(4)
    rot[:3, :3] = np.column_stack([right, up, back])
    h = v.half_height
    side = 0.45 * h
    for k, (text, color) in enumerate(items):
        row = len(items) - 1 - k
        anchor = v.target - right * 1.05 * h * _ASPECT * 0.8 + up * (-0.85 + 0.13 * row) * h
        node = vis[f"aik/labels/{k}"]
        node.set_transform(_translation(anchor) @ rot)
        node["text"].set_object(shapes.text_label(text, side))
        node["swatch"].set_object(mg.Sphere(0.025 * h), shapes.flat(color))
        node["swatch"].set_transform(_translation(np.array([-0.5 * side, 0.0, 0.0])))

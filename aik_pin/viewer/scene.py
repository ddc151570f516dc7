"""Build the playback scene of one or more results on a meshcat visualizer.

Scene tree (under meshcat's root ``/meshcat``)::

    aik/desired/<k>                 desired path(s), dark translucent tube
    aik/traces/<slug>/before|after  traced end-effector path, light tint before the
                                    uncertainty onset, full colour after it
    aik/traces/<slug>/onset         sphere at the end effector when the uncertainty starts
    aik/arms/<slug>/visuals/<geom>  the arm (Pinocchio's MeshcatVisualizer), animated
    aik/markers/<slug>              sphere on the end effector, animated
    aik/limits/<slug>/<joint>       red sphere on a joint, shown while it sits at a bound
    aik/labels/<slug>/text|swatch   legend entry in the scene
    aik/obstacles/<name>/...        obstacles, red while a link is near contact, and
    aik/contacts/<slug>             a rod across the nearest pair (:mod:`.obstacles`)

A multi-task run (:class:`aik_pin.TaskRun`) plays through :class:`.task_runs.TaskRunView`:
its path is its first frame task's with position rows, and a run without one has no path
or marker.

All arms play in one meshcat ``Animation`` whose frame ``k`` is the time ``k / rate`` [s],
so playback runs at real-time speed and the results stay in sync.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from pinocchio.visualize import MeshcatVisualizer

from ..collision.obstacle import Obstacle
from ..model.arm import Arm
from ..sim.results import TrackingResult
from ..style import LAW_NAMES, law_rank
from . import obstacles as obstacle_scene
from . import shapes, staging
from .meshes import warn_missing
from .task_runs import TaskRunView

#: What the scene plays: a single-task result, or a multi-task run's view.
Played = TrackingResult | TaskRunView


@dataclass(frozen=True)
class Entry:
    """One result placed in the scene."""

    result: Played
    arm: Arm
    label: str
    slug: str
    color: int


def make_entries(results: list[Played], arms: list[Arm]) -> list[Entry]:
    """Pair results with arms, colours and unique, path-safe names, in the legend order
    of :data:`~aik_pin.style.LAW_ORDER`."""
    pairs = sorted(zip(results, arms, strict=True), key=lambda pair: law_rank(pair[0].law))
    results, arms = [r for r, _ in pairs], [a for _, a in pairs]
    colors = shapes.assign_colors([r.law for r in results])
    entries, slugs = [], set()
    for i, (res, arm, color) in enumerate(zip(results, arms, colors, strict=True)):
        label = res.label or res.law or f"result {i + 1}"
        label = LAW_NAMES.get(label, label)  # a law's id as the figures name it
        slug = re.sub(r"[^A-Za-z0-9_-]+", "_", label).strip("_").lower() or "result"
        if slug in slugs:
            slug = f"{slug}_{i + 1}"
        slugs.add(slug)
        entries.append(Entry(res, arm, label, slug, color))
    return entries


def frame_indices(result: Played, times: np.ndarray) -> np.ndarray:
    """Index of the recorded sample nearest to each display time (held after the end)."""
    idx = np.rint((times - result.t[0]) / result.dt).astype(int)
    return np.clip(idx, 0, result.steps - 1)


def _positions(arm: Arm, q: np.ndarray, task_x: np.ndarray, rows: tuple[int, ...]) -> np.ndarray:
    """End-effector positions, shape (N, 3): task coordinates where the task has them
    (column ``k`` of ``task_x`` is the world axis ``rows[k]``, those >= 3 are not
    positions), the frame's placement (forward kinematics of ``q``) for the other axes."""
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        out[k] = arm.placement(qk).translation
    for col, row in enumerate(rows):
        if row < 3:
            out[:, row] = task_x[:, col]
    return out


def has_path(result: Played) -> bool:
    """Whether the result has an end-effector path to draw (a multi-task run may not)."""
    return not isinstance(result, TaskRunView) or result.has_path


def paths(entry: Entry, max_points: int = 1500) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired and traced positions, each shape (n, 3) (n = 0 without a path), and their
    sample indices."""
    res = entry.result
    idx = np.unique(np.rint(np.linspace(0, res.steps - 1, min(res.steps, max_points))))
    idx = idx.astype(int)
    if not has_path(res):
        return np.zeros((0, 3)), np.zeros((0, 3)), idx[:0]
    rows = res.rows if isinstance(res, TaskRunView) else tuple(entry.arm.task.rows)
    q = np.asarray(res.q)[idx]
    desired = _positions(entry.arm, q, res.x_d[idx], rows)
    return desired, _positions(entry.arm, q, res.x[idx], rows), idx


def onset_time(result: Played) -> float | None:
    """Earliest start ``at`` [s] of the result's uncertainty inside the run, if any."""
    starts = [float(u.get("at", 0.0)) for u in result.uncertainty]
    inside = [a for a in starts if result.t[0] < a <= result.t[-1]]
    return min(inside) if inside else None


def _load_arm(
    vis: meshcat.Visualizer, entry: Entry, opacity: float, tint: bool
) -> MeshcatVisualizer:
    visual = entry.arm.visual_model
    if visual is None:
        warn_missing(entry.arm)
        visual = pin.GeometryModel()
    visual = visual.copy()
    for obj in visual.geometryObjects:
        if obj.meshPath.lower().endswith(".dae"):
            # meshcat 0.3.2 drops parts of multi-part Collada files; draw the triangles
            # that Pinocchio (coal) already loaded from the same file instead
            obj.meshPath = ""
    viz = MeshcatVisualizer(entry.arm.model, None, visual)
    viz.initViewer(viewer=vis)
    color = shapes.rgba(entry.color, opacity) if tint else None
    viz.loadViewerModel(rootNodeName=f"aik/arms/{entry.slug}", visual_color=color)
    return viz


def build(
    vis: meshcat.Visualizer,
    entries: list[Entry],
    *,
    rate: float = 30.0,
    focus: str | None = None,
    play: bool = True,
    obstacles: list[Obstacle] | None = None,
    near: float = obstacle_scene.NEAR,
) -> staging.View:
    """Draw every entry and the obstacles, and load the synchronised animation (an
    obstacle turns red while a link is within ``near`` [m]); returns the camera view."""
    drawn_paths = [paths(e) for e in entries]
    task = np.vstack([p for desired, traced, _ in drawn_paths for p in (desired, traced)])
    size = line_scale(max([e.arm.reach() for e in entries] + [1e-3]), task)
    points = _animate(
        vis,
        entries,
        rate=rate,
        focus=focus,
        size=size,
        play=play,
        obstacles=obstacles or [],
        near=near,
    )
    drawn: list[np.ndarray] = []
    for entry, (desired, traced, idx) in zip(entries, drawn_paths, strict=True):
        points += [desired, traced]
        if not len(traced):
            continue  # a multi-task run without a frame task with position rows
        if not any(d.shape == desired.shape and np.allclose(d, desired) for d in drawn):
            vis[f"aik/desired/{len(drawn)}"].set_object(
                shapes.tube(desired, 0.005 * size), shapes.flat(shapes.DESIRED_COLOR, 0.45)
            )
            drawn.append(desired)
        onset = onset_time(entry.result)
        k = len(idx) if onset is None else int(np.searchsorted(entry.result.t[idx], onset))
        node = vis[f"aik/traces/{entry.slug}"]
        radius = 0.0025 * size
        if k > 0:
            before = traced[: min(k + 1, len(traced))]
            node["before"].set_object(
                shapes.tube(before, radius), shapes.flat(shapes.lighter(entry.color, 0.55))
            )
        if k < len(traced):
            node["after"].set_object(shapes.tube(traced[k:], radius), shapes.flat(entry.color))
            node["onset"].set_object(mg.Sphere(4 * radius), mg.MeshPhongMaterial(color=entry.color))
            node["onset"].set_transform(_translation(traced[k]))
    view = staging.view(np.vstack(points), task)
    staging.stage(vis, view)
    staging.labels(vis, [(e.label, e.color) for e in entries], view)
    return view


def line_scale(reach: float, task: np.ndarray, ratio: float = 4.0) -> float:
    """Length [m] the widths of tubes and markers are drawn from: the arm's reach, or
    ``ratio`` times the size of the task (``task``: path points, shape (n, 3)) when that is
    smaller, so a small circle on a long arm is not drawn as a blob."""
    span = float(np.linalg.norm(np.ptp(task, axis=0))) if len(task) else reach
    return max(min(reach, ratio * span), 1e-3)


def _animate(
    vis: meshcat.Visualizer,
    entries: list[Entry],
    *,
    rate: float,
    focus: str | None,
    size: float,
    play: bool,
    obstacles: list[Obstacle],
    near: float,
) -> list[np.ndarray]:
    """Load the arms, the obstacles and their animation; returns the joint positions
    visited, (n, 3)."""
    several = len(entries) > 1
    duration = max(float(e.result.t[-1] - e.result.t[0]) for e in entries)
    times = np.arange(int(np.floor(duration * rate + 1e-9)) + 1) / rate
    anim = Animation(default_framerate=rate)
    visited = []
    obstacle_scene.draw(vis, obstacles)
    near_obstacle = np.zeros((len(obstacles), len(times)), dtype=bool)
    for entry in entries:
        pairs = None
        if obstacles:
            sampled = frame_indices(entry.result, times + entry.result.t[0])
            pairs = obstacle_scene.closest(
                entry.arm,
                obstacles,
                np.asarray(entry.result.q)[sampled],
                np.asarray(entry.result.t)[sampled],
                max(near, 0.0) + 0.05,
            )
            close = pairs.distance < near
            near_obstacle[pairs.obstacle[close], np.flatnonzero(close)] = True
            obstacle_scene.draw_contact(vis, entry.slug, 0.002 * size)
        opaque = not several or focus in (entry.label, entry.slug)
        viz = _load_arm(vis, entry, 1.0 if opaque else 0.4, tint=several)
        marked = has_path(entry.result)
        if marked:
            marker = vis[f"aik/markers/{entry.slug}"]
            marker.set_object(mg.Sphere(0.012 * size), mg.MeshPhongMaterial(color=entry.color))
        model, data = entry.arm.model, entry.arm.model.createData()
        gdata = viz.visual_model.createData()
        q_all = np.asarray(entry.result.q)
        held = _held_joints(vis, entry, 0.03 * size)
        for frame, i in enumerate(frame_indices(entry.result, times + entry.result.t[0])):
            pin.forwardKinematics(model, data, q_all[i])
            pin.updateFramePlacements(model, data)
            pin.updateGeometryPlacements(model, data, viz.visual_model, gdata)
            visited += [np.array(M.translation) for M in data.oMi]
            with anim.at_frame(vis, frame) as at:
                # frame 0 is also the static pose, so the page never shows a stale one
                for node in (at, vis) if frame == 0 else (at,):
                    for g_id, obj in enumerate(viz.visual_model.geometryObjects):
                        T = gdata.oMg[g_id].homogeneous.copy()
                        T[:3, :3] = T[:3, :3] @ np.diag(obj.meshScale)
                        node[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)].set_transform(T)
                    if marked:
                        ee = data.oMf[entry.arm.frame_id].translation
                        node[f"aik/markers/{entry.slug}"].set_transform(_translation(ee))
                    for path, joint, column in held:
                        shown = bool(entry.result.at_bound[i, column])  # type: ignore[index]
                        scale = 1.0 if shown else 1e-6  # hidden: shrunk to a point
                        T = _translation(data.oMi[joint].translation)
                        obstacle_scene.put(node[path], (T, np.full(3, scale)), node is at)
                    if pairs is not None:
                        placement = (
                            obstacle_scene.rod(pairs.point_a[frame], pairs.point_b[frame])
                            if pairs.distance[frame] < near
                            else obstacle_scene.hidden()
                        )
                        obstacle_scene.put(
                            node[f"aik/contacts/{entry.slug}"], placement, node is at
                        )
    start = min(float(e.result.t[0]) for e in entries)
    for frame in range(len(times)):
        with anim.at_frame(vis, frame) as at:
            for node in (at, vis) if frame == 0 else (at,):
                for k, obs in enumerate(obstacles):
                    path = f"aik/obstacles/{obs.name}"
                    if obs.moving:
                        node[path].set_transform(
                            obstacle_scene.placement_at(obs, start + times[frame])
                        )
                    red = near_obstacle[k, frame]
                    placement = obstacle_scene.shown() if red else obstacle_scene.hidden()
                    obstacle_scene.put(node[f"{path}/near"], placement, node is at)
    vis.set_animation(anim, play=play, repetitions=1)
    return [np.array(visited)]


def _held_joints(
    vis: meshcat.Visualizer, entry: Entry, radius: float
) -> list[tuple[str, int, int]]:
    """Draw a marker for each joint that ever sits at a bound in the result; returns
    ``(node path, joint id, velocity column)`` of each, for the animation."""
    at_bound = entry.result.at_bound
    if at_bound is None or not np.any(at_bound):
        return []
    model, out = entry.arm.model, []
    for joint in range(1, model.njoints):
        column = int(model.joints[joint].idx_v)
        if column < at_bound.shape[1] and np.any(at_bound[:, column]):
            path = f"aik/limits/{entry.slug}/{model.names[joint]}"
            vis[path].set_object(mg.Sphere(radius), mg.MeshPhongMaterial(color=LIMIT_COLOR))
            out.append((path, joint, column))
    return out


#: Colour of the marker on a joint held at a bound.
LIMIT_COLOR = 0xE0301E


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T

"""Tests of :mod:`aik_pin.plotting`: one legend order for every law, the desired path drawn
under a close tracker, a spatial figure's labels inside its canvas."""

from __future__ import annotations

import matplotlib
import numpy as np
from conftest import THREE_LINK_Q0

from aik_pin import TrackingResult, plotting, robots, track, trajectories
from aik_pin.controllers import TIK

matplotlib.use("Agg")


def _results(laws: list[str]) -> list[TrackingResult]:
    from aik_pin.experiment import build_controller

    gains = {"tik": {"Kp": 400.0, "Kd": 40.0}, "sosmik": {"Kp": 400.0, "Kd": 40.0, "Ki": 1.0,
             "K1": 20.0, "Kr": 1.0}, "csosm-aik": {"Kp": 400.0, "Kd": 40.0, "Ki": 1.0, "K1": 20.0},
             "clik": {"K": 20.0}}  # fmt: skip
    return [
        track(
            robots.three_link(),
            trajectories.preset("paper-three-link"),
            build_controller({"law": law, **gains[law]}),
            q0=THREE_LINK_Q0,
            duration=0.3,
            dt=1e-3,
        )
        for law in laws
    ]


def test_every_figure_has_one_legend_order() -> None:
    results = _results(["csosm-aik", "clik", "tik", "sosmik"])
    want = ["desired", "TIK", "SOSMIK", "CSOSM-AIK", "CLIK"]
    for fig in (
        plotting.time_series(results, "x", "x"),
        plotting.time_series(results, "error", "e"),
        plotting.path_figure(results, "path"),
    ):
        labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert [lab for lab in labels if lab in want] == [w for w in want if w in labels]
        assert labels.index("TIK") < labels.index("CSOSM-AIK")
    curves = {law: (np.array([1.0, 2.0]), np.array([1.0, 2.0])) for law in ("csosm-aik", "tik")}
    fig = plotting.sweep_figure({"a": curves}, "IAE")
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["TIK", "CSOSM-AIK"]


def test_path_figure_shows_the_desired_path_under_a_close_tracker() -> None:
    results = _results(["tik"])
    for r in results:
        for fig in (plotting.path_figure(results, "p"), plotting.time_series(results, "x", "x")):
            desired, tik = fig.axes[0].get_lines()[:2]
            assert desired.get_label() == "desired"
            assert desired.get_linewidth() > 2 * tik.get_linewidth()  # a band around the law
            assert desired.get_zorder() < tik.get_zorder()
        assert r.success


def test_spatial_path_figure_keeps_its_labels_inside() -> None:
    arm = robots.anthropomorphic()
    q0 = np.array([0.5286, -0.0166, 1.12])
    circle = trajectories.Circle(
        center=tuple(arm.task_pose(q0) - [0.2, 0.0, 0.0]),
        radius=0.2,
        period=1.0,
        u=(1.0, 0.0, 0.0),
        v=(0.0, 1.0, 0.0),
    )
    result = track(arm, circle, TIK(Kp=400.0, Kd=40.0), q0=q0, duration=0.3, dt=1e-3)
    fig = plotting.path_figure([result], "4.2 anthropomorphic, eq. (50) at 4 s: end-effector path")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    box, frame = fig.get_tightbbox(renderer), fig.bbox_inches
    assert box.x0 >= frame.x0 and box.y0 >= frame.y0
    assert box.x1 <= frame.x1 and box.y1 <= frame.y1
    ax = fig.axes[0]
    for label in (ax.xaxis.label, ax.yaxis.label, ax.zaxis.label):  # type: ignore[attr-defined]
        ext = label.get_window_extent(renderer)
        assert ext.x0 >= 0 and ext.y0 >= 0 and ext.x1 <= fig.bbox.x1 and ext.y1 <= fig.bbox.y1

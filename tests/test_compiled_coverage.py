"""Tests of the compiled path on every joint kind: it computes the readable path's numbers, or
refuses the loop (``compiled.unsupported``) and the readable path runs.

Arms with continuous joints (``nq != nv``: the UR5 with ``shoulder_pan_joint`` continuous),
prismatic joints and planar chains; every law; every task kind the compiled path accepts;
``track()`` (both integrators) and ``Tracker.step``. Second opinion: the readable path, to
``TOL`` of each signal's size, a velocity-level law's ``qddot = (qdot_cmd - qdot) / h``
compared on the command's own scale (its rounding is divided by ``h``).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from path_helpers import both_paths, tick_rows, tick_scale

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK
from aik_pin.model.urdfgen import JointSpec, serial_chain_urdf
from aik_pin.sim import compiled

#: Relative agreement of the two paths. Their sums run in different orders (numba loops,
#: numpy's BLAS with or without FMA), so they differ by rounding that the closed loop
#: carries over the run; 1e-10 leaves a margin of 1e5 over the 1e-15 of one step.
TOL = 1e-10
DT = 1e-3
LAWS: dict[str, Callable[[], Any]] = {
    "tik": lambda: TIK.matched(20.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=50.0),
}


class Wave:
    """``x_d(t) = x0 + a sin(w t)`` per axis: a small motion from the start pose."""

    def __init__(self, x0: np.ndarray, amplitude: float = 0.02, omega: float = 3.0):
        self.x0, self.a = np.asarray(x0, dtype=float), amplitude * np.linspace(1.0, 0.5, x0.size)
        self.w = omega

    @property
    def dim(self) -> int:
        return int(self.x0.size)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, c = np.sin(self.w * t)[:, None], np.cos(self.w * t)[:, None]
        return self.x0 + self.a * s, self.a * self.w * c, -self.a * self.w**2 * s


@functools.lru_cache(maxsize=4)
def _ur5_continuous(task: str) -> tuple[aik_pin.Arm, np.ndarray]:
    """The UR5 with ``shoulder_pan_joint`` continuous: nq 7, nv 6 (loaded once: runs work
    on copies)."""
    import example_robot_data as erd

    text = Path(erd.robots_loader.ROBOTS["ur5"]().df_path).read_text(encoding="utf-8")
    head, tail = text.split('<joint name="shoulder_pan_joint" type="revolute">', 1)
    xml = head + '<joint name="shoulder_pan_joint" type="continuous">' + tail
    arm = aik_pin.load_arm(xml, "tool0", task)
    assert (arm.nq, arm.nv) == (7, 6)
    return arm, np.array([1.0, 0.0, -1.2, 1.5, -1.8, -1.57, 0.3])


def _chain(name: str, specs: list[JointSpec], task: str) -> aik_pin.Arm:
    return aik_pin.load_arm(serial_chain_urdf(name, specs, (0.25, 0.0, 0.05)), "ee", task)


def _prismatic(task: str) -> tuple[aik_pin.Arm, np.ndarray]:
    specs = [
        JointSpec("revolute", (0, 0, 1), (0, 0, 0.1)),
        JointSpec("prismatic", (1, 0, 0), (0.2, 0, 0), lower=-0.5, upper=0.5),
        JointSpec("revolute", (0, 1, 0), (0.1, 0, 0.2)),
        JointSpec("prismatic", (0, 0, 1), (0.3, 0, 0), lower=-0.5, upper=0.5),
        JointSpec("revolute", (1, 0, 0), (0.2, 0.05, 0)),
    ]
    return _chain("prismatic5", specs, task), np.array([0.3, 0.1, -0.4, 0.05, 0.6])


def _continuous_square(task: str) -> tuple[aik_pin.Arm, np.ndarray]:
    """Three joints for three rows, the first continuous: nq 4, nv 3, no posture term."""
    specs = [
        JointSpec("continuous", (0, 0, 1), (0, 0, 0.1)),
        JointSpec("revolute", (0, 1, 0), (0, 0, 0.3)),
        JointSpec("revolute", (0, 1, 0), (0.35, 0, 0)),
    ]
    theta = 0.4
    return _chain("continuous3", specs, task), np.array(
        [math.cos(theta), math.sin(theta), -0.6, 1.1]
    )


def _planar(kinds: tuple[str, ...], task: str) -> tuple[aik_pin.Arm, np.ndarray]:
    """A planar chain about z; prismatic joints slide along the previous link (x)."""
    specs, q = [], []
    for i, kind in enumerate(kinds):
        axis = (1, 0, 0) if kind == "prismatic" else (0, 0, 1)
        specs.append(JointSpec(kind, axis, (0.3 * (i > 0), 0, 0), lower=-0.5, upper=0.5))
        if kind == "continuous":
            q += [math.cos(0.3 + i), math.sin(0.3 + i)]
        else:
            q.append(0.1 if kind == "prismatic" else 0.3 + 0.2 * i)
    return _chain("planar_" + "_".join(kinds), specs, task), np.array(q)


CASES: dict[str, Callable[[], tuple[aik_pin.Arm, np.ndarray]]] = {
    "ur5-continuous-position": lambda: _ur5_continuous("position"),
    "ur5-continuous-planar-position": lambda: _ur5_continuous("planar-position"),
    "prismatic-position": lambda: _prismatic("position"),
    "continuous-square-position": lambda: _continuous_square("position"),
    "planar-continuous-planar": lambda: _planar(("continuous", "revolute", "revolute"), "planar"),
    "planar-continuous-planar-position": lambda: _planar(
        ("continuous", "revolute", "revolute"), "planar-position"
    ),
    "planar-prismatic-planar": lambda: _planar(("revolute", "prismatic", "revolute"), "planar"),
    "planar-prismatic-redundant": lambda: _planar(
        ("revolute", "prismatic", "revolute", "revolute"), "planar"
    ),
}
#: The cases the compiled path must refuse: none (a posture term on joints that are no
#: vector space reads pin.difference from a buffer Python fills).
REFUSED: set[str] = set()


def assert_close(reference: np.ndarray, fast: np.ndarray, scale: np.ndarray, what: str) -> None:
    gap = np.abs(np.asarray(reference) - np.asarray(fast))
    worst = float(np.max(gap / scale, initial=0.0))
    assert worst <= TOL, f"{what}: {worst:.3g} of its scale"


def _track_fields(result: Any, velocity_level: bool) -> dict[str, np.ndarray]:
    fields = {f: np.asarray(getattr(result, f)) for f in ("q", "qdot", "x", "xdot", "error")}
    fields["damping_factor"] = np.asarray(result.damping_factor)
    fields["qddot"] = np.asarray(result.qddot) * (result.dt if velocity_level else 1.0)
    for name, value in result.states.items():
        fields["state " + name] = np.asarray(value)
    return fields


@pytest.mark.parametrize("integrator", ["semi-implicit-euler", "rk4"])
@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("case", list(CASES))
def test_track_on_every_joint_kind(
    monkeypatch: pytest.MonkeyPatch, case: str, law: str, integrator: str
) -> None:
    arm, q0 = CASES[case]()
    trajectory = Wave(arm.task_pose(q0))

    def run() -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return aik_pin.track(
                arm, trajectory, LAWS[law](), q0=q0, duration=0.4, dt=DT, integrator=integrator
            )

    reference, fast = both_paths(monkeypatch, run)
    assert reference.success and fast.success, (reference.message, fast.message)
    velocity_level = LAWS[law]().order == 1
    a, b = _track_fields(reference, velocity_level), _track_fields(fast, velocity_level)
    for name in a:
        scale = np.maximum(1.0, np.max(np.abs(a[name]), axis=0))
        assert_close(a[name], b[name], scale, name)


@pytest.mark.parametrize("jitter", [False, True])
@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("case", list(CASES))
def test_tracker_on_every_joint_kind(
    monkeypatch: pytest.MonkeyPatch, case: str, law: str, jitter: bool
) -> None:
    arm, q0 = CASES[case]()
    trajectory = Wave(arm.task_pose(q0))
    taken: list[bool] = []

    def run() -> np.ndarray:
        tracker = aik_pin.Tracker(arm, trajectory, LAWS[law](), period=None if jitter else DT)
        rows = tick_rows(tracker, q0.copy(), DT, 300, jitter)
        assert tracker.loop is not None
        taken.append(tracker.loop.compiled is not None)
        reason = compiled.unsupported(tracker.loop)
        assert bool(reason) == (case in REFUSED), reason
        return rows

    reference, fast = both_paths(monkeypatch, run)
    assert taken == [False, case not in REFUSED]
    assert np.all(np.isfinite(reference))
    assert_close(reference, fast, tick_scale(reference, arm.nv), "tick")

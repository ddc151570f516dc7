"""Tests of when a ``Tracker`` compiles: it chooses and warms its path at ``reset()``; no
``step()`` compiles a kernel or switches path.

A tick that compiles takes 0.6 s warm and 16 s with a cold numba cache. Not timed (machines
are noisy): counted. After the reset, 20,001 ticks (past ``AUTO_EVALUATIONS``) make no call
that builds or compiles the compiled step (``ClosedLoop.use_compiled``/``take_compiled``,
``CompiledStep.__init__``/``entry``/``warm_tick``) and add no signature to any numba kernel.
``python -m aik_pin.bench.tick_latency`` measures the latency itself (docs/PERFORMANCE.md).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import aik_pin
from aik_pin import TIK
from aik_pin.model import robots
from aik_pin.sim import compiled
from aik_pin.sim.closed_loop import ClosedLoop
from aik_pin.sim.compiled import CompiledStep
from aik_pin.trajectories import Circle

Q5 = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.3])
TICKS = compiled.AUTO_EVALUATIONS + 1


def _ur5() -> tuple[aik_pin.Arm, Circle]:
    arm = robots.example("ur5", task="position")
    x0 = arm.task_pose(Q5)
    return arm, Circle(tuple(x0 - [0.05, 0, 0]), 0.05, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))


def _count(monkeypatch: pytest.MonkeyPatch) -> Counter[str]:
    """Count every call that builds, switches to or compiles the compiled step."""
    calls: Counter[str] = Counter()
    for owner, name in (
        (ClosedLoop, "use_compiled"),
        (ClosedLoop, "take_compiled"),
        (CompiledStep, "__init__"),
        (CompiledStep, "entry"),
        (CompiledStep, "warm_tick"),
    ):
        original = getattr(owner, name, None)
        if original is None:  # (a version without it)
            continue

        def counted(*args: Any, _f: Callable[..., Any] = original, _n: str = name) -> Any:
            calls[_n] += 1
            return _f(*args)

        monkeypatch.setattr(owner, name, counted)
    return calls


def _signatures() -> dict[str, int]:
    """The number of compiled signatures of every kernel loaded so far."""
    k = compiled.kernels()
    return {
        name: len(f.signatures)
        for name, f in vars(k).items()
        if hasattr(f, "signatures") and hasattr(f, "py_func")
    }


@pytest.mark.parametrize("switch", [None, "1", "0"])
def test_no_tick_compiles_or_switches_path(
    monkeypatch: pytest.MonkeyPatch, switch: str | None
) -> None:
    if switch is None:
        monkeypatch.delenv(compiled.SWITCH, raising=False)
    else:
        monkeypatch.setenv(compiled.SWITCH, switch)
    arm, circle = _ur5()
    tracker = aik_pin.Tracker(arm, circle, TIK.matched(20.0), period=1e-3)
    calls = _count(monkeypatch)
    tracker.reset(Q5)
    assert tracker.loop is not None
    path = tracker.loop.compiled
    assert (path is not None) == (switch != "0")  # unset: compiled, chosen at the reset
    if path is not None:
        assert path.tick_entry is not None  # warmed by the reset
    calls.clear()
    before = _signatures()
    q, v = Q5.copy(), np.zeros(6)
    strided = np.zeros((6, 2))
    for k in range(TICKS):
        if k % 1000 == 999:  # a strided view of the robot's state: no new signature either
            strided[:, 0] = q
            q = strided[:, 0]
        elif k % 1000 == 500 or k == 0:  # nor a read-only one
            q = q.copy()
            q.setflags(write=False)
        cmd = tracker.step(k * 1e-3, q, v)
        q, v = cmd.q_ref, cmd.qdot_ref
    assert tracker.loop.compiled is path
    assert not calls, dict(calls)
    assert _signatures() == before
    assert np.all(np.isfinite(q)) and np.linalg.norm(cmd.error) < 1e-3


def test_the_path_is_chosen_at_reset(monkeypatch: pytest.MonkeyPatch) -> None:
    """``compiled=`` overrides the variable; a reset chooses again; a loop the compiled
    path does not cover (the pose task) is readable whatever is asked."""
    arm, circle = _ur5()
    for switch, choice, expected in (
        ("0", True, "compiled"),
        ("1", False, "readable"),
        ("0", None, "readable"),
        ("auto", None, "compiled"),
    ):
        monkeypatch.setenv(compiled.SWITCH, switch)
        tracker = aik_pin.Tracker(arm, circle, TIK.matched(20.0), compiled=choice)
        tracker.reset(Q5)
        assert tracker.path == expected, (switch, choice)
    monkeypatch.setenv(compiled.SWITCH, "0")
    tracker.reset(Q5)
    assert tracker.path == "readable"
    with pytest.raises(aik_pin.InvalidInput, match="compiled"):
        aik_pin.Tracker(arm, circle, TIK.matched(20.0), compiled="yes")  # type: ignore[arg-type]


def test_track_keeps_its_choice_by_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """``track()`` still chooses by the run's length alone: a short run with the variable
    unset gives the readable path's numbers exactly, whatever the process loaded."""
    arm, circle = _ur5()
    compiled.kernels()  # loaded: the choice must not depend on it

    def run() -> Any:
        return aik_pin.track(arm, circle, TIK.matched(20.0), q0=Q5, duration=0.2, dt=1e-3)

    monkeypatch.setenv(compiled.SWITCH, "0")
    readable = run()
    monkeypatch.delenv(compiled.SWITCH)
    automatic = run()
    assert np.array_equal(readable.q, automatic.q)
    assert np.array_equal(readable.qddot, automatic.qddot)
    assert math.isclose(compiled.AUTO_EVALUATIONS, 20_000)

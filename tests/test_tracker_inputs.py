"""Tests of a ``Tracker`` on inputs a user or a robot can produce: typed errors, never a
traceback or a non-finite command.

- ``Tracker.rates`` with a time or states that are not numbers;
- a user trajectory whose ``sample`` returns ``None``, too few arrays, the wrong shapes or
  no numbers (``Tracker`` and ``track()``);
- a tick after a gap so long that the states' explicit Euler update or the command
  overflows (no ``period``: the horizon is the gap), on both paths.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, InvalidInput, NonFiniteCommand
from aik_pin.sim import compiled
from aik_pin.trajectories import preset

Q3 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
LAWS = {
    "tik": lambda: TIK(Kp=450.0, Kd=450.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=50.0),
}


class UserTrajectory:
    """A trajectory of the user's whose ``sample`` returns ``value(t)``."""

    dim = 3

    def __init__(self, value: Any):
        self.value = value

    def sample(self, t: np.ndarray) -> Any:
        return self.value(t)


def _good(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return preset("paper-three-link").sample(t)


BAD_SAMPLES = {
    "none": lambda t: None,
    "two-arrays": lambda t: _good(t)[:2],
    "transposed": lambda t: tuple(a.T for a in _good(t)),
    "one-row": lambda t: tuple(a[:1] for a in _good(t)) if t.size > 1 else (None, None, None),
    "strings": lambda t: ("x", "y", "z"),
    "nested-none": lambda t: (None, *_good(t)[1:]),
    "nan": lambda t: (np.full((t.size, 3), np.nan), *_good(t)[1:]),
}


@pytest.fixture(scope="module")
def arm(three_link: aik_pin.Arm) -> aik_pin.Arm:
    """The session three-link arm of conftest."""
    return three_link


def test_rates_with_a_time_that_is_not_a_number(arm: aik_pin.Arm) -> None:
    tracker = aik_pin.Tracker(arm, preset("paper-three-link"), LAWS["sosmik"]())
    tracker.reset(Q3)
    z = np.zeros_like(tracker.z)
    for t in ("x", None, math.nan, [0.0]):
        with pytest.raises(InvalidInput, match="t"):
            tracker.rates(t, Q3, np.zeros(3), z)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="states z"):
        tracker.rates(0.0, Q3, np.zeros(3), ["a"] * z.size)  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", list(BAD_SAMPLES))
def test_a_user_trajectory_with_bad_samples(arm: aik_pin.Arm, kind: str) -> None:
    trajectory = UserTrajectory(BAD_SAMPLES[kind])
    expected = "expected|shape|not finite"
    with pytest.raises(InvalidInput, match=expected):
        tracker = aik_pin.Tracker(arm, trajectory, LAWS["tik"](), period=1e-3)
        tracker.reset(Q3)
        tracker.step(0.0, Q3, np.zeros(3))
    with pytest.raises(InvalidInput, match=expected):
        aik_pin.track(arm, trajectory, LAWS["tik"](), q0=Q3, duration=0.01, dt=1e-3)


def test_a_trajectory_without_sample(arm: aik_pin.Arm) -> None:
    class NoSample:
        dim = 3

    tracker = aik_pin.Tracker(arm, NoSample(), LAWS["tik"]())  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="sample"):
        tracker.reset(Q3)


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("path", ["0", "1"])
def test_a_huge_gap_between_ticks_is_refused(
    monkeypatch: pytest.MonkeyPatch, arm: aik_pin.Arm, path: str, law: str
) -> None:
    """No period: the horizon is the gap, 1e300 s, and the states advance over it; the
    command would be ``qdot_ref = inf``, so the tick raises NonFiniteCommand."""
    monkeypatch.setenv(compiled.SWITCH, path)
    tracker = aik_pin.Tracker(arm, preset("paper-three-link"), LAWS[law]())
    tracker.reset(Q3)
    assert tracker.loop is not None and (tracker.loop.compiled is not None) == (path == "1")
    q, v = Q3.copy(), np.zeros(3)
    for k in range(3):
        cmd = tracker.step(k * 1e-3, q, v)
        q, v = cmd.q_ref, cmd.qdot_ref
    with pytest.raises(NonFiniteCommand, match="not finite"):
        tracker.step(1e300, q, v)
    tracker.reset(Q3)  # and the tracker is usable again
    cmd = tracker.step(0.0, Q3, np.zeros(3))
    assert all(np.all(np.isfinite(a)) for a in (cmd.qddot, cmd.qdot_ref, cmd.q_ref))


@pytest.mark.parametrize("path", ["0", "1"])
def test_ticks_with_huge_but_finite_gaps_stay_finite_or_are_refused(
    monkeypatch: pytest.MonkeyPatch, arm: aik_pin.Arm, path: str
) -> None:
    """Gaps from 1 s to 1e300 s: each tick returns a finite command or raises
    NonFiniteCommand."""
    monkeypatch.setenv(compiled.SWITCH, path)
    for gap in 10.0 ** np.arange(0, 301, 20):
        tracker = aik_pin.Tracker(arm, preset("paper-three-link"), LAWS["csosm-aik"]())
        tracker.reset(Q3)
        cmd = tracker.step(0.0, Q3, np.zeros(3))
        try:
            cmd = tracker.step(float(gap), cmd.q_ref, cmd.qdot_ref)
        except NonFiniteCommand:
            continue
        parts = (cmd.qddot, cmd.qdot_ref, cmd.q_ref, cmd.x, cmd.error)
        assert all(np.all(np.isfinite(a)) for a in parts), gap
        assert np.all(np.isfinite(tracker.z)), gap


def test_a_plant_run_whose_command_overflows_ends_as_diverged(arm: aik_pin.Arm) -> None:
    """Under a plant (drive()), a tick whose command is not finite ends the run with
    success = False and the samples up to it, not with an exception."""
    law = TIK(Kp=1e300, Kd=1e300)
    result = aik_pin.track(
        arm,
        preset("paper-three-link"),
        law,
        q0=Q3,
        duration=0.05,
        dt=1e-3,
        plant=aik_pin.KinematicPlant(),
    )
    assert not result.success and "diverged at t" in result.message, result.message
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.qddot))

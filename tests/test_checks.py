"""Tests of :mod:`aik_pin.checks` through the public entries: a gain, damping, configuration or
trajectory argument of the wrong type is an ``AikPinError`` that says what was expected."""

from __future__ import annotations

import pytest

import aik_pin
from aik_pin import TIK, DampedInverse, InvalidGain, InvalidInput
from aik_pin import trajectories as tr

BAD_INPUTS = [
    (InvalidGain, lambda: TIK(1, 1, posture_gain="x")),
    (InvalidGain, lambda: TIK(1, 1, posture_gain=None)),
    (InvalidInput, lambda: TIK(1, 1, inverse="none")),
    (InvalidInput, lambda: DampedInverse("a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: DampedInverse(0.05, None)),  # type: ignore[arg-type]
    (InvalidInput, lambda: aik_pin.model.robots.three_link().check_configuration("ab", "q0")),
    (InvalidInput, lambda: aik_pin.model.robots.three_link().check_configuration("123", "q0")),
    (InvalidInput, lambda: tr.Circle(center=(0, 0), radius="a", period=1.0)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Circle(center="ab", radius=1.0, period=1.0)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Circle(center=(0, 0), radius=1.0, period=None)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Circle(center=(0, 0), radius=1.0, period=1.0, phase="a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Sinusoid("a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Sinusoid(1.0, frequency=None)),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.Stacked(("a",))),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.PoseTrajectory("a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.PoseTrajectory(tr.preset("paper-anthropomorphic"), rotation0="a")),  # type: ignore[arg-type]
    (InvalidInput, lambda: tr.PoseTrajectory(tr.preset("paper-anthropomorphic"), axis="ab")),  # type: ignore[arg-type]
]


@pytest.mark.parametrize(("error", "build"), BAD_INPUTS)
def test_bad_input_types_raise_aik_pin_errors(error: type[Exception], build):  # noqa: ANN001
    with pytest.raises(error, match="expected"):
        build()

"""Regression tests of review findings: singular solves, frozen results, input types, ...

Each test failed before its fix. Second opinions: numpy's least squares and SVD null
spaces for the inverse, the planar task for the pose task, the nominal run for a run that
stops on a non-finite offset.
"""

from __future__ import annotations

import math

import numpy as np

import aik_pin
from aik_pin import SOSMIK, DampedInverse, TrackingResult
from aik_pin.controllers import base as controller_base

Q0_THREE = np.array([math.pi, -math.pi / 2, -math.pi / 2])


# ----------------------------------------------------------------------- 8. docstrings
def test_docstrings_match_the_code():
    assert "manipulability" not in (DampedInverse.__doc__ or "")
    assert "singular value" in (DampedInverse.__doc__ or "")
    assert "D_n = 2 sqrt(K_n)" in (controller_base.__doc__ or "")
    sosmik_doc = SOSMIK.__doc__ or ""
    assert "``Kp / Kd`` is [1/s]" in sosmik_doc and "``Ki / Kd`` is [1/s^2]" in sosmik_doc
    assert "command of step k - 1" in (TrackingResult.__doc__ or "")
    package_doc = aik_pin.__doc__ or ""
    for module in (
        "controllers.analysis",
        "controllers.tuning",
        "viewer",
        "report",
        "plotting",
        "model.urdf_check",
        "sim.closed_loop",
        "sim.integrators",
        "sim.tracker",
    ):
        assert f":mod:`aik_pin.{module}`" in package_doc, module


def test_loops_share_their_validators():
    from aik_pin import trajectories
    from aik_pin.sim import simulate

    assert simulate.positive_number is trajectories.positive_number
    assert not hasattr(simulate, "_positive") and not hasattr(trajectories, "_positive")

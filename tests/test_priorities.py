"""Strict priorities of the multi-task step, on the cases of ``examples/priorities.py``: the
tool's pose on a fixed UR5 leaves nothing to a lower task; on the planar-base UR5 a small
elbow rise is met and a large one conflicts without touching the tool (the run without the
elbow task is the second opinion); per step the tool rows are met to rounding on either
integrator (each step re-solved on its own by ``aik_pin.solve``).

Bounds are the measured values (``python examples/priorities.py``) with a margin.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import aik_pin

ROOT = Path(__file__).resolve().parents[1]
_SPEC = importlib.util.spec_from_file_location("priorities", ROOT / "examples" / "priorities.py")
assert _SPEC is not None and _SPEC.loader is not None
priorities = importlib.util.module_from_spec(_SPEC)
sys.modules["priorities"] = priorities  # the dataclass of the module looks itself up
_SPEC.loader.exec_module(priorities)


def _planar() -> tuple[aik_pin.Arm, np.ndarray]:
    return aik_pin.robots.example("ur5", root="planar"), priorities.Q0.copy()


def test_fixed_ur5_pose_task_leaves_nothing_to_the_elbow() -> None:
    arm, q0 = aik_pin.robots.example("ur5"), priorities.Q0[4:].copy()
    kw = {"integrator": "semi-implicit-euler", "dt": 1e-3, "duration": 0.3}
    both = priorities.run(arm, q0, 0.02, **kw)
    alone = priorities.run(arm, q0, 0.02, elbow=False, **kw)
    assert both.success and alone.success
    # equal to rounding: with the elbow task the pose level takes the SVD route, without it
    # the one-Cholesky route (the closing level before the posture)
    np.testing.assert_allclose(both.q, alone.q, rtol=1e-12, atol=1e-15)
    elbow = both.task("elbow")
    assert abs(elbow.x[-1, 0] - elbow.x[0, 0]) < 1e-12  # [m]: the elbow did not move
    assert abs(elbow.error[-1, 0] - 0.02) < 1e-12


def test_per_step_tool_rows_are_exact_at_the_conflict_and_the_elbow_level_damps() -> None:
    """Semi-implicit Euler, 30 cm rise, the first 0.3 s (the conflict starts at ~0.1 s)."""
    arm, q0 = _planar()
    result = priorities.run(arm, q0, 0.30, integrator="semi-implicit-euler", dt=1e-3, duration=0.3)
    assert result.success
    assert priorities.step_residual(arm, q0, result, 0.30) < 1e-11  # measured 4e-14
    assert 0.03 < float(np.max(result.damping_factor)) <= 0.05 + 1e-12  # measured 0.042
    # the elbow level's projected Jacobian loses rank: the elbow joint reaches several rad/s
    assert float(np.max(np.abs(result.qdot[:, priorities.ELBOW_V]))) > 3.0  # measured ~8


@pytest.mark.slow
def test_rk4_small_rise_is_met_with_the_tool_held() -> None:
    arm, q0 = _planar()
    result = priorities.run(arm, q0, 0.02)
    elbow, tool = result.task("elbow"), result.task("tool")
    assert abs(elbow.error[-1, 0]) < 1e-6  # [m], measured 9.8e-8
    assert abs(elbow.x[-1, 0] - elbow.x[0, 0] - 0.02) < 1e-6
    assert float(np.max(np.abs(tool.error))) < 1e-11  # measured 3e-13
    assert float(np.max(result.damping_factor)) == 0.0


@pytest.mark.slow
def test_rk4_large_rise_conflicts_and_the_tool_is_that_of_the_run_without_elbow_task() -> None:
    arm, q0 = _planar()
    both = priorities.run(arm, q0, 0.30)
    alone = priorities.run(arm, q0, 0.30, elbow=False)
    elbow = both.task("elbow")
    raised = float(elbow.x[-1, 0] - elbow.x[0, 0])
    assert 0.02 < raised < 0.04  # [m], measured 28.9 mm of the 300 asked
    gap = float(np.max(np.abs(both.task("tool").error - alone.task("tool").error)))
    assert gap < 5e-9  # measured 4.8e-10
    assert float(np.max(both.damping_factor)) > 0.04
    assert float(np.max(np.abs(both.qdot[:, priorities.ELBOW_V]))) > 5.0  # measured 10.2


@pytest.mark.slow
def test_semi_implicit_euler_runs_part_at_order_dt_but_each_step_is_exact() -> None:
    arm, q0 = _planar()
    kw = {"integrator": "semi-implicit-euler"}
    both = priorities.run(arm, q0, 0.30, **kw)
    alone = priorities.run(arm, q0, 0.30, elbow=False, **kw)
    gap = float(np.max(np.abs(both.task("tool").error - alone.task("tool").error)))
    assert 3e-5 < gap < 1e-3  # measured 2.9e-4: O(dt), far above RK4's 5e-10
    assert priorities.step_residual(arm, q0, both, 0.30) < 1e-11  # measured 4e-14

"""Tests of ``Tracker`` commands over random chains (hypothesis), every law, both paths.

Chains: :func:`aik_pin.model.urdfgen.random_chain_urdf` (revolute, prismatic, continuous,
with fixed joints), and planar chains in a random tilted plane (all axes parallel,
prismatic axes in the plane), whose position Jacobian has rank 2 everywhere and picks up
rounding in all three rows, where the trace bound alone would skip the damping. On every
tick of a short loop the command (``qddot``, ``qdot_ref``, ``q_ref``) and the law's states
are finite, and the tick is damped whenever ``J`` at the measured ``q`` has ``sigma_min``
below the damping threshold. Second opinion: numpy's SVD of ``Arm.jacobian``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from chain_helpers import JOINT_TYPES, random_chain, random_configuration
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK
from aik_pin.model.urdfgen import JointSpec, serial_chain_urdf
from aik_pin.sim import compiled
from aik_pin.trajectories import Circle

SETTINGS = settings(
    max_examples=15,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
TICKS = 25
LAWS = {
    "tik": lambda: TIK(Kp=450.0, Kd=450.0),
    "sosmik": lambda: SOSMIK(Kp=450.0, Kd=250.0, Ki=300.0, K1=150.0, Kr=600.0),
    "csosm-aik": lambda: CSOSMAIK(Kp=450.0, Kd=200.0, Ki=400.0, K1=150.0),
    "clik": lambda: CLIK(K=50.0),
}


def tilted_planar_chain(seed: int, n: int, kinds: list[str]) -> aik_pin.Arm:
    """``n`` joints moving in the plane normal to a random unit axis ``a``: revolute and
    continuous joints about ``a``, prismatic ones along a random direction in the plane,
    every origin in the plane."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)

    def in_plane(length: float) -> tuple[float, float, float]:
        d = rng.normal(size=3)
        d -= (d @ a) * a
        x, y, z = length * d / np.linalg.norm(d)
        return (float(x), float(y), float(z))

    specs = []
    for i in range(n):
        kind = kinds[i % len(kinds)]
        axis = in_plane(1.0) if kind == "prismatic" else tuple(a)
        bound = 0.5 if kind == "prismatic" else math.pi
        specs.append(JointSpec(kind, axis, in_plane(0.2 * (i > 0)), lower=-bound, upper=bound))
    xml = serial_chain_urdf(f"tilted_{seed}_{n}", specs, in_plane(0.15))
    return aik_pin.load_arm(xml, "ee", "position")


def check_ticks(arm: aik_pin.Arm, q0: np.ndarray, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every law on both paths from ``q0``, along a 2 cm circle from the start pose."""
    x0 = arm.task_pose(q0)
    circle = Circle(tuple(x0 - [0.02, 0, 0]), 0.02, 2.0, u=(1.0, 0, 0), v=(0, 1.0, 0))
    for path in ("0", "1"):
        monkeypatch.setenv(compiled.SWITCH, path)
        for name, make in LAWS.items():
            law = make()
            threshold = law.inverse.threshold
            tracker = aik_pin.Tracker(arm, circle, law, period=1e-3)
            q, v = q0.copy(), np.zeros(arm.nv)
            tracker.reset(q, v)
            for k in range(TICKS):
                cmd = tracker.step(k * 1e-3, q, v)
                where = f"{name}, path {path}, tick {k}"
                for part in (cmd.qddot, cmd.qdot_ref, cmd.q_ref, tracker.z):
                    assert np.all(np.isfinite(part)), where
                jac = arm.jacobian(q)
                s = np.linalg.svd(jac, compute_uv=False)
                sigma_min = 0.0 if jac.shape[0] > jac.shape[1] else float(s[-1])
                if sigma_min < threshold * (1.0 - 1e-6):
                    assert cmd.damping_factor > 0.0, f"{where}: sigma_min {sigma_min:.3g}"
                q, v = cmd.q_ref, cmd.qdot_ref


@SETTINGS
@given(st.integers(0, 10**6), st.integers(2, 7), JOINT_TYPES, st.booleans())
def test_random_chains_give_finite_damped_commands(
    monkeypatch: pytest.MonkeyPatch, seed: int, n: int, types: list[str], fixed: bool
) -> None:
    _, arm = random_chain(seed, n, types, fixed)
    q0, _ = random_configuration(arm, np.random.default_rng(seed))
    check_ticks(arm, q0, monkeypatch)


@SETTINGS
@given(st.integers(0, 10**6), st.integers(3, 7), JOINT_TYPES)
def test_tilted_planar_chains_are_always_damped(
    monkeypatch: pytest.MonkeyPatch, seed: int, n: int, types: list[str]
) -> None:
    arm = tilted_planar_chain(seed, n, types)
    q0, _ = random_configuration(arm, np.random.default_rng(seed))
    q0[:] = q0 * 1e-12 if arm.nq == arm.nv else q0  # near straight, where it is rank 1
    check_ticks(arm, q0, monkeypatch)


@SETTINGS
@given(st.integers(0, 10**6), st.integers(2, 7), JOINT_TYPES, st.booleans(), st.data())
def test_random_chains_with_a_mimic_joint_are_refused_naming_it(
    seed: int, n: int, types: list[str], fixed: bool, data: st.DataObject
) -> None:
    """A ``<mimic>`` on a moving joint of a random chain: aik_pin moves each joint on its
    own, so such a URDF is refused, naming the joint and the one it follows (never a run
    in which the mimic silently does not hold)."""
    import xml.etree.ElementTree as ET

    xml, arm = random_chain(seed, n, types, fixed)
    root = ET.fromstring(xml)
    moving = [j for j in root.iter("joint") if j.get("type") != "fixed"]
    i = data.draw(st.integers(1, len(moving) - 1))
    follower, leader = moving[i], moving[data.draw(st.integers(0, i - 1))]
    ET.SubElement(follower, "mimic", joint=str(leader.get("name")), multiplier="1.0")
    with pytest.raises(aik_pin.InvalidURDF, match=str(follower.get("name"))) as caught:
        aik_pin.load_arm(ET.tostring(root, encoding="unicode"), arm.frame, "position")
    assert str(leader.get("name")) in str(caught.value)

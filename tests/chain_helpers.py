"""Random serial chains for the property tests: the joint types hypothesis draws, the arm
of a seed, and a configuration inside its limits."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

import aik_pin
from aik_pin.model.urdfgen import random_chain_urdf

#: Hypothesis settings of the property tests on random chains.
CHAIN_SETTINGS = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
#: The moving joint types of a chain: one to three of revolute, prismatic, continuous.
JOINT_TYPES = st.lists(
    st.sampled_from(["revolute", "prismatic", "continuous"]), min_size=1, max_size=3, unique=True
)


def random_chain(seed: int, n: int, types: list[str], fixed: bool) -> tuple[str, aik_pin.Arm]:
    """The URDF of :func:`random_chain_urdf` and its arm, frame ``ee``, position task."""
    xml = random_chain_urdf(seed, n, joint_types=types, include_fixed=fixed)
    return xml, aik_pin.load_arm(xml, "ee", "position")


def random_configuration(
    arm: aik_pin.Arm, rng: np.random.Generator
) -> tuple[np.ndarray, dict[str, float]]:
    """A configuration ``q`` (shape (nq,)) and the same one by joint name for yourdfpy."""
    q, by_name = np.zeros(arm.nq), {}
    for jid in range(1, arm.model.njoints):
        joint, name = arm.model.joints[jid], arm.model.names[jid]
        if joint.nq == 2:  # continuous: (cos, sin), beyond +-pi on purpose
            theta = rng.uniform(-2 * math.pi, 2 * math.pi)
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(theta), math.sin(theta))
        else:
            lo, hi = (
                arm.model.lowerPositionLimit[joint.idx_q],
                arm.model.upperPositionLimit[joint.idx_q],
            )
            if hi - lo > 1e300:  # declared without limits: beyond +-pi on purpose
                lo, hi = -2 * math.pi, 2 * math.pi
            theta = rng.uniform(lo, hi)
            q[joint.idx_q] = theta
        by_name[name] = theta
    return q, by_name

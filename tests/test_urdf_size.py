"""Tests of large URDFs (:mod:`aik_pin.model.urdf_check`): the structural check is linear, and
what Pinocchio would take minutes to parse is refused at once with the count."""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET

import pytest

import aik_pin
from aik_pin.errors import InvalidURDF
from aik_pin.model.urdf_check import MAX_ELEMENTS, check_tree


def fixed_links_urdf(count: int) -> str:
    """One revolute joint, then ``count`` fixed links hanging from its child."""
    parts = [
        '<robot name="many"><link name="base"/><link name="l1"/>',
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
    ]
    parts += [
        f'<link name="f{i}"/><joint name="fj{i}" type="fixed"><parent link="l1"/>'
        f'<child link="f{i}"/><origin xyz="0.1 0 0"/></joint>'
        for i in range(count)
    ]
    return "".join(parts) + "</robot>"


def _best_time(root: ET.Element, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        check_tree(root)
        best = min(best, time.perf_counter() - start)
    return best


def test_check_tree_is_linear_in_the_number_of_links() -> None:
    """4x the links takes about 4x the time (measured 4.2x; quadratic would be 16x)."""
    small, large = ET.fromstring(fixed_links_urdf(4_000)), ET.fromstring(fixed_links_urdf(16_000))
    ratio = _best_time(large) / _best_time(small)
    assert ratio < 8.0, f"check_tree took {ratio:.1f}x longer for 4x the links"


def test_a_huge_urdf_is_refused_at_once_with_the_count() -> None:
    start = time.perf_counter()
    with pytest.raises(InvalidURDF, match=r"at most 20000 links and joints, got 120003"):
        aik_pin.load_arm(fixed_links_urdf(60_000), "l1")
    assert time.perf_counter() - start < 30.0  # measured 1.5 s; Pinocchio alone needs minutes


def test_a_large_urdf_under_the_cap_loads() -> None:
    count = 2_000
    assert 2 * count + 2 < MAX_ELEMENTS
    arm = aik_pin.load_arm(fixed_links_urdf(count), "l1")
    assert arm.nv == 1

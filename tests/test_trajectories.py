"""Tests of :mod:`aik_pin.trajectories`: derivatives, circles, the paper's presets.

Second opinions: central finite differences of the samples, and the paper's equations (43),
(44), (49), (51), entry by entry. With step ``H = 1e-5`` s the truncation ``~H^2 |x'''| / 6``
is below 1e-8 for every trajectory here (the fastest is pi rad/s on a 0.25 m circle),
rounding ``~eps |x| / H`` below 1e-9; the bound ``FD_ATOL`` keeps an order of margin.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from aik_pin import InvalidInput, UnknownName
from aik_pin import trajectories as tr

H = 1e-5  # [s]
FD_ATOL = 1e-7
T = np.linspace(0.0, 4.0, 41)


def _orthonormal_pair(seed: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return tuple(q[:, 0].tolist()), tuple(q[:, 1].tolist())


def _cases() -> dict[str, tr.Trajectory]:
    u, v = _orthonormal_pair(5)
    circle3 = tr.Circle(center=(0.1, -0.2, 0.3), radius=0.07, period=1.7, u=u, v=v, phase=0.4)
    return {
        "paper-three-link": tr.preset("paper-three-link"),
        "paper-anthropomorphic": tr.preset("paper-anthropomorphic"),
        "paper-two-link": tr.preset("paper-two-link"),
        "circle-3d": circle3,
        "sinusoid": tr.Sinusoid(amplitude=0.3, frequency=0.7, offset=-0.1, phase=1.1),
        "stacked": tr.Stacked((circle3, tr.Sinusoid(amplitude=2.0, frequency=0.2))),
        "pose": tr.PoseTrajectory(
            position=circle3,
            rotation0=tuple(map(tuple, pin.exp3(np.array([0.3, -0.5, 0.9])))),
            axis=(1.0, 2.0, -0.5),
            angle=tr.Sinusoid(amplitude=0.8, frequency=0.4, phase=0.2),
        ),
    }


CASES = _cases()


def _fd(traj: tr.Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of the pose (world angular velocity for orientation rows) and of
    the velocity."""
    xp, vp, _ = traj.sample(t + H)
    xm, vm, _ = traj.sample(t - H)
    vel = (xp - xm) / (2 * H)
    if isinstance(traj, tr.PoseTrajectory):
        vel[:, 3:] = [
            pin.log3(pin.exp3(a) @ pin.exp3(b).T) / (2 * H)
            for a, b in zip(xp[:, 3:], xm[:, 3:], strict=True)
        ]
    return vel, (vp - vm) / (2 * H)


@pytest.mark.parametrize("name", sorted(CASES))
def test_derivatives_match_finite_differences(name: str):
    traj = CASES[name]
    x, xd, xdd = traj.sample(T)
    assert x.shape == xd.shape == xdd.shape == (T.size, traj.dim)
    vel, acc = _fd(traj, T)
    np.testing.assert_allclose(xd, vel, atol=FD_ATOL, rtol=0)
    np.testing.assert_allclose(xdd, acc, atol=FD_ATOL, rtol=0)


def test_evaluate_is_one_sample():
    traj = CASES["stacked"]
    for a, b in zip(tr.evaluate(traj, 1.3), traj.sample(np.array([1.3])), strict=True):
        np.testing.assert_array_equal(a, b[0])


def test_circle_3d_is_a_circle_in_its_plane():
    traj = CASES["circle-3d"]
    x, _, _ = traj.sample(np.linspace(0, 2, 200))
    c, u, v = np.array(traj.center), np.array(traj.u), np.array(traj.v)
    normal = np.cross(u, v)
    np.testing.assert_allclose(np.linalg.norm(x - c, axis=1), 0.07, atol=1e-12)
    np.testing.assert_allclose((x - c) @ normal, 0.0, atol=1e-12)
    # phase 0.4 at t = 0
    np.testing.assert_allclose(x[0], c + 0.07 * (math.cos(0.4) * u + math.sin(0.4) * v))


@pytest.mark.parametrize(
    ("u", "v"),
    [
        ((1.0, 0.0, 0.0), (0.5, 0.5, 0.0)),  # v not unit
        ((1.0, 0.0, 0.0), (1.0, 0.0, 0.0)),  # parallel
        ((0.6, 0.8, 0.0), (0.8, 0.6, 0.0)),  # unit, not orthogonal
        ((2.0, 0.0), (0.0, 1.0)),  # u not unit, 2-D
        ((1.0, 0.0), (0.0, 1.0, 0.0)),  # wrong size
    ],
)
def test_circle_rejects_non_orthonormal_axes(u, v):
    centre = (0.0,) * len(u)
    with pytest.raises(InvalidInput):
        tr.Circle(center=centre, radius=1.0, period=1.0, u=u, v=v)


@pytest.mark.parametrize("kwargs", [{"radius": 0.0}, {"radius": -1.0}, {"period": 0.0}])
def test_circle_rejects_bad_radius_and_period(kwargs):
    args = {"center": (0.0, 0.0), "radius": 1.0, "period": 1.0, **kwargs}
    with pytest.raises(InvalidInput):
        tr.Circle(**args)


def test_unknown_preset():
    with pytest.raises(UnknownName, match="paper-three-link"):
        tr.preset("paper-four-link")


# ----------------------------------------------------------------------- the paper's equations
def test_paper_three_link_is_eqs_43_44():
    t = np.linspace(0.0, 4.0, 81)
    x, xd, xdd = tr.preset("paper-three-link").sample(t)
    pi = math.pi
    np.testing.assert_allclose(x[:, 0], 0.25 * (1 - np.cos(pi * t)), atol=1e-14)
    np.testing.assert_allclose(x[:, 1], 0.25 * (2 + np.sin(pi * t)), atol=1e-14)
    np.testing.assert_allclose(x[:, 2], np.sin(pi * t / 24), atol=1e-14)
    np.testing.assert_allclose(xd[:, 0], 0.25 * pi * np.sin(pi * t), atol=1e-13)
    np.testing.assert_allclose(xd[:, 1], 0.25 * pi * np.cos(pi * t), atol=1e-13)
    np.testing.assert_allclose(xd[:, 2], pi / 24 * np.cos(pi * t / 24), atol=1e-13)
    np.testing.assert_allclose(xdd[:, 0], 0.25 * pi**2 * np.cos(pi * t), atol=1e-12)
    np.testing.assert_allclose(xdd[:, 1], -0.25 * pi**2 * np.sin(pi * t), atol=1e-12)
    np.testing.assert_allclose(xdd[:, 2], -((pi / 24) ** 2) * np.sin(pi * t / 24), atol=1e-13)
    np.testing.assert_allclose(x[0], [0.0, 0.5, 0.0], atol=1e-15)


def test_paper_anthropomorphic_is_eq49():
    t = np.linspace(0.0, 16.0, 161)
    x, _, _ = tr.preset("paper-anthropomorphic").sample(t)
    r23, r2 = math.sqrt(2 / 3), math.sqrt(2)
    s, c = np.sin(np.pi * t / 4), np.cos(np.pi * t / 4)
    np.testing.assert_allclose(x[:, 0], 0.25 * r23 * s + 6.2621, atol=1e-13)
    np.testing.assert_allclose(x[:, 1], -0.125 * (r23 * s + r2 * c) + 3.8342, atol=1e-13)
    np.testing.assert_allclose(x[:, 2], -0.125 * (r23 * s - r2 * c) + 4.2041, atol=1e-13)


def test_paper_two_link_is_eq51():
    t = np.linspace(0.0, 20.0, 201)
    x, _, _ = tr.preset("paper-two-link").sample(t)
    np.testing.assert_allclose(x[:, 0], 1 + 0.6 * np.cos(np.pi * t / 5), atol=1e-14)
    np.testing.assert_allclose(x[:, 1], 1 + 0.6 * np.sin(np.pi * t / 5), atol=1e-14)


def test_pose_trajectory_orientation_is_exp_of_angle():
    traj = CASES["pose"]
    assert isinstance(traj, tr.PoseTrajectory)
    t = np.linspace(0.0, 3.0, 31)
    x, _, _ = traj.sample(t)
    axis = np.array(traj.axis)
    assert abs(np.linalg.norm(axis) - 1) < 1e-12
    angle = 0.8 * np.sin(2 * math.pi * 0.4 * t + 0.2)
    rot0 = np.asarray(traj.rotation0)
    for rvec, a in zip(x[:, 3:], angle, strict=True):
        np.testing.assert_allclose(pin.exp3(rvec), pin.exp3(axis * a) @ rot0, atol=1e-12)


# ----------------------------------------------------------------------- a circle's plane vectors
def test_a_3d_circle_needs_no_plane_vectors() -> None:
    circle = tr.Circle(center=(0.4, 0.1, 0.5), radius=0.1, period=2.0)
    assert circle.u == (1.0, 0.0, 0.0) and circle.v == (0.0, 1.0, 0.0)
    x, _, _ = circle.sample([0.0])
    assert x.tolist() == [[0.5, 0.1, 0.5]]
    assert tr.Circle(center=(1.0, 1.0), radius=0.6, period=10.0).u == (1.0, 0.0)


def test_a_circle_blames_the_vector_the_user_passed() -> None:
    with pytest.raises(InvalidInput, match=r"circle v of 3 coordinates like its center"):
        tr.Circle(center=(0.4, 0.1, 0.5), radius=0.1, period=2.0, u=(1, 0, 0), v=(0, 1))

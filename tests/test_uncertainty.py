"""Tests of :mod:`aik_pin.uncertainty`: model edits, rates, schedules, the paper's experiments
through ``track()``, and bad input.

Second opinions: closed forms for the edited models (eq. 42), finite differences for the
rates, the nominal model at shifted joints for joint offsets.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK, InvalidExperiment, InvalidInput, UnknownName
from aik_pin.errors import AikPinError
from aik_pin.model.arm import Arm
from aik_pin.model.robots import load_arm, three_link
from aik_pin.model.urdfgen import random_chain_urdf
from aik_pin.trajectories import Circle, preset
from aik_pin.uncertainty import (
    JacobianOffset,
    JointOffsets,
    LinkLengths,
    LinkScale,
    RandomPlacements,
    SinusoidLinks,
    from_table,
    link_lengths,
    paper_eq45,
    paper_eq50,
)

RNG_SEED = 20240611
Q0_THREE = [math.pi, -math.pi / 2, -math.pi / 2]
Q0_ANTHRO = [math.pi / 6] * 3
UR5_Q0 = [0.3, -1.2, 1.6, -1.9, -1.4, 0.2]


@pytest.fixture(scope="session")
def three(three_link: Arm) -> Arm:
    """The session arms of conftest, by shorter names."""
    return three_link


@pytest.fixture(scope="session")
def two(two_link: Arm) -> Arm:
    return two_link


@pytest.fixture(scope="session")
def anthro(anthropomorphic: Arm) -> Arm:
    return anthropomorphic


@pytest.fixture(scope="session")
def ur5(ur5_position: Arm) -> Arm:
    return ur5_position


def snapshot(model: pin.Model) -> list[np.ndarray]:
    """Every joint placement and frame placement, as homogeneous matrices."""
    joints = [np.array(p.homogeneous) for p in model.jointPlacements]
    frames = [np.array(f.placement.homogeneous) for f in model.frames]
    return joints + frames


def same_bits(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def planar_jacobian(q: np.ndarray, a: tuple[float, float, float]) -> np.ndarray:
    """Eq. (42), written out entry by entry."""
    a1, a2, a3 = a
    s1, s12, s123 = math.sin(q[0]), math.sin(q[0] + q[1]), math.sin(q[0] + q[1] + q[2])
    c1, c12, c123 = math.cos(q[0]), math.cos(q[0] + q[1]), math.cos(q[0] + q[1] + q[2])
    return np.array(
        [
            [-a1 * s1 - a2 * s12 - a3 * s123, -a2 * s12 - a3 * s123, -a3 * s123],
            [a1 * c1 + a2 * c12 + a3 * c123, a2 * c12 + a3 * c123, a3 * c123],
            [1.0, 1.0, 1.0],
        ]
    )


def random_q(n: int, count: int, seed: int = RNG_SEED) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-math.pi, math.pi, (count, n))


# ----------------------------------------------------------------------- 1. link lengths
@pytest.mark.parametrize(
    ("make", "lengths"),
    [
        (lambda: LinkLengths([0.75] * 3, at=0.2), (0.75, 0.75, 0.75)),
        (lambda: LinkScale(1.5, at=0.2), (0.75, 0.75, 0.75)),
        (lambda: LinkScale([1.2, 1.5, 0.8], at=0.2), (0.6, 0.75, 0.4)),
    ],
    ids=["lengths", "scale-scalar", "scale-per-link"],
)
def test_length_edits_give_eq42_and_leave_the_original(three: Arm, make, lengths) -> None:
    before = snapshot(three.model)
    arm = three.copy()
    nominal_copy = snapshot(arm.model)
    bound = make().bind(arm)
    bound.update(0.2)
    for q in random_q(3, 8):
        np.testing.assert_allclose(arm.jacobian(q), planar_jacobian(q, lengths), atol=1e-12)
    np.testing.assert_allclose(link_lengths(arm), lengths, rtol=1e-14)
    assert same_bits(snapshot(three.model), before)
    bound.update(0.2 - 1e-3)
    assert same_bits(snapshot(arm.model), nominal_copy)
    q = random_q(3, 1)[0]
    np.testing.assert_allclose(arm.jacobian(q), planar_jacobian(q, (0.5, 0.5, 0.5)), atol=1e-12)


# ----------------------------------------------------------------------- 2. Jacobian offsets
def eq45(q: np.ndarray) -> np.ndarray:
    s1, s12, s123 = np.sin(q[0]), np.sin(q[0] + q[1]), np.sin(q[0] + q[1] + q[2])
    c1, c12, c123 = np.cos(q[0]), np.cos(q[0] + q[1]), np.cos(q[0] + q[1] + q[2])
    return np.array(
        [
            [-0.25 * s1 - 0.3 * s12 - 0.27 * s123, -0.3 * s12 - 0.27 * s123, -0.27 * s123],
            [0.25 * c1 + 0.3 * c12 + 0.27 * c123, 0.3 * c12 + 0.27 * c123, 0.27 * c123],
            [0.85, 0.95, 0.87],
        ]
    )


def eq50(q: np.ndarray) -> np.ndarray:
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s2, c2 = np.sin(q[1]), np.cos(q[1])
    s23, c23 = np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
    return np.array(
        [
            [-s1 * (2.75 * c2 + 1.5 * c23), -c1 * (2.75 * s2 + 1.5 * s23), -1.5 * c1 * s23],
            [c1 * (2.75 * c2 + 1.5 * c23), -s1 * (2.75 * s2 + 1.5 * s23), -1.5 * s1 * s23],
            [0.0, 2.75 * c2 + 1.5 * c23, 1.5 * c23],
        ]
    )


def fd_rate(fn, q: np.ndarray, v: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """``d/dt Delta J(q + v t) v`` at t = 0 by central differences."""
    return (fn(q + h * v) - fn(q - h * v)) / (2 * h) @ v


@pytest.mark.parametrize(("builtin", "formula"), [(paper_eq45, eq45), (paper_eq50, eq50)])
def test_builtin_offsets_match_the_paper_and_their_rate(builtin, formula) -> None:
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(10):
        q, v = rng.uniform(-math.pi, math.pi, 3), rng.uniform(-3, 3, 3)
        dj, rate = builtin(q, v)
        np.testing.assert_allclose(dj, formula(q), atol=1e-14)
        np.testing.assert_allclose(rate, fd_rate(formula, q, v), atol=1e-7)


def user_offset(q: np.ndarray) -> np.ndarray:
    return np.array(
        [
            [0.1 * math.sin(q[0]) * q[1], 0.2, 0.0],
            [0.0, 0.3 * math.cos(q[1] + q[2]), 0.05 * q[0] ** 2],
            [math.exp(0.1 * q[2]), 0.0, 0.0],
        ]
    )


USER_EXPR = (
    "[[0.1*sin(q[0])*q[1], 0.2, 0], [0, 0.3*cos(q[1] + q[2]), 0.05*q[0]**2], [exp(0.1*q[2]), 0, 0]]"
)


@pytest.mark.parametrize(
    "spec",
    [
        JacobianOffset(function=user_offset, scale=2.0, at=1.0),
        JacobianOffset(expr=USER_EXPR, scale=2.0, at=1.0),
    ],
    ids=["callable", "expr"],
)
def test_user_offsets_get_a_matching_rate(three: Arm, spec: JacobianOffset) -> None:
    bound = spec.bind(three.copy())
    rng = np.random.default_rng(RNG_SEED)
    jac, drift = rng.normal(size=(3, 3)), rng.normal(size=3)
    for _ in range(5):
        q, v = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        bound.update(1.0)
        j_out, d_out = bound.jacobian(q, v, jac, drift)
        np.testing.assert_allclose(j_out, jac + 2.0 * user_offset(q), atol=1e-14)
        np.testing.assert_allclose(d_out - drift, 2.0 * fd_rate(user_offset, q, v), atol=1e-7)
        bound.update(1.0 - 1e-3)
        j_off, d_off = bound.jacobian(q, v, jac, drift)
        assert j_off is jac and d_off is drift


@pytest.mark.parametrize(
    ("expr", "words"),
    [
        ("__import__('os').system('true')", "__import__"),
        ("q.__class__", "Attribute"),
        ("[[().__class__]]", "Attribute"),
        ("[[open('x')]]", "open"),
        ("[[foo]]", "foo"),
        ("[[q[0] for _ in q]]", "ListComp"),
        ("[[sin(x=1)]]", "keyword"),
        ("[['a' * 9]]", "numbers"),
        ("[[q[0:2]]]", "q[i]"),
        ("[[lambda: 0]]", "Lambda"),
        ("[[9**9**9]]", "failed"),
        ("[[1, 2", "not valid"),
    ],
)
def test_expr_refuses_unsafe_input(three: Arm, expr: str, words: str) -> None:
    with pytest.raises(InvalidInput, match=words.replace("[", r"\[").replace("]", r"\]")):
        JacobianOffset(expr=expr).bind(three.copy())


# ----------------------------------------------------------------------- 3. schedules
def measured_planar_lengths(arm: Arm, q: np.ndarray) -> np.ndarray:
    """Distances joint -> joint -> end effector from forward kinematics."""
    pin.forwardKinematics(arm.model, arm.data, q)
    points = [np.array(arm.data.oMi[j].translation) for j in range(1, arm.model.njoints)]
    points.append(arm.placement(q).translation)
    return np.linalg.norm(np.diff(points, axis=0), axis=1)


@pytest.mark.parametrize(
    "spec",
    [
        LinkLengths([0.75] * 3, at=0.2),
        LinkScale([0.9, 1.1, 1.3], at=0.2),
        JointOffsets([0.1, -0.2, 0.3], at=0.2),
        RandomPlacements(std_translation=0.02, std_rotation=0.05, seed=1, at=0.2),
    ],
    ids=["lengths", "scale", "offsets", "random"],
)
def test_step_kinds_switch_at_their_time(three: Arm, spec) -> None:
    arm = three.copy()
    nominal = snapshot(arm.model)
    bound = spec.bind(arm)
    dt = 1e-3
    bound.update(0.2 - dt)
    assert same_bits(snapshot(arm.model), nominal)
    bound.update(0.2)
    switched = snapshot(arm.model)
    assert not same_bits(switched, nominal)
    bound.update(0.2 + dt)
    assert same_bits(snapshot(arm.model), switched)
    bound.update(0.2 - dt)
    assert same_bits(snapshot(arm.model), nominal)


def test_jacobian_offset_switches_at_its_time(three: Arm) -> None:
    bound = JacobianOffset(builtin="paper-eq45", at=2.0).bind(three.copy())
    q, v = np.array(Q0_THREE), np.array([0.3, -0.2, 0.5])
    jac, drift = three.jacobian_and_drift(q, v)
    dt = 1e-3
    for t, on in ((2.0 - dt, False), (2.0, True), (2.0 + dt, True)):
        bound.update(t)
        j_out, d_out = bound.jacobian(q, v, jac, drift)
        if on:
            np.testing.assert_allclose(j_out, jac + eq45(q), atol=1e-14)
            np.testing.assert_allclose(d_out, drift + fd_rate(eq45, q, v), atol=1e-8)
        else:
            assert j_out is jac and d_out is drift


def test_sinusoid_lengths_follow_their_formula(two: Arm) -> None:
    arm = two.copy()
    spec = SinusoidLinks(base=[1.2, 1.3], amplitude=[0.1, 0.05], frequency=1.5, phase=0.4)
    bound = spec.bind(arm)
    q = np.array([0.3, 1.1])
    for t in (0.0, 0.13, 0.5, 0.77, 2.2):
        bound.update(t)
        expected = np.array([1.2, 1.3]) + np.array([0.1, 0.05]) * math.sin(
            2 * math.pi * 1.5 * t + 0.4
        )
        np.testing.assert_allclose(measured_planar_lengths(arm, q), expected, rtol=1e-13)


def plant_velocity_check(arm: Arm, spec: SinusoidLinks, q: np.ndarray, v: np.ndarray, t: float):
    """(corrected xdot, uncorrected xdot, d/dt x(q + v t, l(t)) by central differences)."""
    plant = arm.copy()
    bound = spec.bind(plant)
    h = 1e-6
    bound.update(t + h)
    ahead = plant.task_pose(plant.integrate(q, h * v))
    bound.update(t - h)
    behind = plant.task_pose(plant.integrate(q, -h * v))
    bound.update(t)
    _, xdot = plant.task_state(q, v)
    return bound.plant_velocity(q, xdot), xdot, (ahead - behind) / (2 * h)


@pytest.mark.parametrize("name", ["two", "anthro", "ur5", "random-prismatic-fixed"])
def test_plant_sinusoid_velocity_is_the_time_derivative_of_fk(request, name: str) -> None:
    if name == "random-prismatic-fixed":  # prismatic and continuous joints, fixed joints between
        arm = load_arm(random_chain_urdf(0, 5, include_fixed=True), "ee", "position")
        assert any(joint_kind(j.shortname()) == "prismatic" for j in arm.model.joints[1:])
    else:
        arm = request.getfixturevalue(name)
    amplitude = (0.2 * link_lengths(arm)).tolist()  # zero on a zero-length link
    spec = SinusoidLinks(amplitude=amplitude, frequency=1.0, target="plant")
    rng = np.random.default_rng(RNG_SEED)
    for t in (0.1, 0.35, 0.8):
        q = arm.integrate(arm.neutral(), rng.uniform(-2, 2, arm.nv))
        v = rng.uniform(-1.5, 1.5, arm.nv)
        corrected, raw, fd = plant_velocity_check(arm, spec, q, v, t)
        np.testing.assert_allclose(corrected, fd, atol=1e-7)
        assert np.max(np.abs(raw - fd)) > 1e-3  # the correction matters here


def test_plant_sinusoid_velocity_with_later_edits_on_the_same_placements(ur5: Arm) -> None:
    spec = SinusoidLinks(amplitude=(0.2 * link_lengths(ur5)).tolist(), target="plant")
    later = [
        JointOffsets([0.05, -0.1, 0.02, 0.1, -0.03, 0.07], target="plant"),
        RandomPlacements(std_translation=0.02, std_rotation=0.05, seed=9, target="plant"),
    ]
    plant = ur5.copy()
    bounds = [spec.bind(plant), *(u.bind(plant) for u in later)]
    rng = np.random.default_rng(RNG_SEED)
    q, v, t, h = rng.uniform(-2, 2, 6), rng.uniform(-1.5, 1.5, 6), 0.3, 1e-6
    poses = []
    for sign in (1, -1):
        for b in bounds:
            b.update(t + sign * h)
        poses.append(plant.task_pose(plant.integrate(q, sign * h * v)))
    for b in bounds:
        b.update(t)
    _, xdot = plant.task_state(q, v)
    np.testing.assert_allclose(
        bounds[0].plant_velocity(q, xdot), (poses[0] - poses[1]) / (2 * h), atol=1e-7
    )


def test_a_sinusoid_and_another_length_edit_cannot_share_a_link(two: Arm) -> None:
    for first, second in (
        (SinusoidLinks(amplitude=0.1), LinkScale(1.1)),
        (LinkLengths([1.0, 1.0]), SinusoidLinks(amplitude=0.1)),
        (SinusoidLinks(amplitude=0.1), SinusoidLinks(amplitude=0.2)),
    ):
        arm = two.copy()
        first.bind(arm)
        with pytest.raises(InvalidInput, match="one length edit per link"):
            second.bind(arm)
    arm = two.copy()  # two static steps are fine: the later one wins while both are on
    bounds = [LinkLengths([1.0, 1.0], at=0.1).bind(arm), LinkLengths([2.0, 2.0], at=0.2).bind(arm)]
    for t, lengths in ((0.0, [1.2, 1.3]), (0.1, [1.0, 1.0]), (0.2, [2.0, 2.0])):
        for b in bounds:
            b.update(t)
        np.testing.assert_allclose(link_lengths(arm), lengths, rtol=1e-14)


def test_controller_sinusoid_leaves_the_measured_velocity(two: Arm) -> None:
    arm = two.copy()
    bound = SinusoidLinks(amplitude=0.1, frequency=1.0).bind(arm)
    bound.update(0.1)
    xdot = np.array([0.3, -0.2])
    assert bound.plant_velocity(np.zeros(2), xdot) is xdot


# ----------------------------------------------------------------------- 4. joint offsets
@pytest.mark.parametrize(("seed", "fixed"), [(0, False), (1, False), (2, True), (3, True)])
def test_joint_offsets_equal_the_nominal_model_at_shifted_q(seed: int, fixed: bool) -> None:
    arm = load_arm(random_chain_urdf(seed, 5, include_fixed=fixed), "ee", "pose")
    perturbed = arm.copy()
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(-0.4, 0.4, arm.nv)
    JointOffsets(offsets.tolist()).bind(perturbed).update(0.0)
    for _ in range(5):
        q = arm.integrate(arm.neutral(), rng.uniform(-1, 1, arm.nv))
        shifted = arm.integrate(q, offsets)
        np.testing.assert_allclose(
            perturbed.placement(q).homogeneous, arm.placement(shifted).homogeneous, atol=1e-12
        )
        np.testing.assert_allclose(perturbed.jacobian(q), arm.jacobian(shifted), atol=1e-12)


def joint_kind(name: str) -> str:
    if name.startswith("JointModelP"):
        return "prismatic"
    return "continuous" if "RUB" in name or "Unbounded" in name else "revolute"


def test_random_chains_cover_every_joint_kind() -> None:
    kinds = set()
    for seed, fixed in [(0, False), (1, False), (2, True), (3, True)]:
        arm = load_arm(random_chain_urdf(seed, 5, include_fixed=fixed), "ee", "pose")
        kinds |= {joint_kind(arm.model.joints[j].shortname()) for j in range(1, arm.model.njoints)}
    assert kinds == {"prismatic", "continuous", "revolute"}


# ----------------------------------------------------------------------- 5. random placements
def test_random_placements_are_seeded(ur5: Arm) -> None:
    def perturbed(seed: int, std_t: float = 0.01, std_r: float = 0.02) -> list[np.ndarray]:
        arm = ur5.copy()
        RandomPlacements(std_translation=std_t, std_rotation=std_r, seed=seed).bind(arm).update(0)
        return snapshot(arm.model)

    assert same_bits(perturbed(3), perturbed(3))
    assert not same_bits(perturbed(3), perturbed(4))
    assert same_bits(perturbed(3, 0.0, 0.0), snapshot(ur5.model))
    # the tool moves by about the noise scale, not more
    arm = ur5.copy()
    RandomPlacements(std_translation=0.01, std_rotation=0.02, seed=3).bind(arm).update(0)
    shift = np.linalg.norm(arm.task_pose(np.array(UR5_Q0)) - ur5.task_pose(np.array(UR5_Q0)))
    assert 1e-3 < shift < 0.2


def test_edits_on_one_arm_compose_in_order_whatever_the_update_order(three: Arm) -> None:
    arm = three.copy()
    nominal = snapshot(arm.model)
    noise = RandomPlacements(std_translation=0.01, std_rotation=0.03, seed=5, at=0.1)
    step = LinkLengths([0.6, 0.7, 0.8], at=0.2)
    bounds = [noise.bind(arm), step.bind(arm)]
    for b in bounds:
        b.update(0.3)
    both = snapshot(arm.model)
    np.testing.assert_allclose(link_lengths(arm), [0.6, 0.7, 0.8], rtol=1e-14)
    # the same description on a fresh copy, updated in reverse order
    other = three.copy()
    again = [noise.bind(other), step.bind(other)]
    for b in reversed(again):
        b.update(0.3)
    assert same_bits(snapshot(other.model), both)
    for b in bounds:
        b.update(0.15)
    only_noise = three.copy()
    noise.bind(only_noise).update(0.15)
    assert same_bits(snapshot(arm.model), snapshot(only_noise.model))
    for b in bounds:
        b.update(0.0)
    assert same_bits(snapshot(arm.model), nominal)


# ----------------------------------------------------------------------- 6. step cost
def count_models(monkeypatch) -> list[int]:
    """Count every ``pin.Model`` construction or copy from now on."""
    calls = [0]
    for name in ("copy", "__init__", "__copy__", "__deepcopy__"):
        original = getattr(pin.Model, name, None)
        if original is None:
            continue

        def wrapper(*args, _original=original, **kwargs):
            calls[0] += 1
            return _original(*args, **kwargs)

        monkeypatch.setattr(pin.Model, name, wrapper)
    return calls


def mixed_schedule() -> list:
    """Plant: a sinusoid, then a joint-offset step on the same placements (so the sinusoid
    takes the full refresh path from 0.05 s); controller: a sinusoid, a random step and an
    ``expr`` offset."""
    return [
        SinusoidLinks(base=[1.2, 1.3], amplitude=0.1, frequency=1.0, target="plant"),
        JointOffsets([0.01, -0.02], at=0.05, target="plant"),
        SinusoidLinks(amplitude=0.05, frequency=2.0, phase=0.5),
        RandomPlacements(std_translation=0.01, std_rotation=0.01, seed=2, at=0.07),
        JacobianOffset(expr="[[0.1*sin(q[0]), 0], [0, 0.1]]", at=0.1),
    ]


def time_varying_run(arm: Arm, steps: int, uncertainty: list | None):
    dt = 1e-3
    return aik_pin.track(
        arm,
        preset("paper-two-link"),
        CSOSMAIK(450, 200, 400, 150),
        q0=[0.0, math.pi / 2],
        duration=steps * dt,
        dt=dt,
        uncertainty=uncertainty,
    )


def test_a_time_varying_run_allocates_no_model_per_step(two: Arm, monkeypatch) -> None:
    calls = count_models(monkeypatch)
    seen: list[tuple[int, int]] = []  # (id of plant model, id of controller model) per update
    arms: dict[str, Arm] = {}
    original_bind_all = aik_pin.sim.tracker.bind_all

    def spy_bind_all(uncertainty, *, plant: Arm, controller: Arm):
        arms.update(plant=plant, controller=controller)
        bound = original_bind_all(uncertainty, plant=plant, controller=controller)
        first = bound[0]
        inner = first.update

        def update(t: float) -> None:
            seen.append((id(plant.model), id(controller.model)))
            inner(t)

        first.update = update  # type: ignore[method-assign]
        return bound

    monkeypatch.setattr(aik_pin.sim.tracker, "bind_all", spy_bind_all)
    counts = []
    for steps in (100, 1000):
        calls[0] = 0
        seen.clear()
        result = time_varying_run(two, steps, mixed_schedule())
        assert result.success and result.t.size == steps + 1
        counts.append(calls[0])
        assert len(seen) == steps + 1 and len(set(seen)) == 1
        plant_id, controller_id = seen[0]
        assert plant_id != controller_id and id(two.model) not in seen[0]
        # the models the edits write into are the arms' own, not copies made on the way
        assert plant_id == id(arms["plant"].model) and controller_id == id(arms["controller"].model)
    assert counts[0] == counts[1] and counts[0] <= 2
    print(f"pin.Model constructions/copies per run: {counts} for 100 and 1000 steps")


# ----------------------------------------------------------------------- 7. paper experiments
def index_of(result, t: float) -> int:
    return int(np.argmin(np.abs(result.t - t)))


def assert_same_until(a, b, t_switch: float) -> None:
    """Runs agree before ``t_switch`` and differ after it.

    To rounding before: on the compiled path (aik_pin/sim/kernels.py) the nominal run takes
    the task velocity as ``J v`` in the kernel, a perturbed one the plant's
    ``getFrameVelocity``; they differ in the last bit (about 4e-16 here).
    """
    k = index_of(a, t_switch)
    np.testing.assert_allclose(a.q[: k + 1], b.q[: k + 1], rtol=0, atol=1e-12)
    assert np.max(np.abs(a.q[k + 2 :] - b.q[k + 2 :])) > 1e-9


def test_paper_eq45_experiment(three: Arm) -> None:
    def run(uncertainty):
        law = CSOSMAIK(450, 200, 400, 150)
        return aik_pin.track(
            three,
            preset("paper-three-link"),
            law,
            q0=Q0_THREE,
            duration=2.5,
            dt=1e-3,
            uncertainty=uncertainty,
        )

    nominal = run(None)
    perturbed = run(JacobianOffset(builtin="paper-eq45", at=2.0))
    assert perturbed.success and nominal.success
    assert_same_until(nominal, perturbed, 2.0)
    assert perturbed.uncertainty[0]["builtin"] == "paper-eq45"
    assert perturbed.uncertainty[0]["at"] == 2.0


@pytest.mark.parametrize("target", ["plant", "controller"])
def test_paper_link_length_step(three: Arm, target: str) -> None:
    law = CSOSMAIK(450, 200, 400, 150)
    result = aik_pin.track(
        three,
        preset("paper-three-link"),
        law,
        q0=Q0_THREE,
        duration=0.4,
        dt=1e-3,
        uncertainty=LinkLengths([0.75] * 3, at=0.2, target=target),
    )
    assert result.success
    k = index_of(result, 0.2)
    long_arm, short_arm = three_link((0.75, 0.75, 0.75)), three_link((0.5, 0.5, 0.5))
    for i in (k - 1, k, k + 1, k + 50):
        truth = long_arm if target == "plant" and i >= k else short_arm
        np.testing.assert_allclose(result.x[i], truth.task_pose(result.q[i]), atol=1e-12)
    jump = np.linalg.norm(result.x[k, :2] - result.x[k - 1, :2])
    speed_step = 1e-3 * np.max(np.linalg.norm(result.xdot[k - 5 : k + 5, :2], axis=1))
    expected = np.linalg.norm(
        long_arm.task_pose(result.q[k])[:2] - short_arm.task_pose(result.q[k])[:2]
    )
    if target == "plant":
        assert jump > 0.1 and jump == pytest.approx(expected, abs=2 * speed_step)
    else:
        assert jump <= 1.01 * speed_step + 1e-12
    print(f"link step ({target}): |x(0.2) - x(0.2 - dt)| = {jump:.4g} m")


def test_paper_eq50_experiment(anthro: Arm) -> None:
    def run(uncertainty):
        law = CSOSMAIK(500, 400, 500, 150)
        return aik_pin.track(
            anthro,
            preset("paper-anthropomorphic"),
            law,
            q0=Q0_ANTHRO,
            duration=4.5,
            dt=2e-3,
            uncertainty=uncertainty,
        )

    nominal, perturbed = run(None), run(JacobianOffset(builtin="paper-eq50", at=4.0))
    assert perturbed.success
    assert_same_until(nominal, perturbed, 4.0)


def test_paper_two_link_sinusoid_on_the_plant(two: Arm) -> None:
    spec = SinusoidLinks(base=[1.2, 1.3], amplitude=0.1, frequency=1.0, target="plant")
    result = aik_pin.track(
        two,
        preset("paper-two-link"),
        CSOSMAIK(450, 200, 400, 150),
        q0=[0.0, math.pi / 2],
        duration=1.0,
        dt=1e-3,
        uncertainty=spec,
    )
    assert result.success
    for k in (0, 130, 250, 777, 1000):
        t, q, v = result.t[k], result.q[k], result.qdot[k]
        l1, l2 = 1.2 + 0.1 * math.sin(2 * math.pi * t), 1.3 + 0.1 * math.sin(2 * math.pi * t)
        ldot = 0.1 * 2 * math.pi * math.cos(2 * math.pi * t)
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
        np.testing.assert_allclose(
            result.x[k], [l1 * c1 + l2 * c12, l1 * s1 + l2 * s12], atol=1e-12
        )
        jac = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
        xdot = jac @ v + ldot * np.array([c1 + c12, s1 + s12])
        np.testing.assert_allclose(result.xdot[k], xdot, atol=1e-12)


# ----------------------------------------------------------------------- 8. UR5, every law
LAWS = {
    "TIK": lambda: TIK(400, 40),
    "SOSMIK": lambda: SOSMIK(500, 400, 500, 150, 50),
    "CSOSMAIK": lambda: CSOSMAIK(500, 400, 500, 150),
    "CLIK": lambda: CLIK(20),
}


@pytest.fixture(scope="module")
def ur5_circle(ur5: Arm) -> Circle:
    center = ur5.task_pose(np.array(UR5_Q0)) - np.array([0.05, 0.0, 0.0])
    return Circle(center=tuple(center), radius=0.05, period=1.0, u=(1, 0, 0), v=(0, 0, 1))


@pytest.mark.parametrize("law", list(LAWS))
def test_ur5_random_perturbations_run_and_replay(ur5: Arm, ur5_circle: Circle, law: str) -> None:
    def run(uncertainty):
        return aik_pin.track(
            ur5, ur5_circle, LAWS[law](), q0=UR5_Q0, duration=0.5, dt=2e-3, uncertainty=uncertainty
        )

    nominal = run(None)
    nominal_error = np.max(np.abs(nominal.error))
    for seed in (0, 1, 2):
        result = run(RandomPlacements(std_translation=0.01, std_rotation=0.02, seed=seed))
        assert result.success, result.message
        (record,) = result.uncertainty
        assert dict(record) == {
            "kind": "random",
            "target": "controller",
            "at": 0.0,
            "std_translation": 0.01,
            "std_rotation": 0.02,
            "seed": seed,
        }
        replay = run(from_table(record))
        for name in ("q", "qdot", "x", "error", "damping_factor"):
            np.testing.assert_array_equal(getattr(replay, name), getattr(result, name))
        assert not np.array_equal(result.q, nominal.q)
        # a centimetre-scale model error changes the tracking error by a small amount only
        assert np.max(np.abs(result.error)) < 1.5 * nominal_error + 2e-3


# ----------------------------------------------------------------------- 9. bad input
def test_bad_lengths(three: Arm, anthro: Arm) -> None:
    with pytest.raises(InvalidInput, match="expected lengths .* 3 values, got 2"):
        LinkLengths([0.75, 0.75]).bind(three.copy())
    with pytest.raises(InvalidInput, match="lengths >= 0"):
        LinkLengths([0.5, -0.1, 0.5])
    with pytest.raises(InvalidInput, match="number"):
        LinkLengths(["a", 1, 2])
    arm = anthro.copy()
    before = snapshot(arm.model)
    with pytest.raises(InvalidInput, match="link 1 has zero length"):
        LinkLengths([1.0, 5.0, 5.0]).bind(arm)
    with pytest.raises(InvalidInput, match="link 1 has zero length"):
        SinusoidLinks(amplitude=0.1).bind(arm)
    bound = LinkLengths([0.0, 4.0, 4.5]).bind(arm)  # the failed binds left nothing behind
    bound.update(0.0)
    np.testing.assert_allclose(link_lengths(arm), [0.0, 4.0, 4.5], rtol=1e-14)
    bound.update(-1.0)
    assert same_bits(snapshot(arm.model), before)


def test_bad_offsets_and_schedules(three: Arm) -> None:
    with pytest.raises(InvalidInput, match="offsets .* 3 values, got 2"):
        JointOffsets([0.1, 0.2]).bind(three.copy())
    with pytest.raises(InvalidInput, match="as a list"):
        JointOffsets(0.1)
    with pytest.raises(InvalidInput, match="target 'controller' for jacobian-offset"):
        JacobianOffset(builtin="paper-eq45", target="plant")
    with pytest.raises(InvalidInput, match=r"shape \(2, 2\).*\(3, 3\)"):
        JacobianOffset(expr="[[1, 2], [3, 4]]").bind(three.copy())
    with pytest.raises(UnknownName, match="paper-eq45, paper-eq50"):
        JacobianOffset(builtin="paper-eq99")
    with pytest.raises(InvalidInput, match="exactly one"):
        JacobianOffset(builtin="paper-eq45", expr="[[0]]")
    for at in (-0.1, math.nan, True, "1"):
        with pytest.raises(InvalidInput, match="at"):
            LinkScale(1.1, at=at)
    with pytest.raises(InvalidInput, match="target"):
        LinkScale(1.1, target="model")
    with pytest.raises(InvalidInput, match="base >= |amplitude|"):
        SinusoidLinks(amplitude=0.6).bind(three.copy())
    with pytest.raises(InvalidInput, match="integer seed"):
        RandomPlacements(seed=1.5)


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"kind": "bogus"}, "unknown or missing kind 'bogus'"),
        ({"lengths": [1, 1, 1]}, "missing kind"),
        ({"kind": "link-lengths", "lengths": [1, 1, 1], "lenghts": 1}, "unknown key 'lenghts'"),
        ({"kind": "link-lengths", "lengths": "long"}, "key 'lengths' must be"),
        ({"kind": "link-lengths", "lengths": [1, "a", 1]}, "number"),
        ({"kind": "random", "seed": "3"}, "key 'seed' must be int"),
        ({"kind": "random", "seed": True}, "key 'seed' must be int"),
        ({"kind": "link-scale", "factor": 1.1, "at": True}, "key 'at'"),
        ({"kind": "jacobian-offset", "builtin": "paper-eq45", "target": "plant"}, "target"),
        ({"kind": "jacobian-offset", "builtin": "nope"}, "unknown Jacobian offset 'nope'"),
        ({"kind": "jacobian-offset", "expr": "__import__('os')"}, "__import__"),
        ({"kind": "joint-offsets", "offsets": 0.1}, "key 'offsets' must be list"),
    ],
)
def test_bad_tables_name_the_problem(table: dict, words: str) -> None:
    with pytest.raises(
        InvalidExperiment, match=r"\[\[uncertainty\]\].*" + words.replace("(", r"\(")
    ):
        from_table(table)


def test_records_round_trip() -> None:
    specs = [
        LinkLengths([0.75] * 3, at=0.2, target="plant"),
        LinkLengths(0.6),
        LinkScale(1.5),
        LinkScale([1.2, 1.5, 0.8], at=1),
        JointOffsets([0.1, -0.2, 0.3]),
        RandomPlacements(std_translation=0.01, std_rotation=0.02, seed=7),
        SinusoidLinks(base=[1.2, 1.3], amplitude=0.1, frequency=1.0, phase=0.2, target="plant"),
        SinusoidLinks(amplitude=[0.1, 0.2]),
        JacobianOffset(builtin="paper-eq45", at=2.0, scale=0.5),
        JacobianOffset(expr="[[q[0], 0], [0, 1]]"),
    ]
    for spec in specs:
        assert from_table(spec.record()) == spec


# ----------------------------------------------------------------------- unknown kinds
def test_unknown_uncertainty_kind() -> None:
    with pytest.raises(AikPinError, match="link-lengths"):
        aik_pin.uncertainty.from_table({"kind": "wobble"})


@pytest.mark.parametrize("frequency", [-1e308, 1e10])
def test_sinusoid_refuses_a_frequency_whose_phase_overflows(frequency: float):
    """``2 pi f t`` of f = -1e308 Hz is -inf and ``sin`` raises ValueError mid-run."""
    with pytest.raises(InvalidInput, match="frequency"):
        SinusoidLinks(base=[1.2, 1.3], amplitude=0.1, frequency=frequency)

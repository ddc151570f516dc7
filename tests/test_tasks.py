"""Second-opinion tests of the multi-task step's tasks (:mod:`aik_pin.tasks`) on
:class:`aik_pin.Snapshot`.

References, each computed here without the task's code:

- the task coordinates from ``pin.framesForwardKinematics`` (frames, a frame in another
  frame), ``pin.centerOfMass`` (the centre of mass) and ``q`` itself (joints, posture);
- ``J`` against central differences of those coordinates along ``pin.integrate(q, +-h dq)``,
  angular rows as ``log3(R(+h) R(-h)^T) / (2 h)`` (an angular velocity, in world axes or in
  the base frame's);
- ``Jdot v`` against the central difference of ``J(q(t)) v`` along ``q(t) = integrate(q,
  t v)`` with ``v`` constant, where ``d/dt (J v) = Jdot v`` (``qddot = 0``);
- the orientation error against scipy's ``Rotation`` and against a rotation built as
  ``exp3(theta a) R``; :class:`RotationAboutAxis` against differences of its own rotations;
- the posture coordinates of a continuous joint (an angle from ``(cos, sin)``) and of a
  planar root (the SE(2) logarithm written out) by hand.

Central differences with step ``H = 1e-6`` err by ``O(H^2)`` (truncation) and ``O(1e-16 /
H)`` (rounding), below 1e-9 here; the bounds are ``1e-6`` times the signal's size.
"""

from __future__ import annotations

import functools
import math
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

import aik_pin
from aik_pin import ComTask, FrameTask, JointTask, PostureTask, Snapshot
from aik_pin.ik import TaskStack
from aik_pin.tasks import KinematicTask, RotationAboutAxis
from aik_pin.trajectories import Circle

H = 1e-6  # [rad] step of the first differences along q
TAU = 1e-5  # [s] step of the differences along q(t) = integrate(q, t v)
REL = 1e-6  # bound relative to the signal's size

#: Per arm: the end frame and the moving base frame of the relative tasks.
FRAMES = {"ur5": ("tool0", "upper_arm_link"), "panda": ("panda_hand_tcp", "panda_link3")}
#: Per arm: two 1-DoF joints of the joint tasks.
JOINTS = {"ur5": ("elbow_joint", "wrist_2_joint"), "panda": ("panda_joint2", "panda_joint6")}


@functools.cache
def _arm(name: str, root: str = "fixed") -> aik_pin.Arm:
    """The example arm (shared read-only: tests never edit its model)."""
    return aik_pin.robots.example(name, root=root)


@functools.lru_cache(maxsize=1)
def _ur5_continuous() -> aik_pin.Arm:
    """The UR5 with ``shoulder_pan_joint`` continuous: nq 7, nv 6."""
    import example_robot_data as erd

    text = Path(erd.robots_loader.ROBOTS["ur5"]().df_path).read_text(encoding="utf-8")
    head, tail = text.split('<joint name="shoulder_pan_joint" type="revolute">', 1)
    xml = head + '<joint name="shoulder_pan_joint" type="continuous">' + tail
    arm = aik_pin.load_arm(xml, "tool0", "position")
    assert (arm.nq, arm.nv) == (7, 6)
    return arm


def _random_state(model: pin.Model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A configuration within the position limits (+-pi where wider) and a velocity."""
    lo = np.maximum(model.lowerPositionLimit, -math.pi)
    hi = np.minimum(model.upperPositionLimit, math.pi)
    q = pin.neutral(model)
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        i = joint.idx_q
        if joint.nq == 1:
            q[i] = rng.uniform(lo[i], hi[i])
        elif joint.nq == 2:  # continuous: (cos, sin)
            theta = rng.uniform(-math.pi, math.pi)
            q[i : i + 2] = (math.cos(theta), math.sin(theta))
        elif joint.shortname() == "JointModelPlanar":  # (x, y, cos, sin)
            theta = rng.uniform(-math.pi, math.pi)
            q[i : i + 4] = (*rng.uniform(-1.0, 1.0, 2), math.cos(theta), math.sin(theta))
    return q, rng.normal(0.0, 1.0, model.nv)


# ----------------------------------------------------------------- references
def _frame_reference(model: pin.Model, q: np.ndarray, frame: str, base: str | None):
    """``(p, R)`` of ``frame`` in the world, or in ``base``: a fresh forward pass."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    a = data.oMf[model.getFrameId(frame)]
    if base is None:
        return a.translation.copy(), a.rotation.copy()
    b = data.oMf[model.getFrameId(base)]
    return b.rotation.T @ (a.translation - b.translation), b.rotation.T @ a.rotation


def _com_reference(model: pin.Model, q: np.ndarray) -> tuple[np.ndarray, None]:
    data = model.createData()
    return np.array(pin.centerOfMass(model, data, q)), None


#: A reference ``(vector, rotation or None)`` of the task's coordinates at ``q``.
Reference = Callable[[pin.Model, np.ndarray], tuple[np.ndarray, Any]]


def _rate(ref: Reference, model: pin.Model, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Central difference of the reference along ``integrate(q, +-H dq)``: linear rows as
    ``(c+ - c-) / 2H``, angular rows as ``log3(R+ R-^T) / 2H``."""
    (c_p, r_p), (c_m, r_m) = (ref(model, pin.integrate(model, q, s * H * dq)) for s in (1, -1))
    parts = [(c_p - c_m) / (2 * H)]
    if r_p is not None:
        parts.append(pin.log3(r_p @ r_m.T) / (2 * H))
    return np.concatenate(parts)


def _case(arm_name: str, kind: str, rng: np.random.Generator):
    """``(model, task, reference, rows)``: a task, its reference coordinates and the rows of
    the reference the task keeps."""
    model = _arm(arm_name).model
    frame, base = FRAMES[arm_name]
    joints = JOINTS[arm_name]
    q_rest, _ = _random_state(model, rng)
    cases: dict[str, tuple[KinematicTask, Reference, list[int]]] = {
        "position": (FrameTask(frame, "position"), _frame(frame, None), [0, 1, 2]),
        "orientation": (FrameTask(frame, "orientation"), _frame(frame, None), [3, 4, 5]),
        "pose": (FrameTask(frame, "pose"), _frame(frame, None), [0, 1, 2, 3, 4, 5]),
        "axes": (FrameTask(frame, "pose", axes=("x", "z", "ry")), _frame(frame, None), [0, 2, 4]),
        "relative": (
            FrameTask(frame, "pose", relative_to=base),
            _frame(frame, base),
            list(range(6)),
        ),
        "relative-position": (
            FrameTask(frame, "position", relative_to=base),
            _frame(frame, base),
            [0, 1, 2],
        ),
        "com": (ComTask(), _com_reference, [0, 1, 2]),
        "com-xy": (ComTask(axes=("x", "y")), _com_reference, [0, 1]),
        "joint": (JointTask(list(joints)), _joints(joints), [0, 1]),
        "posture": (PostureTask(q_rest), _posture(q_rest), list(range(model.nv))),
    }
    task, ref, rows = cases[kind]
    task.bind(model)
    return model, task, ref, rows


def _frame(frame: str, base: str | None) -> Reference:
    return lambda model, q: _frame_reference(model, q, frame, base)


def _joints(names: tuple[str, ...]) -> Reference:
    def ref(model: pin.Model, q: np.ndarray) -> tuple[np.ndarray, None]:
        return np.array([q[model.joints[model.getJointId(n)].idx_q] for n in names]), None

    return ref


def _posture(q_rest: np.ndarray) -> Reference:
    return lambda model, q: (np.array(pin.difference(model, q_rest, q)), None)


KINDS = (
    "position",
    "orientation",
    "pose",
    "axes",
    "relative",
    "relative-position",
    "com",
    "com-xy",
    "joint",
    "posture",
)


def _close(got: np.ndarray, want: np.ndarray, what: str, rel: float = REL) -> None:
    bound = rel * (1.0 + float(np.max(np.abs(want))))
    err = float(np.max(np.abs(got - want)))
    assert err <= bound, f"{what}: max error {err:.3g} > {bound:.3g}"


# ----------------------------------------------------------------- J, J v, Jdot v
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("arm_name", ["ur5", "panda"])
def test_jacobian_velocity_and_drift_against_finite_differences(arm_name: str, kind: str):
    rng = np.random.default_rng(zlib.crc32(f"{arm_name} {kind}".encode()))
    model, task, ref, rows = _case(arm_name, kind, rng)
    snap = Snapshot(model)
    for _ in range(3):
        q, v = _random_state(model, rng)
        snap.update(q, v)
        task.start(snap)
        jac, drift = task.model(snap)
        assert jac.shape == (task.dim, model.nv) and drift.shape == (task.dim,)
        fd = np.column_stack([_rate(ref, model, q, e)[rows] for e in np.eye(model.nv)])
        _close(jac, fd, f"{kind} J")
        # measure(): coordinates and velocity J v
        x_d = task.targets(np.array([0.0]))[0][0]
        x, xdot, _ = task.measure(snap, x_d)
        vec, rot = ref(model, q)
        full = vec if rot is None else np.concatenate([vec, pin.log3(rot)])
        _close(x, full[rows], f"{kind} x")
        _close(xdot, _rate(ref, model, q, v)[rows], f"{kind} xdot")
        _close(xdot, jac @ v, f"{kind} xdot = J v")
        # drift: d/dt (J(q(t)) v) at constant v
        speeds = []
        for s in (1.0, -1.0):
            snap.update(pin.integrate(model, q, s * TAU * v), v)
            speeds.append(task.model(snap)[0] @ v)
        _close(drift, (speeds[0] - speeds[1]) / (2 * TAU), f"{kind} Jdot v")


def test_frame_task_on_a_planar_root_against_finite_differences():
    """The Snapshot's J and drift on a mobile base (nq 10, nv 9)."""
    rng = np.random.default_rng(7)
    model = _arm("ur5", "planar").model
    task = FrameTask("tool0", "pose")
    task.bind(model)
    ref = _frame("tool0", None)
    snap = Snapshot(model)
    q, v = _random_state(model, rng)
    jac, drift = task.model(snap.update(q, v))
    fd = np.column_stack([_rate(ref, model, q, e) for e in np.eye(model.nv)])
    _close(jac, fd, "J")
    speeds = [
        task.model(snap.update(pin.integrate(model, q, s * TAU * v), v))[0] @ v for s in (1, -1)
    ]
    _close(drift, (speeds[0] - speeds[1]) / (2 * TAU), "Jdot v")


# ----------------------------------------------------------------- orientation error
@pytest.mark.parametrize("arm_name", ["ur5", "panda"])
def test_orientation_error_is_log3_of_target_times_transpose(arm_name: str):
    rng = np.random.default_rng(11)
    model = _arm(arm_name).model
    frame, base = FRAMES[arm_name]
    snap = Snapshot(model)
    for relative in (None, base):
        q, v = _random_state(model, rng)
        snap.update(q, v)
        p, rot = _frame_reference(model, q, frame, relative)
        r_d = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
        p_d = rng.normal(0.0, 0.5, 3)
        task = FrameTask(frame, "pose", position=p_d, orientation=r_d, relative_to=relative)
        task.bind(model)
        task.start(snap)
        x_d = task.targets(np.array([0.0]))[0][0]
        error = task.measure(snap, x_d)[2]
        want = (Rotation.from_matrix(r_d) * Rotation.from_matrix(rot).inv()).as_rotvec()
        np.testing.assert_allclose(error[3:], want, atol=1e-9)
        np.testing.assert_allclose(error[:3], p_d - p, atol=1e-12)
        # a hand-built target: R_d = exp3(theta a) R, so the error is theta a
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        theta = 1.3
        target = pin.exp3(theta * axis) @ rot
        built = FrameTask(frame, "orientation", orientation=target, relative_to=relative)
        built.bind(model)
        x_d = built.targets(np.array([0.0]))[0][0]
        np.testing.assert_allclose(built.measure(snap, x_d)[2], theta * axis, atol=1e-9)


def test_orientation_subset_error_keeps_the_world_components():
    """``axes=("rz",)``: the z component of ``log3(R_d R^T)``, not of another difference."""
    model = _arm("ur5").model
    rng = np.random.default_rng(3)
    q, v = _random_state(model, rng)
    snap = Snapshot(model).update(q, v)
    _, rot = _frame_reference(model, q, "tool0", None)
    r_d = pin.exp3(np.array([0.2, -0.4, 0.9])) @ rot
    task = FrameTask("tool0", "orientation", orientation=r_d, axes=("rz",))
    task.bind(model)
    task.start(snap)
    error = task.measure(snap, task.targets(np.array([0.0]))[0][0])[2]
    np.testing.assert_allclose(error, [0.9], atol=1e-9)


# ----------------------------------------------------------------- RotationAboutAxis
def test_rotation_about_axis_rates_against_differences_of_its_rotations():
    rng = np.random.default_rng(5)
    start = Rotation.random(random_state=9).as_matrix()
    axis = np.array([0.3, -1.2, 0.5])  # not unit: normalised by the trajectory
    traj = RotationAboutAxis(start=start, axis=axis, amplitude=0.8, frequency=0.7)
    unit = axis / np.linalg.norm(axis)
    t = rng.uniform(0.0, 2.0, 6)
    h, h2 = 1e-4, 1e-5

    def rotations(times: np.ndarray) -> list[np.ndarray]:
        return [pin.exp3(r) for r in traj.sample_orientation(times)[0]]

    def rates(times: np.ndarray) -> np.ndarray:
        plus, minus = rotations(times + h2), rotations(times - h2)
        return np.array([pin.log3(a @ b.T) / (2 * h2) for a, b in zip(plus, minus, strict=True)])

    rotvec, w_d, alpha_d = traj.sample_orientation(t)
    theta = 0.8 * np.sin(2 * math.pi * 0.7 * t)
    for k in range(t.size):
        want = (Rotation.from_rotvec(theta[k] * unit) * Rotation.from_matrix(start)).as_matrix()
        np.testing.assert_allclose(pin.exp3(rotvec[k]), want, atol=1e-12)
    scale = 0.8 * (2 * math.pi * 0.7) ** 2
    np.testing.assert_allclose(w_d, rates(t), atol=1e-6 * scale)
    np.testing.assert_allclose(alpha_d, (rates(t + h) - rates(t - h)) / (2 * h), atol=1e-4 * scale)


def test_orientation_trajectory_target_reaches_the_error():
    """A FrameTask on a RotationAboutAxis: targets and error from the sampled rotation."""
    model = _arm("panda").model
    q, v = _random_state(model, np.random.default_rng(2))
    snap = Snapshot(model).update(q, v)
    _, rot = _frame_reference(model, q, "panda_hand_tcp", None)
    traj = RotationAboutAxis(start=rot, axis=np.array([0.0, 0.0, 1.0]), amplitude=0.5, frequency=1)
    task = FrameTask("panda_hand_tcp", "orientation", orientation=traj)
    task.bind(model)
    task.start(snap)
    t = np.array([0.1])
    x_d, w_d, alpha_d = task.targets(t)
    theta = 0.5 * math.sin(2 * math.pi * 0.1)
    np.testing.assert_allclose(task.measure(snap, x_d[0])[2], [0.0, 0.0, theta], atol=1e-9)
    np.testing.assert_allclose(w_d[0], [0, 0, 0.5 * 2 * math.pi * math.cos(2 * math.pi * 0.1)])
    np.testing.assert_allclose(
        alpha_d[0], [0, 0, -0.5 * (2 * math.pi) ** 2 * math.sin(0.2 * math.pi)]
    )


# ----------------------------------------------------------------- posture, nq != nv
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def test_posture_on_a_continuous_joint():
    """Coordinates: the angle difference from ``(cos, sin)`` wrapped to (-pi, pi]; ``J = I``
    exactly (SO(2) commutes)."""
    model = _ur5_continuous().model
    rng = np.random.default_rng(4)
    q, v = _random_state(model, rng)
    q_rest, _ = _random_state(model, rng)
    task = PostureTask(q_rest)
    task.bind(model)
    assert task.dim == model.nv == 6
    snap = Snapshot(model).update(q, v)
    x, xdot, e = task.measure(snap, task.targets(np.array([0.0]))[0][0])
    pan = _wrap(math.atan2(q[1], q[0]) - math.atan2(q_rest[1], q_rest[0]))
    np.testing.assert_allclose(x, [pan, *(q[2:] - q_rest[2:])], atol=1e-12)
    np.testing.assert_allclose(e, -x, atol=1e-15)
    np.testing.assert_allclose(xdot, v)
    jac, drift = task.model(snap)
    fd = np.column_stack([_rate(_posture(q_rest), model, q, d) for d in np.eye(model.nv)])
    _close(jac, fd, "J")
    np.testing.assert_array_equal(drift, np.zeros(6))


def _se2_log(q_rest: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hand-written log of ``rest^-1 pose`` on SE(2) from ``(x, y, cos, sin)``."""
    th_r, th = math.atan2(q_rest[3], q_rest[2]), math.atan2(q[3], q[2])
    c, s = math.cos(th_r), math.sin(th_r)
    t = np.array([[c, s], [-s, c]]) @ (q[:2] - q_rest[:2])
    phi = _wrap(th - th_r)
    a, b = math.sin(phi) / phi, (1 - math.cos(phi)) / phi
    v_inv = np.linalg.inv(np.array([[a, -b], [b, a]]))
    return np.array([*(v_inv @ t), phi])


def test_posture_coordinates_on_a_planar_root():
    model = _arm("ur5", "planar").model
    rng = np.random.default_rng(8)
    q, v = _random_state(model, rng)
    q_rest, _ = _random_state(model, rng)
    task = PostureTask(q_rest)
    task.bind(model)
    assert (model.nq, model.nv, task.dim) == (10, 9, 9)
    snap = Snapshot(model).update(q, v)
    x = task.measure(snap, np.zeros(9))[0]
    np.testing.assert_allclose(x[:3], _se2_log(q_rest[:4], q[:4]), atol=1e-12)
    np.testing.assert_allclose(x[3:], q[4:] - q_rest[4:], atol=1e-12)


def test_posture_jacobian_on_a_planar_root_near_rest():
    """At ``q = q_rest`` the SE(2) log's derivative is the identity: ``J = I`` holds."""
    model = _arm("ur5", "planar").model
    q, v = _random_state(model, np.random.default_rng(9))
    task = PostureTask(q)
    task.bind(model)
    snap = Snapshot(model).update(q, v)
    fd = np.column_stack([_rate(_posture(q), model, q, d) for d in np.eye(model.nv)])
    _close(task.model(snap)[0], fd, "J")


@pytest.mark.xfail(
    strict=True,
    reason="PostureTask takes J = I and xdot = v; on a planar (or free-flyer) root away from "
    "q_rest, d/dt difference(q_rest, q) = dDifference(q_rest, q) v, whose base block is a "
    "rotation by the base's heading difference (off-diagonal 0.6 at 0.64 rad)",
)
def test_posture_jacobian_on_a_planar_root_away_from_rest():
    model = _arm("ur5", "planar").model
    rng = np.random.default_rng(0)
    q, v = _random_state(model, rng)
    q_rest, _ = _random_state(model, rng)
    task = PostureTask(q_rest)
    task.bind(model)
    snap = Snapshot(model).update(q, v)
    fd = np.column_stack([_rate(_posture(q_rest), model, q, d) for d in np.eye(model.nv)])
    _close(task.model(snap)[0], fd, "J")
    _close(task.measure(snap, np.zeros(9))[1], _rate(_posture(q_rest), model, q, v), "xdot")


# ----------------------------------------------------------------- bad input
def _bind(task: KinematicTask, arm_name: str = "ur5") -> None:
    """Bind through the public stack (what solve and track_tasks do)."""
    TaskStack([task], aik_pin.TIK(Kp=10.0, Kd=6.0), _arm(arm_name).model)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: _bind(FrameTask("no_such_frame")), "frame 'no_such_frame' not in model"),
        (lambda: _bind(FrameTask("tool0", relative_to="nowhere")), "frame 'nowhere' not in model"),
        (lambda: FrameTask("tool0", "twist"), "unknown frame task kind 'twist'"),
        (lambda: FrameTask("tool0", "position", axes=("rx",)), "expected axes of the position"),
        (lambda: FrameTask("tool0", "pose", axes=("x", "x")), "each once"),
        (lambda: FrameTask("tool0", "pose", axes=()), "expected axes"),
        (lambda: ComTask(axes=("w",)), "expected axes among x, y, z"),
        (lambda: _bind(FrameTask("tool0", weight=0.0)), r"weight > 0"),
        (lambda: _bind(FrameTask("tool0", weight=-1.0)), r"weight > 0"),
        (lambda: _bind(FrameTask("tool0", weight=[1.0, 2.0])), "3 numbers"),
        (lambda: _bind(PostureTask(weight=float("nan"))), r"weight > 0 and finite"),
        (lambda: FrameTask("tool0", priority=-1), "priority >= 0"),
        (lambda: FrameTask("tool0", priority=1.5), "priority as an integer"),
        (
            lambda: _bind(FrameTask("tool0", "orientation", orientation=np.diag([1.0, 1.0, -1]))),
            "not a rotation matrix",
        ),
        (
            lambda: _bind(FrameTask("tool0", "orientation", orientation=2 * np.eye(3))),
            "not a rotation matrix",
        ),
        (
            lambda: _bind(FrameTask("tool0", "orientation", orientation=np.eye(2))),
            "3x3 rotation matrix",
        ),
        (
            lambda: _bind(FrameTask("tool0", position=Circle((0, 0), 0.1, 1.0))),
            "position trajectory of dimension 3",
        ),
        (
            lambda: _bind(JointTask(["elbow_joint"], values=Circle((0, 0), 0.1, 1.0))),
            "trajectory of dimension 1",
        ),
        (
            lambda: _bind(ComTask(Circle((0, 0, 0), 0.1, 1.0), axes=("x", "y"))),
            "trajectory of dimension 2",
        ),
        (lambda: _bind(JointTask(["no_joint"])), "joint 'no_joint' not in model"),
        (lambda: _bind(PostureTask(q_rest=[0.0] * 5)), "q_rest as 6"),
        (lambda: _bind(FrameTask("tool0", position=[0.0, 1.0])), "position \\[m\\] as 3"),
    ],
)
def test_bad_input_is_one_clear_error(make: Callable[[], Any], match: str):
    with pytest.raises(aik_pin.AikPinError, match=match):
        make()


def test_joint_task_refuses_a_continuous_joint():
    with pytest.raises(aik_pin.InvalidInput, match="use a PostureTask"):
        TaskStack(
            [JointTask(["shoulder_pan_joint"])],
            aik_pin.TIK(Kp=1.0, Kd=2.0),
            _ur5_continuous().model,
        )

"""Collision avoidance: obstacles, the arm's collision pairs, the distance rows of the
multi-task step, and the collision report of every run."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import aik_pin
from aik_pin import FrameTask, InvalidExperiment, InvalidInput, JointTask, Obstacle, track_tasks
from aik_pin.collision import CollisionScene, Line
from aik_pin.collision.report import collision_report
from aik_pin.controllers.limited import stopping_speed
from aik_pin.limits import CollisionLimit
from aik_pin.limits.collision import DAMPER_SPEED
from aik_pin.resources import examples_dir

POINT = """<robot name="point">
<link name="world"/><link name="px"/><link name="py"/>
<link name="ball"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
<joint name="jx" type="prismatic"><parent link="world"/><child link="px"/><axis xyz="1 0 0"/>
<limit lower="-2" upper="2" velocity="2" effort="1"/></joint>
<joint name="jy" type="prismatic"><parent link="px"/><child link="py"/><axis xyz="0 1 0"/>
<limit lower="-2" upper="2" velocity="2" effort="1"/></joint>
<joint name="jz" type="prismatic"><parent link="py"/><child link="ball"/><axis xyz="0 0 1"/>
<limit lower="-2" upper="2" velocity="2" effort="1"/></joint>
</robot>"""

MARGIN, INFLUENCE = 0.02, 0.10


def point_mass() -> aik_pin.Arm:
    """Three prismatic joints carrying a 5 cm sphere: ``q`` is its centre [m]."""
    return aik_pin.load_arm(POINT, "ball")


def wall() -> Obstacle:
    """A 10 cm thick wall whose face is at x = 0.25 m."""
    return Obstacle("box", [0.1, 1.0, 1.0], [0.3, 0.0, 0.0], name="wall")


# ---------------------------------------------------------------------- obstacles
@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (("cone", 0.1), {}, "unknown obstacle shape"),
        (("sphere", [0.1, 0.2]), {}, "as a radius"),
        (("box", [0.1, 0.2]), {}, r"\[x, y, z\]"),
        (("capsule", [0.1, -0.2]), {}, "> 0"),
        (("sphere", float("nan")), {}, "finite"),
        (("sphere", 0.1, [0.0, 0.0]), {}, r"\[x, y, z\]"),
        (("box", [0.1] * 3, [0, 0, 0], np.diag([1.0, 1.0, -1.0])), {}, "rotation"),
        (("sphere", 0.1, [0, 0, 0], None, aik_pin.trajectories.Sinusoid()), {}, "dimension 3"),
        (("mesh", 1.0), {}, "needs mesh="),
        (("mesh", 1.0), {"mesh": "/nonexistent/part.stl"}, "not found"),
        (("box", [0.1] * 3), {"mesh": "part.stl"}, "is for shape 'mesh'"),
    ],
)
def test_obstacle_refuses_bad_input(args, kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        Obstacle(*args, **kwargs)


def test_moving_obstacle_follows_its_line():
    obs = Obstacle("sphere", 0.05, trajectory=Line([0, -1, 0], [0, 1, 0], 2.0))
    assert obs.moving and np.allclose(obs.position, [0, -1, 0])
    x, v = obs.state(0.5)
    assert np.allclose(x, [0, -0.5, 0]) and np.allclose(v, [0, 1, 0])
    x, v = obs.state(3.0)
    assert np.allclose(x, [0, 1, 0]) and np.allclose(v, 0.0)


# ---------------------------------------------------------------------- pairs
def test_self_pairs_leave_out_adjacent_links_and_the_srdf(tmp_path):
    arm = aik_pin.robots.example("ur5")
    scene = CollisionScene(arm)
    names = {frozenset(scene.pair_names(k)) for k in range(scene.n_self)}
    # adjacent links never, and every pair of the default SRDF is gone
    assert frozenset(("upper_arm_link", "forearm_link")) not in names
    assert frozenset(("shoulder_link", "upper_arm_link")) not in names
    assert frozenset(("upper_arm_link", "wrist_1_link")) in names
    unfiltered = CollisionScene(arm, srdf=False)
    assert unfiltered.n_self >= scene.n_self
    srdf = tmp_path / "mine.srdf"
    srdf.write_text(
        '<robot name="ur5"><disable_collisions link1="upper_arm_link" link2="wrist_1_link"'
        ' reason="test"/></robot>'
    )
    mine = CollisionScene(arm, srdf=srdf)
    mine_names = {frozenset(mine.pair_names(k)) for k in range(mine.n_self)}
    assert frozenset(("upper_arm_link", "wrist_1_link")) not in mine_names
    assert mine.n_self == unfiltered.n_self - 1
    (tmp_path / "bad.srdf").write_text("<robot>")
    with pytest.raises(InvalidInput, match="not XML"):
        CollisionScene(arm, srdf=tmp_path / "bad.srdf")


def test_panda_fingers_are_not_a_pair():
    """The fingers sit 5 mm apart by design; they are one body once they are locked."""
    scene = CollisionScene(aik_pin.robots.example("panda_collision"))
    names = {frozenset(scene.pair_names(k)) for k in range(scene.n_self)}
    assert frozenset(("panda_leftfinger", "panda_rightfinger")) not in names


def test_pairs_touching_at_the_neutral_configuration_are_left_out():
    def chain(length: float) -> aik_pin.Arm:
        links = "".join(
            f'<link name="l{i}"><collision><origin xyz="0 0 0.25"/><geometry>'
            f'<cylinder radius="0.05" length="{length}"/></geometry></collision></link>'
            for i in range(4)
        )
        joints = "".join(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            '<origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>'
            '<limit lower="-3" upper="3" velocity="1" effort="1"/></joint>'
            for i in range(1, 4)
        )
        return aik_pin.load_arm(f'<robot name="stack">{links}{joints}</robot>', "l3")

    # 1.2 m cylinders 0.5 m apart: l0-l2 and l1-l3 overlap when straight, l0-l3 do not
    long = CollisionScene(chain(1.2))
    assert [long.pair_names(k) for k in range(long.n_self)] == [("l0", "l3")]
    short = CollisionScene(chain(0.3))
    assert short.n_self == 3  # l0-l2, l0-l3, l1-l3: none touches


# --------------------------------------------------------------- distance and gradient
@pytest.mark.parametrize("name", ["panda_collision", "ur5"])
def test_distance_rate_matches_finite_differences(name):
    arm = aik_pin.robots.example(name)
    rng = np.random.default_rng(3)
    obstacle = Obstacle("sphere", 0.05, [0.3, 0.2, 0.4])
    limit = CollisionLimit(arm, 0.0, 2.0, obstacles=[obstacle])
    scene = limit.scene
    q = pin.neutral(arm.model) + rng.uniform(-0.3, 0.3, arm.nv)
    v = rng.normal(size=arm.nv)
    snap = aik_pin.Snapshot(arm.model).update(q, v)
    scene.place(snap.data, 0.0)
    near = scene.near(2.0)
    assert near
    g, c = limit.gradients(snap, near)
    eps = 1e-6
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, pin.integrate(arm.model, q, eps * v))
    scene.place(data, 0.0)
    checked = 0
    for row, prox in enumerate(near):
        i, j = scene.pairs[prox.pair]
        moved = scene._distance(int(i), int(j))[0]
        rate = (moved - prox.distance) / eps
        if prox.distance > 0.01:  # away from contact the distance is smooth
            assert rate == pytest.approx(g[row] @ v + c[row], rel=1e-3, abs=1e-4)
            checked += 1
    assert checked >= 3


def test_braking_speed_is_the_root_of_travel_plus_braking():
    """``h s + s^2 / (2 a) = D`` at ``s = stopping_speed(D, a, h)``."""
    for room, accel, h in ((0.08, 2.0, 1e-3), (0.001, 10.0, 1e-2), (0.5, 0.5, 1e-3)):
        s = float(stopping_speed(np.array([room]), np.array([accel]), h)[0])
        assert h * s + s * s / (2 * accel) == pytest.approx(room, rel=1e-12)


# -------------------------------------------------------------- the point mass
def run_point(law, *, avoid: bool, duration=1.5, q0=(0.0, 0.0, 0.0), qdot0=None, **kw):
    arm = point_mass()
    obstacles = [wall()]
    limits = [CollisionLimit(arm, MARGIN, INFLUENCE, obstacles=obstacles, **kw)] if avoid else []
    return track_tasks(
        arm,
        [FrameTask("ball", "position", position=[0.6, 0.0, 0.0])],
        law,
        q0=np.array(q0),
        qdot0=qdot0,
        duration=duration,
        dt=2e-3,
        limits=limits,
        obstacles=[] if avoid else obstacles,
    )


@pytest.mark.parametrize(
    "law", [aik_pin.TIK(Kp=400.0, Kd=40.0), aik_pin.CLIK(K=20.0)], ids=["tik", "clik"]
)
def test_point_mass_stops_at_the_margin(law):
    free = run_point(law, avoid=False)
    assert not free.collision_free
    assert free.collision_report["min_distance"] < -0.05  # the ball went into the wall
    assert free.collision_report["pair"] == ["ball", "wall"]
    held = run_point(law, avoid=True)
    assert held.success and held.collision_free
    closest = held.collision_report["min_distance"]
    assert MARGIN - 1e-6 <= closest <= MARGIN + 1e-3  # the face is flat: the rows are exact
    # the ball waits at the margin: centre at 0.25 - 0.05 - 0.02 m
    assert held.q[-1, 0] == pytest.approx(0.18, abs=1e-3)


def test_braking_condition_holds_from_a_fast_approach():
    """The ball starts 9 cm from the wall at 1 m/s towards it: the order-2 row brakes it
    within the deceleration and it stops at the margin, never inside."""
    law = aik_pin.TIK(Kp=400.0, Kd=40.0)
    kw = dict(avoid=True, duration=0.5, q0=[0.11, 0.0, 0.0], qdot0=[1.0, 0.0, 0.0])
    run = run_point(law, deceleration=20.0, **kw)
    assert run.success and np.min(run.collision_distance) >= MARGIN - 1e-6
    assert np.max(-run.qddot[:, 0]) <= 20.0 + 1e-6  # never harder than the deceleration
    assert np.max(-run.qddot[:, 0]) > 15.0  # but it needed most of it
    # with 2 m/s^2 the ball is already too fast to stop in time: the first step brakes
    # harder (no joint acceleration bound here) and it still stops at the margin
    weak = run_point(law, deceleration=2.0, **kw)
    assert weak.success and np.min(weak.collision_distance) >= MARGIN - 1e-6
    assert np.max(-weak.qddot[:, 0]) > 100.0


@pytest.mark.slow
def test_moving_sphere_is_avoided():
    """A 10 cm sphere crosses just below the ball at 0.5 m/s; the ball steps aside and
    comes back once it has passed."""
    sphere = Obstacle("sphere", 0.1, trajectory=Line([0.0, -0.6, -0.08], [0.0, 0.6, -0.08], 2.4))
    arm = point_mass()
    law = aik_pin.TIK(Kp=400.0, Kd=40.0)
    task = FrameTask("ball", "position", position=[0.0, 0.0, 0.0])
    kw = dict(q0=np.zeros(3), duration=3.0, dt=2e-3)
    hit = track_tasks(arm, [task], law, obstacles=[sphere], **kw)
    assert not hit.collision_free and hit.collision_report["min_distance"] < -0.05
    limit = CollisionLimit(arm, MARGIN, INFLUENCE, obstacles=[sphere])
    dodged = track_tasks(
        arm, [FrameTask("ball", "position", position=[0.0, 0.0, 0.0])], law, limits=[limit], **kw
    )
    assert dodged.success and dodged.collision_free
    assert dodged.collision_report["min_distance"] >= MARGIN - 1e-3
    assert np.max(np.abs(dodged.q[:, 2])) > 0.05  # it moved out of the way
    assert np.abs(dodged.tasks[0].error[-1]).max() < 1e-3  # and came back


def test_collision_limit_refuses_bad_settings():
    arm = point_mass()
    with pytest.raises(InvalidInput, match="above the margin"):
        CollisionLimit(arm, 0.1, 0.05)
    with pytest.raises(InvalidInput, match="margin >= 0"):
        CollisionLimit(arm, -0.1)
    with pytest.raises(InvalidInput, match="CollisionScene or an Arm"):
        CollisionLimit("arm")
    with pytest.raises(InvalidInput, match="Obstacle objects"):
        CollisionLimit(arm, obstacles=["box"])


def test_report_without_geometry_is_free():
    report, series = collision_report(None, np.zeros(3), np.zeros((3, 2)))
    assert report["free"] and report["min_distance"] is None and np.all(np.isinf(series))
    run = track_tasks(
        aik_pin.robots.builtin("two-link"),
        [FrameTask("ee", "position", position=[1.0, 1.0, 0.0], axes=("x", "y"))],
        aik_pin.CLIK(K=10.0),
        q0=[0.3, 0.5],
        duration=0.05,
        dt=1e-2,
    )
    assert run.collision_free


# ------------------------------------------------------------------- the Panda
@pytest.mark.slow
@pytest.mark.parametrize("law", ["tik", "clik"])
def test_panda_box_is_reported_then_avoided(law):
    """examples/panda_obstacle.toml: without [collision] the fingers hit the box (and MuJoCo
    counts contacts), with it the hand keeps 2 cm (less 1 mm), MuJoCo counts none, and the
    error is back under 0.1 mm within 0.5 s after the hand leaves the box's influence."""
    from aik_pin.bench.collision import obstacle_rows

    off, on = obstacle_rows((law,))
    assert off.success and not off.free and off.min_distance < -0.03
    assert on.success and on.free and on.min_distance >= MARGIN - 1e-3
    assert on.left is not None and on.settled is not None
    assert on.settled - on.left <= 0.5
    if off.mujoco_contacts is not None:  # MuJoCo's own collision detection agrees
        assert off.mujoco_contacts > 100 and on.mujoco_contacts == 0


# ---------------------------------------------------------------- UR5 self-collision
@pytest.mark.slow
def test_ur5_folding_the_wrist_into_the_upper_arm():
    arm = aik_pin.robots.example("ur5")
    q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    task = lambda: JointTask(["elbow_joint"], values=[3.1])  # noqa: E731
    law = aik_pin.TIK(Kp=16.0, Kd=8.0)
    kw = dict(q0=q0, duration=2.5, dt=2e-3, joint_limits=True)
    free = track_tasks(arm, [task()], law, **kw)
    assert not free.collision_free
    assert free.collision_report["pair"] is not None
    # the hulls of the UR5's meshes have edges where the distance's gradient jumps: a low
    # deceleration in the braking condition leaves the joint limits room to absorb them
    limit = CollisionLimit(arm, MARGIN, INFLUENCE, deceleration=0.5)
    held = track_tasks(arm, [task()], law, limits=[limit], **kw)
    assert held.success and held.collision_free
    assert held.collision_report["min_distance"] >= MARGIN - 1e-3


# ------------------------------------------------------------- the property test
def chain_urdf(lengths: list[float], axes: list[str]) -> str:
    """A chain of revolute joints with a 4 cm sphere at each link's end."""
    links = ['<link name="base"/>']
    joints = []
    parent = "base"
    offset = 0.0
    for i, (length, axis) in enumerate(zip(lengths, axes, strict=True)):
        links.append(
            f'<link name="l{i}"><collision><origin xyz="0 0 {length}"/><geometry>'
            '<sphere radius="0.04"/></geometry></collision></link>'
        )
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 {offset}"/><axis xyz="{axis}"/>'
            '<limit lower="-3" upper="3" velocity="2" effort="1"/></joint>'
        )
        parent, offset = f"l{i}", length
    links.append('<link name="ee"/>')
    joints.append(
        f'<joint name="tip" type="fixed"><parent link="{parent}"/><child link="ee"/>'
        f'<origin xyz="0 0 {offset}"/></joint>'
    )
    return f'<robot name="chain">{"".join(links + joints)}</robot>'


@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lengths=st.lists(st.floats(0.15, 0.35), min_size=2, max_size=4),
    seed=st.integers(0, 10_000),
    order2=st.booleans(),
)
def test_random_chains_with_random_obstacles_keep_the_margin(lengths, seed, order2):
    rng = np.random.default_rng(seed)
    axes = [("0 1 0", "1 0 0", "0 0 1")[int(k)] for k in rng.integers(0, 3, len(lengths))]
    axes[0] = "0 1 0"
    arm = aik_pin.load_arm(chain_urdf(lengths, axes), "ee")
    q0 = rng.uniform(-1.0, 1.0, arm.nv)
    goal = rng.uniform(-1.5, 1.5, arm.nv)
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, goal)
    target = data.oMf[arm.frame_id].translation.copy()
    # spheres near the straight line from the start to the goal, clear of the start
    pin.framesForwardKinematics(arm.model, data, q0)
    start = data.oMf[arm.frame_id].translation.copy()
    obstacles = []
    for _ in range(int(rng.integers(1, 4))):
        centre = start + rng.uniform(0.3, 0.7) * (target - start) + rng.normal(0, 0.05, 3)
        obstacles.append(Obstacle("sphere", float(rng.uniform(0.03, 0.08)), centre))
    limit = CollisionLimit(arm, MARGIN, INFLUENCE, obstacles=obstacles)
    pin.forwardKinematics(arm.model, data, q0)
    limit.scene.place(data, 0.0)
    if any(p.distance < MARGIN + 0.01 for p in limit.scene.near(INFLUENCE)):
        return  # the start is not collision-free: nothing to keep
    law = aik_pin.TIK(Kp=16.0, Kd=8.0) if order2 else aik_pin.CLIK(K=4.0)
    run = track_tasks(
        arm,
        [FrameTask("ee", "position", position=target)],
        law,
        q0=q0,
        duration=1.5,
        dt=2e-3,
        limits=[limit],
        joint_limits=True,
        max_error=10.0,
    )
    report = run.collision_report
    said_so = not run.success or report["relaxed_steps"] > 0
    closest = report["min_distance"]
    assert said_so or closest is None or closest >= MARGIN - 1e-3, report
    assert math.isfinite(float(np.max(np.abs(run.q))))


# ------------------------------------------------------------------- experiment files
def test_collision_tables_are_checked(tmp_path):
    from aik_pin.experiment import load_experiment

    base = (examples_dir() / "panda_obstacle.toml").read_text()
    exp = load_experiment(base)
    assert exp.collision is not None and exp.collision.margin == MARGIN
    assert [o.shape for o in exp.obstacles] == ["box"]
    for old, new, message in (
        ('shape = "box"', 'shape = "cone"', "unknown obstacle shape"),
        ("margin = 0.02 ", "margin = 0.2 ", "margin < influence"),
        ("self = true", 'self = "yes"', "true or false"),
        ("size = [0.2, 0.1, 0.12]", "size = [0.2, 0.1]", r"\[x, y, z\]"),
        ("obstacles = true", "obstacles = true\nspeed = 1.0", "speed"),
    ):
        assert old in base
        with pytest.raises(InvalidExperiment, match=message):
            load_experiment(base.replace(old, new, 1))
    single = (examples_dir() / "panda_joint_limits.toml").read_text()
    with pytest.raises(InvalidExperiment, match=r"\[collision\] applies to files with"):
        load_experiment(single + "\n[collision]\nmargin = 0.02\n")


def test_run_json_and_table_carry_the_collision_verdict(tmp_path, capsys):
    """``aik-pin run`` of a short cut of examples/panda_obstacle.toml: the table's column and
    ``--json``'s ``collision`` of each controller."""
    import json

    from aik_pin.cli import main

    text = (examples_dir() / "panda_obstacle.toml").read_text()
    short = text.replace("duration = 3.0", "duration = 0.02")
    short = short[: short.index("# The gains of panda_circle.toml")]  # tik only
    path = tmp_path / "short.toml"
    path.write_text(short)
    assert main(["run", str(path), "--json", "--quiet"]) == 0
    record = json.loads(capsys.readouterr().out)
    (tik,) = record["controllers"]
    collision = tik["collision"]
    assert collision["free"] is True and collision["margin"] == MARGIN
    assert collision["min_distance"] > MARGIN and len(collision["pair"]) == 2
    assert record["tables"]["obstacle"][0]["shape"] == "box"
    assert main(["run", str(path), "--quiet"]) == 0
    table = capsys.readouterr().out
    assert "collision" in table.splitlines()[1] and "free " in table


@pytest.mark.slow
def test_law_states_stop_while_an_obstacle_holds_the_arm(monkeypatch):
    """CSOSM-AIK's integral, ``s`` and ``zeta_hat`` stop growing while the wall holds the
    ball on the x axis; without the anti-windup they keep integrating the error."""
    from aik_pin.ik.stack import TaskStack

    law = aik_pin.CSOSMAIK(Kp=1600.0, Kd=80.0, Ki=6400.0, K1=20.0)
    held = run_point(law, avoid=True, duration=1.0)
    states = held.tasks[0].states
    late = held.t >= 0.6  # the ball waits at the margin from about 0.3 s
    assert held.q[late, 0] == pytest.approx(0.18, abs=1e-4)
    for name in ("integral", "s", "zeta_hat"):
        x = states[name][late, 0]
        assert np.ptp(x) < 1e-9 * max(1.0, abs(x[0])), name
    monkeypatch.setattr(TaskStack, "held_rates", lambda stack, y: stack._rates.copy())
    wound = run_point(law, avoid=True, duration=1.0)
    grown = wound.tasks[0].states["integral"][:, 0]
    assert grown[-1] > 2.0 * states["integral"][-1, 0]


def test_moving_obstacle_table_and_one_solve():
    """An ``[[obstacle]]`` with a ``line`` moves; ``aik_pin.solve`` takes the limit too."""
    from aik_pin.experiment import load_experiment

    text = (examples_dir() / "panda_obstacle.toml").read_text()
    moving = text.replace(
        "position = [-0.4393, 0.2728, 0.4869]    # its near face 3 cm inside the circle's "
        "far point",
        "position = [-0.4393, 0.2728, 0.4869]\nline = { end = [-0.4393, 0.6, 0.4869], "
        "duration = 2.0 }",
    )
    assert moving != text
    (box,) = load_experiment(moving).obstacles
    assert box.moving and np.allclose(box.state(1.0)[1], [0.0, (0.6 - 0.2728) / 2.0, 0.0])
    with pytest.raises(InvalidExperiment, match="line"):
        load_experiment(moving.replace("duration = 2.0 }", "duration = -2.0 }"))
    arm = point_mass()
    limit = CollisionLimit(arm, MARGIN, INFLUENCE, obstacles=[wall()])
    snap = aik_pin.Snapshot(arm.model).update([0.17, 0.0, 0.0], [0.0, 0.0, 0.0])
    task = FrameTask("ball", "position", position=[0.6, 0.0, 0.0])
    step = aik_pin.solve(snap, [task], [limit], h=0.01)  # CLIK, K = 1/h: 43 cm in one step
    assert step.limited and step.command[0] == pytest.approx(
        DAMPER_SPEED * (0.03 - MARGIN) / (INFLUENCE - MARGIN), rel=1e-6
    )

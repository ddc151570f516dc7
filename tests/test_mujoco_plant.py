"""Tests of ``MuJoCoPlant`` on its own (:mod:`aik_pin.plants`): its model, joint servos, edits,
bad input.

Second opinion: Pinocchio. MuJoCo's joint-space inertia (``mj_fullM``) and bias forces
(``qfrc_bias``) must equal ``pin.crba`` and ``pin.rnea(q, v, 0)`` on random states, and with
exact inertias a computed-torque plant must do what an exact double integrator does.
"""

from __future__ import annotations

import os
import sys
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from aik_pin import AikPinError, InvalidInput, robots
from aik_pin.errors import InvalidDynamics, MissingExtra
from aik_pin.model import urdfgen

if os.environ.get("CI"):
    import mujoco  # noqa: F401  CI installs the [mujoco] extra: these tests must run there
else:
    pytest.importorskip("mujoco")

from aik_pin.plants import MuJoCoPlant  # noqa: E402

pytestmark = pytest.mark.mujoco


def _continuous_arm() -> robots.Arm:
    """The three-link arm with a continuous (unbounded, nq = 2) middle joint."""
    text = urdfgen.three_link_urdf((0.5, 0.5, 0.5))
    text = text.replace('name="joint2" type="revolute"', 'name="joint2" type="continuous"')
    return robots.load_arm(text, "ee", "planar", name="three-link-continuous")


ARMS = {
    "three_link": robots.three_link,
    "continuous": _continuous_arm,
    "ur5": lambda: robots.example("ur5"),
    "panda": lambda: robots.example("panda"),
}


def _pinocchio_dynamics(model: pin.Model, q: np.ndarray, v: np.ndarray):
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    return mass, np.asarray(pin.rnea(model, data, q, v, np.zeros(model.nv)))


def _reset(plant: MuJoCoPlant, arm, q=None, v=None) -> np.ndarray:
    q = robots.random_configurations(arm, 1, seed=3)[0] if q is None else q
    plant.reset(arm, q, np.zeros(arm.nv) if v is None else v)
    return q


@pytest.mark.parametrize("name", sorted(ARMS))
def test_mass_matrix_and_bias_forces_match_pinocchio(name):
    arm = ARMS[name]()
    plant = MuJoCoPlant()
    _reset(plant, arm)
    rng = np.random.default_rng(11)
    for q in robots.random_configurations(arm, 8, seed=5):
        v = rng.normal(scale=2.0, size=arm.nv)
        mass, bias = plant.mass_matrix(q, v)
        mass_pin, bias_pin = _pinocchio_dynamics(arm.model, q, v)
        np.testing.assert_allclose(mass, mass_pin, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(bias, bias_pin, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(
            plant.frame_position(q), arm.placement(q).translation, atol=1e-12
        )


def test_payload_and_mass_scale_change_mujoco_only():
    arm = robots.example("ur5")
    plant = MuJoCoPlant(payload=0.5, mass_scale=1.2)
    _reset(plant, arm)
    # the same edits made by hand on a Pinocchio copy: every inertia scaled, then a solid
    # sphere (radius 2 cm) at the end-effector frame added to its parent joint's body
    edited = arm.model.copy()
    for j in range(1, edited.njoints):
        edited.inertias[j] = pin.Inertia(
            1.2 * edited.inertias[j].mass,
            edited.inertias[j].lever,
            1.2 * edited.inertias[j].inertia,
        )
    frame = edited.frames[arm.frame_id]
    sphere = pin.Inertia(0.5, np.zeros(3), np.eye(3) * 0.4 * 0.5 * 0.02**2)
    edited.inertias[frame.parentJoint] += frame.placement.act(sphere)
    q = robots.random_configurations(arm, 1, seed=9)[0]
    v = np.linspace(-1.0, 1.0, arm.nv)
    mass, bias = plant.mass_matrix(q, v)
    mass_pin, bias_pin = _pinocchio_dynamics(edited, q, v)
    np.testing.assert_allclose(mass, mass_pin, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bias, bias_pin, rtol=1e-9, atol=1e-9)
    # the joint controller keeps the nominal model
    nominal, _ = _pinocchio_dynamics(arm.model, q, v)
    assert plant.controller.model is not None
    controller_mass, _ = _pinocchio_dynamics(plant.controller.model, q, v)
    np.testing.assert_allclose(controller_mass, nominal, rtol=1e-12)
    assert not np.allclose(mass, nominal, rtol=1e-3)


def test_damping_and_friction_replace_the_urdf_values():
    arm = robots.example("panda")  # its URDF has damping 0.003 on every joint
    plant = MuJoCoPlant()
    _reset(plant, arm)
    assert np.all(plant.model.dof_damping == 0.0) and np.all(plant.model.dof_frictionloss == 0)
    damping = tuple(0.1 * (i + 1) for i in range(arm.nv))
    plant = MuJoCoPlant(joint_damping=damping, friction=0.4)
    _reset(plant, arm)
    np.testing.assert_allclose(plant.model.dof_damping, damping)
    np.testing.assert_allclose(plant.model.dof_frictionloss, 0.4)
    with pytest.raises(InvalidInput, match="damping of 1 or 7 numbers"):
        _reset(MuJoCoPlant(joint_damping=(0.1, 0.2)), arm)


def _follow(arm, plant: MuJoCoPlant, seconds: float = 1.5, dt: float = 1e-3):
    """A joint-space PD loop on a sinusoidal reference, on the plant and on the kinematic
    plant of ``track()`` (semi-implicit Euler); the largest gap between them [rad]."""
    q0 = robots.random_configurations(arm, 1, seed=3)[0]
    amplitude, omega = 0.3, 3.0
    v0 = np.full(arm.nv, amplitude * omega)
    _reset(plant, arm, q0, v0)
    theta0 = plant.joints.angles(q0)
    q, v, theta_k, v_k = q0, v0, theta0.copy(), v0.copy()
    gap = 0.0
    for k in range(int(round(seconds / dt))):
        t = k * dt
        ref = theta0 + amplitude * np.sin(omega * t)
        vref = amplitude * omega * np.cos(omega * t)
        aref = -amplitude * omega**2 * np.sin(omega * t)
        acc = aref + 40.0 * (vref - v) + 400.0 * (ref - plant.joints.angles(q))
        acc_k = aref + 40.0 * (vref - v_k) + 400.0 * (ref - theta_k)
        q, v = plant.advance(SimpleNamespace(qddot=acc), dt)
        v_k = v_k + dt * acc_k
        theta_k = theta_k + dt * v_k
        gap = max(gap, float(np.max(np.abs(plant.joints.angles(q) - theta_k))))
    return gap


@pytest.mark.parametrize("name", ["panda", "continuous"])
def test_computed_torque_with_exact_inertias_lands_on_the_kinematic_plant(name):
    # the servo's reference is MuJoCo's own discrete trajectory to the kinematic plant's
    # next state, and MuJoCo's M and bias equal Pinocchio's: the gap is round-off
    # (measured 4.4e-15 rad on both arms)
    assert _follow(ARMS[name](), MuJoCoPlant()) < 1e-10


def test_independent_joint_pd_leaves_the_coupling_to_the_feedback():
    # exact inertias, but the PD servo ignores the off-diagonal inertia and the Coriolis
    # torques (measured 0.028 rad on the Panda): worse than computed torque, still bounded
    gap = _follow(robots.example("panda"), MuJoCoPlant("pd-feedforward"))
    assert 1e-3 < gap < 0.1


def test_payload_makes_computed_torque_wrong():
    arm = robots.example("ur5")
    exact = _follow(arm, MuJoCoPlant())
    heavy = _follow(arm, MuJoCoPlant(payload=0.5))  # measured 0.013 rad
    assert heavy > 1e-3 > 1e6 * exact


def test_record_states_both_rates():
    arm = robots.three_link()
    plant = MuJoCoPlant("pd-feedforward", timestep=3e-4, payload=0.5)
    _reset(plant, arm)
    plant.advance(SimpleNamespace(qddot=np.zeros(arm.nv)), 1e-3)
    record = plant.record()
    assert record["engine"] == "mujoco" and record["control_period"] == 1e-3
    assert record["substeps"] == 4 and record["mujoco_timestep"] == pytest.approx(2.5e-4)
    assert record["timestep"] == 3e-4 and record["joint_controller"]["law"] == "pd-feedforward"
    assert record["uncertainty"]["payload"] == 0.5


def test_kinematic_mismatch_is_refused():
    arm = robots.three_link()
    plant = MuJoCoPlant(urdf=urdfgen.three_link_urdf((0.6, 0.5, 0.5)))
    with pytest.raises(InvalidInput, match="0.1 m away"):
        _reset(plant, arm)


def _three_link_text() -> str:
    return urdfgen.three_link_urdf((0.5, 0.5, 0.5))


def test_link_without_inertia_is_named():
    text = _three_link_text()
    start = text.index('<link name="link2">')
    inertial = text.index("<inertial>", start)
    end = text.index("</inertial>", inertial) + len("</inertial>")
    arm = robots.load_arm(text[:inertial] + text[end:], "ee", "planar")
    with pytest.raises(InvalidDynamics, match="link 'link2' \\(moved by joint 'joint2'\\)"):
        _reset(MuJoCoPlant(), arm)


def test_urdf_mujoco_refuses_names_the_link():
    text = _three_link_text()
    start = text.index('<link name="link3">')
    bad = text[:start] + text[start:].replace('izz="0.001"', 'izz="0.01"', 1)
    arm = robots.load_arm(bad, "ee", "planar")
    with pytest.raises(InvalidDynamics, match="MuJoCo cannot load .*link 'link3': inertia must"):
        _reset(MuJoCoPlant(), arm)


def test_arm_without_urdf_text():
    arm = robots.three_link()
    bare = robots.Arm(arm.model, arm.frame, arm.task)
    with pytest.raises(InvalidDynamics, match="carries no URDF text"):
        _reset(MuJoCoPlant(), bare)


def test_bad_arguments():
    with pytest.raises(InvalidInput, match="timestep"):
        MuJoCoPlant(timestep=0.0)
    with pytest.raises(AikPinError, match="unknown joint controller 'pid'"):
        MuJoCoPlant("pid")
    with pytest.raises(InvalidInput, match="payload >= 0"):
        MuJoCoPlant(payload=-1.0)
    with pytest.raises(InvalidInput, match="bandwidth"):
        MuJoCoPlant(joint_bandwidth=-3.0)


def test_without_the_extra_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    with pytest.raises(MissingExtra, match=r'pip install "aik_pin\[mujoco\]"') as info:
        MuJoCoPlant()
    assert isinstance(info.value, ImportError)


@pytest.mark.parametrize(
    ("edit", "expected", "tolerance"),
    [
        # joint 3 of the three-link arm: inertia 0.001 kg m^2, the servo asks 2 rad/s^2,
        # i.e. 0.002 N m; its velocity after 50 ms [rad/s]:
        ({}, 0.1, 1e-9),  # no loss: 2 * 0.05
        ({"friction": 0.0005}, 0.075, 0.0075),  # Coulomb: (0.002 - 0.0005) / 0.001 * 0.05
        ({"friction": 0.05}, 0.0, 0.005),  # friction above the torque: it sticks
        ({"joint_damping": 0.5}, 0.004, 0.0006),  # time constant 2 ms: v -> 0.002 / 0.5
    ],
)
def test_friction_and_damping_act_on_the_mujoco_arm(edit, expected, tolerance):
    arm = robots.three_link()
    plant = MuJoCoPlant(**edit)
    _reset(plant, arm, np.array([0.3, 0.5, -0.4]))
    for _ in range(50):
        _, v = plant.advance(SimpleNamespace(qddot=np.array([0.0, 0.0, 2.0])), 1e-3)
    # the servo's feedback (restarted at every tick) adds a few percent; MuJoCo's dry
    # friction is a soft constraint, so a stuck joint creeps slightly
    assert abs(v[2] - expected) <= tolerance


def test_a_blow_up_ends_in_nan_with_mujocos_warning_and_no_log_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo's default handler would write MUJOCO_LOG.TXT here
    arm = robots.three_link()
    plant = MuJoCoPlant(mass_scale=1e-9)  # the servo's torques hit an almost massless arm
    _reset(plant, arm, np.array([0.3, 0.5, -0.4]))
    q, v = plant.advance(SimpleNamespace(qddot=np.full(3, 1e4)), 1e-3)
    assert not np.any(np.isfinite(q)) and not np.any(np.isfinite(v))
    assert "unstable" in plant.record()["warning"]
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    _reset(plant, arm, np.array([0.3, 0.5, -0.4]))  # a reset starts afresh
    assert plant.record()["warning"] is None
    assert np.all(np.isfinite(plant.advance(SimpleNamespace(qddot=np.zeros(3)), 1e-3)[0]))


def test_joint_values_beyond_mujocos_bound_are_refused():
    with pytest.raises(InvalidInput, match="MuJoCo simulates joint values below 1e"):
        _reset(MuJoCoPlant(), robots.three_link(), np.array([0.0, 0.0, 1.2e21]))

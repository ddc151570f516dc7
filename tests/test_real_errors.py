"""The errors of a real robot's signals (:mod:`aik_pin.uncertainty.signals`): noise,
quantization, delay and a servo's lag, against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

import aik_pin as ap
from aik_pin import trajectories as tr
from aik_pin.errors import InvalidExperiment, InvalidInput
from aik_pin.model import robots
from aik_pin.uncertainty import Delay, MeasurementNoise, Quantization, ServoLag, from_table
from aik_pin.uncertainty.signals import SignalChain, step_response

Q0 = [math.pi, -math.pi / 2, -math.pi / 2]


@pytest.fixture(scope="module")
def arm() -> ap.Arm:
    return robots.three_link()


def _run(arm: ap.Arm, uncertainty, law=None, duration: float = 0.3) -> ap.TrackingResult:
    law = law if law is not None else ap.TIK([400.0] * 3, [40.0] * 3)
    return ap.track(
        arm, tr.preset("paper-three-link"), law, q0=Q0, duration=duration, dt=1e-3,
        uncertainty=uncertainty,
    )  # fmt: skip


def _chain(errors, n: int = 3, order: int = 2) -> SignalChain:
    return SignalChain(errors, n, n, 3, np.zeros(n), np.zeros(n), order)


# ------------------------------------------------------------------------------ noise
def test_joint_noise_is_the_seeded_gaussian_draw():
    chain = _chain([MeasurementNoise(std=[0.1, 0.2, 0.3], on="joints", seed=5)])
    rng = np.random.default_rng(5)
    q = np.array([1.0, 2.0, 3.0])
    for _ in range(4):
        expected = q + np.array([0.1, 0.2, 0.3]) * rng.standard_normal(3)
        qm, vm = chain.measure(0.0, q, np.zeros(3))
        np.testing.assert_array_equal(qm, expected)
        np.testing.assert_array_equal(vm, np.zeros(3))


def test_noise_is_seeded_and_reproducible(arm: ap.Arm):
    for on in ("task", "joints"):
        first = _run(arm, MeasurementNoise(std=1e-3, on=on, seed=3))
        again = _run(arm, MeasurementNoise(std=1e-3, on=on, seed=3))
        other = _run(arm, MeasurementNoise(std=1e-3, on=on, seed=4))
        np.testing.assert_array_equal(first.q, again.q)
        np.testing.assert_array_equal(first.error, again.error)
        assert not np.array_equal(first.q, other.q)


def test_task_noise_before_at_changes_nothing(arm: ap.Arm):
    clean = _run(arm, None)
    late = _run(arm, MeasurementNoise(std=1e-2, on="task", seed=1, at=0.2))
    before = clean.t < 0.2
    np.testing.assert_allclose(late.q[before], clean.q[before], rtol=0, atol=1e-12)
    assert np.abs(late.q[~before] - clean.q[~before]).max() > 1e-6


# ------------------------------------------------------------------------------ delay
@pytest.mark.parametrize("ticks", [0, 1, 2, 5])
def test_measurement_delay_shifts_the_signal_by_exactly_n_ticks(ticks: int):
    chain = _chain([Delay(measure_ticks=ticks)])
    seen = [chain.measure(0.0, np.full(3, float(k)), np.full(3, -float(k))) for k in range(12)]
    for k, (qm, vm) in enumerate(seen):
        np.testing.assert_array_equal(qm, np.full(3, float(max(k - ticks, 0))))
        np.testing.assert_array_equal(vm, np.full(3, -float(max(k - ticks, 0))))


@pytest.mark.parametrize("ticks", [1, 3])
def test_command_delay_acts_exactly_m_ticks_late(arm: ap.Arm, ticks: int):
    """The joints accelerate at tick k by the law's command of tick k - M (zero before)."""
    r = _run(arm, Delay(command_ticks=ticks), duration=0.05)
    applied = np.diff(r.qdot, axis=0) / r.dt
    np.testing.assert_allclose(applied[:ticks], 0.0, atol=1e-9)
    np.testing.assert_allclose(applied[ticks:], r.qddot[: -ticks - 1], rtol=1e-9, atol=1e-6)


def test_no_delay_is_the_plain_run(arm: ap.Arm):
    plain, chained = _run(arm, None), _run(arm, Delay(0, 0))
    np.testing.assert_array_equal(plain.q, chained.q)
    np.testing.assert_array_equal(plain.error, chained.error)
    assert chained.uncertainty[0]["kind"] == "delay"


def test_measurement_delay_makes_the_error_a_lag_of_the_path(arm: ap.Arm):
    """CLIK told the pose 5 ms late tracks the circle about 5 ms behind: its error after
    the transient is near |xdot_d| * 5 ms, against a fraction of that without delay."""
    law = ap.CLIK([20.0] * 3)
    late = _run(arm, Delay(measure_ticks=5), law=law, duration=1.0)
    speed = 2 * math.pi * 0.25 / 2.0  # the circle: radius 0.25 m, period 2 s [m/s]
    worst = float(np.max(late.metrics["max_abs_after"][:2]))
    assert 0.5 * speed * 5e-3 < worst < 3 * speed * 5e-3


# ----------------------------------------------------------------------- quantization
def test_quantization_rounds_to_the_resolution():
    res = 2 * math.pi / 4096
    chain = _chain([Quantization(resolution=res)])
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.uniform(-4, 4, 3)
        qm, _ = chain.measure(0.0, q, np.zeros(3))
        counts = qm / res
        np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-9)
        assert np.all(np.abs(qm - q) <= res / 2 + 1e-15)


def test_quantization_per_joint_resolution():
    chain = _chain([Quantization(resolution=[0.1, 0.5, 1.0])])
    qm, _ = chain.measure(0.0, np.array([0.26, 0.74, -1.6]), np.zeros(3))
    np.testing.assert_allclose(qm, [0.3, 0.5, -2.0])


# ------------------------------------------------------------------------- servo lag
@pytest.mark.parametrize(
    "servo",
    [
        ServoLag(bandwidth=30.0),
        ServoLag(bandwidth=30.0, order=2),
        ServoLag(bandwidth=30.0, order=2, damping=0.4),
        ServoLag(bandwidth=30.0, order=2, damping=2.5),
    ],
    ids=["first", "critical", "under", "over"],
)
def test_servo_lag_matches_its_closed_form_step_response(servo: ServoLag):
    dt, n = 1e-3, 400
    chain = _chain([servo], order=1)
    chain.reference[:] = 1.0  # a unit step of the commanded path at t = 0; command 0
    q, v = np.zeros(3), np.zeros(3)
    out = [q[0]]
    for _ in range(n):
        q, v = chain.advance(q, v, np.zeros(3), dt)
        out.append(q[0])
    t = dt * np.arange(n + 1)
    np.testing.assert_allclose(out, step_response(servo, t), rtol=0, atol=1e-12)


def test_second_order_step_response_against_a_fine_integration():
    """The closed forms themselves, against RK4 of q'' = w^2 (1 - q) - 2 zeta w q'."""
    for zeta in (0.4, 1.0, 2.5):
        servo, w, h = ServoLag(bandwidth=10.0, order=2, damping=zeta), 10.0, 1e-4
        s = np.zeros(2)

        def f(s, w=w, zeta=zeta):
            return np.array([s[1], w * w * (1 - s[0]) - 2 * zeta * w * s[1]])

        for _ in range(5000):
            k1 = f(s)
            k2 = f(s + h / 2 * k1)
            k3 = f(s + h / 2 * k2)
            k4 = f(s + h * k3)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        assert float(step_response(servo, 0.5)) == pytest.approx(s[0], abs=1e-9)


def test_servo_lag_slows_the_tracking(arm: ap.Arm):
    law = ap.CLIK([20.0] * 3)
    ideal = _run(arm, None, law=law, duration=1.0)
    slow = _run(arm, ServoLag(bandwidth=20.0), law=law, duration=1.0)
    assert slow.success
    late = float(np.max(slow.metrics["max_abs_after"][:2]))
    assert late > 3 * float(np.max(ideal.metrics["max_abs_after"][:2]))


# ------------------------------------------------------------------- files and refusals
@pytest.mark.parametrize(
    "table",
    [
        {"kind": "measurement-noise", "std": 0.001, "on": "joints", "seed": 4},
        {"kind": "measurement-noise", "std": [0.001, 0.002, 0.003], "on": "task", "seed": 0},
        {"kind": "quantization", "resolution": 0.0015},
        {"kind": "delay", "measure_ticks": 2, "command_ticks": 1},
        {"kind": "servo-lag", "bandwidth": 40.0, "order": 2, "damping": 0.7},
    ],
)
def test_tables_round_trip(table: dict):
    made = from_table(table)
    record = made.record()
    assert from_table(record).record() == record
    assert {k: v for k, v in record.items() if k != "at"} == table


@pytest.mark.parametrize(
    ("table", "says"),
    [
        ({"kind": "measurement-noise", "std": 0.1, "sigma": 1}, "unknown key 'sigma'"),
        ({"kind": "measurement-noise", "std": 0.1, "on": "pose"}, "on = 'task' or 'joints'"),
        ({"kind": "measurement-noise", "std": -0.1}, "std >= 0"),
        ({"kind": "measurement-noise", "std": 0.1, "seed": -1}, "seed as an integer >= 0"),
        ({"kind": "measurement-noise", "std": 0.1, "target": "plant"}, "takes no target"),
        ({"kind": "quantization", "resolution": 0.0}, "resolution"),
        ({"kind": "quantization", "resolution": [0.1, "a"]}, "resolution"),
        ({"kind": "delay", "measure_ticks": 1.5}, "'measure_ticks' must be int"),
        ({"kind": "delay", "command_ticks": -2}, "command_ticks as an integer >= 0"),
        ({"kind": "delay", "measure_ticks": 1, "at": 0.5}, "delay acts from the start"),
        ({"kind": "servo-lag", "bandwidth": 0}, "bandwidth > 0"),
        ({"kind": "servo-lag", "bandwidth": 10.0, "order": 3}, "order = 1 or 2"),
        ({"kind": "servo-lag", "bandwidth": 10.0, "tau": 0.1}, "unknown key 'tau'"),
    ],
)
def test_bad_tables_are_refused_in_one_line(table: dict, says: str):
    with pytest.raises(InvalidExperiment, match=says) as info:
        from_table(table)
    assert "\n" not in str(info.value)


def test_sizes_that_do_not_fit_the_arm_are_refused(arm: ap.Arm):
    with pytest.raises(InvalidInput, match="std with 1 or 3 values"):
        _run(arm, MeasurementNoise(std=[0.1, 0.2], on="joints"))
    with pytest.raises(InvalidInput, match="at most one 'delay'"):
        _run(arm, [Delay(1), Delay(2)])


def test_paths_that_do_not_apply_them_refuse_them(arm: ap.Arm):
    noise = MeasurementNoise(std=1e-3)
    with pytest.raises(InvalidInput, match="applied by aik_pin.track"):
        ap.Tracker(arm, tr.preset("paper-three-link"), ap.TIK([400.0] * 3, [40.0] * 3),
                   uncertainty=noise)  # fmt: skip
    with pytest.raises(InvalidInput, match="semi-implicit Euler, not with integrator 'rk4'"):
        ap.track(arm, tr.preset("paper-three-link"), ap.CLIK([20.0] * 3), q0=Q0,
                 duration=0.01, dt=1e-3, uncertainty=noise, integrator="rk4")  # fmt: skip

"""Tests of :class:`aik_pin.TrackingResult` (:mod:`aik_pin.sim.results`) and its metrics:
frozen, read-only data, saving and loading, broken files, file modes.

Second opinions: ``np.trapezoid`` and closed forms for the metrics.
"""

from __future__ import annotations

import dataclasses
import json
import math
import stat
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import aik_pin
from conftest import THREE_LINK_Q0

from aik_pin import CSOSMAIK, SOSMIK, Arm, ResultFileError, TrackingResult, track
from aik_pin import trajectories as tr
from aik_pin.sim.metrics import tracking_metrics
from aik_pin.sim.results import ARRAYS, jsonable
from aik_pin.uncertainty import LinkLengths


@pytest.fixture(scope="module")
def result(three_link: Arm) -> TrackingResult:
    law = CSOSMAIK(450.0, 200.0, 400.0, 150.0)
    return track(
        three_link, tr.preset("paper-three-link"), law, q0=THREE_LINK_Q0, duration=0.5, dt=1e-3
    )


def _hand_made(t: np.ndarray, error: np.ndarray, qddot: np.ndarray) -> TrackingResult:
    n, m = error.shape
    zeros = np.zeros((n, m))
    return TrackingResult(
        t=t,
        q=np.zeros((n, qddot.shape[1])),
        qdot=np.zeros((n, qddot.shape[1])),
        qddot=qddot,
        x=zeros,
        x_d=error,
        xdot=zeros,
        xdot_d=zeros,
        error=error,
        damping_factor=np.zeros(n),
        unreachable=np.zeros(n, dtype=bool),
        states={"s": zeros},
        axes=tuple(f"a{i}" for i in range(m)),
        units=("m",) * m,
        joint_names=tuple(f"j{i}" for i in range(qddot.shape[1])),
        law="hand",
        options={"law": "hand"},
        uncertainty=(),
        integrator="none",
        dt=float(t[1] - t[0]),
        success=True,
        message="ok",
        metrics=tracking_metrics(t, error, qddot),
    )


# ----------------------------------------------------------------------- read-only
@pytest.mark.parametrize("name", ARRAYS)
def test_arrays_are_read_only(result: TrackingResult, name: str):
    arr = getattr(result, name)
    with pytest.raises(ValueError):
        arr[0] = 1
    with pytest.raises(ValueError):
        result.states["s"][0] = 1.0
    with pytest.raises(ValueError):
        result.metrics["ISE"][0] = 1.0
    with pytest.raises(TypeError):
        result.states["new"] = np.zeros(1)  # type: ignore[index]


def test_result_is_frozen_and_does_not_alias_inputs():
    t = np.linspace(0, 1, 11)
    err = np.zeros((11, 2))
    res = _hand_made(t, err, np.zeros((11, 2)))
    err[0, 0] = 5.0  # the caller's array stays writable and is not the result's
    assert res.error[0, 0] == 0.0
    with pytest.raises(AttributeError):
        res.success = False  # type: ignore[misc]


# ----------------------------------------------------------------------- files
def test_save_load_round_trip(result: TrackingResult, tmp_path: Path):
    npz, sidecar = result.save(tmp_path / "run")
    assert npz.exists() and sidecar.exists()
    loaded = TrackingResult.load(tmp_path / "run.json")
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(result, name))
        assert getattr(loaded, name).dtype == getattr(result, name).dtype
        assert not getattr(loaded, name).flags.writeable
    assert set(loaded.states) == set(result.states)
    for k in result.states:
        np.testing.assert_array_equal(loaded.states[k], result.states[k])
    assert set(loaded.metrics) == set(result.metrics)
    for k in result.metrics:
        np.testing.assert_array_equal(loaded.metrics[k], result.metrics[k])
    for name in ("axes", "units", "joint_names", "law", "integrator", "dt", "success"):
        assert getattr(loaded, name) == getattr(result, name), name
    for name in ("message", "arm", "frame", "task", "label", "warnings"):
        assert getattr(loaded, name) == getattr(result, name), name
    assert json.loads(json.dumps(jsonable(loaded.options))) == json.loads(
        json.dumps(jsonable(result.options))
    )
    assert list(loaded.uncertainty) == [dict(u) for u in result.uncertainty]


def test_save_leaves_no_temporary_files(result: TrackingResult, tmp_path: Path):
    result.save(tmp_path / "a")
    result.save(tmp_path / "a.npz")  # overwrite through the other suffix
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.npz"]


def test_truncated_npz_raises(result: TrackingResult, tmp_path: Path):
    npz, _ = result.save(tmp_path / "run")
    data = npz.read_bytes()
    npz.write_bytes(data[: len(data) // 2])
    with pytest.raises(ResultFileError):
        TrackingResult.load(tmp_path / "run")


def test_missing_npz_raises(result: TrackingResult, tmp_path: Path):
    npz, _ = result.save(tmp_path / "run")
    npz.unlink()
    with pytest.raises(ResultFileError):
        TrackingResult.load(tmp_path / "run")


@pytest.mark.parametrize(
    "text",
    ['{"format": "someone-else/1", "law": "tik"}', "[1, 2, 3]", "{not json", ""],
)
def test_foreign_sidecar_raises(result: TrackingResult, tmp_path: Path, text: str):
    _, sidecar = result.save(tmp_path / "run")
    sidecar.write_text(text)
    with pytest.raises(ResultFileError):
        TrackingResult.load(tmp_path / "run")


def test_sidecar_missing_keys_raises(result: TrackingResult, tmp_path: Path):
    _, sidecar = result.save(tmp_path / "run")
    meta = json.loads(sidecar.read_text())
    del meta["metrics"]
    sidecar.write_text(json.dumps(meta))
    with pytest.raises(ResultFileError):
        TrackingResult.load(tmp_path / "run")


def test_missing_files_raise(tmp_path: Path):
    with pytest.raises(ResultFileError):
        TrackingResult.load(tmp_path / "nothing")


# ----------------------------------------------------------------------- metrics
def test_metrics_equal_independent_trapezoids():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 3, 400))  # uneven steps
    err = np.stack([np.sin(3 * t) * np.exp(-t), 0.1 * np.cos(t) + rng.normal(0, 0.01, t.size)], 1)
    qdd = rng.normal(size=(t.size, 3))
    met = tracking_metrics(t, err, qdd)
    span = t[-1] - t[0]
    ise = np.trapezoid(err**2, t, axis=0)
    np.testing.assert_allclose(met["ISE"], ise, rtol=1e-12)
    np.testing.assert_allclose(met["IAE"], np.trapezoid(np.abs(err), t, axis=0), rtol=1e-12)
    itae = np.trapezoid((t - t[0])[:, None] * np.abs(err), t, axis=0)
    np.testing.assert_allclose(met["ITAE"], itae, rtol=1e-12)
    np.testing.assert_allclose(met["max_abs"], np.abs(err).max(axis=0), rtol=0)
    np.testing.assert_allclose(met["RMS"], np.sqrt(ise / span), rtol=1e-12)
    tv = np.sum(np.linalg.norm(np.diff(qdd, axis=0), axis=1)) / span
    np.testing.assert_allclose(met["chattering"], tv, rtol=1e-12)
    assert met["chattering"].shape == ()


def test_metrics_of_a_hand_made_result_against_closed_forms():
    """e = (sin t, 0.5) on [0, 2 pi]: ISE = (pi, pi/2), IAE = (4, pi),
    ITAE = (4 pi, pi^2), with the trapezoid error O(dt^2) (dt = 2 pi / 20000)."""
    t = np.linspace(0, 2 * math.pi, 20001)
    err = np.stack([np.sin(t), np.full_like(t, 0.5)], axis=1)
    qdd = np.stack([np.sin(t), np.zeros_like(t)], axis=1)  # total variation 4
    res = _hand_made(t, err, qdd)
    dt = t[1] - t[0]
    tol = 10 * dt**2
    np.testing.assert_allclose(res.metrics["ISE"], [math.pi, math.pi / 2], atol=tol)
    np.testing.assert_allclose(res.metrics["IAE"], [4.0, math.pi], atol=tol)
    # |sin| has kinks at multiples of pi, where the trapezoid error is O(dt^2) too
    np.testing.assert_allclose(res.metrics["ITAE"], [4 * math.pi, math.pi**2], atol=10 * tol)
    np.testing.assert_allclose(res.metrics["RMS"], [math.sqrt(0.5), 0.5], atol=tol)
    np.testing.assert_allclose(res.metrics["max_abs"], [1.0, 0.5], atol=1e-8)
    np.testing.assert_allclose(res.metrics["chattering"], 4 / (2 * math.pi), atol=tol)


def test_chattering_of_an_alternating_command():
    """qddot = +-1 every step: total variation 2 per step, so the index is 2 / dt."""
    for dt in (1e-3, 5e-4):
        t = np.arange(0, 1 + dt / 2, dt)
        qdd = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)[:, None]
        met = tracking_metrics(t, np.zeros((t.size, 1)), qdd)
        assert float(met["chattering"]) == pytest.approx(2.0 / dt, rel=1e-9)


def test_track_metrics_are_recomputable(result: TrackingResult):
    """The metrics stored by track() are those of its recorded error and qddot."""
    ise = np.trapezoid(np.asarray(result.error) ** 2, result.t, axis=0)
    np.testing.assert_allclose(result.metrics["ISE"], ise, rtol=1e-12)
    iae = np.trapezoid(np.abs(result.error), result.t, axis=0)
    np.testing.assert_allclose(result.metrics["IAE"], iae, rtol=1e-12)


def test_dotted_stems_do_not_collide(result: TrackingResult, tmp_path: Path):
    # stems such as "sweep_0.5" and "sweep_0.25" must name different files
    first, _ = result.save(tmp_path / "sweep_scale0.5")
    second, _ = result.save(tmp_path / "sweep_scale0.25")
    assert first.name == "sweep_scale0.5.npz"
    assert second.name == "sweep_scale0.25.npz"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "sweep_scale0.25.json",
        "sweep_scale0.25.npz",
        "sweep_scale0.5.json",
        "sweep_scale0.5.npz",
    ]
    assert TrackingResult.load(tmp_path / "sweep_scale0.5").steps == result.steps


# ---------------------------------------------------------- frozen results and their files
@pytest.fixture(scope="module")
def perturbed(three_link: Arm) -> TrackingResult:
    return track(
        three_link,
        tr.preset("paper-three-link"),
        SOSMIK([450, 450, 400], 250, 300, 150, 600),
        q0=THREE_LINK_Q0,
        duration=0.05,
        dt=1e-3,
        uncertainty=LinkLengths([0.55, 0.5, 0.5]),
    )


def test_result_is_frozen_at_every_level(perturbed: TrackingResult):
    with pytest.raises(TypeError):
        perturbed.options["gains"]["Kp"] = [0.0]  # type: ignore[index]
    with pytest.raises(TypeError):
        perturbed.options["damping"]["threshold"] = 1.0  # type: ignore[index]
    assert isinstance(perturbed.options["gains"]["Kp"], tuple)
    record = perturbed.uncertainty[0]
    with pytest.raises(TypeError):
        record["kind"] = "other"  # type: ignore[index]
    assert isinstance(record["lengths"], tuple)


def test_result_does_not_share_nested_data_with_its_inputs(perturbed: TrackingResult):
    options = {"gains": {"K": [1.0]}}
    lengths = [0.5]
    records = ({"kind": "link-lengths", "lengths": lengths},)
    result = dataclasses.replace(perturbed, options=options, uncertainty=records)
    options["gains"]["K"].append(2.0)
    lengths[0] = 9.0
    assert result.options["gains"]["K"] == (1.0,)
    assert result.uncertainty[0]["lengths"] == (0.5,)


def test_frozen_result_still_saves_loads_and_prints_json(perturbed: TrackingResult, tmp_path):
    perturbed.save(tmp_path / "r")
    loaded = TrackingResult.load(tmp_path / "r")
    assert loaded.options == perturbed.options
    assert loaded.uncertainty == perturbed.uncertainty
    text = json.dumps(jsonable(loaded.options), allow_nan=False)
    assert json.loads(text)["gains"]["Kp"] == [450.0, 450.0, 400.0]
    json.dumps(loaded.summary(), allow_nan=False)


def test_non_finite_metrics_save_as_null_and_load_as_nan(perturbed: TrackingResult, tmp_path):
    metrics = dict(perturbed.metrics)
    metrics["ISE"] = np.array([np.nan, 1.0, np.inf])
    metrics["chattering"] = np.array(np.nan)
    # only a run that stopped early may carry non-finite metrics
    result = dataclasses.replace(perturbed, metrics=metrics, success=False, message="diverged")
    _, json_path = result.save(tmp_path / "diverged")
    meta = json.loads(json_path.read_text())
    assert meta["metrics"]["ISE"] == [None, 1.0, None]
    assert meta["metrics"]["chattering"] is None
    loaded = TrackingResult.load(tmp_path / "diverged")
    assert np.isnan(loaded.metrics["ISE"][0]) and loaded.metrics["ISE"][1] == 1.0
    assert np.isnan(loaded.metrics["ISE"][2])  # inf is not JSON either: read back as nan
    assert np.isnan(loaded.metrics["chattering"])


def test_save_wraps_os_errors_with_the_path(perturbed: TrackingResult, tmp_path: Path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ResultFileError, match="cannot write result file .*file"):
        perturbed.save(blocker / "sub" / "r")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


# ----------------------------------------------------------------------- file modes
@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
@pytest.mark.slow
def test_result_files_follow_the_umask(user: Path, umask: int, mode: int) -> None:
    proc = aik_pin("run", "short.toml", "--out", "results", "--quiet", cwd=user, umask=umask)
    assert proc.returncode == 0, proc.stderr
    files = sorted((user / "results").iterdir())
    assert [f.name for f in files] == [
        "short_csosm-aik.json",
        "short_csosm-aik.npz",
        "short_tik.json",
        "short_tik.npz",
    ]
    assert {oct(stat.S_IMODE(f.stat().st_mode)) for f in files} == {oct(mode)}

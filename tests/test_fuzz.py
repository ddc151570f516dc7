"""Tests of every input reader under fuzzing: mutated URDF, TOML, result files and calls end in
an ``AikPinError`` or a finite, consistent run.

The corpora come from the seeded mutators in :mod:`fuzz.mutate`, :mod:`fuzz.toml_mutate`,
:mod:`fuzz.result_mutate` (saved results) and :mod:`fuzz.call_mutate` (user trajectories,
``Tracker`` call sequences); a bad call that returns normally counts as a failure
(``accepted``). Every case runs in a child process (:mod:`fuzz.isolate`), so a crash or a
hang is recorded against the input that caused it. Pinocchio's own URDF parser is also run,
unguarded, on the URDF corpus: it dies on cycles (SIGSEGV, Pinocchio 4.1.0); those inputs
must be refused by :func:`aik_pin.model.urdf_check.check_tree`.
"""

from __future__ import annotations

import collections
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fuzz import calls
from fuzz.call_mutate import (
    TRACKER_MUTATIONS,
    TRAJECTORY_MUTATIONS,
    tracker_corpus,
    trajectory_corpus,
)
from fuzz.mutate import URDF_MUTATIONS, urdf_corpus
from fuzz.report import CALL_TIMEOUT, Run, run
from fuzz.result_mutate import RESULT_MUTATIONS, result_corpus
from fuzz.toml_mutate import TOML_MUTATIONS, toml_corpus

from aik_pin.errors import InvalidURDF
from aik_pin.model.urdf_check import check_tree

#: The corpora take seconds to build and run: system tests, run with ``-m slow``.
pytestmark = pytest.mark.slow

#: Known failures by case name (none: the diverging CLIK run with gain 1e308 that reported
#: chattering = inf now gives a finite index, see test_properties.py).
KNOWN_BAD: dict[str, str] = {}


@pytest.fixture(scope="module")
def urdf_run() -> Run:
    return run("load_arm", list(urdf_corpus()))


@pytest.fixture(scope="module")
def toml_run() -> Run:
    return run("toml", list(toml_corpus()))


def test_corpus_is_seeded_large_and_covers_every_kind() -> None:
    urdf, toml = list(urdf_corpus()), list(toml_corpus())
    assert len(urdf) + len(toml) >= 500
    assert {c.kind for c in urdf} == set(URDF_MUTATIONS)
    assert {c.kind for c in toml} == set(TOML_MUTATIONS)
    assert [c.payload for c in urdf] == [c.payload for c in urdf_corpus()]  # deterministic
    seeds = [c.payload for c in urdf if c.kind == "truncate"]
    assert len(set(seeds)) == len(seeds)  # distinct per case


def _summary(result: Run) -> str:
    return ", ".join(f"{k}={n}" for k, n in sorted(result.counts().items()))


def test_every_urdf_ends_in_aikpin_error_or_a_finite_run(urdf_run: Run) -> None:
    assert urdf_run.bad() == [], _summary(urdf_run)
    outcomes = collections.Counter(r["outcome"] for r in urdf_run.records)
    assert outcomes["ok"] > 0 and outcomes["aikpin:InvalidURDF"] > 0


def test_urdf_error_messages_name_the_problem(urdf_run: Run) -> None:
    for case, record in zip(urdf_run.cases, urdf_run.records, strict=True):
        if case.kind == "cycle":
            assert record["outcome"] == "aikpin:InvalidURDF"
            assert "tree" in record["detail"] or "cycle" in record["detail"], record
        if case.kind == "nan_inf":
            assert "finite" in record["detail"], record


def test_every_toml_ends_in_aikpin_error_or_a_finite_run(toml_run: Run) -> None:
    bad = {c.name: r["outcome"] for c, r in toml_run.bad()}
    assert {k: v for k, v in bad.items() if KNOWN_BAD.get(k) != v} == {}, _summary(toml_run)
    outcomes = collections.Counter(r["outcome"] for r in toml_run.records)
    assert outcomes["ok"] > 0 and outcomes["aikpin:InvalidExperiment"] > 0


def test_pinocchio_crashes_are_refused_before_pinocchio(urdf_run: Run) -> None:
    """Unguarded Pinocchio dies on some inputs; aik_pin's tree check refuses all of them."""
    probe = run("pinocchio", list(urdf_run.cases))
    crashes = [
        c
        for c, r in zip(probe.cases, probe.records, strict=True)
        if r["outcome"].startswith(("crash", "hang"))
    ]
    outcome = {c.name: r["outcome"] for c, r in zip(urdf_run.cases, urdf_run.records, strict=True)}
    for case in crashes:
        with pytest.raises(InvalidURDF):
            check_tree(ET.fromstring(case.payload.decode("utf-8")))
        assert outcome[case.name] == "aikpin:InvalidURDF"
    # what Pinocchio 4.1.0 does on this corpus (measured): only cycles kill it
    assert {c.kind for c in crashes} <= {"cycle"}


# --------------------------------------------------------------- results, trajectories, ticks
@pytest.fixture(scope="module")
def result_run() -> Run:
    return run("result", list(result_corpus()), CALL_TIMEOUT)


@pytest.fixture(scope="module")
def trajectory_run() -> Run:
    return run("trajectory", list(trajectory_corpus()), CALL_TIMEOUT)


@pytest.fixture(scope="module")
def tracker_run() -> Run:
    return run("tracker", list(tracker_corpus()), CALL_TIMEOUT)


def _bad(result: Run) -> dict[str, str]:
    return {c.name: f"{r['outcome']}: {r['detail'][:120]}" for c, r in result.bad()}


def test_call_corpora_are_seeded_large_and_cover_every_kind() -> None:
    results, trajectories, ticks = (
        list(result_corpus()),
        list(trajectory_corpus()),
        list(tracker_corpus()),
    )
    assert len(results) + len(trajectories) + len(ticks) >= 500
    assert {c.kind for c in results} == set(RESULT_MUTATIONS)
    assert {c.kind for c in trajectories} == set(TRAJECTORY_MUTATIONS)
    assert {c.kind for c in ticks} == set(TRACKER_MUTATIONS)
    assert [c.payload for c in ticks] == [c.payload for c in tracker_corpus()]  # deterministic


def test_every_result_file_is_refused_or_loads_consistently(result_run: Run) -> None:
    assert _bad(result_run) == {}, _summary(result_run)
    outcomes = collections.Counter(r["outcome"] for r in result_run.records)
    assert outcomes["ok"] > 0 and outcomes["aikpin:ResultFileError"] > 0


def test_every_trajectory_is_refused_or_tracked_finitely(trajectory_run: Run) -> None:
    assert _bad(trajectory_run) == {}, _summary(trajectory_run)
    outcomes = collections.Counter(r["outcome"] for r in trajectory_run.records)
    assert outcomes["ok"] > 0 and outcomes["aikpin:InvalidInput"] > 0


def test_every_tracker_call_is_refused_or_gives_a_finite_command(tracker_run: Run) -> None:
    assert _bad(tracker_run) == {}, _summary(tracker_run)
    outcomes = collections.Counter(r["outcome"] for r in tracker_run.records)
    assert outcomes["ok"] > 0 and outcomes["aikpin:InvalidInput"] > 0


def test_the_call_checks_catch_a_silent_success_and_a_bad_result() -> None:
    """The harness itself can fail: a good tick marked as one to refuse is ``accepted``, and
    a loaded result with a NaN joint angle is inconsistent."""
    spec = {
        "arm": "ur5",
        "law": "clik",
        "limits": False,
        "period": 0.01,
        "trajectory": {"circle": True},
        "ops": [
            {"op": "reset", "q": "nominal", "t": 0.0},
            {"op": "step", "t": 0.0, "q": "nominal", "qdot": "zero", "bad": True},
        ],
    }
    assert calls.check_tracker(json.dumps(spec).encode())[0] == "accepted"
    spec["ops"][1]["bad"] = False
    assert calls.check_tracker(json.dumps(spec).encode())[0] == "ok"
    good = calls.arm("ur5")
    q0 = np.array(calls.Q0["ur5"])
    from aik_pin import CLIK, track

    result = track(good, calls._circle("ur5"), CLIK(10.0), q0=q0, duration=0.02, dt=0.005)
    assert calls.consistent(result) == ""
    q = np.array(result.q)
    q[1, 2] = math.nan
    broken = type(result)(
        **{**{f: getattr(result, f) for f in result.__dataclass_fields__}, "q": q}
    )
    assert "q" in calls.consistent(broken)

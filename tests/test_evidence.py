"""The evidence study (:mod:`aik_pin.report.evidence`): its units, runs, tables and CLI.

Second opinions: a unit run twice gives the same rows (seeded draws); a unit's rows agree
with :func:`aik_pin.track` run on the same drawn case; the decision table is checked on
rows whose answer is known by construction.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from sweep_helpers import local_cluster

from aik_pin.cli import main
from aik_pin.experiment.loader import experiment_from_data, run_experiment
from aik_pin.report import evidence
from aik_pin.report.evidence import (
    ARMS,
    CONDITIONS,
    HEADING,
    Condition,
    Unit,
    decisions,
    replace_section,
    run_unit,
    unit_experiment_data,
    units,
)


def _condition(name: str) -> int:
    return next(i for i, c in enumerate(CONDITIONS) if c.name.startswith(name))


def test_conditions_without_their_kind_are_left_out_and_said():
    todo, skipped = units(2, 1.0)
    kinds = {k for c in CONDITIONS for k in c.kinds}
    for condition in CONDITIONS:
        ran = any(CONDITIONS[u.condition] is condition for u in todo)
        assert ran == (condition.available() == "")
    missing = [c for c in CONDITIONS if c.available()]
    assert len(skipped) == len(missing)
    assert kinds >= {"jacobian-offset", "link-scale", "random"}
    # deterministic conditions get one run per arm, random ones the asked number
    nominal = [u for u in todo if u.condition == _condition("nominal")]
    offset = [u for u in todo if u.condition == _condition("Jacobian offset")]
    assert len(nominal) == len(ARMS) and len(offset) == 2 * len(ARMS)


def test_a_new_condition_is_one_row_of_the_table(monkeypatch):
    def scaled(rng, arm, nv):
        return [{"kind": "link-scale", "target": "controller", "factor": 1.1}], None

    extra = Condition("links x 1.1", "link lengths", scaled, random=False, kinds=("link-scale",))
    monkeypatch.setattr(evidence, "CONDITIONS", (*CONDITIONS, extra))
    todo, _ = units(1, 1.0)
    assert [u.arm for u in todo if u.condition == len(CONDITIONS)] == [0, 1, 2]
    unknown = Condition("quantization", "q", scaled, kinds=("no-such-kind",))
    assert "no uncertainty kind no-such-kind" in unknown.available()


def test_draws_are_seeded_and_differ_between_runs():
    c = _condition("link lengths")
    first = unit_experiment_data(Unit(1, c, 0, 1.0, 23))["uncertainty"]
    again = unit_experiment_data(Unit(1, c, 0, 1.0, 23))["uncertainty"]
    other = unit_experiment_data(Unit(1, c, 1, 1.0, 23))["uncertainty"]
    assert first == again and first != other
    assert all(0.8 <= f <= 1.2 for f in first[0]["factor"]) and len(first[0]["factor"]) == 6


@pytest.mark.slow
def test_a_unit_measures_what_a_plain_run_gives():
    unit = Unit(1, _condition("Jacobian offset"), 0, 0.8, 23)
    rows = run_unit(unit)
    assert [r["law"] for r in rows] == list(evidence.study_laws())
    assert rows == [dict(r, wall_s=rows[i]["wall_s"]) for i, r in enumerate(run_unit(unit))]
    data = unit_experiment_data(unit)
    exp = experiment_from_data(data, evidence.EXAMPLES / "ur5_circle.toml")
    clik = dataclasses.replace(exp, controllers=exp.controllers[:1])
    [result] = run_experiment(clik)
    late = result.t >= evidence.AFTER
    after = float(np.linalg.norm(result.error[late], axis=1).max())
    assert rows[0]["law"] == "clik" and rows[0]["success"]
    assert rows[0]["after"] == pytest.approx(after, rel=1e-12)
    assert rows[0]["chattering"] == pytest.approx(float(result.metrics["chattering"]))


def _row(arm, condition, law, after, success=True):
    return {
        "arm": arm,
        "condition": condition,
        "run": 0,
        "law": law,
        "success": success,
        "after": after,
        "chattering": 1.0,
        "within_limits": True,
        "message": "",
        "wall_s": 0.0,
    }


def test_the_decision_table_names_the_winner_and_its_margin():
    name = CONDITIONS[_condition("link lengths")].name
    rows = []
    for arm in ("three-link", "UR5", "Panda"):
        for law, after in zip(evidence.LAWS, (1e-3, 4e-3, 8e-3, 2e-3, 5e-3, 6e-3), strict=True):
            rows.append(_row(arm, name, law, after))
    [line] = decisions(rows)
    assert line[0] == "link lengths" and line[1] == "CLIK"
    assert line[2] == "CSOSM-AIK: 2.00x"
    assert "UR5 2" in line[4]  # CSOSM-AIK / CLIK on each arm
    # a law that fails a run of a cell loses there
    rows = [r if (r["law"], r["arm"]) != ("clik", "UR5") else {**r, "success": False} for r in rows]
    rows.append(_row("UR5", name, "clik", math.nan, success=False))
    [line] = decisions(rows)
    assert line[1] == "CSOSM-AIK"


def test_the_section_replaces_its_older_self_only():
    doc = "# Report\n\n## A\n\ntext\n\n" + HEADING + "\n\nold\n\n## B\n\nkept\n"
    new = replace_section(doc, HEADING + "\n\nnew table")
    assert "old" not in new and "new table" in new and "## B\n\nkept" in new
    assert new.index("## A") < new.index(HEADING) < new.index("## B")
    appended = replace_section("# Report\n", HEADING + "\n\nfirst")
    assert appended.endswith(HEADING + "\n\nfirst\n")


def test_cli_refuses_bad_sizes_in_one_line(capsys, tmp_path):
    assert main(["reproduce", "evidence", "--runs", "0", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "expected runs as an integer >= 1" in err and "Traceback" not in err
    assert main(["reproduce", "two-link", "--runs", "3", "--out", str(tmp_path)]) == 2
    assert "reproduce evidence only" in capsys.readouterr().err


def test_update_docs_keeps_the_committed_evidence_section(tmp_path):
    from aik_pin.report import update_docs

    docs, out = tmp_path / "docs", tmp_path / "out"
    docs.mkdir()
    out.mkdir()
    (docs / "REPRODUCTION.md").write_text(f"# old\n\n{HEADING}\n\nfull size\n\n## End\n")
    (out / "REPORT.md").write_text(f"# new\n\n{HEADING}\n\nsmall sample\n\n## End\n\nnew\n")
    text = update_docs(out / "REPORT.md", docs).read_text()
    assert text.startswith("# new") and "full size" in text and "small sample" not in text
    assert text.rstrip().endswith("new")


def test_a_part_of_the_study_is_chosen_by_arm_and_kind_of_error():
    todo, _ = units(3, 1.0, arms=["UR5"], errors=["none", "measurement noise"])
    assert {ARMS[u.arm].name for u in todo} == {"UR5"}
    assert sorted(CONDITIONS[u.condition].error for u in todo) == ["measurement noise"] * 3 + [
        "none"
    ]
    with pytest.raises(evidence.InvalidInput, match="no arm 'ur6'; expected one of"):
        units(1, 1.0, arms=["ur6"])
    with pytest.raises(evidence.InvalidInput, match="no kind of error 'noise'"):
        units(1, 1.0, errors=["noise"])


def _comparable(rows):
    """Rows without their wall time, NaN made comparable, in a fixed order."""
    out = [
        {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        for row in rows
    ]
    for row in out:
        del row["wall_s"]
    return sorted(out, key=lambda r: (r["arm"], r["condition"], r["run"], r["law"]))


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_rows_of_local_processes():
    """``--scheduler``: a real LocalCluster (2 worker processes on 127.0.0.1) runs a part of
    the study and returns exactly the rows one local process gives (seeded per unit)."""
    part = {
        "arms": ["three-link"],
        "errors": ["none", "Jacobian offset", "measurement noise", "delay 2"],
    }
    local, local_info = evidence.run_study(2, duration=0.6, workers=1, **part)
    with local_cluster() as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        remote, remote_info = evidence.run_study(2, duration=0.6, scheduler=address, **part)
    assert remote_info["where"] == f"Dask scheduler {address}"
    assert remote_info["units"] == local_info["units"] == 6
    assert len(local) == 6 * len(evidence.study_laws())
    assert all(r["success"] for r in local)
    assert _comparable(remote) == _comparable(local)

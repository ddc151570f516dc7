"""The evidence study: which law to use, under the errors real robots have.

Every law (CLIK, TIK, SOSMIK, CSOSM-AIK, pink, mink) at matched bandwidth
(:func:`~aik_pin.controllers.tuning.matched_gains`, every nominal pole at ``-OMEGA``)
tracks the circle of each arm (:data:`ARMS`: the three-link arm, the UR5, the Panda) under
each condition of :data:`CONDITIONS`. A *cell* is (arm, condition, law); each holds
``runs`` seeded Monte Carlo runs (one for a deterministic condition). Per run it records
the after-transient error (the largest position error norm from :data:`AFTER` on [m]),
the chattering (total variation of ``qddot`` per second [rad/s^3]), whether the joints
stayed within the URDF's limits and whether the run succeeded.

:data:`CONDITIONS` is a table: a new kind of error is one more :class:`Condition`, which
may name the uncertainty kinds it needs (:data:`aik_pin.uncertainty.parse.KINDS`); a
condition whose kinds or extras are not installed is left out and the report says so.

Each run draws its random values from ``numpy.random.default_rng((seed, arm, condition,
run))``, so a run is the same wherever it runs: on local processes
(:class:`~concurrent.futures.ProcessPoolExecutor`) or on a Dask cluster
(:func:`aik_pin.sweep.scheduler.connect`, ``--scheduler``).
"""

from __future__ import annotations

import dataclasses
import math
import os
import platform
import re
import time
import tomllib
import warnings
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import AikPinError, InvalidInput
from ..experiment.loader import experiment_from_data, run_experiment
from ..extras import install_command, installed
from ..style import LAW_NAMES
from ..uncertainty.parse import KINDS
from .cases import EXAMPLES
from .format import fmt, table

#: Every law of the study, in the order of the tables.
LAWS = ("clik", "tik", "sosmik", "csosm-aik", "pink", "mink")
#: Nominal pole magnitude of every law [1/s].
OMEGA = 20.0
#: The after-transient error is measured from this time on [s].
AFTER = 0.5
#: Run length [s] and control period [s] (semi-implicit Euler on the kinematic plant).
DURATION, DT = 4.0, 1e-3
#: Runs per cell at full size, and the seed.
FULL_RUNS, SEED = 50, 23
#: The sample of ``aik-pin reproduce all``: runs per cell and run length [s].
SMALL_RUNS, SMALL_DURATION = 1, 1.0
#: The heading of the study's section in the report.
HEADING = "## Which law to use: the evidence"


@dataclass(frozen=True)
class StudyArm:
    """One arm of the study: its experiment file (robot, trajectory, start) and the
    Jacobian offset it gets (``[[uncertainty]]`` keys of ``kind = "jacobian-offset"``)."""

    name: str
    experiment: str
    offset: dict[str, Any]


def _offset_expr(rows: int, joints: int) -> str:
    """A configuration-dependent ``rows x joints`` offset [m/rad] of eq. (45)'s size."""
    entries = [
        [f"{0.1 * (1 + (i + j) % 3):g}*cos(q[{j}] + {i})" for j in range(joints)]
        for i in range(rows)
    ]
    return "[" + ", ".join("[" + ", ".join(r) + "]" for r in entries) + "]"


ARMS = (
    StudyArm("three-link", "three_link_nominal", {"builtin": "paper-eq45"}),
    StudyArm("UR5", "ur5_circle", {"expr": _offset_expr(3, 6)}),
    StudyArm("Panda", "panda_circle", {"expr": _offset_expr(3, 7)}),
)

Draw = Callable[[np.random.Generator, StudyArm, int], tuple[list[dict[str, Any]], dict | None]]


@dataclass(frozen=True)
class Condition:
    """One condition of the study.

    Attributes:
        name: Its row in the tables.
        error: The kind of error it stands for (a row of the decision table).
        draw: ``(rng, arm, nv) -> (uncertainty tables, plant table or None)`` of one run.
        random: False for a deterministic condition: one run per cell.
        kinds: Uncertainty kinds it needs (it is left out when one is not known).
        extras: Modules it needs (it is left out when one is not installed).
    """

    name: str
    error: str
    draw: Draw
    random: bool = True
    kinds: tuple[str, ...] = ()
    extras: tuple[str, ...] = ()

    def available(self) -> str:
        """Why the condition cannot run here, or ``""``."""
        missing = [k for k in self.kinds if k not in KINDS]
        if missing:
            return f"no uncertainty kind {', '.join(missing)} on this version"
        absent = [m for m in self.extras if not installed(m)]
        return f"{', '.join(absent)} not installed" if absent else ""


def _nominal(rng: np.random.Generator, arm: StudyArm, nv: int) -> tuple[list, None]:
    return [], None


def _jacobian_offset(rng: np.random.Generator, arm: StudyArm, nv: int) -> tuple[list, None]:
    scale = float(rng.uniform(0.0, 2.0))
    return [{"kind": "jacobian-offset", **arm.offset, "scale": scale}], None


def _link_lengths(rng: np.random.Generator, arm: StudyArm, nv: int) -> tuple[list, None]:
    factor = rng.uniform(0.8, 1.2, size=nv).tolist()
    return [{"kind": "link-scale", "target": "controller", "factor": factor}], None


def _miscalibrated(rng: np.random.Generator, arm: StudyArm, nv: int) -> tuple[list, None]:
    seed = int(rng.integers(0, 2**31 - 1))
    table_ = {"kind": "random", "seed": seed, "std_translation": 0.005, "std_rotation": 0.01}
    return [table_], None


def _payload(servo: str) -> Draw:
    def draw(rng: np.random.Generator, arm: StudyArm, nv: int) -> tuple[list, dict]:
        payload = float(rng.uniform(0.0, 0.5))
        plant = {"engine": "mujoco", "joint_controller": servo, "payload": payload}
        return [], plant

    return draw


def _noise(rng: np.random.Generator, arm: StudyArm, nv: int) -> tuple[list, None]:
    seed = int(rng.integers(0, 2**31 - 1))
    return [{"kind": "measurement-noise", "on": "task", "std": 1e-4, "seed": seed}], None


def _delay(ticks: int) -> Draw:
    def draw(rng: np.random.Generator, arm: StudyArm, nv: int) -> tuple[list, None]:
        return [{"kind": "delay", "measure_ticks": ticks, "command_ticks": 0}], None

    return draw


#: The conditions, in the order of the tables: add a row to study a new kind of error.
CONDITIONS = (
    Condition("nominal", "none", _nominal, random=False),
    Condition(
        "Jacobian offset (eq. (45)), scale U(0, 2)",
        "Jacobian offset",
        _jacobian_offset,
        kinds=("jacobian-offset",),
    ),
    Condition(
        "link lengths x U(0.8, 1.2) each", "link lengths", _link_lengths, kinds=("link-scale",)
    ),
    Condition(
        "miscalibrated URDF (5 mm, 0.01 rad per joint)",
        "miscalibrated URDF",
        _miscalibrated,
        kinds=("random",),
    ),
    Condition(
        "payload U(0, 0.5) kg, MuJoCo, computed torque",
        "payload (computed torque)",
        _payload("computed-torque"),
        extras=("mujoco",),
    ),
    Condition(
        "payload U(0, 0.5) kg, MuJoCo, independent-joint PD",
        "payload (joint PD)",
        _payload("pd-feedforward"),
        extras=("mujoco",),
    ),
    Condition(
        "measurement noise 0.1 mm on the task",
        "measurement noise",
        _noise,
        kinds=("measurement-noise",),
    ),  # fmt: skip
    *(
        Condition(
            f"measurement delay {n} tick{'s' if n > 1 else ''}",
            f"delay {n}",
            _delay(n),
            random=False,
            kinds=("delay",),
        )
        for n in (1, 2, 5)
    ),
)


def study_laws() -> tuple[str, ...]:
    """The laws of :data:`LAWS` that can run here (pink and mink need the ``peers`` extra)."""
    needs = {"pink": ("pink",), "mink": ("mink", "mujoco")}
    return tuple(law for law in LAWS if all(installed(m) for m in needs.get(law, ())))


# ----------------------------------------------------------------------- one unit of work
@dataclass(frozen=True)
class Unit:
    """The runs of one (arm, condition, run index): every law of :data:`LAWS`."""

    arm: int
    condition: int
    run: int
    duration: float
    seed: int


def unit_experiment_data(unit: Unit) -> dict[str, Any]:
    """The experiment table of ``unit``: the arm's file, its six laws, the drawn errors."""
    arm, condition = ARMS[unit.arm], CONDITIONS[unit.condition]
    path = EXAMPLES / f"{arm.experiment}.toml"
    data = tomllib.loads(path.read_text())
    rng = np.random.default_rng((unit.seed, unit.arm, unit.condition, unit.run))
    uncertainty, plant = condition.draw(rng, arm, len(data["simulation"]["q0"]))
    data["simulation"] = {
        **data["simulation"],
        "duration": unit.duration,
        "dt": DT,
        "integrator": "semi-implicit-euler",
    }
    data["controller"] = [{"law": law, "label": law, "bandwidth": OMEGA} for law in study_laws()]
    data["uncertainty"] = uncertainty
    data.pop("limits", None)
    if plant is not None:
        data["plant"] = {**plant, "timestep": 2.5e-4}
    else:
        data.pop("plant", None)
    return data


def run_unit(unit: Unit) -> list[dict[str, Any]]:
    """Run every law of ``unit``; one row per law (plain values, for any worker)."""
    data = unit_experiment_data(unit)
    exp = experiment_from_data(data, EXAMPLES / f"{ARMS[unit.arm].experiment}.toml")
    rows = []
    for law in study_laws():
        one = dataclasses.replace(
            exp, controllers=tuple(c for c in exp.controllers if c.label == law)
        )
        start = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                [result] = run_experiment(one)
        except AikPinError as exc:
            rows.append(
                _row(unit, law, None, str(exc).splitlines()[0], time.perf_counter() - start)
            )
            continue
        rows.append(_row(unit, law, result, result.message if not result.success else "",
                         time.perf_counter() - start))  # fmt: skip
    return rows


def _row(unit: Unit, law: str, result: Any, message: str, wall: float) -> dict[str, Any]:
    row: dict[str, Any] = {
        "arm": ARMS[unit.arm].name,
        "condition": CONDITIONS[unit.condition].name,
        "run": unit.run,
        "law": law,
        "success": False,
        "after": math.nan,
        "chattering": math.nan,
        "within_limits": None,
        "message": message,
        "wall_s": wall,
    }
    if result is None:
        return row
    position = [i for i, unit_ in enumerate(result.units) if unit_ == "m"]
    late = result.t >= AFTER
    error = np.linalg.norm(result.error[late][:, position], axis=1)
    row["success"] = (
        bool(result.success) and bool(late.any()) and result.t[-1] >= unit.duration - DT
    )
    row["after"] = float(error.max()) if error.size else math.nan
    row["chattering"] = float(result.metrics["chattering"])
    row["within_limits"] = result.within_limits
    return row


# ----------------------------------------------------------------------- running the study
def units(
    runs: int,
    duration: float,
    seed: int = SEED,
    *,
    arms: Sequence[str] | None = None,
    errors: Sequence[str] | None = None,
) -> tuple[list[Unit], list[str]]:
    """Every unit of the study, and a note per condition left out (and why).

    ``arms`` (names of :data:`ARMS`) and ``errors`` (:attr:`Condition.error` values) keep
    a part of the study; ``None`` keeps all.

    Raises:
        InvalidInput: An arm or a kind of error the study does not have.
    """
    arm_names = [a.name for a in ARMS]
    kinds = [c.error for c in CONDITIONS]
    for given, known, what in ((arms, arm_names, "arm"), (errors, kinds, "kind of error")):
        unknown = [x for x in given or () if x not in known]
        if unknown:
            raise InvalidInput(
                f"the study has no {what} {unknown[0]!r}; expected one of: {', '.join(known)}"
            )
    out, skipped = [], []
    for c, condition in enumerate(CONDITIONS):
        if errors is not None and condition.error not in errors:
            continue
        why = condition.available()
        if why:
            skipped.append(f"{condition.name}: {why}")
            continue
        count = runs if condition.random else 1
        out += [
            Unit(a, c, r, duration, seed)
            for a in range(len(ARMS))
            if arms is None or ARMS[a].name in arms
            for r in range(count)
        ]
    return out, skipped


def run_study(
    runs: int = FULL_RUNS,
    *,
    duration: float = DURATION,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = None,
    arms: Sequence[str] | None = None,
    errors: Sequence[str] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Run the study; returns its rows and how it ran (sizes, wall time, machine).

    ``arms`` and ``errors`` run a part of it (:func:`units`). The rows do not depend on
    where they ran: local processes and a Dask cluster give the same numbers.

    Raises:
        InvalidInput: ``runs < 1``, a bad ``workers``, an unknown arm or kind of error, or
            an unreachable ``scheduler``.
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise InvalidInput(f"expected runs as an integer >= 1, got {runs!r}")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise InvalidInput(f"expected workers >= 1, got {workers!r}")
    todo, skipped = units(runs, duration, arms=arms, errors=errors)
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    if scheduler is not None:
        from ..sweep.scheduler import connect

        client = connect(scheduler)
        try:
            for i, batch in enumerate(client.gather(client.map(run_unit, todo, pure=False)), 1):
                rows += batch
                if progress and i % 10 == 0:
                    progress(f"evidence: {i}/{len(todo)} units")
        finally:
            client.close()
        where = f"Dask scheduler {scheduler}"
    else:
        count = workers or min(2, os.cpu_count() or 1)
        where = f"{count} local process{'es' if count > 1 else ''}"
        if count == 1:
            mapped: Iterable[list[dict[str, Any]]] = map(run_unit, todo)
            rows = _collect(mapped, len(todo), progress)
        else:
            with ProcessPoolExecutor(max_workers=count) as pool:
                rows = _collect(pool.map(run_unit, todo), len(todo), progress)
    wall = time.perf_counter() - start
    runs_done = sum(1 for _ in rows)
    info = {
        "runs": runs,
        "duration": duration,
        "units": len(todo),
        "law_runs": runs_done,
        "wall_s": wall,
        "law_run_s": sum(r["wall_s"] for r in rows) / max(1, runs_done),
        "where": where,
        "load": (load_before, os.getloadavg()[0]),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}",
        "skipped": skipped
        + [f"{_name(law)}: {install_command('peers')}" for law in LAWS if law not in study_laws()],
    }
    return rows, info


def _collect(
    mapped: Iterable[list[dict[str, Any]]], total: int, progress: Callable[[str], None] | None
) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for i, batch in enumerate(mapped, 1):
        rows += batch
        if progress and (i % 10 == 0 or i == total):
            progress(f"evidence: {i}/{total} units")
    return rows


# ----------------------------------------------------------------------- the tables
Cell = dict[str, float]


def cells(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, str, str], Cell]:
    """Per (arm, condition, law): runs, success share, after-transient median and p95 [m]
    (over the successful runs), chattering median [rad/s^3] and the within-limits share."""
    grouped: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for row in rows:
        grouped.setdefault((row["arm"], row["condition"], row["law"]), []).append(row)
    out = {}
    for key, group in grouped.items():
        ok = [r for r in group if r["success"]]
        after = np.array([r["after"] for r in ok])
        chat = np.array([r["chattering"] for r in ok])
        limits = [r["within_limits"] for r in group if r["within_limits"] is not None]
        out[key] = {
            "runs": float(len(group)),
            "success": len(ok) / len(group),
            "median": float(np.median(after)) if after.size else math.nan,
            "p95": float(np.percentile(after, 95.0)) if after.size else math.nan,
            "chattering": float(np.median(chat)) if chat.size else math.nan,
            "within": float(np.mean(limits)) if limits else math.nan,
        }
    return out


def _name(law: str) -> str:
    return LAW_NAMES.get(law, law)


def _mm(x: float) -> str:
    return "-" if not math.isfinite(x) else fmt(1e3 * x)


def study_tables(rows: Sequence[dict[str, Any]]) -> str:
    """One table per arm: each condition and law, median and p95 [mm], chattering, limits."""
    by_cell = cells(rows)
    parts = []
    for arm in ARMS:
        lines = []
        for condition in CONDITIONS:
            for law in LAWS:
                c = by_cell.get((arm.name, condition.name, law))
                if c is None:
                    continue
                within = "-" if math.isnan(c["within"]) else f"{100 * c['within']:.0f} %"
                lines.append([
                    condition.name, _name(law), f"{c['runs']:.0f}", f"{100 * c['success']:.0f} %",
                    _mm(c["median"]), _mm(c["p95"]), fmt(c["chattering"]), within,
                ])  # fmt: skip
        if lines:
            parts.append(f"### {arm.name}")
            parts.append(
                table(
                    (
                        "condition",
                        "law",
                        "runs",
                        "success",
                        f"error after {AFTER:g} s, median [mm]",
                        "p95 [mm]",
                        "chattering, median [rad/s^3]",
                        "within limits",
                    ),
                    lines,
                )  # fmt: skip
            )
    return "\n\n".join(parts)


def decisions(rows: Sequence[dict[str, Any]]) -> list[list[str]]:
    """Per kind of error: the law with the lowest after-transient median on every arm's
    scale (geometric mean over the arms of median / best median), the runner-up's factor,
    the winner per arm, and CSOSM-AIK's factor against CLIK (below 1: it helps)."""
    by_cell = cells(rows)
    out = []
    for condition in CONDITIONS:
        arms = [a.name for a in ARMS if (a.name, condition.name, LAWS[0]) in by_cell]
        if not arms:
            continue
        scores: dict[str, list[float]] = {law: [] for law in LAWS}
        winners, csosm = [], []
        for arm in arms:
            medians = {
                law: by_cell[(arm, condition.name, law)]["median"]
                for law in LAWS
                if (arm, condition.name, law) in by_cell
                and by_cell[(arm, condition.name, law)]["success"] == 1.0
            }
            finite = {k: v for k, v in medians.items() if math.isfinite(v)}
            if not finite:
                continue
            best = min(finite.values())
            for law in LAWS:
                value = finite.get(law, math.inf)
                scores[law].append(value / best if best > 0 else math.inf)
            winners.append(f"{arm}: {_name(min(finite, key=lambda k: finite[k]))}")
            if "csosm-aik" in finite and "clik" in finite and finite["clik"] > 0:
                csosm.append(f"{arm} {finite['csosm-aik'] / finite['clik']:.2g}")
        score = {
            law: float(np.exp(np.mean(np.log(v)))) if v and all(map(math.isfinite, v)) else math.inf
            for law, v in scores.items()
        }
        ranked = sorted(score, key=lambda k: score[k])
        first, second = ranked[0], ranked[1]
        margin = score[second] / score[first] if math.isfinite(score[second]) else math.inf
        out.append([
            condition.error, _name(first), f"{_name(second)}: {_factor(margin)}",
            ", ".join(winners), ", ".join(csosm) or "-",
        ])  # fmt: skip
    return out


def _factor(x: float) -> str:
    """A ratio as ``1.4x``, ``12x``, ``350x``."""
    return f"{x:.2f}x" if x < 10 else f"{x:.3g}x"


def evidence_section(rows: Sequence[dict[str, Any]], info: dict[str, Any]) -> str:
    """The report's section: how the study ran, its tables and the decision table."""
    load = info["load"]
    per_run = info["law_run_s"]
    full_units = len(units(FULL_RUNS, DURATION)[0])
    full_law_runs = full_units * len(LAWS)
    scale = DURATION / info["duration"]
    full_hours = full_law_runs * per_run * scale / 2.0 / 3600.0
    skipped = info["skipped"]
    parts = [
        HEADING,
        "Every law at matched bandwidth (every nominal pole at "
        f"-{OMEGA:g} 1/s: `bandwidth = {OMEGA:g}`, "
        "`aik_pin.controllers.tuning.matched_gains`), pink and mink run inside aik_pin's "
        "loop (`docs/guide/peers.md`: what each is given). Each arm tracks the circle of its "
        "example file (`three_link_nominal.toml`, `ur5_circle.toml`, `panda_circle.toml`) "
        f"from rest, semi-implicit Euler at dt = {DT:g} s, for {info['duration']:g} s. "
        f"The error after the transient is the largest position error norm from t = {AFTER:g} s "
        "on, over the successful runs; chattering is the total variation of qddot per second; "
        "within limits is the share of runs whose joints stayed inside the URDF's limits. "
        f"Each random condition has {info['runs']} seeded run(s) per law and arm, a "
        "deterministic one a single run. On the UR5 and the Panda the Jacobian offset is a "
        "configuration-dependent 3 x nv matrix of eq. (45)'s size (`aik_pin/report/evidence.py`: "
        "`_offset_expr`); the three-link arm gets eq. (45) itself.",
        f"This sample: {info['units']} units ({info['law_runs']} law runs) on {info['where']} in "
        f"{info['wall_s']:.0f} s, {per_run:.2f} s per law run on average; load average "
        f"{load[0]:.2f} before, {load[1]:.2f} after; {info['machine']}. At full size "
        f"(`aik-pin reproduce evidence`, {FULL_RUNS} runs per random cell, {DURATION:g} s) the "
        f"study is {full_law_runs} law runs: about {full_hours:.1f} h on two local processes at "
        "that time per run, scaled by the run length; `--scheduler tcp://HOST:PORT` spreads "
        "it over a Dask cluster.",
    ]
    if skipped:
        parts.append("Left out here: " + "; ".join(skipped) + ".")
    parts.append(study_tables(rows))
    parts.append("### Decision table")
    parts.append(
        "Per kind of error, the law whose after-transient median is lowest relative to the "
        "best law on each arm (geometric mean over the arms; a law that failed any run of a "
        "cell counts as losing there), the runner-up and its factor, the winner on each arm, "
        "and CSOSM-AIK's median over CLIK's on each arm (below 1: CSOSM-AIK helps)."
    )
    parts.append(
        table(
            (
                "kind of error",
                "use",
                "runner-up: factor",
                "winner per arm",
                "CSOSM-AIK / CLIK per arm",
            ),
            decisions(rows),
        )  # fmt: skip
    )
    return "\n\n".join(parts)


def _section_pattern() -> re.Pattern[str]:
    return re.compile(rf"^{re.escape(HEADING)}\n.*?(?=^## |\Z)", re.S | re.M)


def section_of(document: str) -> str:
    """The evidence section of ``document`` (to the next ``## `` heading), or ``""``."""
    found = _section_pattern().search(document)
    return found.group(0).rstrip() + "\n" if found else ""


def replace_section(document: str, section: str) -> str:
    """``document`` with its evidence section (from :data:`HEADING` to the next ``## ``
    heading) replaced by ``section``, or ``section`` appended."""
    pattern = _section_pattern()
    if pattern.search(document):
        return pattern.sub(lambda _: section.rstrip() + "\n\n", document, count=1).rstrip() + "\n"
    return document.rstrip() + "\n\n" + section.rstrip() + "\n"


def write_evidence(out: Path, rows: Sequence[dict[str, Any]], info: dict[str, Any]) -> Path:
    """Write ``out/EVIDENCE.md`` (the section) and ``out/evidence.csv`` (every row)."""
    import csv

    out.mkdir(parents=True, exist_ok=True)
    with open(out / "evidence.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]) if rows else ["arm"])
        writer.writeheader()
        writer.writerows(rows)
    path = out / "EVIDENCE.md"
    path.write_text(evidence_section(rows, info).rstrip() + "\n")
    return path

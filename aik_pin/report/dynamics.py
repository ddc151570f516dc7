"""The report's dynamic-plant study: the laws driving an arm in MuJoCo.

Every law at matched poles tracks its circle on the kinematic plant, then in MuJoCo under a
computed-torque servo and under an independent-joint PD servo, with end-effector payloads
that the servo's model does not know. The three-link arm (``three_link_mujoco.toml``, the
paper's circle, in a horizontal plane) and the UR5 (``ur5_circle.toml`` with an exact
kinematic model), which lifts its payload against gravity, each get a payload sweep.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import plotting
from ..model import robots
from ..plants import MuJoCoPlant
from ..style import LAW_NAMES
from .cases import FAIR_OMEGA, Case, case, fair_controller
from .format import Runs, fmt, position_iae, rel, table

LAWS = ("tik", "sosmik", "csosm-aik", "clik")
SERVOS = {"computed-torque": "computed torque", "pd-feedforward": "independent-joint PD"}
HEAVY = 0.5  # [kg]: the payload of the tables and the verdicts


@dataclass(frozen=True)
class Study:
    """One arm of the study: its experiment file, run length and payloads."""

    name: str
    experiment: str
    duration: float  # [s]
    payloads: tuple[float, ...]  # [kg]
    uncertainty: tuple[dict[str, object], ...] | None = None  # None keeps the file's


STUDIES = (
    Study("three-link", "three_link_mujoco", 2.0, (0.0, 0.05, 0.2, 0.5)),
    Study("UR5", "ur5_circle", 1.0, (0.0, 0.25, 0.5), ()),
)


def _key(study: Study, servo: str, payload: float, law: str) -> str:
    return f"dyn:{study.name}:{servo}:{payload:g}:{law}"


def dynamic_cases() -> list[Case]:
    """Each law of each study on the kinematic plant, and in MuJoCo per servo and payload."""
    out = []
    for study in STUDIES:
        unc = None if study.uncertainty is None else list(study.uncertainty)
        for law in LAWS:
            plants = [("kinematic", 0.0, {"engine": "kinematic"})] + [
                (servo, p, {"engine": "mujoco", "joint_controller": servo, "payload": p})
                for servo in SERVOS
                for p in study.payloads
            ]
            for servo, payload, plant in plants:
                out.append(
                    case(
                        study.experiment,
                        _key(study, servo, payload, law),
                        controller=fair_controller(law),
                        simulation={"duration": study.duration, "dt": 1e-3},
                        uncertainty=unc,
                        label=law,
                        plant=plant,
                    )
                )
    return out


def dynamic_curves(runs: Runs) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """``{panel title: {law: (payloads, IAE)}}``, one panel per study and servo; diverged
    runs are left out."""
    curves = {}
    for study in STUDIES:
        for servo, name in SERVOS.items():
            per_law = {}
            for law in LAWS:
                results = [(p, runs[_key(study, servo, p, law)][0]) for p in study.payloads]
                points = [(p, position_iae(r)) for p, r in results if r.success]
                per_law[law] = (np.array([x for x, _ in points]), np.array([y for _, y in points]))
            curves[f"{study.name}, {name}"] = per_law
    return curves


def dynamics_figure(runs: Runs, directory: Path) -> Path:
    """The payload sweeps, one panel per arm and servo."""
    curves = dynamic_curves(runs)
    return plotting.save(
        plotting.sweep_figure(
            curves,
            "IAE, position axes [m s]",
            xlabels=["end-effector payload [kg]"] * len(curves),
            title="Dynamic plant (MuJoCo): payload the servo's model does not know",
            columns=2,
        ),
        directory / "mujoco_payload.png",
    )


def _round_off(gap: float) -> str:
    """A relative gap as the report states it: round-off-level values (whose last digits
    depend on the order of floating-point operations, e.g. the compiled or the readable
    step) as a bound, larger ones as numbers."""
    return "below 1e-10, round-off" if gap < 1e-10 else f"{gap:.2g}"


def _joint_inertia(payload: float) -> float:
    """MuJoCo's inertia about joint 3 of the three-link arm at q = 0 [kg m^2]."""
    arm = robots.three_link()
    plant = MuJoCoPlant(payload=payload)
    q = np.zeros(arm.nv)
    plant.reset(arm, q, q)
    return float(plant.mass_matrix(q, q)[0][2, 2])


def _cell(runs: Runs, key: str, reference: float) -> str:
    r = runs[key][0]
    if not r.success:
        return r.message
    iae = position_iae(r)
    return f"{fmt(iae)} ({iae / reference:.3g}x)"


def _study_table(runs: Runs, study: Study) -> tuple[str, float]:
    """The table of one study and the largest relative gap of the exact computed torque."""
    kinematic = {law: position_iae(runs[_key(study, "kinematic", 0.0, law)][0]) for law in LAWS}
    exact = {law: position_iae(runs[_key(study, "computed-torque", 0.0, law)][0]) for law in LAWS}
    gap = max(abs(exact[law] / kinematic[law] - 1.0) for law in LAWS)
    header = ["law", "kinematic plant"] + [
        f"{name}, {p:g} kg" for name in SERVOS.values() for p in (0.0, HEAVY)
    ]
    rows = []
    for law in LAWS:
        row = [LAW_NAMES[law], fmt(kinematic[law])]
        for servo in SERVOS:
            row += [_cell(runs, _key(study, servo, p, law), kinematic[law]) for p in (0.0, HEAVY)]
        rows.append(row)
    return table(header, rows), gap


def _ratio(runs: Runs, study: Study, servo: str) -> float | None:
    """CSOSM-AIK's IAE over TIK's with the heavy payload; ``None`` when either diverged."""
    tik = runs[_key(study, servo, HEAVY, "tik")][0]
    cs = runs[_key(study, servo, HEAVY, "csosm-aik")][0]
    return position_iae(cs) / position_iae(tik) if tik.success and cs.success else None


def _verdict(runs: Runs, study: Study, servo: str) -> str:
    tik = runs[_key(study, servo, HEAVY, "tik")][0]
    cs = runs[_key(study, servo, HEAVY, "csosm-aik")][0]
    ratio = _ratio(runs, study, servo)
    if ratio is not None:
        answer = f"{'yes' if ratio < 0.95 else 'no'}: CSOSM-AIK's IAE is {ratio:.3g} times TIK's"
    elif not cs.success:
        answer = f"no: CSOSM-AIK {cs.message}" + (", TIK does not" if tik.success else ", TIK too")
    else:
        answer = "yes: TIK diverges and CSOSM-AIK does not"
    return f"- {study.name}, {SERVOS[servo]}: {answer}."


def dynamics_conclusion(runs: Runs) -> str:
    """One line for the report's conclusions."""
    helps = {study.name: [_ratio(runs, study, servo) for servo in SERVOS] for study in STUDIES}
    shown = "; ".join(
        f"{name} " + ", ".join("diverged" if r is None else f"{r:.3g}" for r in ratios)
        for name, ratios in helps.items()
    )
    line = (
        f"- **On a dynamic plant (MuJoCo) with an unknown {HEAVY:g} kg payload**, CSOSM-AIK's "
        f"IAE over TIK's (computed torque, independent-joint PD): {shown}."
    )
    three, ur5 = helps["three-link"], helps["UR5"]
    if all(r is not None and r < 0.95 for r in ur5) and all(r is None or r >= 0.95 for r in three):
        line += (
            " Its integral and adaptive states help where the payload is a persistent torque "
            "(gravity on the UR5), not where it takes most of a joint's loop gain away (the "
            "three-link arm)."
        )
    return line


def dynamics_section(runs: Runs, path: Path, out: Path) -> str:
    """Tables, figure and verdicts of the dynamic-plant study."""
    parts = [
        "## A dynamic plant: the laws drive the arm in MuJoCo",
        f"Every law at matched poles (-{FAIR_OMEGA:g} 1/s), the IK at dt = 1 ms. MuJoCo "
        "integrates the arm built from its URDF at 0.25 ms; the joint servo (computed torque "
        "with Pinocchio's RNEA, or an independent-joint PD with gravity) runs at that rate "
        "on the nominal model. A payload at the end effector is known to MuJoCo only. "
        "Cells: IAE of the position axes [m s] and its ratio to the kinematic plant's.",
    ]
    gaps = []
    for study in STUDIES:
        text, gap = _study_table(runs, study)
        gaps.append(gap)
        parts.append(
            f"**{study.name}** (`{study.experiment}.toml`, {study.duration:g} s"
            + (", exact kinematic model" if study.uncertainty == () else "")
            + f"):\n\n{text}"
        )
    nominal, heavy = _joint_inertia(0.0), _joint_inertia(HEAVY)
    parts += [
        "**An independent engine agrees:** with exact inertias and computed torque, every "
        "law's IAE equals the kinematic plant's on both arms (largest relative gap "
        f"{_round_off(max(gaps))}). "
        "The servo's reference is MuJoCo's own discrete path to the state the kinematic "
        "plant reaches at the next tick, and MuJoCo's mass matrix and bias forces equal "
        "Pinocchio's (`tests/test_mujoco_plant.py`), so only round-off separates the two. "
        "The independent-joint PD servo leaves the coupling between the links to the "
        "feedback, even with exact inertias.",
        f"**The payload is a different error on each arm.** The three-link arm carries each "
        f"link's 1 kg at its joint, so its inertia about joint 3 is {fmt(nominal)} kg m^2; "
        f"{HEAVY:g} kg at the tip makes it {fmt(heavy)} kg m^2 ({heavy / nominal:.3g} times), "
        "and its plane is horizontal: the servo then delivers a small fraction of the "
        "acceleration the law asks of that joint, a loss of loop gain. The UR5 lifts its "
        "payload against gravity, and the nominal servo compensates the arm's weight, not the "
        "payload's: a persistent torque error, which the IK sees as a persistent "
        "disturbance.",
        f"**Does CSOSM-AIK's adaptive term help with {HEAVY:g} kg?** At matched poles TIK has "
        "neither its integral nor its adaptive state, so the ratio of their errors answers:",
        "\n".join(_verdict(runs, study, servo) for study in STUDIES for servo in SERVOS),
        f"![dynamic plant: payload sweeps]({rel(path, out)})",
        "Runs that diverge (the tables say when) are left out of the figure.",
    ]
    return "\n\n".join(parts)

"""The report's dynamic-plant study: the laws driving the three-link arm in MuJoCo.

Every law at matched poles runs ``examples/three_link_mujoco.toml`` for one turn of the
circle on the kinematic plant, then in MuJoCo under a computed-torque servo and under an
independent-joint PD servo, each with end-effector payloads from 0 to 0.5 kg that the
servo's model does not know.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plotting
from ..model import robots
from ..plants import MuJoCoPlant
from ..style import LAW_NAMES
from .cases import FAIR_OMEGA, Case, case, fair_controller
from .format import Runs, fmt, position_iae, rel, table

EXPERIMENT = "three_link_mujoco"
DURATION = 2.0  # [s]: one turn of the circle
LAWS = ("tik", "sosmik", "csosm-aik", "clik")
SERVOS = {"computed-torque": "computed torque", "pd-feedforward": "independent-joint PD"}
PAYLOADS = (0.0, 0.05, 0.1, 0.2, 0.5)  # [kg]
HEAVY = 0.5  # [kg]: the payload of the table and the verdict


def _key(servo: str, payload: float, law: str) -> str:
    return f"dyn:{servo}:{payload:g}:{law}"


def dynamic_cases() -> list[Case]:
    """Each law on the kinematic plant, and in MuJoCo for every servo and payload."""
    out = []
    for law in LAWS:
        common = {"controller": fair_controller(law), "label": law}
        out.append(
            case(
                EXPERIMENT,
                f"dyn:kinematic:{law}",
                simulation={"duration": DURATION},
                plant={"engine": "kinematic"},
                **common,
            )
        )
        for servo in SERVOS:
            for payload in PAYLOADS:
                plant = {"engine": "mujoco", "joint_controller": servo, "payload": payload}
                out.append(
                    case(
                        EXPERIMENT,
                        _key(servo, payload, law),
                        simulation={"duration": DURATION},
                        plant=plant,
                        **common,
                    )
                )
    return out


def dynamic_curves(runs: Runs) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """``{panel title: {law: (payloads, IAE x + y)}}`` for the figure; diverged runs omitted."""
    curves = {}
    for servo, name in SERVOS.items():
        per_law = {}
        for law in LAWS:
            points = [
                (p, position_iae(runs[_key(servo, p, law)][0]))
                for p in PAYLOADS
                if runs[_key(servo, p, law)][0].success
            ]
            per_law[law] = (np.array([x for x, _ in points]), np.array([y for _, y in points]))
        curves[f"MuJoCo, {name}: payload [kg]"] = per_law
    return curves


def _joint3_inertia(payload: float) -> float:
    """MuJoCo's inertia about joint 3 of the three-link arm [kg m^2], payload at the tip."""
    arm = robots.three_link()
    plant = MuJoCoPlant(payload=payload)
    q = np.zeros(arm.nv)
    plant.reset(arm, q, q)
    return float(plant.mass_matrix(q, q)[0][2, 2])


def _cell(runs: Runs, key: str, reference: float) -> str:
    r = runs[key][0]
    if not r.success:
        return f"diverged ({r.message})"
    iae = position_iae(r)
    return f"{fmt(iae)} ({iae / reference:.3g}x)"


def dynamics_section(runs: Runs, path: Path, out: Path) -> str:
    """Tables, figure and verdict of the dynamic-plant study."""
    kinematic = {law: position_iae(runs[f"dyn:kinematic:{law}"][0]) for law in LAWS}
    exact = {law: position_iae(runs[_key("computed-torque", 0.0, law)][0]) for law in LAWS}
    worst = max(abs(exact[law] / kinematic[law] - 1.0) for law in LAWS)
    rows = []
    for law in LAWS:
        row = [LAW_NAMES[law], fmt(kinematic[law])]
        for servo in SERVOS:
            for payload in (0.0, HEAVY):
                row.append(_cell(runs, _key(servo, payload, law), kinematic[law]))
        rows.append(row)
    header = ["law", "kinematic plant"] + [
        f"{name}, {p:g} kg" for name in SERVOS.values() for p in (0.0, HEAVY)
    ]
    return "\n\n".join(
        [
            "## A dynamic plant: the laws drive the arm in MuJoCo",
            f"`{EXPERIMENT}.toml`, one turn ({DURATION:g} s), every law at matched poles "
            f"(-{FAIR_OMEGA:g} 1/s), the IK at dt = 1 ms. MuJoCo integrates the arm built from "
            "its URDF at 0.25 ms, and the joint servo (computed torque with Pinocchio's RNEA, "
            "or an independent-joint PD with gravity) runs at that rate on the nominal "
            "model. A payload at the end effector is known to MuJoCo only. Cells: IAE of x "
            "plus y [m s] and its ratio to the kinematic plant's.",
            table(header, rows),
            f"**An independent engine agrees:** with exact inertias and computed torque, "
            f"every law's IAE is within {100 * worst:.2g} % of the kinematic plant's. The "
            "servo's reference is MuJoCo's own discrete path to the state the kinematic plant "
            "reaches at the next tick, and MuJoCo's mass matrix and bias forces equal "
            "Pinocchio's (`tests/test_mujoco_plant.py`), so nothing but round-off separates "
            "the two. The independent-joint PD servo leaves the coupling between the links to "
            "the feedback even with exact inertias.",
            _payload_text(runs),
            f"![dynamic plant: payload sweep]({rel(path, out)})",
        ]
    )


def _payload_text(runs: Runs) -> str:
    nominal, heavy = _joint3_inertia(0.0), _joint3_inertia(HEAVY)
    sentences = [
        f"**A payload is a large model error on this arm.** The built-in arm carries each "
        f"link's 1 kg at its joint, so its inertia about joint 3 is {fmt(nominal)} kg m^2; "
        f"{HEAVY:g} kg at the tip makes it {fmt(heavy)} kg m^2 ({heavy / nominal:.3g} times). "
        "The servo's nominal model then delivers a small fraction of the acceleration the law "
        "asks of that joint: a loss of loop gain more than an additive disturbance."
    ]
    for servo, name in SERVOS.items():
        results = {law: runs[_key(servo, HEAVY, law)][0] for law in LAWS}
        tik, cs = results["tik"], results["csosm-aik"]
        if not cs.success:
            verdict = f"no: CSOSM-AIK diverges ({cs.message}) while TIK " + (
                "tracks" if tik.success else "diverges too"
            )
        elif not tik.success:
            verdict = "yes: TIK diverges and CSOSM-AIK does not"
        else:
            ratio = position_iae(cs) / position_iae(tik)
            verdict = (
                f"{'yes' if ratio < 0.95 else 'no'}: CSOSM-AIK's IAE is {ratio:.3g} times TIK's"
            )
        sentences.append(
            f"**Does CSOSM-AIK's adaptive term help with {HEAVY:g} kg under {name}?** {verdict} "
            "(at matched poles TIK has neither its integral nor its adaptive state)."
        )
    return " ".join(sentences[:1]) + "\n\n" + "\n\n".join(sentences[1:])


def dynamics_figure(runs: Runs, directory: Path) -> Path:
    """The payload sweep, one panel per servo."""
    return plotting.save(
        plotting.sweep_figure(dynamic_curves(runs), "IAE, x + y [m s]"),
        directory / "mujoco_payload.png",
    )

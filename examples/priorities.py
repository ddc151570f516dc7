"""Strict priorities on the UR5: a lower task gets only what the tool's pose leaves free.

Usage (from the repository root)::

    python examples/priorities.py            # about two minutes (RK4 at 0.5 ms, 3 s runs)
    python examples/priorities.py --markdown

Three tasks: the tool's pose held at its start (priority 0), the height of the elbow
(``forearm_link``'s z, priority 1, TIK ``Kp = 25``, ``Kd = 10``) raised by ``rise``, and a
posture task (priority 2, TIK ``Kp = 10``, ``Kd = 2 sqrt(10)``); the main law is TIK
``Kp = 400``, ``Kd = 40``.

- On the fixed UR5 (6 joints, a 6-D pose) the pose task leaves no null space: the elbow
  task changes nothing.
- On the UR5 on a planar base (9 degrees of freedom) a small rise is met while the tool
  holds; a large one conflicts with the tool: the elbow stops where the tool's rows leave
  it no more freedom, and the tool's error is that of the same run without the elbow task.
- Per step the priority is exact on either integrator (the tool rows' ``J y - rhs`` at
  rounding). Between runs, RK4 keeps the tool's error equal to ~1e-9; the semi-implicit
  Euler step leaves the task's manifold at second order in ``dt``, so two runs with
  different null-space motion part at O(dt).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

import aik_pin
from aik_pin import TIK, FrameTask, PostureTask, Snapshot

#: The planar-base UR5's start: base at the origin (x, y, cos yaw, sin yaw), then the arm.
Q0 = np.array([0.0, 0.0, 1.0, 0.0, 0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
#: Elbow rises [m]: one the arm can meet with the tool held, one it cannot.
RISES = (0.02, 0.30)
DT, DURATION = 5e-4, 3.0
#: The arm joints' velocity index of ``elbow_joint`` on the planar-base UR5 (3 base dofs first).
ELBOW_V = 5


def elbow_height(arm: aik_pin.Arm, q: np.ndarray) -> float:
    """``forearm_link``'s height [m] at ``q``."""
    snap = Snapshot(arm.model).update(q, np.zeros(arm.nv))
    return float(snap.frame(snap.frame_id("forearm_link")).placement.translation[2])


def make_tasks(
    z_elbow: float,
    *,
    elbow: bool = True,
    tool_target: tuple | None = None,
    q_rest: np.ndarray | None = None,
) -> list[aik_pin.tasks.KinematicTask]:
    """The tool (priority 0), the elbow at height ``z_elbow`` [m] (priority 1, unless
    ``elbow=False``) and the posture (priority 2). ``tool_target = (p, R)`` and ``q_rest``
    fix the tool's and the posture's targets; by default they hold their start."""
    position, orientation = (None, None) if tool_target is None else tool_target
    tasks: list[aik_pin.tasks.KinematicTask] = [
        FrameTask("tool0", "pose", position=position, orientation=orientation, name="tool")
    ]
    if elbow:
        tasks.append(
            FrameTask(
                "forearm_link",
                "position",
                axes=("z",),
                position=[0.0, 0.0, z_elbow],
                priority=1,
                name="elbow",
                law=TIK(Kp=25.0, Kd=10.0),
            )
        )
    posture_law = TIK(Kp=10.0, Kd=2.0 * np.sqrt(10.0))
    tasks.append(PostureTask(q_rest=q_rest, priority=2, name="posture", law=posture_law))
    return tasks


def run(
    arm: aik_pin.Arm,
    q0: np.ndarray,
    rise: float,
    *,
    elbow: bool = True,
    integrator: str = "rk4",
    dt: float = DT,
    duration: float = DURATION,
) -> aik_pin.TaskRun:
    """One run: the elbow raised by ``rise`` [m] from its start height (or no elbow task)."""
    tasks = make_tasks(elbow_height(arm, q0) + rise, elbow=elbow)
    return aik_pin.track_tasks(
        arm,
        tasks,
        TIK(Kp=400.0, Kd=40.0),
        q0=q0,
        duration=duration,
        dt=dt,
        integrator=integrator,
    )


def step_residual(arm: aik_pin.Arm, q0: np.ndarray, result: aik_pin.TaskRun, rise: float) -> float:
    """Largest ``|J y - rhs|`` of the tool rows over ten states of ``result``, each solved
    on its own by :func:`aik_pin.solve` with the run's tasks and targets [m/s^2, rad/s^2]."""
    snap = Snapshot(arm.model).update(q0, np.zeros(arm.nv))
    start = snap.frame(snap.frame_id("tool0")).placement
    target = (start.translation.copy(), start.rotation.copy())
    z_elbow = elbow_height(arm, q0) + rise
    worst = 0.0
    for k in np.linspace(0, result.t.size - 1, 10).astype(int):
        snap.update(result.q[k], result.qdot[k])
        tasks = make_tasks(z_elbow, tool_target=target, q_rest=q0)
        step = aik_pin.solve(snap, tasks, law=TIK(Kp=400.0, Kd=40.0))
        rows = step.rows[0]
        worst = max(
            worst, float(np.max(np.abs(step.jacobian[rows] @ step.command - step.rhs[rows])))
        )
    return worst


@dataclass(frozen=True)
class Row:
    """One line of the table (lengths [mm], speeds [rad/s])."""

    case: str
    integrator: str
    elbow_error_end: float
    elbow_raised: float
    tool_error: float
    tool_vs_alone: float
    step_residual: float
    elbow_speed: float
    damping: float


def measure(arm_name: str, rise: float, integrator: str) -> Row:
    """The run with and without the elbow task, and the per-step residual."""
    if arm_name == "fixed":
        arm, q0 = aik_pin.robots.example("ur5"), Q0[4:].copy()
    else:
        arm, q0 = aik_pin.robots.example("ur5", root="planar"), Q0.copy()
    both = run(arm, q0, rise, integrator=integrator)
    alone = run(arm, q0, rise, elbow=False, integrator=integrator)
    tool, elbow = both.task("tool"), both.task("elbow")
    elbow_v = ELBOW_V if arm_name != "fixed" else ELBOW_V - 3
    return Row(
        case=f"{arm_name} UR5, rise {rise * 100:g} cm",
        integrator=integrator,
        elbow_error_end=1e3 * float(abs(elbow.error[-1, 0])),
        elbow_raised=1e3 * float(elbow.x[-1, 0] - elbow.x[0, 0]),
        tool_error=float(np.max(np.abs(tool.error))),
        tool_vs_alone=float(np.max(np.abs(tool.error - alone.task("tool").error))),
        step_residual=step_residual(arm, q0, both, rise),
        elbow_speed=float(np.max(np.abs(both.qdot[:, elbow_v]))),
        damping=float(np.max(both.damping_factor)),
    )


CASES = (
    ("fixed", RISES[0], "rk4"),
    ("planar", RISES[0], "rk4"),
    ("planar", RISES[1], "rk4"),
    ("planar", RISES[0], "semi-implicit-euler"),
    ("planar", RISES[1], "semi-implicit-euler"),
)


def table(markdown: bool = False) -> str:
    """One row per case of :data:`CASES`."""
    head = (
        "| case | integrator | elbow error at the end [mm] | elbow raised [mm] | "
        "max tool error | max tool error difference to the run without elbow task | "
        "max per-step tool residual | max elbow joint speed [rad/s] | max damping factor |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for case in CASES:
        r = measure(*case)
        lines.append(
            f"| {r.case} | {r.integrator} | {r.elbow_error_end:.3g} | {r.elbow_raised:.3g} | "
            f"{r.tool_error:.2g} | {r.tool_vs_alone:.2g} | {r.step_residual:.2g} | "
            f"{r.elbow_speed:.3g} | {r.damping:.3g} |"
        )
    return "\n".join(lines if markdown else lines[:1] + lines[2:])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="priorities", description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="a Markdown table")
    print(table(markdown=parser.parse_args(argv).markdown))


if __name__ == "__main__":
    main()

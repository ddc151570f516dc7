"""Write ``docs/PERFORMANCE.md`` and its plots from one benchmark run."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import paths, report
from .env import environment_text
from .limits import LIMITS_TARGET, LimitsRow, limits_table
from .paths import PathRow
from .scaling import JointRow, MemoryRow, StepsRow

NOTES = """\
## How a step is made, and what limits it

Every loop (a `Tracker.step`, a semi-implicit Euler step, each of RK4's four stages) makes
the same Pinocchio calls from Python: with no uncertainty bound the plant and the
controller's copy are equal models and one `computeJointJacobiansTimeVariation` pass
serves both (it computes the joint placements and velocities with the same operations as
`forwardKinematics`, which `tests/test_kinematics.py` checks), then
`updateFramePlacement(...).homogeneous`, `getFrameJacobian` and, for an
acceleration-level law, `getFrameJacobianTimeVariation`, the full 6xN matrices.
Everything between these calls and the next ones is one call of a numba function
(`aik_pin/sim/kernels.py`, compiled on first use and cached on disk): the task pose
from the 4x4 placement and its velocity `J v` on the task's rows, the drift `Jdot v`,
`z = [e, edot, ff, states]`, the law `y = L z` with the matrix of
`LawDescription.matrix` and the robust sign term, the posture term, one LU with
partial pivoting of `[G | b | I]` (`G = J`, or `J J^T` for a redundant task) whose
inverse's trace bounds the smallest singular value exactly as
`DampedInverse.solve_fast` does, then the state and joint updates and the sample row,
written into one preallocated table (`Recorder.table`). The buffers are packed into a
few 2-D arrays because numba's dispatcher pays per argument.

When the trace bound cannot rule damping out, the kernel takes the smallest singular
value of `J` (`np.linalg.svd`) and, below the threshold, solves the damped system
`J J^T + lambda^2 I` as `DampedInverse.solve` does. A system with more task rows than
joints (the 2-joint chain below), a zero pivot or a non-finite `J` returns a code and
goes through the readable `DampedInverse.solve` in Python (counted in
`CompiledStep.python_solves`). With an uncertainty bound its update and its
edits of the velocity, `J` and `Jdot v` stay in Python, with a second kinematics pass;
with joint limits the limited solve's box test and DAQP stay in Python; the `pose`
task (its log map) and one-joint arms take the readable path throughout (the table of
the two paths above measures each). Each remaining Python-to-C call costs 0.2-1 us
whatever its size (the primitives table), so a step costs its kinematics calls, one
kernel call and the loop's own bookkeeping.

The readable path (`ClosedLoop.rates`, the loops of `aik_pin/sim/integrators.py`) is
the reference: `AIK_PIN_COMPILED=0` selects it, `AIK_PIN_COMPILED=1` the compiled one
whenever it covers the loop (this page's aik_pin rows). Unset, a run of at least
`AUTO_EVALUATIONS` rate evaluations goes compiled, because importing numba and loading
the cache costs more than a short run saves (the first-call table); the choice depends on
the run alone, so a run gives the same numbers in any process. A `Tracker` chooses its
path at `reset()` (`compiled=`, else the variable: unset means compiled), which also
loads and runs the tick kernel once, so that no tick compiles (the tick latency section).
`tests/test_compiled.py` keeps the two paths equal to 1e-12 for every
law, task, integrator, uncertainty kind and with joint limits; where the limited solve's
QP engages, to ten times the spread of the readable path itself under a 1e-15 change of
the start (the QP's Hessian is nearly singular by design).

numba writes its cache next to the source, in `aik_pin/sim/__pycache__/`, when that
folder is writable (an editable install, or a user's own site-packages); a read-only
install falls back to numba's per-user cache folder, and `NUMBA_CACHE_DIR` overrides both.
The cache is keyed by the source file's time stamp, so an upgrade recompiles once.
"""


def replace_section(page: str, heading: str, new: str) -> str:
    """``page`` with its ``heading`` section (up to the next ``## ``) replaced by ``new``;
    a page without it gets ``new`` before its closing notes (``## How a step is made``),
    or at its end."""
    start = page.find(f"\n{heading}\n")
    if start < 0:
        notes = page.find("\n## How a step is made")
        if notes < 0:
            return page.rstrip("\n") + "\n\n" + new
        return page[: notes + 1] + new + "\n" + page[notes + 1 :]
    end = page.find("\n## ", start + 1)
    rest = page[end + 1 :] if end >= 0 else ""
    return page[: start + 1] + new + ("\n" + rest if rest else "")


def write_section(page: Path, heading: str, text: str) -> None:
    """Put ``text`` as the ``heading`` section of the page at ``page`` (a new page if
    missing), as every benchmark's ``--write-docs`` does."""
    old = page.read_text(encoding="utf-8") if page.exists() else "# Performance\n"
    page.write_text(replace_section(old, heading, text), encoding="utf-8")
    print(f"wrote {page}", file=sys.stderr)


def write_docs(
    directory: Path,
    command: str,
    info: dict[str, Any],
    rows: Sequence[report.RatioRow],
    runs: dict[str, tuple[int, float]],
    joints: Sequence[JointRow],
    steps: Sequence[StepsRow],
    memory: Sequence[MemoryRow],
    primitives: dict[str, float],
    profile: str,
    online: Sequence[dict[str, Any]] = (),
    baseline: Sequence[dict[str, Any]] | None = None,
    *,
    with_limits: Sequence[LimitsRow] = (),
    by_path: Sequence[PathRow] = (),
    sweep: dict[str, Any] | None = None,
    first: dict[str, float] | None = None,
    sweeps: str = "",
) -> Path:
    """Write the Markdown page and the two PNG plots into ``directory``.

    ``sweeps`` is the ``## Sweeps`` section of :mod:`aik_pin.bench.sweep_scaling`.
    """
    directory.mkdir(parents=True, exist_ok=True)
    report.plot_joints(joints, directory / "performance_joints.png")
    report.plot_steps(steps, directory / "performance_steps.png")
    worst = max(rows, key=lambda r: r.ratio)
    pink_rows = [r for r in rows if r.pink_us is not None]
    parts = [
        "# Performance",
        "",
        f"Generated by `{command}` (from the repository root). Do not edit by hand.",
        "",
        "```",
        environment_text(info),
        "```",
        "",
        "Each cell is a median over repeats, measured in one process. *floor* is the bare",
        "Pinocchio calls that the same step needs (plant: `forwardKinematics` with v,",
        "`updateFramePlacement`, `getFrameVelocity`; controller model:",
        "`computeJointJacobiansTimeVariation`, `getFrameJacobian`,",
        "`getFrameJacobianTimeVariation`; `integrate`), timed over the states of the",
        "aik_pin run. *aik_pin* is the whole `track()` call (set-up, loop, result and",
        "metrics) divided by its samples, on the compiled path; *readable path* is the same",
        "call with `AIK_PIN_COMPILED=0`. *pink* is `solve_ik` (daqp) plus",
        "`Configuration.integrate_inplace` with a position-only `FrameTask` on the same ur5",
        "circle, with pink's default limits; *no limits* passes `limits=[]`.",
        "",
        "## Targets",
        "",
        f"- aik_pin / floor <= {report.FLOOR_TARGET:g}: worst {worst.ratio:.2f} "
        f"({worst.arm}, {worst.law}); "
        + ("reached." if worst.ratio <= report.FLOOR_TARGET else "**not reached** (see below)."),
    ]
    pink_rows = [r for r in pink_rows if r.pink_bare_us is not None]
    if pink_rows:
        low = min(pink_rows, key=lambda r: r.pink_bare_us / r.aik_us)  # type: ignore[operator]
        ratio = low.pink_bare_us / low.aik_us  # type: ignore[operator]
        parts.append(
            f"- pink / aik_pin >= {report.PINK_TARGET:g}, both without limits: lowest "
            f"{ratio:.1f} ({low.law}); "
            + ("reached." if ratio >= report.PINK_TARGET else "**not reached**.")
        )
    if with_limits and all(r.pink_us is not None for r in with_limits):
        low_l = min(with_limits, key=lambda r: r.pink_us / r.limited_us)  # type: ignore[operator]
        ratio_l = low_l.pink_us / low_l.limited_us  # type: ignore[operator]
        parts.append(
            f"- with joint limits on, pink / aik_pin >= {LIMITS_TARGET:g}: lowest "
            f"{ratio_l:.1f} ({low_l.law}); "
            + ("reached." if ratio_l >= LIMITS_TARGET else "**not reached**.")
        )
    euler = {k: v for k, v in runs.items() if "RK4" not in k}
    slowest = max(euler.items(), key=lambda kv: kv[1][1])
    parts += [
        f"- paper three-link case, 40,000 steps, < {report.RUN_TARGET:g} s per law: slowest "
        f"{slowest[1][1]:.3f} s ({slowest[0]}).",
        "- memory: the preallocated arrays plus a constant (table below).",
        *report.online_targets(online, baseline),
        "",
        "## Step cost against the floor and pink [us per step]",
        "",
        report.ratio_table(rows),
        "",
    ]
    if with_limits:
        parts += [
            "## Step cost with joint limits [us per step]",
            "",
            "The same ur5 circle with `track(..., joint_limits=True)`: the URDF's position and",
            "velocity limits and the default acceleration limits (velocity / 0.2 s). Far",
            "from every bound, one check clears the steps ahead over which no bound can bind",
            "(then only the command's own acceleration cap is tested); DAQP runs only when",
            "the law's command leaves the box. pink keeps its default configuration and",
            "velocity limits and solves its QP every step.",
            "",
            limits_table(list(with_limits)),
            "",
        ]
    parts += paths.section(by_path, sweep, first)
    parts += [
        *report.online_section(online, baseline),
        "## Whole runs: the paper's 4 s three-link case (semi-implicit Euler at dt = 1e-4 s, "
        "and RK4 at dt = 5e-4 s)",
        "",
        report.runs_table(runs),
        "",
        "## Step cost against the number of joints",
        "",
        "Generated chains `aik_pin.model.urdfgen.uniform_chain_urdf(n)`, position task, CSOSM-AIK,",
        "a 5 cm circle. With 2 joints the 3-row task is over-determined and takes the",
        "damped least-squares path.",
        "",
        report.joints_table(joints),
        "",
        "![step cost against joints](performance_joints.png)",
        "",
        "## Whole-run time against the number of steps",
        "",
        "ur5 circle, CSOSM-AIK, dt = 1e-3 s (the paper's three-link trajectory is meant for",
        "4 s: continued past about 28 s it drives the arm into a singularity).",
        "",
        report.steps_table(steps),
        "",
        "![run time against steps](performance_steps.png)",
        "",
        "## Peak memory",
        "",
        "tracemalloc peak of one `track()` call (ur5 circle, CSOSM-AIK). The loop writes into",
        "arrays preallocated for every sample; `TrackingResult` then keeps read-only copies",
        "of them, and the metrics make temporaries of the same length, so the peak is a fixed",
        "number of bytes per sample plus a constant, with no growth from the steps themselves.",
        "",
        report.memory_table(memory),
        "",
        "## Cost of the primitives of a step",
        "",
        report.primitives_table(primitives),
        "",
    ]
    if profile:
        parts += [
            "## Line profile of the step loop (line_profiler, ur5, CSOSM-AIK, 5,000 steps)",
            "",
            "Profiling inflates every line by a similar fixed cost; read the shares.",
            "",
            "```",
            profile,
            "```",
            "",
        ]
    if sweeps:
        parts += [sweeps, ""]
    parts.append(NOTES)
    path = directory / "PERFORMANCE.md"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path

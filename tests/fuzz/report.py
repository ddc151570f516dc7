"""Run the fuzz corpora and rewrite the table in ``docs/RELIABILITY.md``.

``python -m tests.fuzz.report`` (from the repository root) regenerates the part of the file
between the ``fuzz-table`` markers; ``--print`` only prints it.
"""

from __future__ import annotations

import argparse
import collections
import platform
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import pinocchio as pin

from .call_mutate import tracker_corpus, trajectory_corpus
from .isolate import run_isolated
from .mutate import REPO, Case, urdf_corpus
from .result_mutate import result_corpus
from .toml_mutate import toml_corpus

DOC = REPO / "docs" / "RELIABILITY.md"
BEGIN, END = "<!-- fuzz-table:begin -->", "<!-- fuzz-table:end -->"
CALL_TIMEOUT = 30.0  # [s] per case of the result, trajectory and tracker corpora


@dataclass(frozen=True)
class Run:
    """Cases of one corpus and the record of each (see :func:`run_isolated`)."""

    cases: tuple[Case, ...]
    records: tuple[dict[str, str], ...]

    def counts(self) -> collections.Counter[tuple[str, str]]:
        return collections.Counter(
            (c.kind, r["outcome"]) for c, r in zip(self.cases, self.records, strict=True)
        )

    def bad(self) -> list[tuple[Case, dict[str, str]]]:
        """Cases that ended in anything but ``ok`` or an ``AikPinError``."""
        return [
            (c, r)
            for c, r in zip(self.cases, self.records, strict=True)
            if not r["outcome"].startswith(("ok", "aikpin:"))
        ]


TITLES = {
    "result": "Result files → `TrackingResult.load` + the viewer's scene",
    "trajectory": "User and built-in trajectories → 0.02 s `track()` + 3 `Tracker` ticks",
    "tracker": "`Tracker` construction and call sequences (ticks, resets, rates)",
}


def run(mode: str, cases: Sequence[Case], timeout: float = 60.0) -> Run:
    return Run(tuple(cases), tuple(run_isolated(cases, mode, timeout)))


def _table(title: str, result: Run) -> list[str]:
    counts = result.counts()
    outcomes = sorted({o for _, o in counts}, key=lambda o: (o != "ok", o))
    kinds = list(dict.fromkeys(c.kind for c in result.cases))
    sources = sorted({c.source for c in result.cases})
    head = ["mutation", "inputs", *(o.replace("aikpin:", "") for o in outcomes)]
    lines = [f"**{title}** ({len(result.cases)} inputs; seeds: {', '.join(sources)})", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for kind in kinds:
        row = [str(counts[(kind, o)]) for o in outcomes]
        total = sum(counts[(kind, o)] for o in outcomes)
        lines.append(f"| {kind} | {total} | " + " | ".join(row) + " |")
    totals = [str(sum(counts[(k, o)] for k in kinds)) for o in outcomes]
    lines.append(f"| **all** | {len(result.cases)} | " + " | ".join(totals) + " |")
    return lines + [""]


def render(urdf: Run, toml: Run, probe: Run, others: Sequence[tuple[str, Run]] = ()) -> str:
    crashes = [
        (c, r)
        for c, r in zip(probe.cases, probe.records, strict=True)
        if r["outcome"].startswith(("crash", "hang"))
    ]
    by_kind = collections.Counter(c.kind for c, _ in crashes)
    outcome = {c.name: r["outcome"] for c, r in zip(urdf.cases, urdf.records, strict=True)}
    refused = sum(outcome.get(c.name) == "aikpin:InvalidURDF" for c, _ in crashes)
    runs = [urdf, toml, *(r for _, r in others)]
    records = [rec for r in runs for rec in r.records]
    bad = [b for r in runs for b in r.bad()]
    own_crashes = sum(r["outcome"].startswith(("crash", "hang")) for r in records)
    failed = ", ".join(f"`{c.name}` {r['outcome']}" for c, r in bad)
    lines = [
        BEGIN,
        f"Pinocchio {pin.__version__}, Python {platform.python_version()}. Regenerate with "
        "`python -m tests.fuzz.report`. Columns: `ok` = loaded and ran a short finite track; "
        "class names = the `AikPinError` subclass raised; anything else (`error:*`, `nan`, "
        "`crash:*`, `hang`) is a failure.",
        "",
        *_table("URDF → `aik_pin.load_arm` + 0.05 s CLIK track", urdf),
        *_table("TOML → `load_experiment` + `run_experiment` (at most 50 steps)", toml),
        *(line for title, r in others for line in _table(title, r)),
        f"**Crashes or hangs of aik_pin's process: {own_crashes}.** ",
        f"Other failures (a traceback of a non-aik_pin error, NaN/inf in a result or a "
        f"command, a bad call accepted): {len(bad) - own_crashes} ({failed or 'none'}).",
        "",
        f"**Raw Pinocchio parser** (`pin.buildModelFromXML` on the same {len(probe.cases)} URDFs, "
        f"no aik_pin check first, in child processes): {len(crashes)} child processes died "
        f"({', '.join(f'{n} {k}' for k, n in by_kind.items()) or 'none'}; "
        f"{', '.join(sorted({r['outcome'] for _, r in crashes})) or '-'}). "
        f"Through `aik_pin.load_arm`, {refused} of them end in `InvalidURDF` before Pinocchio "
        "sees them.",
        "",
        "Crashing inputs: " + (", ".join(f"`{c.name}`" for c, _ in crashes) or "none") + ".",
        END,
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.fuzz.report", description=__doc__)
    parser.add_argument("--print", action="store_true", help="print, do not write the file")
    args = parser.parse_args(argv)
    urdf_cases = list(urdf_corpus())
    others = [
        (TITLES["result"], run("result", list(result_corpus()), CALL_TIMEOUT)),
        (TITLES["trajectory"], run("trajectory", list(trajectory_corpus()), CALL_TIMEOUT)),
        (TITLES["tracker"], run("tracker", list(tracker_corpus()), CALL_TIMEOUT)),
    ]
    table = render(
        run("load_arm", urdf_cases),
        run("toml", list(toml_corpus())),
        run("pinocchio", urdf_cases),
        others,
    )
    if args.print:
        print(table)
        return 0
    text = DOC.read_text(encoding="utf-8")
    start, stop = text.index(BEGIN), text.index(END) + len(END)
    DOC.write_text(text[:start] + table + text[stop:], encoding="utf-8")
    print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

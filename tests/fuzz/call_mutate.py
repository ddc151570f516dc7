"""Seeded generators of bad calls: user trajectories and ``Tracker`` call sequences.

A case's payload is a JSON spec (NaN and Infinity allowed) that :mod:`fuzz.calls` turns
into Python objects and calls:

- **trajectories**: a user trajectory whose ``sample`` returns ``None``, too few arrays,
  the wrong shapes, non-finite, complex or text values, or declares a bad ``dim``; huge
  targets; built-in trajectories with mutated arguments. Each runs a short ``track()`` and
  a few ``Tracker`` ticks.
- **tracker**: a ``Tracker`` built and ticked with non-finite, mis-shaped or mistyped
  ``q``/``qdot``/``t``, time running backwards, huge and tiny gaps, jumps of the measured
  state, bad ``reset`` arguments and states, ``step`` before ``reset``, bad constructor
  arguments, bad ``rates`` calls; with and without joint limits.

Each operation of a spec says whether it must be refused (``"bad": true``): a bad call that
returns a command is a silent success, and a command that is not finite is a failure.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from .mutate import Case

Spec = dict[str, Any]
Generator = Callable[[np.random.Generator], Spec]

ARMS = ("three_link", "ur5", "panda")
LAWS = ("tik", "sosmik", "csosm-aik", "clik")
NONFINITE = (math.nan, math.inf, -math.inf)
WRONG_TYPES: tuple[Any, ...] = ("abc", None, {"q": 1}, True, "1.0", [["a"]], [None])


def _choice(rng: np.random.Generator, values: tuple[Any, ...] | list[Any]) -> Any:
    return values[int(rng.integers(len(values)))]


def _base(rng: np.random.Generator, **extra: Any) -> Spec:
    return {
        "arm": _choice(rng, ARMS),
        "law": _choice(rng, LAWS),
        "limits": bool(rng.random() < 0.4),
        "period": _choice(rng, (None, 0.001, 0.01)),
        **extra,
    }


# --------------------------------------------------------------------------- trajectories
def returns_none(rng: np.random.Generator) -> Spec:
    return _base(rng, trajectory={"user": "none"}, bad=True)


def wrong_count(rng: np.random.Generator) -> Spec:
    return _base(rng, trajectory={"user": "count", "count": _choice(rng, (0, 1, 2, 4))}, bad=True)


def wrong_shape(rng: np.random.Generator) -> Spec:
    how = _choice(rng, ("extra_column", "flat", "one_row", "transposed", "scalar", "3d"))
    return _base(
        rng, trajectory={"user": "shape", "how": how, "which": int(rng.integers(3))}, bad=True
    )


def non_finite(rng: np.random.Generator) -> Spec:
    return _base(
        rng,
        trajectory={
            "user": "value",
            "value": _choice(rng, NONFINITE),
            "which": int(rng.integers(3)),
            "row": int(rng.integers(3)),
        },
        bad=True,
    )


def wrong_type(rng: np.random.Generator) -> Spec:
    kind = _choice(rng, ("text", "complex", "object", "dict"))  # object: numbers, accepted
    return _base(
        rng,
        trajectory={"user": "type", "kind": kind, "which": int(rng.integers(3))},
        bad=kind != "object",
    )


def bad_dim(rng: np.random.Generator) -> Spec:
    dim = _choice(rng, ("3", 3.5, -1, 0, None, 10**9, "missing", [3], True))
    return _base(rng, trajectory={"user": "dim", "dim": dim}, bad=True)


def huge_target(rng: np.random.Generator) -> Spec:
    """Finite but absurd targets: refused, or a finite run that reports divergence or an
    unreachable target."""
    return _base(rng, trajectory={"user": "huge", "scale": _choice(rng, (1e6, 1e150, 1e300))})


def builtin_args(rng: np.random.Generator) -> Spec:
    name = _choice(rng, ("Circle", "Sinusoid", "PoseTrajectory", "Stacked"))
    field = {
        "Circle": ("center", "radius", "period", "u", "v", "phase"),
        "Sinusoid": ("amplitude", "frequency", "offset", "phase"),
        "PoseTrajectory": ("rotation0", "axis", "angle", "position"),
        "Stacked": ("parts",),
    }[name]
    value = _choice(
        rng, (math.nan, math.inf, -1.0, 0.0, "x", None, [], [1.0], [1.0, 2.0, 3.0, 4.0], 1e308)
    )
    return _base(
        rng, trajectory={"builtin": name, "field": _choice(rng, field), "value": value}, bad=True
    )


TRAJECTORY_MUTATIONS: dict[str, Generator] = {
    "returns_none": returns_none,
    "wrong_count": wrong_count,
    "wrong_shape": wrong_shape,
    "non_finite": non_finite,
    "wrong_type": wrong_type,
    "bad_dim": bad_dim,
    "huge_target": huge_target,
    "builtin_args": builtin_args,
}


# --------------------------------------------------------------------------- tracker calls
def _ticks(rng: np.random.Generator, n: int, period: float | None) -> list[Spec]:
    dt = period or 0.002
    return [{"op": "step", "t": k * dt, "q": "nominal", "qdot": "zero"} for k in range(n)]


def _tracker(rng: np.random.Generator, bad_at: Callable[[list[Spec]], None]) -> Spec:
    spec = _base(rng, trajectory={"circle": True})
    ops = [{"op": "reset", "q": "nominal", "t": 0.0}, *_ticks(rng, 4, spec["period"])]
    bad_at(ops)
    spec["ops"] = ops
    return spec


def _one_tick(ops: list[Spec], rng: np.random.Generator) -> Spec:
    return ops[1 + int(rng.integers(len(ops) - 1))]


def step_nonfinite(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        op = _one_tick(ops, rng)
        op[_choice(rng, ("q", "qdot"))] = {
            "poke": _choice(rng, NONFINITE),
            "at": int(rng.integers(3)),
        }
        op["bad"] = True

    return _tracker(rng, edit)


def step_shape(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        op = _one_tick(ops, rng)
        op[_choice(rng, ("q", "qdot"))] = {
            "shape": _choice(rng, ("short", "long", "2d", "scalar", "empty"))
        }
        op["bad"] = True

    return _tracker(rng, edit)


def step_type(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        op = _one_tick(ops, rng)
        op[_choice(rng, ("q", "qdot"))] = {"literal": _choice(rng, WRONG_TYPES + ("complex",))}
        op["bad"] = True

    return _tracker(rng, edit)


def time_order(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        i = 2 + int(rng.integers(len(ops) - 2))
        how = _choice(rng, ("back", "nan", "inf", "text", "none", "huge_gap", "tiny_gap", "same"))
        prev = ops[i - 1]["t"]
        ops[i]["t"] = {
            "back": prev - 1e-3,
            "nan": math.nan,
            "inf": math.inf,
            "text": "later",
            "none": None,
            "huge_gap": prev + 1e300,
            "tiny_gap": prev + 1e-300,
            "same": prev,
        }[how]
        ops[i]["bad"] = how in ("back", "nan", "inf", "text", "none")
        if how == "huge_gap":  # the ticks after it come later still
            for later in ops[i + 1 :]:
                later["t"] = later["t"] + 1e300

    return _tracker(rng, edit)


def state_jump(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        op = _one_tick(ops, rng)
        op[_choice(rng, ("q", "qdot"))] = {"offset": _choice(rng, (0.3, 10.0, 1e3, 1e150, 1e300))}

    return _tracker(rng, edit)


def reset_bad(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        what = _choice(rng, ("q", "qdot", "t", "states_name", "states_shape", "states_nan"))
        reset = ops[0]
        if what == "q":
            reset["q"] = {"poke": math.nan, "at": 0}
        elif what == "qdot":
            reset["qdot"] = {"shape": "long"}
        elif what == "t":
            reset["t"] = _choice(rng, (math.nan, math.inf, "0", None))
        elif what == "states_name":
            reset["states"] = {"ghost": [0.0, 0.0, 0.0]}
        elif what == "states_shape":
            reset["states"] = {"first": [0.0]}
        else:
            reset["states"] = {"first": [math.nan, 0.0, 0.0]}
        reset["bad"] = True

    return _tracker(rng, edit)


def step_before_reset(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        first = ops.pop(0)
        ops.insert(0, {**ops[0], "bad": True})
        ops.insert(1, first)

    return _tracker(rng, edit)


def ctor_bad(rng: np.random.Generator) -> Spec:
    spec = _tracker(rng, lambda ops: None)
    what = _choice(rng, ("period", "q_rest", "limits", "controller", "trajectory", "arm"))
    spec["ctor"] = {
        "what": what,
        "value": _choice(rng, (0.0, -1.0, math.nan, "x", 1e308, [1.0], None, 3)),
    }
    spec["bad"] = not (what == "period" and spec["ctor"]["value"] in (None, 1e308))
    return spec


def rates_bad(rng: np.random.Generator) -> Spec:
    def edit(ops: list[Spec]) -> None:
        how = _choice(rng, ("t_text", "t_nan", "z_shape", "z_nan", "q_nan"))
        ops.insert(
            2,
            {
                "op": "rates",
                "t": ops[1]["t"],
                "q": "nominal",
                "qdot": "zero",
                "how": how,
                "bad": True,
            },
        )

    return _tracker(rng, edit)


TRACKER_MUTATIONS: dict[str, Generator] = {
    "step_nonfinite": step_nonfinite,
    "step_shape": step_shape,
    "step_type": step_type,
    "time_order": time_order,
    "state_jump": state_jump,
    "reset_bad": reset_bad,
    "step_before_reset": step_before_reset,
    "ctor_bad": ctor_bad,
    "rates_bad": rates_bad,
}


def _corpus(mutations: dict[str, Generator], per_kind: int, salt: int) -> Iterator[Case]:
    for k, (kind, make) in enumerate(mutations.items()):
        for i in range(per_kind):
            spec = make(np.random.default_rng([salt, k, i]))
            yield Case(kind, spec["arm"], i, json.dumps(spec).encode())


def trajectory_corpus(per_kind: int = 16) -> Iterator[Case]:
    """Every trajectory mutation ``per_kind`` times (seeded)."""
    return _corpus(TRAJECTORY_MUTATIONS, per_kind, 11)


def tracker_corpus(per_kind: int = 16) -> Iterator[Case]:
    """Every tracker-call mutation ``per_kind`` times (seeded)."""
    return _corpus(TRACKER_MUTATIONS, per_kind, 13)

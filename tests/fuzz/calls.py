"""Run the specs of :mod:`fuzz.call_mutate` and the packed results of :mod:`fuzz.result_mutate`.

Each check returns ``(outcome, detail)`` as :mod:`fuzz.checks` does, with two more failure
outcomes: ``accepted`` (a call that must be refused returned normally: a silent success)
and ``nan`` (a command, result or loaded file holding a non-finite number where it must
not, or an inconsistent loaded result).
"""

from __future__ import annotations

import functools
import json
import math
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

import aik_pin
from aik_pin.errors import AikPinError

from .result_mutate import unpack

Outcome = tuple[str, str]

Q0 = {
    "three_link": [math.pi, -math.pi / 2, -math.pi / 2],
    "ur5": [0.0, -1.2, 1.6, -1.9, -1.57, 0.0],
    "panda": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
}
CONTROLLERS = {
    "tik": aik_pin.TIK,
    "sosmik": aik_pin.SOSMIK,
    "csosm-aik": aik_pin.CSOSMAIK,
    "clik": aik_pin.CLIK,
}
LIMIT_TOLERANCE = 1e-9  # [rad]: a reference this far past a bound counts as a crossing


class Refused(Exception):
    """An ``AikPinError`` that a spec's operation raised (carried to the outcome)."""


class Failure(Exception):
    """A failure outcome found while running a spec."""

    def __init__(self, outcome: str, detail: str):
        super().__init__(detail)
        self.outcome = outcome


@functools.cache
def arm(name: str) -> aik_pin.Arm:
    return aik_pin.robots.three_link() if name == "three_link" else aik_pin.robots.example(name)


def _circle(name: str) -> aik_pin.trajectories.Trajectory:
    """A 2 cm circle through the arm's start pose."""
    t = aik_pin.trajectories
    x0 = arm(name).task_pose(np.array(Q0[name]))
    if name == "three_link":
        circle = t.Circle((float(x0[0]) - 0.02, float(x0[1])), 0.02, 2.0)
        return t.Stacked((circle, t.Sinusoid(offset=float(x0[2]))))
    return t.Circle(tuple((x0 - [0.02, 0.0, 0.0]).tolist()), 0.02, 2.0, (1, 0, 0), (0, 1, 0))


class UserTrajectory:
    """A trajectory of the user's own that misbehaves as its spec says."""

    def __init__(self, base: Any, spec: dict[str, Any]):
        self.base, self.spec = base, spec
        if spec.get("user") == "dim" and spec["dim"] == "missing":
            self.__class__ = _NoDim

    @property
    def dim(self) -> Any:
        return self.spec["dim"] if self.spec.get("user") == "dim" else self.base.dim

    def sample(self, t: np.ndarray) -> Any:
        spec, kind = self.spec, self.spec.get("user")
        out = [np.array(a) for a in self.base.sample(t)]
        if kind == "none":
            return None
        if kind == "count":
            return tuple(out[: spec["count"]]) if spec["count"] < 3 else (*out, out[0])
        if kind == "huge":
            out[0] = out[0] * spec["scale"]
        which = spec.get("which", 0)
        if kind == "shape":
            a = out[which]
            out[which] = {
                "extra_column": np.hstack([a, a[:, :1]]),
                "flat": a.reshape(-1),
                "one_row": a[:1],
                "transposed": a.T,
                "scalar": np.float64(1.0),
                "3d": a[None],
            }[spec["how"]]
        if kind == "value":
            out[which][min(spec["row"], len(t) - 1), 0] = spec["value"]
        if kind == "type":
            a = out[which]
            out[which] = {
                "text": a.astype(str),
                "complex": a + 1j,
                "object": a.astype(object),
                "dict": {"x": a},
            }[spec["kind"]]
        return tuple(out)


class _NoDim:
    """A user trajectory without a ``dim``."""

    def __init__(self, base: Any, spec: dict[str, Any]):
        self.base, self.spec = base, spec

    sample = UserTrajectory.sample


def _builtin(name: str, spec: dict[str, Any]) -> Any:
    """A built-in trajectory with one argument replaced by ``spec['value']``."""
    t, base = aik_pin.trajectories, _circle(name)
    value = spec["value"]
    three = arm(name).task.dim == 3 and name != "three_link"
    if spec["builtin"] == "Circle":
        args: dict[str, Any] = {"center": (0.3, 0.1, 0.4), "radius": 0.02, "period": 2.0}
        if three:
            args.update(u=(1.0, 0.0, 0.0), v=(0.0, 1.0, 0.0))
        args[spec["field"]] = value
        return t.Circle(**args)
    if spec["builtin"] == "Sinusoid":
        return t.Sinusoid(**{spec["field"]: value})
    if spec["builtin"] == "PoseTrajectory":
        return t.PoseTrajectory(**{"position": base, spec["field"]: value})
    return t.Stacked(value)


def _trajectory(spec: dict[str, Any]) -> Any:
    traj = spec["trajectory"]
    if "builtin" in traj:
        return _builtin(spec["arm"], traj)
    if "user" in traj:
        return UserTrajectory(_circle(spec["arm"]), traj)
    return _circle(spec["arm"])


def _vector(value: Any, reference: np.ndarray) -> Any:
    """A ``q``/``qdot`` argument from its spec: ``nominal``/``zero`` or a mutation of them."""
    if isinstance(value, str):
        return reference.copy()
    if "poke" in value:
        out = reference.copy()
        out[value["at"] % out.size] = value["poke"]
        return out
    if "offset" in value:
        return reference + value["offset"]
    if "shape" in value:
        return {
            "short": reference[:-1],
            "long": np.append(reference, 0.0),
            "2d": reference[None],
            "scalar": np.float64(reference[0]),
            "empty": np.zeros(0),
        }[value["shape"]]
    literal = value["literal"]
    return reference + 1j if literal == "complex" else literal


def _check_command(cmd: aik_pin.Command, limits: Any) -> None:
    for field in ("qddot", "qdot_ref", "q_ref", "x_d", "x", "error"):
        if not np.all(np.isfinite(getattr(cmd, field))):
            raise Failure("nan", f"non-finite {field} in a command")
    if not (math.isfinite(cmd.damping_factor) and math.isfinite(cmd.horizon)):
        raise Failure("nan", "non-finite damping or horizon in a command")
    if limits is not None:
        q = np.asarray(cmd.q_ref)
        lo, hi = np.asarray(limits.lower), np.asarray(limits.upper)
        if q.size == lo.size and (
            np.any(q < lo - LIMIT_TOLERANCE) or np.any(q > hi + LIMIT_TOLERANCE)
        ):
            raise Failure("limits", f"q_ref {q.tolist()} crosses the joint limits")


def _run_op(tracker: aik_pin.Tracker, op: dict[str, Any], name: str, limits: Any) -> None:
    a = arm(name)
    q_ref, v_ref = np.array(Q0[name]), np.zeros(a.nv)
    kind = op["op"]
    if kind == "reset":
        states = op.get("states")
        if states is not None and "first" in states:
            first = (tracker.controller.state_names or ("first",))[0]
            states = {first: states["first"]}
        if states is not None:
            states = {k: np.array(v, dtype=float) for k, v in states.items()}
        qdot = _vector(op["qdot"], v_ref) if "qdot" in op else None
        tracker.reset(_vector(op["q"], q_ref), qdot, op["t"], states=states)
        return
    q, qdot = _vector(op["q"], q_ref), _vector(op["qdot"], v_ref)
    if kind == "step":
        cmd = tracker.step(op["t"], q, qdot)
        jumped = isinstance(op["q"], dict) and "offset" in op["q"]
        _check_command(cmd, None if jumped else limits)
        return
    how, z = op["how"], tracker.z.copy()
    t = {"t_text": "soon", "t_nan": math.nan}.get(how, op["t"])
    if how == "z_shape":
        z = np.append(z, 0.0)
    if how == "z_nan":
        z = np.append(z[:-1], math.nan) if z.size else np.array([math.nan])
    if how == "q_nan":
        q = q.copy()
        q[0] = math.nan
    cmd_rates = tracker.rates(t, q, qdot, z)
    if not all(np.all(np.isfinite(r)) for r in cmd_rates):
        raise Failure("nan", "non-finite rates")


def _guarded(run: Any) -> Outcome:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            note = run()
    except Failure as exc:
        return exc.outcome, str(exc)[:200]
    except AikPinError as exc:
        return f"aikpin:{type(exc).__name__}", str(exc)[:200]
    except Exception as exc:  # noqa: BLE001 - the point is to catch everything else
        return f"error:{type(exc).__name__}", str(exc)[:200]
    return note


def _attempt(bad: bool, call: Any, what: str) -> str:
    """Run ``call``; an ``AikPinError`` is a refusal (its class name is returned)."""
    try:
        call()
    except AikPinError as exc:
        return f"aikpin:{type(exc).__name__}"
    if bad:
        raise Failure("accepted", f"{what} should have been refused")
    return "ok"


def check_tracker(payload: bytes, frame: str = "") -> Outcome:
    """Build a ``Tracker`` and run the spec's operations on it."""
    spec = json.loads(payload)
    name = spec["arm"]

    def run() -> Outcome:
        a, traj = arm(name), _trajectory(spec)
        ctrl = CONTROLLERS[spec["law"]].matched(20.0)
        kwargs: dict[str, Any] = {"period": spec["period"], "joint_limits": spec["limits"] or None}
        target: Any = a
        ctor = spec.get("ctor")
        if ctor is not None:
            value = ctor["value"]
            if ctor["what"] in ("period", "q_rest"):
                kwargs[ctor["what"]] = value
            elif ctor["what"] == "limits":
                kwargs["joint_limits"] = value
            elif ctor["what"] == "controller":
                ctrl = value
            elif ctor["what"] == "trajectory":
                traj = value
            else:
                target = value
        made: list[aik_pin.Tracker] = []
        first = _attempt(
            bool(spec.get("bad")),
            lambda: made.append(aik_pin.Tracker(target, traj, ctrl, **kwargs)),
            "the Tracker's arguments",
        )
        if not made:
            return first, ""
        tracker = made[0]
        limits = tracker.joint_limits
        outcomes = [first]
        for op in spec.get("ops", []):
            outcomes.append(
                _attempt(
                    bool(op.get("bad")),
                    lambda op=op: _run_op(tracker, op, name, limits),
                    f"{op['op']} {op}",
                )
            )
        refused = [o for o in outcomes if o != "ok"]
        return (refused[0] if refused else "ok"), ""

    return _guarded(run)


def check_trajectory(payload: bytes, frame: str = "") -> Outcome:
    """Run a short ``track()`` and a few ``Tracker`` ticks along the spec's trajectory."""
    spec = json.loads(payload)
    name, traj_spec = spec["arm"], spec["trajectory"]
    must_refuse = bool(spec.get("bad"))

    def run() -> Outcome:
        a, q0 = arm(name), np.array(Q0[name])
        if "builtin" in traj_spec:
            value = traj_spec["value"]
            invalid = (
                value is None
                or isinstance(value, str)
                or (isinstance(value, float) and not math.isfinite(value))
            )
            made: list[Any] = []
            first = _attempt(invalid, lambda: made.append(_trajectory(spec)), "the trajectory")
            if not made:
                return first, ""
            traj = made[0]
            must = False
        else:
            traj, must = _trajectory(spec), must_refuse
        ctrl = CONTROLLERS[spec["law"]].matched(20.0)
        results: list[aik_pin.TrackingResult] = []
        outcome = _attempt(
            must,
            lambda: results.append(
                aik_pin.track(
                    a,
                    traj,
                    ctrl,
                    q0=q0,
                    duration=0.02,
                    dt=0.005,
                    joint_limits=spec["limits"] or None,
                )
            ),
            "track() along the trajectory",
        )
        if results:
            result = results[0]
            note = _finite(result)
            if note:
                raise Failure("nan", note)
            if "huge" == traj_spec.get("user") and result.success and not result.unreachable.any():
                raise Failure("accepted", "an absurd target reported as a reachable success")
        tick = _attempt(
            must, lambda: _ticks(a, traj, q0, spec), "Tracker ticks along the trajectory"
        )
        return (outcome if outcome != "ok" else tick), ""

    return _guarded(run)


def _ticks(a: aik_pin.Arm, traj: Any, q0: np.ndarray, spec: dict[str, Any]) -> None:
    ctrl = CONTROLLERS[spec["law"]].matched(20.0)
    tracker = aik_pin.Tracker(a, traj, ctrl, period=spec["period"] or 0.005)
    tracker.reset(q0)
    for k in range(3):
        _check_command(tracker.step(0.005 * k, q0, np.zeros(a.nv)), None)


def _finite(result: aik_pin.TrackingResult) -> str:
    for field in (
        "t",
        "q",
        "qdot",
        "qddot",
        "x",
        "x_d",
        "xdot",
        "xdot_d",
        "error",
        "damping_factor",
    ):
        if not np.all(np.isfinite(getattr(result, field))):
            return f"non-finite {field} in the result"
    return ""


# --------------------------------------------------------------------------- result files
def consistent(result: aik_pin.TrackingResult) -> str:
    """What is wrong with a loaded result, or ``""``: types, shapes and finiteness."""
    if type(result.success) is not bool or not isinstance(result.message, str):
        return "success is not a bool or message not a string"
    if not (isinstance(result.dt, float) and math.isfinite(result.dt) and result.dt > 0):
        return f"dt = {result.dt!r}"
    n, m = result.t.shape[0] if result.t.ndim == 1 else -1, len(result.axes)
    if n < 0 or len(result.units) != m:
        return "t is not one-dimensional, or axes and units differ in length"
    shapes = {"x": (n, m), "x_d": (n, m), "xdot": (n, m), "xdot_d": (n, m), "error": (n, m)}
    shapes.update(damping_factor=(n,), unreachable=(n,))
    for field, shape in shapes.items():
        if getattr(result, field).shape != shape:
            return f"{field} has shape {getattr(result, field).shape}, expected {shape}"
    nv = result.qdot.shape[1] if result.qdot.ndim == 2 else -1
    if result.q.ndim != 2 or result.q.shape[0] != n or result.qdot.shape != (n, nv):
        return "q or qdot has the wrong shape"
    if result.qddot.shape != (n, nv):
        return "qddot has the wrong shape"
    for field in (
        "t",
        "q",
        "qdot",
        "qddot",
        "x",
        "x_d",
        "xdot",
        "xdot_d",
        "error",
        "damping_factor",
    ):
        arr = getattr(result, field)
        if arr.dtype.kind != "f" or not np.all(np.isfinite(arr)):
            return f"{field} is not finite floats"
    if result.unreachable.dtype != bool:
        return "unreachable is not boolean"
    for key, arr in result.states.items():
        if arr.shape != (n, m) or not np.all(np.isfinite(arr)):
            return f"state {key} has shape {arr.shape} or is not finite"
    if result.within_limits is not None and type(result.limit_report["within"]) is not bool:
        return "limits.within is not a bool"
    return ""


def check_result(payload: bytes, frame: str = "") -> Outcome:
    """Write the packed files, load them, check the result; if it loads, prepare its scene."""
    json_bytes, npz_bytes = unpack(payload)

    def run() -> Outcome:
        with tempfile.TemporaryDirectory(prefix="aik_pin_result_") as folder:
            stem = Path(folder) / "case"
            Path(f"{stem}.json").write_bytes(json_bytes)
            Path(f"{stem}.npz").write_bytes(npz_bytes)
            result = aik_pin.TrackingResult.load(stem)
            note = consistent(result)
            if note:
                raise Failure("accepted", f"loaded an inconsistent result: {note}")
            _view(result)
        return "ok", ""

    return _guarded(run)


def _view(result: aik_pin.TrackingResult) -> None:
    """What ``aik-pin view`` computes from a result before it talks to meshcat: the arm
    rebuilt from the result's names, the scene entries, paths, frame indices and the
    uncertainty's onset."""
    from aik_pin.viewer import playback, scene

    arms = playback._arms([result], None)
    for entry in scene.make_entries([result], arms):
        scene.paths(entry)
        scene.frame_indices(result, np.linspace(0.0, float(result.t[-1]), 7))
        scene.onset_time(result)

"""Build uncertainty descriptions from ``[[uncertainty]]`` tables (a public contract)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import InvalidExperiment, InvalidInput, UnknownName
from .base import Uncertainty
from .jacobian import JacobianOffset
from .model_edits import JointOffsets, LinkLengths, LinkScale, RandomPlacements
from .signals import Delay, MeasurementNoise, Quantization, ServoLag
from .time_varying import SinusoidLinks

#: kind -> (class, keys of that kind and their accepted types)
KINDS: dict[str, tuple[type[Uncertainty], dict[str, tuple[type, ...]]]] = {
    "link-lengths": (LinkLengths, {"lengths": (list, float, int)}),
    "link-scale": (LinkScale, {"factor": (list, float, int)}),
    "joint-offsets": (JointOffsets, {"offsets": (list,)}),
    "random": (
        RandomPlacements,
        {"std_translation": (float, int), "std_rotation": (float, int), "seed": (int,)},
    ),
    "sinusoid": (
        SinusoidLinks,
        {
            "base": (list, float, int),
            "amplitude": (list, float, int),
            "frequency": (float, int),
            "phase": (float, int),
        },
    ),
    "jacobian-offset": (
        JacobianOffset,
        {"builtin": (str,), "expr": (str,), "scale": (float, int)},
    ),
    "measurement-noise": (
        MeasurementNoise,
        {"std": (list, float, int), "on": (str,), "seed": (int,)},
    ),
    "quantization": (Quantization, {"resolution": (list, float, int)}),
    "delay": (Delay, {"measure_ticks": (int,), "command_ticks": (int,)}),
    "servo-lag": (ServoLag, {"bandwidth": (float, int), "order": (int,), "damping": (float, int)}),
}
_COMMON = {"kind": (str,), "target": (str,), "at": (float, int)}


def from_table(table: Mapping[str, Any], where: str = "[[uncertainty]]") -> Uncertainty:
    """One ``[[uncertainty]]`` table (or a result's uncertainty record) -> a description.

    Raises:
        InvalidExperiment: Unknown kind or key, a wrong type, or an invalid value; the
            message names the table.
    """
    if not isinstance(table, Mapping):
        raise InvalidExperiment(f"{where} must be a table, got {type(table).__name__}")
    kind = table.get("kind")
    if not isinstance(kind, str) or kind not in KINDS:
        raise InvalidExperiment(
            f"{where}: unknown or missing kind {kind!r}; expected one of: {', '.join(KINDS)}"
        )
    cls, keys = KINDS[kind]
    allowed = {**_COMMON, **keys}
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key not in allowed:
            raise InvalidExperiment(
                f"{where}: unknown key {key!r} for kind {kind!r}; "
                f"expected keys: {', '.join(sorted(allowed))}"
            )
        types = allowed[key]
        if isinstance(value, bool) or not isinstance(value, types):
            names = " or ".join(t.__name__ for t in types)
            raise InvalidExperiment(f"{where}: key {key!r} must be {names}, got {value!r}")
        if key != "kind":
            kwargs[key] = value
    try:
        return cls(**kwargs)
    except (InvalidInput, UnknownName) as exc:
        raise InvalidExperiment(f"{where}: {exc}") from None

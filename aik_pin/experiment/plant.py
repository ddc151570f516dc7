"""The ``[plant]`` table of experiment files: what the IK drives.

```toml
[plant]
engine = "mujoco"                    # "kinematic" (default: the double integrator) | "mujoco"
joint_controller = "computed-torque" # | "pd-feedforward"
timestep = 2.5e-4                    # MuJoCo's step [s]; the IK runs at [simulation] dt
joint_bandwidth = 100.0              # joint servo bandwidth [rad/s]
payload = 0.5                        # end-effector payload [kg]      (plant only)
mass_scale = 1.0                     # factor on link masses          (plant only)
joint_damping = 0.0                  # joint damping [N m s/rad], one or one per joint
friction = 0.0                       # Coulomb joint friction [N m], one or one per joint
```

The keys after ``engine`` apply to ``engine = "mujoco"`` only (see
:class:`aik_pin.plants.MuJoCoPlant`); ``damping`` is the older name of ``joint_damping``,
still read. A file asking for MuJoCo without the ``[mujoco]``
extra is refused when it is loaded, with the install command.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from ..errors import InvalidExperiment
from ..plants import JOINT_CONTROLLERS, MuJoCoPlant
from ..plants.mujoco_urdf import import_mujoco
from .schema import as_number, as_numbers, as_string, as_table, check_keys

ENGINES = ("kinematic", "mujoco")
MUJOCO_KEYS = (
    "joint_controller",
    "timestep",
    "joint_bandwidth",
    "payload",
    "mass_scale",
    "joint_damping",
    "damping",
    "friction",
)
PLANT_KEYS = ("engine", *MUJOCO_KEYS)


@dataclass(frozen=True)
class PlantSpec:
    """The ``[plant]`` table: the engine and the keyword arguments of its plant."""

    engine: str = "kinematic"
    options: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))


def parse_plant(table: Any) -> PlantSpec:
    """Check the ``[plant]`` table.

    Raises:
        InvalidExperiment: Unknown key or engine, a wrong type or value.
        MissingExtra: ``engine = "mujoco"`` without the ``mujoco`` package.
    """
    where = "[plant]"
    table = as_table(table, where)
    check_keys(table, PLANT_KEYS, where)
    engine = as_string(table.get("engine", "kinematic"), "engine", where)
    if engine not in ENGINES:
        raise InvalidExperiment(
            f"{where}: unknown engine {engine!r}; expected one of: {', '.join(ENGINES)}"
        )
    options = {k: v for k, v in table.items() if k != "engine"}
    if engine == "kinematic":
        if options:
            raise InvalidExperiment(
                f'{where}: the keys {", ".join(options)} apply to engine = "mujoco" only'
            )
        return PlantSpec()
    import_mujoco()
    kwargs: dict[str, Any] = {}
    if "joint_controller" in options:
        law = as_string(options["joint_controller"], "joint_controller", where)
        if law not in JOINT_CONTROLLERS:
            raise InvalidExperiment(
                f"{where}: unknown joint_controller {law!r}; expected one of: "
                + ", ".join(JOINT_CONTROLLERS)
            )
        kwargs["joint_controller"] = law
    for key in ("timestep", "joint_bandwidth", "mass_scale"):
        if key in options:
            kwargs[key] = as_number(options[key], key, where, positive=True)
    if "joint_damping" in options and "damping" in options:
        raise InvalidExperiment(
            f"{where}: give joint_damping once (damping is its older name), not both"
        )
    for key in ("payload", "joint_damping", "damping", "friction"):
        if key not in options:
            continue
        value = options[key]
        numbers = as_numbers(value, key, where) if isinstance(value, list) else None
        name = "joint_damping" if key == "damping" else key
        kwargs[name] = numbers if numbers is not None else as_number(value, key, where)
        if min(numbers or (kwargs[name],)) < 0.0:
            raise InvalidExperiment(f"{where}: expected {key} >= 0, got {value!r}")
    if isinstance(kwargs.get("payload"), tuple):
        raise InvalidExperiment(f"{where}: expected payload to be one number [kg]")
    build_plant(PlantSpec(engine, MappingProxyType(kwargs)))  # checks the values
    return PlantSpec(engine, MappingProxyType(kwargs))


def build_plant(spec: PlantSpec) -> MuJoCoPlant | None:
    """A fresh plant for one run, or ``None`` for the kinematic double integrator."""
    if spec.engine == "kinematic":
        return None
    try:
        return MuJoCoPlant(**dict(spec.options))
    except InvalidExperiment:
        raise
    except ValueError as exc:
        raise InvalidExperiment(f"[plant]: {exc}") from None

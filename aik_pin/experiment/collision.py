"""The ``[collision]`` and ``[[obstacle]]`` tables of multi-task experiment files.

```toml
[collision]          # keep the arm's links and the obstacles apart
margin = 0.02        # [m] the smallest distance allowed
influence = 0.10     # [m] pairs farther than this give no row
self = true          # the arm's own links
obstacles = true     # the [[obstacle]] tables
# srdf = "my_arm.srdf"   disable_collisions pairs (example-robot-data's own by default)
# damper_speed = 0.5     [m/s] CLIK's velocity damper; deceleration = 2.0 [m/s^2] the others'

[[obstacle]]
shape = "box"        # sphere | box | capsule | cylinder | mesh
size = [0.1, 0.4, 0.3]   # [m]; radius for a sphere, [radius, length] for a capsule/cylinder
position = [0.45, 0.0, 0.35]
# orientation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]; mesh = "part.stl" (size: its scale)
# [obstacle.line] start = [...], end = [...], duration = 2.0   a moving obstacle [m, s]
```

Without ``[collision]`` the obstacles are only reported on (every run's collision report
lists the closest pairs); with it a :class:`~aik_pin.limits.CollisionLimit` keeps them
apart. Both tables apply to files with ``[[task]]`` tables (``aik_pin.track_tasks``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..collision.obstacle import Line, Obstacle
from ..errors import AikPinError, InvalidExperiment
from ..limits.collision import DAMPER_SPEED, DECELERATION, INFLUENCE, MARGIN, CollisionLimit
from ..model.arm import Arm
from .schema import as_number, as_numbers, as_string, as_table, check_keys

COLLISION_KEYS = (
    "margin",
    "influence",
    "self",
    "obstacles",
    "srdf",
    "damper_speed",
    "deceleration",
)
OBSTACLE_KEYS = ("shape", "size", "position", "orientation", "mesh", "name", "line")
LINE_KEYS = ("start", "end", "duration")


@dataclass(frozen=True)
class CollisionSpec:
    """The checked ``[collision]`` table (``None`` fields: the defaults)."""

    margin: float = MARGIN
    influence: float = INFLUENCE
    self_collision: bool = True
    obstacles: bool = True
    srdf: str | None = None
    damper_speed: float = DAMPER_SPEED
    deceleration: float = DECELERATION


def _flag(table: Mapping[str, Any], key: str, where: str) -> bool:
    value = table.get(key, True)
    if not isinstance(value, bool):
        raise InvalidExperiment(f"{where}: expected {key} = true or false, got {value!r}")
    return value


def parse_collision(value: Any, base: Path, shown: str) -> CollisionSpec:
    """The ``[collision]`` table checked (``base``: the folder of a relative SRDF)."""
    where = f"{shown}: [collision]"
    table = as_table(value, "[collision]")
    check_keys(table, COLLISION_KEYS, "[collision]")
    margin = as_number(table.get("margin", MARGIN), "margin", where)
    influence = as_number(table.get("influence", INFLUENCE), "influence", where, positive=True)
    if margin < 0.0 or influence <= margin:
        raise InvalidExperiment(
            f"{where}: expected 0 <= margin < influence [m], got margin = {margin:g}, "
            f"influence = {influence:g}"
        )
    srdf = None
    if "srdf" in table:
        srdf = str(base / as_string(table["srdf"], "srdf", where))
        if not Path(srdf).is_file():
            raise InvalidExperiment(f"{where}: srdf file {srdf!r} not found")
    return CollisionSpec(
        margin=margin,
        influence=influence,
        self_collision=_flag(table, "self", where),
        obstacles=_flag(table, "obstacles", where),
        srdf=srdf,
        damper_speed=as_number(
            table.get("damper_speed", DAMPER_SPEED), "damper_speed", where, positive=True
        ),
        deceleration=as_number(
            table.get("deceleration", DECELERATION), "deceleration", where, positive=True
        ),
    )


def parse_obstacles(tables: Any, base: Path, shown: str) -> tuple[Obstacle, ...]:
    """The ``[[obstacle]]`` tables as obstacles (a relative mesh path is read from ``base``)."""
    if not isinstance(tables, list):
        raise InvalidExperiment(f"{shown}: expected [[obstacle]] tables, got a single value")
    out = []
    for i, value in enumerate(tables, start=1):
        where = f"[[obstacle]] #{i}"
        table = as_table(value, where)
        check_keys(table, OBSTACLE_KEYS, where)
        for key in ("shape", "size"):
            if key not in table:
                raise InvalidExperiment(f"{shown}: {where}: missing key {key!r}")
        shape = as_string(table["shape"], "shape", where)
        size = table["size"]
        size = as_numbers(size, "size", where) if isinstance(size, list) else size
        position = as_numbers(table.get("position", [0.0, 0.0, 0.0]), "position", where, 3)
        trajectory = None
        if "line" in table:
            line = as_table(table["line"], f"{where} line")
            check_keys(line, LINE_KEYS, f"{where} line")
            try:
                trajectory = Line(
                    as_numbers(line.get("start", list(position)), "line start", where, 3),
                    as_numbers(line.get("end"), "line end", where, 3),
                    as_number(line.get("duration"), "line duration", where, positive=True),
                )
            except AikPinError as exc:
                raise InvalidExperiment(f"{shown}: {where}: {exc}") from None
        mesh = None
        if "mesh" in table:
            mesh = base / as_string(table["mesh"], "mesh", where)
        name = as_string(table.get("name", f"obstacle{i}"), "name", where)
        try:
            out.append(
                Obstacle(
                    shape,
                    size,
                    position,
                    table.get("orientation"),
                    trajectory,
                    mesh=mesh,
                    name=name,
                )
            )
        except AikPinError as exc:
            raise InvalidExperiment(f"{shown}: {where}: {exc}") from None
    return tuple(out)


def build_collision(
    spec: CollisionSpec | None, obstacles: tuple[Obstacle, ...], arm: Arm
) -> tuple[list[CollisionLimit], list[Obstacle]]:
    """The run's collision limits (none without ``[collision]``, or with nothing to keep
    apart) and the obstacles only reported on."""
    if spec is None or not (spec.self_collision or (spec.obstacles and obstacles)):
        return [], list(obstacles)
    limit = CollisionLimit(
        arm,
        spec.margin,
        spec.influence,
        damper_speed=spec.damper_speed,
        deceleration=spec.deceleration,
        obstacles=obstacles if spec.obstacles else (),
        self_collision=spec.self_collision,
        srdf=spec.srdf,
    )
    return [limit], [] if spec.obstacles else list(obstacles)

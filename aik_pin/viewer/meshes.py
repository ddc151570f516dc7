"""The visual meshes a URDF names that cannot be found, for the viewer's warning.

:func:`aik_pin.model.robots.load_arm` keeps an arm whose meshes are missing (it still
tracks; it only has no visual model). The viewer then draws it without them and says
which files it looked for (:func:`warn_missing`).
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

from ..model.arm import Arm


def mesh_files(urdf: str) -> list[str]:
    """The ``filename`` of every ``<visual>`` mesh of a URDF text, in file order, once."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError:
        return []
    names = [m.get("filename", "") for m in root.iter("mesh") if m.get("filename")]
    visual = {m.get("filename", "") for v in root.iter("visual") for m in v.iter("mesh")}
    return list(dict.fromkeys(n for n in names if n in visual))


def missing_meshes(arm: Arm) -> list[str]:
    """Visual mesh files of ``arm``'s URDF that the viewer cannot draw.

    When the arm has no visual model although its URDF names meshes, those that do not
    resolve to a file (relative to the URDF's folder, or absolute) are missing; a
    ``package://`` path is listed as it is written (its package folders were not found).
    """
    if arm.visual_model is not None or not arm.urdf:
        return []
    base = Path(arm.source).parent if arm.source and Path(arm.source).suffix else Path.cwd()
    missing = []
    for name in mesh_files(arm.urdf):
        path = name.removeprefix("file://")
        if name.startswith("package://") or not (base / path).is_file():
            missing.append(name)
    return missing


def warn_missing(arm: Arm) -> None:
    """Warn (``UserWarning``) about each visual mesh of ``arm`` that cannot be drawn."""
    missing = missing_meshes(arm)
    if missing:
        shown = ", ".join(missing[:5]) + (
            f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        )
        warnings.warn(
            f"arm {arm.name!r}: mesh file(s) not found: {shown}; the viewer draws the arm "
            "without its visual meshes",
            UserWarning,
            stacklevel=3,
        )

"""Which pairs of the arm's collision objects can collide with each other.

From every pair of the arm's objects, :func:`self_pairs` leaves out

- objects on one rigid body (the same joint once the fingers are locked) and on adjacent
  bodies (one joint the parent of the other): they touch by construction;
- pairs that touch at the neutral configuration (distance <= :data:`TOUCH` there);
- the SRDF's ``<disable_collisions link1= link2=>`` pairs: a user's file, or for
  example-robot-data's arms the SRDF that ships with them (:func:`default_srdf`).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from .. import files
from ..errors import InvalidInput

#: Two objects at most this far apart at the neutral configuration [m] touch.
TOUCH = 1e-4


def default_srdf(source: str) -> Path | None:
    """The SRDF of an example-robot-data arm (``source`` ``example-robot-data:NAME``), or
    ``None`` for other arms or when it has none."""
    prefix = "example-robot-data:"
    if not source.startswith(prefix):
        return None
    import example_robot_data as erd

    loader = erd.robots_loader.ROBOTS.get(source[len(prefix) :])
    if loader is None or not loader.srdf_filename:
        return None
    # the loader's own paths, without building its robot as its constructor does
    urdf = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    root = loader.model_path or erd.getModelPath(urdf)
    path = os.path.join(root, loader.path, loader.srdf_subpath, loader.srdf_filename)
    return Path(path) if path and Path(path).is_file() else None


def disabled_pairs(srdf: str | os.PathLike[str]) -> set[frozenset[str]]:
    """The link pairs of an SRDF's ``disable_collisions`` elements.

    Raises:
        InvalidInput: The file is missing, not XML, or an element lacks a link name.
    """
    text = files.read_text(srdf, "SRDF")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InvalidInput(f"SRDF {str(srdf)!r} is not XML: {exc}") from None
    found: set[frozenset[str]] = set()
    for element in root.iter("disable_collisions"):
        a, b = element.get("link1"), element.get("link2")
        if not a or not b:
            raise InvalidInput(
                f"SRDF {str(srdf)!r}: a disable_collisions element without link1 or link2"
            )
        found.add(frozenset((a, b)))
    return found

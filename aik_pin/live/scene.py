"""The arm's visual meshes in a viser scene, one copy per law, posed from ``q``.

Each geometry of the arm's visual model becomes one viser mesh, with the vertices that
Pinocchio (coal) already loaded from the URDF's mesh files (scale applied) or a trimesh
primitive for boxes, cylinders, spheres and capsules. A copy is posed by setting each
mesh's position and orientation from ``oMg`` (:func:`pinocchio.updateGeometryPlacements`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..model.arm import Arm


def triangles(geometry: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (n, 3) [m] and faces (f, 3) of one coal geometry, or ``None`` when it has
    no drawable shape."""
    import trimesh

    kind = type(geometry).__name__
    if kind.startswith("BVHModel") or kind == "Convex":
        vertices = np.asarray(geometry.vertices(), dtype=np.float32)
        count = int(geometry.num_tris)
        if count == 0 or vertices.size == 0:
            return None
        corners = [geometry.tri_indices(i) for i in range(count)]
        faces = np.array([(c[0], c[1], c[2]) for c in corners], dtype=np.uint32)
        return vertices, faces
    if kind == "Box":
        mesh = trimesh.creation.box(extents=2.0 * np.asarray(geometry.halfSide))
    elif kind == "Cylinder":
        mesh = trimesh.creation.cylinder(geometry.radius, 2.0 * geometry.halfLength)
    elif kind == "Sphere":
        mesh = trimesh.creation.icosphere(2, geometry.radius)
    elif kind == "Capsule":
        mesh = trimesh.creation.capsule(2.0 * geometry.halfLength, geometry.radius)
    else:
        return None
    return np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32)


def quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(w, x, y, z)`` of a rotation matrix."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    return np.array([q.w, q.x, q.y, q.z])


class ArmCopy:
    """One drawn copy of the arm under ``name`` in a viser scene.

    Args:
        scene: ``server.scene`` of a viser server.
        arm: The arm (its model and visual model).
        name: The scene path of this copy, e.g. ``"/arms/tik"``.
        color: RGB 0-255.
        opacity: 1 for the shown law, less for a ghost.
    """

    def __init__(
        self, scene: Any, arm: Arm, name: str, color: tuple[int, int, int], opacity: float
    ):
        self.model = arm.model
        self.data = arm.model.createData()
        visual = arm.visual_model if arm.visual_model is not None else pin.GeometryModel()
        self.visual = visual
        self.geometry_data = pin.GeometryData(visual)
        self.handles: list[tuple[int, Any]] = []
        for i, obj in enumerate(visual.geometryObjects):
            shape = triangles(obj.geometry)
            if shape is None:
                continue
            vertices, faces = shape
            handle = scene.add_mesh_simple(
                f"{name}/{i}",
                vertices,
                faces,
                color=color,
                opacity=None if opacity >= 1.0 else opacity,
                side="double",
            )
            self.handles.append((i, handle))

    @property
    def drawn(self) -> int:
        """How many meshes this copy draws."""
        return len(self.handles)

    def pose(self, q: np.ndarray) -> None:
        """Place every mesh at configuration ``q`` (nq,)."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.visual, self.geometry_data)
        placements = self.geometry_data.oMg
        for i, handle in self.handles:
            oMg = placements[i]
            handle.position = np.asarray(oMg.translation, dtype=float)
            handle.wxyz = quaternion_wxyz(oMg.rotation)

    def show(self, visible: bool) -> None:
        """Show or hide the whole copy."""
        for _, handle in self.handles:
            handle.visible = visible

"""Scene primitives of the viewer: colours, tubes along paths, text labels.

Paths (the desired circle, the traced end-effector path) are drawn as thin tubes with an
unlit material, so that they keep a visible width and one flat colour in any view; WebGL
draws ``Line`` objects one pixel wide whatever their ``linewidth``.
"""

from __future__ import annotations

from typing import Any

import meshcat.geometry as mg
import numpy as np

from ..style import LAW_COLOURS

#: Colour of each law [0xRRGGBB]; further results take :data:`PALETTE` in order.
LAW_COLORS = {law: int(hex_colour[1:], 16) for law, hex_colour in LAW_COLOURS.items()}
PALETTE = (0x1F77B4, 0xD62728, 0x2CA02C, 0x9467BD, 0xFF7F0E, 0x8C564B, 0xE377C2, 0x17BECF)
#: Colour of the desired path [0xRRGGBB].
DESIRED_COLOR = 0x222222


def assign_colors(laws: list[str]) -> list[int]:
    """One distinct colour per result: the law's own colour first, else the next free one."""
    used: list[int] = []
    for law in laws:
        color = LAW_COLORS.get(law)
        if color is None or color in used:
            color = next((c for c in PALETTE if c not in used), PALETTE[len(used) % len(PALETTE)])
        used.append(color)
    return used


def rgba(color: int, alpha: float = 1.0) -> np.ndarray:
    """``0xRRGGBB`` to an RGBA array in [0, 1]."""
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255, 255 * alpha]) / 255.0


def lighter(color: int, amount: float = 0.5) -> int:
    """``color`` mixed with white; ``amount`` is the share of white in [0, 1]."""
    channels = [(color >> s) & 255 for s in (16, 8, 0)]
    mixed = [round(c + (255 - c) * amount) for c in channels]
    return (mixed[0] << 16) | (mixed[1] << 8) | mixed[2]


def css(color: int) -> str:
    """``0xRRGGBB`` as a CSS colour ``#rrggbb``."""
    return f"#{color:06x}"


def tube(points: np.ndarray, radius: float, sides: int = 8) -> mg.TriangularMeshGeometry:
    """A closed-ring tube of ``radius`` [m] along a polyline, shape (N, 3), N >= 2.

    Ring frames are carried along by parallel transport, so the tube does not twist.
    """
    pts = np.asarray(points, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = pts[keep]
    if len(pts) < 2:
        pts = np.vstack([pts[:1], pts[:1] + [radius * 1e-3, 0.0, 0.0]])
    tangents = np.gradient(pts, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    ref = np.eye(3)[int(np.argmin(np.abs(tangents[0])))]
    normal = np.cross(tangents[0], ref)
    normal /= np.linalg.norm(normal)
    angles = 2.0 * np.pi * np.arange(sides) / sides
    rings = np.empty((len(pts), sides, 3))
    for i, (p, t) in enumerate(zip(pts, tangents, strict=True)):
        normal = normal - np.dot(normal, t) * t  # parallel transport of the ring frame
        normal /= np.linalg.norm(normal)
        binormal = np.cross(t, normal)
        rings[i] = p + radius * (
            np.outer(np.cos(angles), normal) + np.outer(np.sin(angles), binormal)
        )
    ring = np.arange(sides)
    faces = []
    for i in range(len(pts) - 1):
        a, b = i * sides + ring, i * sides + (ring + 1) % sides
        c, d = a + sides, b + sides
        faces.append(np.column_stack([a, b, d]))
        faces.append(np.column_stack([a, d, c]))
    return mg.TriangularMeshGeometry(rings.reshape(-1, 3), np.vstack(faces))


def flat(color: int, opacity: float = 1.0) -> mg.MeshBasicMaterial:
    """Unlit material of one colour."""
    return mg.MeshBasicMaterial(color=color, opacity=opacity)


class _TextTexture(mg.Texture):
    """Meshcat's ``_text`` texture: the viewer draws ``text`` on a 256 x 256 canvas."""

    def __init__(self, text: str, font_size: int = 48, font_face: str = "sans-serif"):
        super().__init__()
        self.text, self.font_size, self.font_face = text, font_size, font_face

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {
            "uuid": self.uuid,
            "type": "_text",
            "text": self.text,
            "font_size": self.font_size,
            "font_face": self.font_face,
        }


class _Plane(mg.Geometry):
    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
            "widthSegments": 1,
            "heightSegments": 1,
        }


def text_label(text: str, size: float) -> mg.Mesh:
    """A square plane of side ``size`` [m] facing +z with ``text`` written across it."""
    material = mg.MeshBasicMaterial(map=_TextTexture(text), transparent=True, depthWrite=False)
    return mg.Mesh(_Plane(size, size), material)


#: Colour of an obstacle [0xRRGGBB], and of one with an arm's link near contact.
OBSTACLE_COLOR = 0x8C8C8C
NEAR_COLOR = 0xE0301E

_Y_TO_Z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # x rotation +90 deg


def obstacle_parts(obs: Any) -> list[tuple[mg.Geometry, np.ndarray]]:
    """Meshcat geometries drawing an :class:`aik_pin.Obstacle`, each with its 4 x 4
    placement in the obstacle's frame (meshcat's cylinders run along y, the obstacle's
    along z; a capsule is a cylinder and two spheres)."""
    s = [float(x) for x in obs.size]
    along_z = np.eye(4)
    along_z[:3, :3] = _Y_TO_Z
    if obs.shape == "sphere":
        return [(mg.Sphere(s[0]), np.eye(4))]
    if obs.shape == "box":
        return [(mg.Box(s), np.eye(4))]
    if obs.shape == "cylinder":
        return [(mg.Cylinder(s[1], s[0]), along_z)]
    if obs.shape == "capsule":
        parts: list[tuple[mg.Geometry, np.ndarray]] = [(mg.Cylinder(s[1], s[0]), along_z)]
        for end in (-0.5, 0.5):
            cap = np.eye(4)
            cap[2, 3] = end * s[1]
            parts.append((mg.Sphere(s[0]), cap))
        return parts
    loaders = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}
    suffix = str(obs.mesh).lower()[-4:]
    scale = np.eye(4)
    scale[:3, :3] = np.diag(np.broadcast_to(np.asarray(s, dtype=float), (3,)))
    return [(loaders.get(suffix, mg.StlMeshGeometry).from_file(str(obs.mesh)), scale)]

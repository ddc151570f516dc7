"""Serial-chain URDFs built with yourdfpy's object model, and the files in ``urdf/``.

Each link carries a cylinder to the next joint, a sphere at its joint and its own colour.
``python -m aik_pin.model.urdfgen [--out DIR] [--check]`` regenerates (or checks) ``urdf/*.urdf``
(the checkout's; a wheel's copy can be checked, and regenerated only into ``--out DIR``).
"""

from __future__ import annotations

import argparse
import colorsys
import math
import numbers
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import yourdfpy
from lxml import etree
from numpy.typing import ArrayLike

from .. import resources
from ..errors import AikPinError, InvalidInput

Vec3 = tuple[float, float, float]
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
MOVING_TYPES = ("revolute", "continuous", "prismatic")
#: The shipped URDFs: the checkout's ``urdf/``, or the installed package's copy.
URDF_DIR = resources.urdf_dir()
_EFFORT, _VELOCITY = 100.0, 10.0  # [N m] or [N], [rad/s] or [m/s]
#: Position limit that means none: Pinocchio's own default (the largest double), which
#: :meth:`aik_pin.model.limits.JointLimits.from_model` reads as no bound.
NO_LIMIT = sys.float_info.max


def _floats(value: ArrayLike, n: int, what: str, positive: bool = False) -> list[float]:
    """Return ``value`` as ``n`` finite (and if asked, positive) floats, or raise InvalidInput."""
    kind = "positive finite" if positive else "finite"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(0, np.nan)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        raise InvalidInput(f"expected {what} as {n} {kind} numbers, got {value!r}")
    return [float(v) for v in arr]


def _vec3(value: ArrayLike, what: str) -> Vec3:
    """Return ``value`` as a tuple of three finite floats, or raise InvalidInput."""
    x, y, z = _floats(value, 3, what)
    return (x, y, z)


@dataclass(frozen=True)
class JointSpec:
    """One joint of a serial chain and the link it carries.

    Attributes:
        type: ``"revolute"``, ``"continuous"``, ``"prismatic"`` or ``"fixed"``.
        axis: Joint axis in the joint frame; normalised when written. Ignored if fixed.
        xyz: Joint origin translation in the parent link frame [m].
        rpy: Joint origin roll, pitch, yaw in the parent link frame [rad].
        lower: Lower limit [rad] or [m]; used by revolute and prismatic joints.
        upper: Upper limit [rad] or [m]; used by revolute and prismatic joints.
        name: Joint name, or ``None`` for the default (``jointK``, ``fixedI``).
        limited: ``False``: a revolute or prismatic joint without position or velocity
            limits (written as position limits of :data:`NO_LIMIT` and velocity 0, which
            URDF readers take as none), keeping one coordinate per joint where a continuous
            joint would take two (cos, sin).
    """

    type: str
    axis: Vec3
    xyz: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)
    lower: float = -math.pi
    upper: float = math.pi
    name: str | None = None
    limited: bool = True

    def __post_init__(self) -> None:
        if self.type not in JOINT_TYPES:
            raise InvalidInput(f"expected joint type in {JOINT_TYPES}, got {self.type!r}")
        for field_name in ("axis", "xyz", "rpy"):
            object.__setattr__(self, field_name, _vec3(getattr(self, field_name), field_name))
        if self.type != "fixed" and np.linalg.norm(self.axis) < 1e-9:
            raise InvalidInput(f"expected a non-zero axis for a {self.type} joint, got {self.axis}")
        for limit in (self.lower, self.upper):
            if not isinstance(limit, numbers.Real) or not math.isfinite(limit):
                raise InvalidInput(f"expected finite lower and upper limits, got {limit!r}")
        if self.type in ("revolute", "prismatic") and not self.lower < self.upper:
            raise InvalidInput(f"expected lower < upper, got {self.lower} >= {self.upper}")
        if self.name is not None and not (isinstance(self.name, str) and self.name):
            raise InvalidInput(f"expected name as a non-empty str or None, got {self.name!r}")


def _transform(xyz: ArrayLike, rpy: ArrayLike) -> np.ndarray:
    """Return the 4x4 pose of a URDF origin, ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float)), xyz
    out[np.abs(out) < 1e-15] = 0.0  # cos(pi/2) noise would make the files platform-dependent
    return out


def _segment_visual(
    end: np.ndarray, radius: float, material: yourdfpy.Material
) -> yourdfpy.Visual | None:
    """Return a cylinder from the link origin to ``end`` [m], or ``None`` if zero length."""
    length = float(np.linalg.norm(end))
    if length < 1e-9:
        return None
    dx, dy, dz = end / length
    # Ry(pitch) Rx(roll) maps z onto (cos(roll) sin(pitch), -sin(roll), cos(roll) cos(pitch)).
    rpy = (math.atan2(-dy, math.hypot(dx, dz)), math.atan2(dx, dz), 0.0)
    geometry = yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=radius, length=length))
    return yourdfpy.Visual(origin=_transform(end / 2, rpy), geometry=geometry, material=material)


def _link(name: str, index: int, end: Vec3, radius: float, moving: bool) -> yourdfpy.Link:
    """Return a link with its segment cylinder, joint sphere (or base box) and inertial."""
    rgb = colorsys.hsv_to_rgb((index * 0.618034) % 1.0, 0.65, 0.9)
    rgba = np.round([*rgb, 1.0], 3)
    material = yourdfpy.Material(name=f"{name}_color", color=yourdfpy.Color(rgba=rgba))
    box = yourdfpy.Box(size=np.full(3, 4.0 * radius))
    shape = (
        yourdfpy.Geometry(sphere=yourdfpy.Sphere(1.5 * radius)) if index else yourdfpy.Geometry(box)
    )
    segment = _segment_visual(np.asarray(end), radius, material)
    visuals = [yourdfpy.Visual(origin=np.eye(4), geometry=shape, material=material)]
    inertial = yourdfpy.Inertial(origin=np.eye(4), mass=1.0, inertia=np.eye(3) * 1e-3)
    return yourdfpy.Link(
        name, inertial if moving else None, visuals + ([segment] if segment else [])
    )


def _joint(spec: JointSpec, name: str, parent: str, child: str) -> yourdfpy.Joint:
    """Return the yourdfpy joint of ``spec``; continuous joints get no position limits."""
    joint = yourdfpy.Joint(name, spec.type, parent, child, _transform(spec.xyz, spec.rpy))
    if spec.type != "fixed":
        joint.axis = np.asarray(spec.axis) / np.linalg.norm(spec.axis)
        bounded = spec.type != "continuous"
        if not spec.limited:
            joint.limit = yourdfpy.Limit(_EFFORT, 0.0, -NO_LIMIT, NO_LIMIT)
        else:
            joint.limit = yourdfpy.Limit(
                _EFFORT, _VELOCITY, spec.lower if bounded else None, spec.upper if bounded else None
            )
    return joint


def serial_chain_urdf(
    name: str,
    joints: Sequence[JointSpec],
    tool_xyz: Vec3,
    *,
    tool_rpy: Vec3 = (0.0, 0.0, 0.0),
    link_radius: float = 0.03,
) -> str:
    """Return the URDF XML of a serial chain ``base_link -> link1 ... linkN -> ee``.

    Moving joints are named ``joint1``, ``joint2``, ... in order, fixed ones ``fixedI``
    (``I`` the index of the link they carry), unless :attr:`JointSpec.name` is given.

    Args:
        name: Robot name.
        joints: Joint ``i`` carries ``link{i}``. At least one.
        tool_xyz: Origin of ``ee`` in the last link's frame [m].
        tool_rpy: Roll, pitch, yaw of ``ee`` in the last link's frame [rad].
        link_radius: Radius of the visual cylinders [m].

    Returns:
        The URDF document (no XML declaration, so ``io.StringIO`` parsers accept it).
    """
    if not isinstance(name, str) or not name:
        raise InvalidInput(f"expected name as a non-empty str, got {name!r}")
    if not joints or not all(isinstance(j, JointSpec) for j in joints):
        raise InvalidInput(f"expected a non-empty sequence of JointSpec, got {joints!r}")
    if not (isinstance(link_radius, numbers.Real) and 0 < link_radius < math.inf):
        raise InvalidInput(f"expected a positive finite link_radius [m], got {link_radius!r}")
    tool_pose = (_vec3(tool_xyz, "tool_xyz"), _vec3(tool_rpy, "tool_rpy"))
    tool = JointSpec("fixed", (1, 0, 0), *tool_pose, name="ee_joint")
    link_names = ["base_link", *(f"link{i}" for i in range(1, len(joints) + 1)), "ee"]
    links = [
        _link(link_names[i], i, spec.xyz, link_radius, moving=i > 0)
        for i, spec in enumerate([*joints, tool])
    ]
    links.append(_link("ee", len(links), (0.0, 0.0, 0.0), link_radius / 2, moving=False))
    urdf_joints, n_moving = [], 0
    for i, spec in enumerate([*joints, tool], start=1):
        n_moving += spec.type != "fixed"
        default = f"joint{n_moving}" if spec.type != "fixed" else f"fixed{i}"
        urdf_joints.append(_joint(spec, spec.name or default, link_names[i - 1], link_names[i]))
    names = [j.name for j in urdf_joints]
    if len(set(names)) != len(names):
        raise InvalidInput(f"expected unique joint names, got {', '.join(names)}")
    robot = yourdfpy.Robot(name=name, links=links, joints=urdf_joints)
    root = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml()
    return etree.tostring(root, pretty_print=True, encoding="unicode")


def _planar_urdf(name: str, lengths: list[float], *, limited: bool = True) -> str:
    """Return a planar arm with revolute z joints ``lengths`` [m] apart along x; with
    ``limited`` each limited to +-pi [rad] and 10 rad/s, else unlimited."""
    offsets = [0.0, *lengths[:-1]]
    joints = [JointSpec("revolute", (0, 0, 1), (a, 0.0, 0.0), limited=limited) for a in offsets]
    return serial_chain_urdf(name, joints, (lengths[-1], 0, 0), link_radius=0.06 * min(lengths))


def three_link_urdf(a: Sequence[float] = (0.5, 0.5, 0.5)) -> str:
    """Return the planar three-link arm of the paper, eq. (41), without joint limits.

    The paper's arm has none, and its runs start at q1 = pi and turn past it; the joints
    are revolute (one angle each) with no position or velocity limit (:class:`JointSpec`
    ``limited=False``).

    Args:
        a: Link lengths ``(a1, a2, a3)`` [m].
    """
    return _planar_urdf("three_link", _floats(a, 3, "a [m]", positive=True), limited=False)


def two_link_urdf(l1: float = 1.2, l2: float = 1.3) -> str:
    """Return a planar two-link arm with link lengths ``l1``, ``l2`` [m]."""
    return _planar_urdf("two_link", _floats((l1, l2), 2, "(l1, l2) [m]", positive=True))


def anthropomorphic_urdf(a2: float, a3: float) -> str:
    """Return the 3-DoF anthropomorphic arm of the paper, eq. (47).

    Args:
        a2: Upper-arm length [m].
        a3: Forearm length [m].
    """
    a2, a3 = _floats((a2, a3), 2, "(a2, a3) [m]", positive=True)
    joints = [
        JointSpec("revolute", (0, 0, 1), (0, 0, 0)),
        JointSpec("revolute", (0, -1, 0), (0, 0, 0)),  # about -y, so z = +a2 sin(q2)
        JointSpec("revolute", (0, -1, 0), (a2, 0, 0)),
    ]
    return serial_chain_urdf("anthropomorphic", joints, (a3, 0, 0), link_radius=0.03 * min(a2, a3))


def random_chain_urdf(
    seed: int,
    n_joints: int,
    *,
    joint_types: Sequence[str] = ("revolute", "prismatic", "continuous"),
    include_fixed: bool = False,
) -> str:
    """Return a seeded random serial chain with ``n_joints`` moving joints.

    Axes are random unit vectors; every origin (joints and tool) has a translation in
    [-0.4, 0.4]^3 [m] and rpy in [-pi, pi]^3 [rad]. With ``include_fixed``, a fixed joint
    precedes each moving joint with probability 0.3. Prismatic limits are +-0.5 [m].
    """
    _check_count(n_joints)
    if not joint_types or any(t not in MOVING_TYPES for t in joint_types):
        raise InvalidInput(f"expected joint_types among {MOVING_TYPES}, got {joint_types!r}")
    rng = np.random.default_rng(seed)

    def spec(kind: str, axis: np.ndarray, bound: float = math.pi) -> JointSpec:
        xyz, rpy = rng.uniform(-0.4, 0.4, 3), rng.uniform(-math.pi, math.pi, 3)
        return JointSpec(
            kind, _vec3(axis, "axis"), _vec3(xyz, "xyz"), _vec3(rpy, "rpy"), -bound, bound
        )

    joints = []
    for _ in range(n_joints):
        if include_fixed and rng.random() < 0.3:
            joints.append(spec("fixed", np.ones(3)))
        kind = str(rng.choice(list(joint_types)))
        axis = rng.normal(size=3)
        joints.append(
            spec(kind, axis / np.linalg.norm(axis), 0.5 if kind == "prismatic" else math.pi)
        )
    tool = spec("fixed", np.ones(3))
    return serial_chain_urdf(f"random_{seed}_{n_joints}", joints, tool.xyz, tool_rpy=tool.rpy)


def _check_count(n_joints: int) -> None:
    """Raise InvalidInput unless ``n_joints`` is an int >= 1."""
    if not isinstance(n_joints, numbers.Integral) or n_joints < 1:
        raise InvalidInput(f"expected n_joints as an int >= 1, got {n_joints!r}")


def uniform_chain_urdf(n_joints: int, link_length: float = 0.3) -> str:
    """Return ``n_joints`` revolute joints with axes z, y, y, z, y, y, ... spaced along z.

    Joint 1 is at the base origin; every later joint and the tool sit ``link_length`` [m]
    along the parent's z axis.
    """
    _check_count(n_joints)
    (length,) = _floats((link_length,), 1, "link_length [m]", positive=True)
    axes: list[Vec3] = [(0, 0, 1), (0, 1, 0), (0, 1, 0)]
    joints = [
        JointSpec("revolute", axes[i % 3], (0.0, 0.0, length if i else 0.0))
        for i in range(n_joints)
    ]
    return serial_chain_urdf(f"uniform_{n_joints}", joints, (0.0, 0.0, length))


def _anthropomorphic_builtin() -> str:
    # a2 = a3 = 5.0 [m] is a documented choice of ours: the paper does not give the lengths.
    return anthropomorphic_urdf(5.0, 5.0)


#: File stem in ``urdf/`` -> generator of that file's content.
BUILTIN_URDFS: dict[str, Callable[[], str]] = {
    "three_link": three_link_urdf,
    "two_link": two_link_urdf,
    "anthropomorphic": _anthropomorphic_builtin,
}


def write_builtin_urdfs(directory: str | Path | None = None) -> list[Path]:
    """Write every :data:`BUILTIN_URDFS` entry to ``directory/<stem>.urdf``; return the paths.

    ``directory`` defaults to the checkout's ``urdf/`` (:class:`~aik_pin.resources.NeedsCheckout`
    from a wheel: its copy is not rewritten in place).
    """
    if directory is None:
        directory = resources.in_checkout("urdf", "write_builtin_urdfs()", "pass a directory")
    Path(directory).mkdir(parents=True, exist_ok=True)
    paths = [Path(directory) / f"{stem}.urdf" for stem in BUILTIN_URDFS]
    for path, generate in zip(paths, BUILTIN_URDFS.values(), strict=True):
        path.write_text(generate(), encoding="utf-8")
    return paths


def stale_builtin_urdfs(directory: str | Path = URDF_DIR) -> list[Path]:
    """Return the builtin files in ``directory`` that are missing or differ from fresh output."""
    stale = []
    for stem, generate in BUILTIN_URDFS.items():
        path = Path(directory) / f"{stem}.urdf"
        if not path.is_file() or path.read_text(encoding="utf-8") != generate():
            stale.append(path)
    return stale


def main(argv: Sequence[str] | None = None) -> int:
    """Regenerate (or with ``--check``, verify) the checked-in URDFs; return the exit code."""
    parser = argparse.ArgumentParser(prog="python -m aik_pin.model.urdfgen", description=__doc__)
    parser.add_argument("--out", type=Path, help="output directory (default: urdf/)")
    parser.add_argument("--check", action="store_true", help="only report stale files")
    args = parser.parse_args(argv)
    if args.check:
        stale = stale_builtin_urdfs(URDF_DIR if args.out is None else args.out)
        for path in stale:
            print(f"{path} differs from generated output", file=sys.stderr)
        return 1 if stale else 0
    try:
        out = args.out or resources.in_checkout("urdf", parser.prog, "pass --out DIR")
    except AikPinError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    for path in write_builtin_urdfs(out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Arms: any URDF (`load_arm`), the paper's generated arms, and example-robot-data's.

``load_arm`` keeps only the chain that moves the end-effector frame: joints that do not
support the frame (a gripper's fingers, a second arm) are locked at their neutral position
with ``pin.buildReducedModel``, so the task Jacobian has no zero columns. Joints must be
1-DoF (revolute, continuous or prismatic); a spherical joint is refused. ``root=`` puts the
arm's base on a planar joint (a mobile base moving in the world's ``(x, y)`` plane and
turning about ``z``) or a free-flyer (:data:`ROOTS`); Pinocchio adds that joint in front of
the URDF's root link.
What urdfdom prints while Pinocchio parses goes into the :class:`InvalidURDF` message (or a
warning), not onto the terminal.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
import tempfile
import threading
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin

from .. import files
from ..errors import InvalidInput, InvalidURDF, UnknownName, names_list
from .arm import ROOT_JOINTS, Arm
from .tasks import Task, get_task
from .urdf_check import check_size, check_tree

#: Largest URDF file read [bytes]: far above the 20,000 elements of ``check_size``.
URDF_LIMIT = 64 << 20

#: The joint that carries an arm's base: ``root=`` of :func:`load_arm` and the other sources.
ROOTS: dict[str, Callable[[], pin.JointModel] | None] = {
    "fixed": None,
    "planar": pin.JointModelPlanar,
    "free-flyer": pin.JointModelFreeFlyer,
}


def root_joint(root: str) -> pin.JointModel | None:
    """The Pinocchio joint model of ``root`` (``None`` for ``"fixed"``).

    Raises:
        InvalidInput: ``root`` is not one of :data:`ROOTS`.
    """
    if not isinstance(root, str) or root not in ROOTS:
        raise InvalidInput(f"unknown root {root!r}; expected one of: {', '.join(ROOTS)}")
    factory = ROOTS[root]
    return None if factory is None else factory()


#: Default end-effector frame of example-robot-data arms.
EXAMPLE_FRAMES = {
    "ur3": "tool0",
    "ur5": "tool0",
    "ur10": "tool0",
    "ur3_limited": "tool0",
    "ur5_limited": "tool0",
    "ur10_limited": "tool0",
    "panda": "panda_hand_tcp",
    "panda_collision": "panda_hand_tcp",
}


def _read_urdf(urdf: str | os.PathLike[str]) -> tuple[str, str | None, dict[str, str]]:
    """Return ``(xml_text, path_or_None, mimics)``; check the text is XML with a sound robot
    tree. ``mimics`` maps each ``<mimic>`` joint to the joint it follows.

    The tree is checked in Python (:func:`aik_pin.model.urdf_check.check_tree`) because
    Pinocchio's parser crashes the interpreter on some malformed trees (cycles).
    """
    text: str
    path: str | None = None
    if not isinstance(urdf, (str, os.PathLike)):
        raise InvalidURDF(f"expected a URDF file path or XML string, got {type(urdf).__name__}")
    if isinstance(urdf, os.PathLike) or not str(urdf).lstrip().startswith("<"):
        path = os.fspath(urdf)
        if not os.path.exists(path):
            raise InvalidURDF(f"URDF file {path!r} not found")
        text = files.read_text(path, "URDF", limit=URDF_LIMIT, error=InvalidURDF)
    else:
        text = str(urdf)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InvalidURDF(f"URDF {path or '<xml string>'} is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise InvalidURDF(f"expected a <robot> root element, got <{root.tag}>")
    where = path or "<xml string>"
    try:
        check_size(root)
        check_tree(root)
    except InvalidURDF as exc:
        raise InvalidURDF(f"URDF {where}: {exc}") from None
    mimics = {
        str(joint.get("name")): str(mimic.get("joint", ""))
        for joint in root.findall("joint")
        if (mimic := joint.find("mimic")) is not None
    }
    return text, path, mimics


def _refuse_mimics(arm: Arm, mimics: dict[str, str], where: str) -> None:
    """Refuse a ``<mimic>`` joint on the chain to the frame: aik_pin moves every joint of
    the chain independently, so the coupling would be broken with no error (a gripper's
    mimic fingers, off the chain, are locked and do not matter)."""
    for name in arm.joint_names:
        if name in mimics:
            raise InvalidURDF(
                f"URDF {where}: joint {name!r} mimics {mimics[name]!r}; aik_pin moves every "
                f"joint between the root and {arm.frame!r} independently and does not support "
                "mimic joints there (make it a separate revolute joint, or fixed)"
            )


_STDERR_LOCK = threading.Lock()


@contextlib.contextmanager
def _stderr_captured() -> Iterator[list[str]]:
    """Send file descriptor 2 to a temporary file while the block runs; the list it yields
    receives the lines written there (urdfdom writes its parse errors straight to fd 2).

    The lock keeps two loads from swapping the descriptor under each other; anything another
    thread writes to fd 2 meanwhile lands in the same file.
    """
    lines: list[str] = []
    with _STDERR_LOCK, tempfile.TemporaryFile(mode="w+b") as sink:
        if sys.stderr is not None:
            sys.stderr.flush()
        saved = os.dup(2)
        try:
            os.dup2(sink.fileno(), 2)
            yield lines
        finally:
            if sys.stderr is not None:
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read(1 << 16).decode("utf-8", errors="replace")
            lines.extend(" ".join(line.split()) for line in text.splitlines() if line.strip())


def _build_model(text: str, where: str, root: pin.JointModel | None = None) -> pin.Model:
    """``pin.buildModelFromXML(text[, root])`` with urdfdom's messages in the error, not on
    stderr."""
    with _stderr_captured() as printed:
        try:
            model = (
                pin.buildModelFromXML(text) if root is None else pin.buildModelFromXML(text, root)
            )
        except Exception as exc:  # noqa: BLE001 - Boost.Python maps C++ errors to many types
            error: Exception | None = exc
        else:
            error = None
    said = "; ".join(printed)
    if error is not None:
        detail = f" ({said})" if said else ""
        raise InvalidURDF(f"Pinocchio cannot build {where}: {error}{detail}")
    if said:
        warnings.warn(f"URDF {where}: Pinocchio's URDF parser printed: {said}", UserWarning, 3)
    return model


def _geometry(
    model: pin.Model, text: str, path: str | None, kind: pin.GeometryType, dirs: list[str]
) -> pin.GeometryModel | None:
    try:
        if path is not None:
            return pin.buildGeomFromUrdf(model, path, kind, package_dirs=dirs)
        return pin.buildGeomFromUrdfString(model, text, kind, package_dirs=dirs)
    except (ValueError, RuntimeError, OSError):
        return None  # meshes that cannot be found: the arm still works without a viewer


def _reduce_to_chain(
    model: pin.Model, frame_id: int, geoms: list[pin.GeometryModel | None]
) -> tuple[pin.Model, list[pin.GeometryModel | None]]:
    """Lock every joint that does not move ``frame_id``."""
    chain = set(model.supports[model.frames[frame_id].parentJoint])
    locked = [j for j in range(1, model.njoints) if j not in chain]
    if not locked:
        return model, geoms
    q_ref = pin.neutral(model)
    present = [g for g in geoms if g is not None]
    if present:
        reduced, reduced_geoms = pin.buildReducedModel(model, present, locked, q_ref)
        it = iter(reduced_geoms)
        return reduced, [None if g is None else next(it) for g in geoms]
    return pin.buildReducedModel(model, locked, q_ref), geoms


def check_chain_limits(model: pin.Model, where: str) -> None:
    """Refuse position limits with ``lower >= upper`` on the chain's bounded joints, and warn
    of a velocity limit of 0, which :class:`~aik_pin.model.limits.JointLimits` reads as no
    limit (not on a joint whose position limits are the largest double: one declared
    without limits, as :func:`aik_pin.model.urdfgen.three_link_urdf` writes).

    Raises:
        InvalidURDF: A revolute or prismatic joint has ``lower >= upper`` (or a non-finite
            bound); the message names the joint.
    """
    for joint_id in range(1, model.njoints):
        joint, name = model.joints[joint_id], str(model.names[joint_id])
        if joint.shortname() in ROOT_JOINTS:
            continue  # the root has no position bound (see aik_pin.model.limits)
        unit = "m" if joint.shortname().startswith("JointModelP") else "rad"
        free = False  # position limits at the largest double: a joint declared unlimited
        if joint.nq == 1:  # continuous joints, stored as (cos, sin), have no position bound
            lower = float(model.lowerPositionLimit[joint.idx_q])
            upper = float(model.upperPositionLimit[joint.idx_q])
            if not (np.isfinite(lower) and np.isfinite(upper) and lower < upper):
                raise InvalidURDF(
                    f"{where}: joint {name!r}: expected <limit lower < upper>, got lower = "
                    f"{lower:g} {unit}, upper = {upper:g} {unit} (absent bounds read as 0 and 0)"
                )
            free = lower <= -sys.float_info.max and upper >= sys.float_info.max
        if not float(model.velocityLimit[joint.idx_v]) > 0.0 and not free:
            warnings.warn(
                f'{where}: joint {name!r} has <limit velocity="0">: aik_pin reads it '
                f"as no velocity limit, so enforced limits will not bound its speed [{unit}/s]",
                UserWarning,
                stacklevel=4,
            )


def check_root(model: pin.Model, root: str, where: str) -> None:
    """Refuse a planar or free-flyer joint other than the root that ``root`` asked for.

    Raises:
        InvalidURDF: Such a joint comes from the URDF itself (a ``floating`` or ``planar``
            joint), or the model's first joint is not the ``root`` asked for.
    """
    for joint_id in range(1, model.njoints):
        kind = model.joints[joint_id].shortname()
        if kind in ROOT_JOINTS and not (joint_id == 1 and ROOT_JOINTS[kind] == root):
            raise InvalidURDF(
                f"{where}: joint {model.names[joint_id]!r} is a {kind}; aik_pin arms are "
                "chains of 1-DoF joints on a root of its own (load_arm(..., root='planar' "
                "or 'free-flyer'), with the URDF's root link as the base)"
            )


def arm_from_model(
    model: pin.Model,
    frame: str | None,
    task: str | Task,
    *,
    name: str,
    visual_model: pin.GeometryModel | None = None,
    collision_model: pin.GeometryModel | None = None,
    source: str = "",
    urdf: str = "",
) -> Arm:
    """Wrap a Pinocchio model into an :class:`Arm`, keeping only the chain to ``frame``.

    ``frame=None`` picks the last frame of the model (for most URDFs, the tool). ``urdf`` is
    the text the model was built from, kept on the arm for physics plants.
    """
    if model.nv == 0:
        raise InvalidURDF(f"{source or name}: the model has no moving joint")
    frames = [f.name for f in model.frames]
    if frame is None:
        frame = frames[-1]
    if not model.existFrame(frame):
        raise UnknownName(f"frame {frame!r} not in model; frames: {names_list(frames)}")
    model, (visual_model, collision_model) = _reduce_to_chain(
        model, int(model.getFrameId(frame)), [visual_model, collision_model]
    )
    if model.nv == 0:
        raise InvalidURDF(f"{source or name}: no moving joint between the root and {frame!r}")
    check_chain_limits(model, source or name)
    return Arm(
        model=model,
        frame=frame,
        task=get_task(task),
        name=name,
        visual_model=visual_model,
        collision_model=collision_model,
        source=source,
        urdf=urdf,
    )


def load_arm(
    urdf: str | os.PathLike[str],
    frame: str | None = None,
    task: str | Task = "position",
    *,
    name: str | None = None,
    package_dirs: Sequence[str] = (),
    root: str = "fixed",
) -> Arm:
    """Load a serial arm from a URDF file path or an XML string.

    Args:
        urdf: Path to a ``.urdf`` file, or the URDF text itself.
        frame: End-effector frame (a link or joint name); ``None`` picks the last frame.
        task: ``"planar"``, ``"planar-position"``, ``"position"`` or ``"pose"``.
        name: Arm name; the URDF's robot name by default.
        package_dirs: Folders in which ``package://`` mesh paths are resolved.
        root: ``"fixed"`` (the URDF's root link is the world), ``"planar"`` (a mobile base
            in the world's ``(x, y)`` plane, turning about ``z``) or ``"free-flyer"``.

    Raises:
        InvalidInput: ``root`` is not one of :data:`ROOTS`.
        InvalidURDF: Missing file, not XML, not a chain of 1-DoF joints, no moving joint,
            a joint of the chain with position limits ``lower >= upper``, or a ``<mimic>``
            joint on the chain (named in the message).
        UnknownName: Unknown frame or task.

    Warns:
        UserWarning: A joint of the chain has velocity limit 0 (read as no limit).
    """
    joint = root_joint(root)
    text, path, mimics = _read_urdf(urdf)
    model = _build_model(text, path or "the URDF string", joint)
    check_root(model, root, path or "<xml string>")
    dirs = list(package_dirs) + ([str(Path(path).parent)] if path else [])
    visual = _geometry(model, text, path, pin.GeometryType.VISUAL, dirs)
    collision = _geometry(model, text, path, pin.GeometryType.COLLISION, dirs)
    arm = arm_from_model(
        model,
        frame,
        task,
        name=name or model.name or "arm",
        visual_model=visual,
        collision_model=collision,
        source=path or "<xml>",
        urdf=text,
    )
    _refuse_mimics(arm, mimics, path or "<xml string>")
    return arm


# ----------------------------------------------------------------------- the paper's arms
def _urdfgen() -> ModuleType:
    """:mod:`aik_pin.model.urdfgen`, imported on first use (``python -m`` runs it as a script,
    so the package must not import it first)."""
    from . import urdfgen

    return urdfgen


def three_link(lengths: Sequence[float] = (0.5, 0.5, 0.5), *, root: str = "fixed") -> Arm:
    """Planar three-link arm of section 4.1 (eq. 41); task ``(x, y, phi)``, frame ``ee``."""
    urdf = _urdfgen().three_link_urdf(lengths)
    return load_arm(urdf, "ee", "planar", name="three-link", root=root)


def anthropomorphic(a2: float = 5.0, a3: float = 5.0, *, root: str = "fixed") -> Arm:
    """Anthropomorphic 3-DOF arm of section 4.2 (eq. 47); task ``(x, y, z)``, frame ``ee``.

    The paper gives no link lengths; 5 m each is aik_pin's documented choice (see
    ``docs/REPRODUCTION.md``: it keeps eq. (49)'s circle inside the workspace).
    """
    urdf = _urdfgen().anthropomorphic_urdf(a2, a3)
    return load_arm(urdf, "ee", "position", name="anthropomorphic", root=root)


def two_link(l1: float = 1.2, l2: float = 1.3, *, root: str = "fixed") -> Arm:
    """Planar two-link arm of section 4.3; task ``(x, y)``, frame ``ee``."""
    urdf = _urdfgen().two_link_urdf(l1, l2)
    return load_arm(urdf, "ee", "planar-position", name="two-link", root=root)


BUILTINS: dict[str, Callable[..., Arm]] = {
    "three-link": three_link,
    "anthropomorphic": anthropomorphic,
    "two-link": two_link,
}


def builtin(name: str, *, root: str = "fixed") -> Arm:
    """A built-in arm by name (see :data:`BUILTINS`) on a ``root`` (see :func:`load_arm`)."""
    try:
        factory = BUILTINS[name]
    except (KeyError, TypeError):
        raise UnknownName(
            f"unknown builtin arm {name!r}; expected one of: {names_list(list(BUILTINS))}"
        ) from None
    return factory(root=root)


@functools.lru_cache(maxsize=8)
def _example_models(
    name: str, root: str = "fixed"
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel, str]:
    """example-robot-data's models of ``name`` (meshes included) on ``root`` and its URDF
    text, loaded once per process.

    ``"fixed"`` is example-robot-data's own model (a free-flyer for its floating robots);
    another root rebuilds the model from the robot's URDF with that root joint.
    """
    import example_robot_data as erd

    loader = erd.robots_loader.ROBOTS[name]()
    urdf_path = loader.df_path
    text = Path(urdf_path).read_text(encoding="utf-8") if urdf_path.endswith(".urdf") else ""
    if root == "fixed":
        robot = erd.load(name)
    elif not text:
        raise InvalidInput(f"example robot {name!r} has no URDF, so it cannot take root {root!r}")
    else:
        dirs = [str(Path(loader.model_path).parent.parent)]
        robot = pin.RobotWrapper.BuildFromURDF(urdf_path, dirs, root_joint(root))
    return robot.model, robot.visual_model, robot.collision_model, text


def example(
    name: str, frame: str | None = None, task: str | Task = "position", *, root: str = "fixed"
) -> Arm:
    """An arm from example-robot-data, e.g. ``example("ur5")`` (frame ``tool0``), on a
    ``root`` (see :func:`load_arm`), e.g. ``example("ur5", root="planar")``.

    The robot is loaded once per process and root; every call returns an arm on fresh
    copies of its models.

    Raises:
        UnknownName: ``name`` is not one of example-robot-data's robots, or the frame is
            not in its model.
        InvalidInput: ``root`` is not one of :data:`ROOTS`.
    """
    import example_robot_data as erd

    root_joint(root)  # checked before anything is loaded
    available = sorted(erd.robots_loader.ROBOTS)
    if not isinstance(name, str) or name not in available:
        raise UnknownName(f"unknown example robot {name!r}; available: {names_list(available)}")
    model, visual, collision, text = _example_models(name, root)
    check_root(model, root, f"example-robot-data:{name}")
    return arm_from_model(
        model.copy(),
        frame if frame is not None else EXAMPLE_FRAMES.get(name),
        task,
        name=name,
        visual_model=visual.copy(),
        collision_model=collision.copy(),
        source=f"example-robot-data:{name}",
        urdf=text,
    )


def random_configurations(arm: Arm, count: int, seed: int = 0) -> np.ndarray:
    """Seeded random configurations within joint limits (or +-pi), shape (count, nq)."""
    rng = np.random.default_rng(seed)
    out = np.empty((count, arm.nq))
    for i in range(count):
        v = rng.uniform(-np.pi, np.pi, arm.nv)
        out[i] = arm.integrate(arm.neutral(), v)
    return out

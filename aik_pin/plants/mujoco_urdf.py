"""The arm's URDF, made ready for MuJoCo's URDF reader, and the model MuJoCo builds from it.

MuJoCo reads URDF directly. Before it does, :func:`mujoco_urdf` edits a copy of the text:

- **Meshes are dropped.** Every ``<visual>`` goes (MuJoCo discards visuals anyway), and so
  does every ``<collision>`` whose geometry is a ``<mesh>``: MuJoCo cannot read Collada
  (``.dae``) and cannot resolve ``package://`` paths. Primitive collision shapes stay; the
  plant disables contacts, so no geometry touches the dynamics.
- **Inertias are kept.** The compiler is told ``inertiafromgeom="false"``: every mass and
  inertia comes from the ``<inertial>`` elements, never from shapes, so MuJoCo sees the
  same inertias as Pinocchio. Links on fixed joints are fused into their parent
  (``fusestatic``), as Pinocchio does.
- **Joints outside the arm's chain are fixed** (a gripper's fingers), at 0, the neutral
  position at which :func:`aik_pin.model.robots.load_arm` locks them.
- **Plant-side edits** (:class:`~aik_pin.plants.edits.DynamicEdits`): every ``<inertial>``
  mass and inertia is multiplied by ``mass_scale``, and a payload link is fixed to the
  end-effector frame.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Any

from ..errors import InvalidDynamics
from ..extras import install_command, require
from ..model.arm import Arm
from .edits import DynamicEdits

PAYLOAD_LINK = "aik_pin_payload"
INSTALL_HINT = install_command("mujoco")
_COMPILER = {
    "discardvisual": "true",
    "fusestatic": "true",
    "inertiafromgeom": "false",
    "balanceinertia": "false",
}


def import_mujoco() -> Any:
    """The ``mujoco`` module, or :class:`MissingExtra` saying how to install it."""
    return require("mujoco", "mujoco", "the MuJoCo plant")


def mujoco_urdf(arm: Arm, edits: DynamicEdits, urdf: str | None = None) -> tuple[str, int]:
    """The URDF text MuJoCo should read for ``arm``, and how many meshes were dropped.

    Args:
        arm: The arm; its joints are the ones left moving.
        edits: Plant-side dynamic edits.
        urdf: The URDF text; ``arm.urdf`` by default.

    Raises:
        InvalidDynamics: No URDF text, or a moving link without mass (named).
    """
    text = arm.urdf if urdf is None else urdf
    if not text:
        raise InvalidDynamics(
            f"arm {arm.name!r} carries no URDF text; load it with load_arm() or pass urdf="
        )
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InvalidDynamics(f"the URDF of {arm.name!r} is not well-formed XML: {exc}") from None
    dropped = _drop_meshes(root)
    links = {link.get("name", ""): link for link in root.findall("link")}
    joints = root.findall("joint")
    moving = set(arm.joint_names)
    for joint in joints:
        if joint.get("name") not in moving and joint.get("type") != "fixed":
            joint.set("type", "fixed")
            for tag in ("axis", "limit", "dynamics", "mimic", "calibration", "safety_controller"):
                for child in joint.findall(tag):
                    joint.remove(child)
    check_inertias(links, joints, moving)
    for inertial in root.iter("inertial"):
        _scale_inertial(inertial, edits.mass_scale)
    if edits.payload > 0.0:
        _add_payload(root, links, joints, arm.frame, edits)
    _set_compiler(root)
    return ET.tostring(root, encoding="unicode"), dropped


def check_inertias(
    links: dict[str, ET.Element], joints: list[ET.Element], moving: set[str]
) -> None:
    """Every link a moving joint carries (with the links fixed to it) must have mass.

    Raises:
        InvalidDynamics: Naming the first link without mass.
    """
    fixed_children: dict[str, list[str]] = {}
    for joint in joints:
        if joint.get("type") == "fixed":
            parent, child = _link_of(joint, "parent"), _link_of(joint, "child")
            fixed_children.setdefault(parent, []).append(child)
    for joint in joints:
        if joint.get("name") not in moving:
            continue
        child = _link_of(joint, "child")
        group, total = [child], 0.0
        while group:
            name = group.pop()
            total += _mass(links.get(name))
            group.extend(fixed_children.get(name, []))
        if not total > 0.0:
            raise InvalidDynamics(
                f"link {child!r} (moved by joint {joint.get('name')!r}) has no <inertial> with "
                "a positive mass; a dynamic plant needs the mass and inertia of every moving link"
            )


def load_model(text: str, arm_name: str) -> Any:
    """``mujoco.MjModel`` from prepared URDF text.

    Raises:
        InvalidDynamics: MuJoCo refuses the model; the message names the link it blames.
    """
    mujoco = import_mujoco()
    try:
        return mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        message = str(exc).strip()
        first = message.splitlines()[0].removeprefix("Error: ") if message else "unknown error"
        named = re.search(r"Element name '([^']*)'", message)
        where = f"link {named.group(1)!r}: " if named else ""
        raise InvalidDynamics(
            f"MuJoCo cannot load the URDF of {arm_name!r}: {where}{first}"
        ) from None


def _drop_meshes(root: ET.Element) -> int:
    dropped = 0
    for link in root.findall("link"):
        for element in list(link):
            if element.tag not in ("visual", "collision"):
                continue
            has_mesh = element.find("geometry/mesh") is not None
            dropped += int(has_mesh)
            if element.tag == "visual" or has_mesh:
                link.remove(element)
    for material in root.findall("material"):
        root.remove(material)  # textures name files MuJoCo would try to read
    return dropped


def _link_of(joint: ET.Element, tag: str) -> str:
    element = joint.find(tag)
    return "" if element is None else element.get("link", "")


def _mass(link: ET.Element | None) -> float:
    if link is None:
        return 0.0
    mass = link.find("inertial/mass")
    try:
        return 0.0 if mass is None else float(mass.get("value", "0"))
    except ValueError:
        return 0.0


def _scale_inertial(inertial: ET.Element, scale: float) -> None:
    if scale == 1.0:
        return
    mass = inertial.find("mass")
    if mass is not None:
        mass.set("value", repr(float(mass.get("value", "0")) * scale))
    inertia = inertial.find("inertia")
    if inertia is not None:
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            if key in inertia.attrib:
                inertia.set(key, repr(float(inertia.get(key, "0")) * scale))


def _add_payload(
    root: ET.Element,
    links: dict[str, ET.Element],
    joints: list[ET.Element],
    frame: str,
    edits: DynamicEdits,
) -> None:
    """Fix a link holding the payload sphere to the end-effector frame's link."""
    host = frame if frame in links else ""
    for joint in joints:
        if not host and joint.get("name") == frame:
            host = _link_of(joint, "child")
    if not host:
        raise InvalidDynamics(f"frame {frame!r} is neither a link nor a joint of the URDF")
    m, r = edits.payload, edits.payload_radius
    i = 0.4 * m * r * r  # solid sphere [kg m^2]
    link = ET.SubElement(root, "link", name=PAYLOAD_LINK)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(m))
    ET.SubElement(
        inertial, "inertia", ixx=repr(i), ixy="0", ixz="0", iyy=repr(i), iyz="0", izz=repr(i)
    )
    joint = ET.SubElement(root, "joint", name=f"{PAYLOAD_LINK}_joint", type="fixed")
    ET.SubElement(joint, "parent", link=host)
    ET.SubElement(joint, "child", link=PAYLOAD_LINK)
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")


def _set_compiler(root: ET.Element) -> None:
    extension = root.find("mujoco")
    if extension is None:
        extension = ET.Element("mujoco")
        root.insert(0, extension)
    compiler = extension.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(extension, "compiler")
    compiler.attrib.update(_COMPILER)

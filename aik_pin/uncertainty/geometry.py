"""In-place edits of an arm's placements, shared by every geometric uncertainty on that arm.

A *slot* names one placement of a ``pin.Model``: ``("joint", j)`` is ``jointPlacements[j]``
(joint j in its parent joint's frame) and ``("frame", f)`` is ``frames[f].placement`` (frame
f in its parent joint's frame). One :class:`Geometry` per model keeps the nominal value of
every slot any edit touches, and the edits bound to that model in order. Whenever an edit
switches, :meth:`Geometry.refresh` starts again from the nominal values and applies the
active edits in order, so the result does not depend on the order in which edits switch or
on the direction time moves. Writing goes into the model's own ``SE3`` objects; no model is
ever copied or allocated.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ..model.arm import Arm
from .base import Bound

Slot = tuple[str, int]

#: id(model) -> its Geometry; an entry lives as long as some bound edit holds the Geometry,
#: which itself holds references into the model, so the id cannot be reused meanwhile.
_GEOMETRIES: weakref.WeakValueDictionary[int, Geometry] = weakref.WeakValueDictionary()


def chain_joints(arm: Arm) -> list[int]:
    """Ids of the moving joints that support the end-effector frame, root first; without a
    planar or free-flyer root, so a mobile arm has the links of the same arm on a fixed base."""
    parent = int(arm.model.frames[arm.frame_id].parentJoint)
    return [int(j) for j in arm.model.supports[parent]][1 if arm.root == "fixed" else 2 :]


def link_slots(arm: Arm) -> list[Slot]:
    """The placement that carries each moving link, in chain order.

    Link i (0-based) of the chain ``j_1, ..., j_n`` is the placement of ``j_{i+2}`` in the
    frame of ``j_{i+1}``; the last link is the end-effector frame's placement in ``j_n``. So
    fixed joints and extra frames in between are folded into the link that carries them.
    The placement of ``j_1`` (the base offset) is not a link. For a prismatic joint the
    link is the fixed part, its travel is not included.
    """
    joints = chain_joints(arm)
    return [*(("joint", j) for j in joints[1:]), ("frame", arm.frame_id)]


def slot_parent(arm: Arm, slot: Slot) -> int:
    """The joint whose frame a slot's placement is expressed in."""
    kind, index = slot
    if kind == "joint":
        return int(arm.model.parents[index])
    return int(arm.model.frames[index].parentJoint)


def live_placement(model: pin.Model, slot: Slot) -> Any:
    """The model's own ``SE3`` object of a slot (writes go into the model)."""
    kind, index = slot
    return model.jointPlacements[index] if kind == "joint" else model.frames[index].placement


def link_lengths(arm: Arm) -> np.ndarray:
    """Length of each moving link [m], in chain order (see :func:`link_slots`)."""
    model = arm.model
    return np.array(
        [float(np.linalg.norm(live_placement(model, s).translation)) for s in link_slots(arm)]
    )


class Geometry:
    """The placements of one model that edits touch, their nominal values and the edits."""

    def __init__(self, model: pin.Model):
        self.model = model
        self.live: dict[Slot, Any] = {}
        self.nominal: dict[Slot, pin.SE3] = {}
        self.edits: list[PlacementEdit] = []

    @staticmethod
    def of(arm: Arm) -> Geometry:
        """The shared :class:`Geometry` of ``arm.model`` (created on first use)."""
        geometry = _GEOMETRIES.get(id(arm.model))
        if geometry is None or geometry.model is not arm.model:
            geometry = Geometry(arm.model)
            _GEOMETRIES[id(arm.model)] = geometry
        return geometry

    def add(self, edit: PlacementEdit) -> None:
        """Register an edit; its slots' current values become their nominal values.

        Raises:
            InvalidInput: A time-varying length edit and another length edit would set the
                same link, so one would silently override the other.
        """
        if edit.sets_lengths:
            mine = set(edit.slots)
            for other in self.edits:
                clash = other.sets_lengths and (other.time_varying or edit.time_varying)
                if clash and mine.intersection(other.slots):
                    raise InvalidInput(
                        f"expected one length edit per link when one of them varies in time; "
                        f"got {edit.record.get('kind')!r} after {other.record.get('kind')!r} "
                        "on the same arm"
                    )
        for slot in edit.slots:
            if slot not in self.live:
                placement = live_placement(self.model, slot)
                self.live[slot] = placement
                self.nominal[slot] = pin.SE3(placement)
        self.edits.append(edit)

    def refresh(self) -> None:
        """Nominal values, then every active edit in order, written into the model.

        Also marks each edit ``shadowed`` when a later active edit touches its slots (then
        a time-varying edit must refresh all instead of writing its slots directly).
        """
        values = {slot: pin.SE3(p) for slot, p in self.nominal.items()}
        touched: set[Slot] = set()
        for edit in reversed(self.edits):
            edit.shadowed = bool(touched.intersection(edit.slots))
            if edit.on:
                touched.update(edit.slots)
        for edit in self.edits:
            if edit.on:
                edit.apply(values)
        for slot, value in values.items():
            live = self.live[slot]
            live.rotation, live.translation = value.rotation, value.translation


class PlacementEdit(Bound):
    """A geometric edit of some slots of one arm, active from ``t >= at``.

    Subclasses implement :meth:`apply`, which rewrites ``values[slot]`` for its slots given
    the values left by the earlier edits.

    Attributes:
        sets_lengths: The edit sets link lengths (so it overrides earlier length edits).
        time_varying: The edit changes the model at every step, not only at ``at``.
    """

    sets_lengths = False
    time_varying = False

    def __init__(self, record: dict[str, Any], arm: Arm, slots: list[Slot], at: float):
        super().__init__(record)
        self.arm, self.slots, self.at, self.on = arm, list(slots), float(at), False
        self.shadowed = False
        self.geometry = Geometry.of(arm)
        self.geometry.add(self)

    def apply(self, values: dict[Slot, pin.SE3]) -> None:
        """Rewrite this edit's slots in ``values`` (called only while active)."""
        raise NotImplementedError

    def update(self, t: float) -> None:
        """Switch at ``at``; the model is rewritten only when the state changes."""
        on = t >= self.at
        if on != self.on:
            self.on = on
            self.geometry.refresh()

"""Uncertainty: perturb the controller's model copy (default) or the plant, over time.

Each :class:`Uncertainty` is a description; :meth:`Uncertainty.bind` attaches it to one arm
(the plant's or the controller's private copy) and returns a :class:`Bound` object that
``track()`` calls every step. Model edits are made in place on that arm's own
``pin.Model`` (see :mod:`aik_pin.uncertainty.geometry`): a step schedule writes the
placements only when it switches, a sinusoid rewrites a few translations per step, and no
model is allocated during a run.

Kinds (the ``kind`` key of an ``[[uncertainty]]`` table):

- ``link-lengths``: each moving link's length, in chain order. Link i runs from joint i to
  joint i+1 (the last one to the end-effector frame); its direction is kept.
- ``link-scale``: one factor for every link, or one per link.
- ``joint-offsets``: constant joint offsets [rad or m], an encoder calibration error.
- ``random``: seeded Gaussian noise on every joint placement and on the end-effector frame.
- ``sinusoid``: link lengths ``base + amplitude sin(2 pi frequency t + phase)`` (section 4.3).
- ``jacobian-offset``: ``J + Delta J(q)`` in the controller (see :mod:`.offsets`).
- ``measurement-noise``, ``quantization``, ``delay``, ``servo-lag``: errors of the loop's
  signals rather than of a model (:mod:`.signals`), applied by :func:`aik_pin.track`.

Every kind takes ``at`` (a step from ``t >= at`` [s], default 0) and ``target``
(``"controller"`` or ``"plant"``). Several geometric edits of one arm compose in the order
they were bound, each acting on the placements the earlier ones left; a sinusoid may not
share a link with another length edit (one would silently override the other).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..checks import real_number
from ..errors import InvalidInput
from ..model.arm import Arm

TARGETS = ("controller", "plant")


def per_link(value: np.ndarray, count: int, what: str, *, broadcast: bool) -> np.ndarray:
    """``value`` with one entry per link (or per joint); a single entry may broadcast."""
    if broadcast and value.size == 1:
        return np.full(count, float(value[0]))
    if value.shape != (count,):
        spread = "1 (for all) or " if broadcast else ""
        raise InvalidInput(f"expected {what} with {spread}{count} values, got {value.size}")
    return value


@dataclass
class Bound:
    """An uncertainty attached to one arm; ``track()`` calls these every step.

    Attributes:
        record: The ``[[uncertainty]]`` table that recreates the description.
    """

    record: dict[str, Any]

    def update(self, t: float) -> None:
        """Bring the arm's model to its state at time ``t`` [s]."""

    def plant_velocity(self, q: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """Measured task velocity, plus any part due to time-varying plant parameters."""
        return xdot

    def jacobian(
        self, q: np.ndarray, v: np.ndarray, jac: np.ndarray, drift: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The controller's ``(J, Jdot v)`` after this uncertainty."""
        return jac, drift


@dataclass
class Uncertainty:
    """Base description: the target arm and the step time (keyword-only arguments).

    Attributes:
        target: ``"controller"`` (the controller's model copy) or ``"plant"`` (the true arm).
        at: The perturbation applies from ``t >= at`` [s].
    """

    target: str = field(default="controller", kw_only=True)
    at: float = field(default=0.0, kw_only=True)
    kind: str = field(init=False, default="")

    def __post_init__(self) -> None:
        if not isinstance(self.target, str) or self.target not in TARGETS:
            raise InvalidInput(f"expected target 'controller' or 'plant', got {self.target!r}")
        at = real_number(self.at, "at [s]")
        if at < 0.0:
            raise InvalidInput(f"expected at >= 0 [s], got {self.at!r}")
        self.at = at

    def record(self) -> dict[str, Any]:
        """The ``[[uncertainty]]`` table that recreates this perturbation."""
        out: dict[str, Any] = {"kind": self.kind, "target": self.target, "at": self.at}
        out.update(self._keys())
        return out

    def _keys(self) -> dict[str, Any]:
        return {}

    def active(self, t: float) -> bool:
        """True from ``t >= at`` on."""
        return t >= self.at

    def bind(self, arm: Arm) -> Bound:
        """Attach this description to ``arm`` (edited in place from then on)."""
        raise NotImplementedError


def bind_all(
    uncertainty: Sequence[Uncertainty] | Uncertainty | None, *, plant: Arm, controller: Arm
) -> list[Bound]:
    """Bind each description to its target arm, in order."""
    if uncertainty is None:
        return []
    items = [uncertainty] if isinstance(uncertainty, Uncertainty) else list(uncertainty)
    bound = []
    for item in items:
        if not isinstance(item, Uncertainty):
            raise InvalidInput(f"expected an aik_pin Uncertainty, got {type(item).__name__}")
        bound.append(item.bind(plant if item.target == "plant" else controller))
    return bound

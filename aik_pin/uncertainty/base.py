"""Uncertainty: perturb the controller's model copy (default) or the plant, over time.

Each :class:`Uncertainty` is a description; :meth:`Uncertainty.bind` attaches it to one arm
(the plant's or the controller's private copy) and returns a :class:`Bound` object that
``track()`` calls every step. Model edits are made in place on that arm's own
``pin.Model``: nominal and perturbed joint placements are computed once, and a step
schedule only writes them when it switches, so no model is allocated during a run.

Kinds (the ``kind`` key of an ``[[uncertainty]]`` table):

- ``link-lengths``: each moving link's length, in chain order. Link i runs from joint i to
  joint i+1 (the last one to the end-effector frame); its direction is kept.
- ``link-scale``: one factor for every link, or one per link.
- ``joint-offsets``: constant joint offsets [rad or m], an encoder calibration error.
- ``random``: seeded Gaussian noise on every joint placement and on the end-effector frame.
- ``sinusoid``: link lengths ``base + amplitude sin(2 pi frequency t)`` (section 4.3).
- ``jacobian-offset``: ``J + Delta J(q)`` in the controller (see :mod:`.jacobian_offsets`).

Every kind takes ``at`` (a step from ``t >= at`` [s], default 0) and ``target``
(``"controller"`` or ``"plant"``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..arm import Arm
from ..errors import InvalidInput

TARGETS = ("controller", "plant")


@dataclass
class Bound:
    """An uncertainty attached to one arm; ``track()`` calls these every step."""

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
    """Base description: the target arm and the step time.

    Attributes:
        target: ``"controller"`` (the controller's model copy) or ``"plant"`` (the true arm).
        at: The perturbation applies from ``t >= at`` [s].
    """

    target: str = "controller"
    at: float = 0.0
    kind: str = field(init=False, default="")

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise InvalidInput(f"unknown target {self.target!r}; expected controller or plant")
        if not isinstance(self.at, (int, float)) or not math.isfinite(self.at) or self.at < 0:
            raise InvalidInput(f"expected at >= 0 [s] and finite, got {self.at!r}")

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

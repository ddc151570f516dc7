"""``jacobian-offset``: the controller's Jacobian becomes ``J + scale * Delta J(q)``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..checks import real_number
from ..errors import InvalidInput
from ..model.arm import Arm
from .base import Bound, Uncertainty
from .offsets import (
    BUILTIN_OFFSETS,
    OffsetWithRate,
    builtin_offset,
    expression_offset,
    with_finite_difference_rate,
)


@dataclass
class JacobianOffset(Uncertainty):
    """Additive offset on the controller's task Jacobian, switched on at ``at``.

    Give exactly one of ``builtin`` (``"paper-eq45"``, ``"paper-eq50"``), ``expr`` (a matrix
    expression in ``q``) or ``function`` (a Python callable ``q -> Delta J`` of shape
    (m, nv)). The drift gains ``scale * dDelta J/dt qdot``: analytic for the built-ins, a
    central difference along ``qdot`` otherwise. An offset that turns non-finite during a
    run stops it (``success=False``, message "non-finite controller Jacobian or drift")
    with the samples before that step kept.

    Attributes:
        scale: Multiplies the offset (0 gives the nominal model).
    """

    builtin: str = ""
    expr: str = ""
    function: Callable[[np.ndarray], np.ndarray] | None = None
    scale: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.kind = "jacobian-offset"
        if not isinstance(self.builtin, str) or not isinstance(self.expr, str):
            raise InvalidInput(
                f"expected builtin and expr as strings, got {self.builtin!r} and {self.expr!r}"
            )
        if self.function is not None and not callable(self.function):
            raise InvalidInput(f"expected function to be callable, got {self.function!r}")
        given = [bool(self.builtin), bool(self.expr), self.function is not None]
        if sum(given) != 1:
            raise InvalidInput(
                "jacobian-offset needs exactly one of builtin, expr or function; "
                f"built-ins: {', '.join(BUILTIN_OFFSETS)}"
            )
        if self.target != "controller":
            raise InvalidInput(
                f"expected target 'controller' for jacobian-offset, got {self.target!r}: it acts "
                "on the controller's Jacobian only; perturb the plant (a physical arm) with "
                "link-lengths, link-scale, sinusoid or random"
            )
        self.scale = real_number(self.scale, "scale")
        if self.builtin:
            builtin_offset(self.builtin)
        if self.expr:
            expression_offset(self.expr)

    def _keys(self) -> dict[str, Any]:
        keys: dict[str, Any] = {"scale": self.scale}
        if self.builtin:
            keys["builtin"] = self.builtin
        elif self.expr:
            keys["expr"] = self.expr
        else:
            keys["function"] = getattr(self.function, "__qualname__", repr(self.function))
        return keys

    def bind(self, arm: Arm) -> Bound:
        return self.bind_rows(arm.task.dim, arm.model, arm.integrate)

    def bind_rows(
        self,
        dim: int,
        model: Any,
        integrate: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> Bound:
        """Bind to ``dim`` task rows of a Pinocchio ``model`` (a multi-task frame task's)."""
        if integrate is None:

            def integrate(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
                return np.asarray(pin.integrate(model, q, dq))

        if self.builtin:
            offset = builtin_offset(self.builtin)
        else:
            fn = expression_offset(self.expr) if self.expr else self.function
            if fn is None:
                raise InvalidInput("jacobian-offset has no offset to apply")
            offset = with_finite_difference_rate(fn, integrate)
        probe, _ = offset(np.asarray(pin.neutral(model)), np.zeros(model.nv))
        expected = (int(dim), int(model.nv))
        if np.shape(probe) != expected:
            raise InvalidInput(
                f"Jacobian offset has shape {np.shape(probe)}, but the arm's task Jacobian has "
                f"shape {expected}"
            )
        return _OffsetBound(self.record(), offset, self.scale, self.at)


class _OffsetBound(Bound):
    def __init__(self, record: dict[str, Any], offset: OffsetWithRate, scale: float, at: float):
        super().__init__(record)
        self._offset, self._scale, self._at = offset, float(scale), at
        self._on = False

    def update(self, t: float) -> None:
        self._on = t >= self._at

    def jacobian(
        self, q: np.ndarray, v: np.ndarray, jac: np.ndarray, drift: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        if not self._on or self._scale == 0.0:
            return jac, drift
        # A non-finite offset flows on: the solve gives a non-finite command and the loop
        # stops the run there (success=False), keeping the samples before it.
        dj, rate = self._offset(q, v)
        return jac + self._scale * dj, drift + self._scale * rate

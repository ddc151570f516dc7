"""The second-order sliding surface of paper eq. (12), shared by SOSMIK and CSOSM-AIK."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..errors import InvalidInput
from .base import Controller, Terms

#: ``form`` values: the sign the Lyapunov step (19) needs, or the signs as printed.
FORMS = ("proof", "printed")


class SlidingSurfaceLaw(Controller):
    r"""Common part of the sliding-mode laws.

    The surface ``s`` is a filter state integrated by the controller, eq. (12):

    .. math:: \dot s = -K_1 s + K_d \dot e + K_p e + K_i \int e

    and the laws (11), (25), (26) share the structure

    .. math:: \ddot q = (K_d J)^{-1} \{K_d \ddot x_d - K_d \dot J \dot q + K_p \dot e
              + K_i e \pm K_1 s \pm u\}

    where the sign is ``+`` for ``form="proof"`` (what the step from (18) to (20) needs) and
    ``-`` for ``form="printed"``. The printed sign gives the nominal closed loop a real
    eigenvalue in the right half-plane (see ``docs/REPRODUCTION.md``).
    """

    state_names: ClassVar[tuple[str, ...]] = ("integral", "s")

    def _set_form(self, form: str) -> None:
        if form not in FORMS:
            raise InvalidInput(f"unknown form {form!r}; expected one of: {', '.join(FORMS)}")
        self.form = form
        self.sign = 1.0 if form == "proof" else -1.0

    def _extra_options(self) -> dict[str, Any]:
        return {"form": self.form}

    def reset(self, **initial: np.ndarray) -> None:
        """Reset the states (see :meth:`Controller.reset`) and the last surface rate.

        ``sdot`` is the rate :meth:`advance` integrates; it is zero until the next
        :meth:`task_command`, so ``advance`` right after a reset moves only the integral.
        """
        super().reset(**initial)
        self._sdot = np.zeros(self.dim)

    def surface_rate(self, e: np.ndarray, edot: np.ndarray) -> np.ndarray:
        """``sdot`` of eq. (12) at the current states, shape (m,)."""
        g, st = self.gains, self.states
        return -g["K1"] * st["s"] + g["Kd"] * edot + g["Kp"] * e + g["Ki"] * st["integral"]

    def robust_term(self, sdot: np.ndarray) -> np.ndarray:
        """The term that replaces ``u_r`` in the law, in the units of ``Kd * acceleration``."""
        raise NotImplementedError

    def task_command(
        self, e: np.ndarray, edot: np.ndarray, xdot_d: np.ndarray, xddot_d: np.ndarray
    ) -> np.ndarray:
        g, st = self.gains, self.states
        self._sdot = self.surface_rate(e, edot)
        bracket = g["Kp"] * edot + g["Ki"] * e
        bracket = bracket + self.sign * (g["K1"] * st["s"] + self.robust_term(self._sdot))
        return xddot_d + bracket / g["Kd"]

    def surface_terms(self) -> Terms:
        """``sdot`` of eq. (12) as linear terms (see :meth:`Controller.kernel_terms`)."""
        g = self.gains
        return {"s": -g["K1"], "edot": g["Kd"], "e": g["Kp"], "integral": g["Ki"]}

    def kernel_terms(self) -> tuple[Terms, dict[str, Terms], tuple[str, np.ndarray] | None]:
        g = self.gains
        rhs = {
            "edot": g["Kp"] / g["Kd"],
            "e": g["Ki"] / g["Kd"],
            "s": self.sign * g["K1"] / g["Kd"],
        }
        return rhs, {"integral": {"e": 1.0}, "s": self.surface_terms()}, None

    def advance(self, e: np.ndarray, edot: np.ndarray, dt: float) -> None:
        st = self.states
        st["integral"] += dt * e
        st["s"] += dt * self._sdot

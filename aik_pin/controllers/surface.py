"""The second-order sliding surface of paper eq. (12), shared by SOSMIK and CSOSM-AIK."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..errors import InvalidGain
from ..renames import warn_renamed
from .base import Controller
from .law import LawDescription, Term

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

    Args:
        form: ``"proof"`` (default) or ``"printed"``.
        **kwargs: ``inverse`` and ``posture_gain`` of :class:`Controller`.
    """

    option_values: ClassVar[dict[str, tuple[str, ...]]] = {"form": FORMS}

    def __init__(self, *, form: str = "proof", **kwargs: Any):
        super().__init__(**kwargs)
        self.form = self.check_option("form", form)
        self.sign = 1.0 if form == "proof" else -1.0

    def _set_form(self, form: str) -> None:
        """Deprecated: pass ``form=`` to :class:`SlidingSurfaceLaw`'s constructor."""
        warn_renamed(f"{type(self).__name__}._set_form()", "SlidingSurfaceLaw(form=...)")
        self.form = self.check_option("form", form)
        self.sign = 1.0 if form == "proof" else -1.0

    def surface(self, gains: dict[str, np.ndarray]) -> LawDescription:
        """The part both laws share, with the robust term left to the subclass."""
        g, sign = gains, self.sign
        # The bracket of (11) is divided by Kd: (Kd J)^-1 {Kd xddot_d + B} = J^-1 (xddot_d + B/Kd).
        command = (
            Term("edot", g["Kp"] / g["Kd"]),
            Term("e", g["Ki"] / g["Kd"]),
            Term("s", sign * g["K1"] / g["Kd"]),
        )
        rates = (
            (Term("e", np.ones_like(g["Kp"])),),  # d/dt integral = e
            (  # eq. (12)
                Term("s", -g["K1"]),
                Term("edot", g["Kd"]),
                Term("e", g["Kp"]),
                Term("integral", g["Ki"]),
            ),
        )
        return LawDescription(
            order=2, dim=g["Kp"].size, command=command, states=("integral", "s"), rates=rates
        )

    @classmethod
    def surface_gains(cls, bandwidth: float) -> dict[str, float]:
        """Gains placing the surface poles and the inner loop's at ``-omega``.

        CSOSM-AIK's nominal characteristic polynomial factors as
        ``(Kd s^2 + Kp s + Ki)(s^2 + K1 s + K1 + Kd)`` times ``s`` (the conserved
        ``zeta_hat - s``), so ``K1 = 2 omega``, ``Kd = omega^2 - 2 omega``,
        ``Kp = 2 omega Kd``, ``Ki = omega^2 Kd`` put all four poles at ``-omega``; this
        needs ``omega > 2`` 1/s (``Kd > 0``).
        """
        if bandwidth <= 2.0:
            raise InvalidGain(
                f"the sliding laws need bandwidth > 2 1/s (Kd = omega^2 - 2 omega > 0), "
                f"got {bandwidth}"
            )
        kd = bandwidth**2 - 2.0 * bandwidth
        return {
            "Kp": 2.0 * bandwidth * kd,
            "Kd": kd,
            "Ki": bandwidth**2 * kd,
            "K1": 2.0 * bandwidth,
        }

"""Gains that give every law the same nominal closed-loop poles.

Table 1 of the paper gives the three laws very different closed loops (TIK's slow pole is
near ``-Kp/Kd``; the sliding laws' slow poles are the roots of ``Kd s^2 + Kp s + Ki``), so a
comparison at those gains compares tunings as much as methods. :func:`matched_gains` places
the nominal per-axis poles (see :mod:`aik_pin.controllers.analysis`) at ``-omega``:

- TIK: ``(s + omega)^2`` with ``Kp = omega^2``, ``Kd = 2 omega``.
- CSOSM-AIK (eq. 26): the nominal characteristic polynomial factors as
  ``(Kd s^2 + Kp s + Ki)(s^2 + K1 s + K1 + Kd)`` times ``s`` (the conserved
  ``zeta_hat - s``). ``K1 = 2 omega``, ``Kd = omega^2 - 2 omega``, ``Kp = 2 omega Kd``,
  ``Ki = omega^2 Kd`` put all four poles at ``-omega``.
- SOSMIK: the same surface, but with ``Kr = 0`` its inner loop is ``s^2 + K1 s + K1``,
  whose slow root tends to -1 1/s for large ``K1`` and cannot be placed; its fastest
  choice is ``K1 = 2 omega`` as for CSOSM-AIK. The switching term ``Kr sign(sdot)``, set
  here to ``Kd * robust_acceleration``, is what removes that slow mode.
- CLIK: ``K = omega``.
"""

from __future__ import annotations

from ..errors import InvalidInput
from .base import Controller
from .clik import CLIK
from .csosm_aik import CSOSMAIK
from .sosmik import SOSMIK
from .tik import TIK

MATCHED_LAWS = ("tik", "sosmik", "csosm-aik", "clik")


def matched_gains(law: str, omega: float, robust_acceleration: float = 2.4) -> dict[str, float]:
    """Gains placing the nominal poles of ``law`` at ``-omega`` [1/s].

    Args:
        law: ``"tik"``, ``"sosmik"``, ``"csosm-aik"`` or ``"clik"``.
        omega: Pole magnitude [1/s]; the sliding laws need ``omega > 2``.
        robust_acceleration: SOSMIK's ``Kr / Kd`` [m/s^2]; the default is Table 1's
            600 / 250.

    Raises:
        InvalidInput: Unknown law or ``omega`` out of range.
    """
    if law not in MATCHED_LAWS:
        raise InvalidInput(f"unknown law {law!r}; expected one of: {', '.join(MATCHED_LAWS)}")
    if not omega > 0.0:
        raise InvalidInput(f"expected omega > 0 [1/s], got {omega!r}")
    if law == "tik":
        return {"Kp": omega**2, "Kd": 2.0 * omega}
    if law == "clik":
        return {"K": omega}
    if omega <= 2.0:
        raise InvalidInput(
            f"the sliding laws need omega > 2 1/s (Kd = omega^2 - 2 omega > 0), got {omega}"
        )
    kd = omega**2 - 2.0 * omega
    gains = {"Kp": 2.0 * omega * kd, "Kd": kd, "Ki": omega**2 * kd, "K1": 2.0 * omega}
    if law == "sosmik":
        gains["Kr"] = robust_acceleration * kd
    return gains


def matched_controller(law: str, omega: float, **options: object) -> Controller:
    """A law built with :func:`matched_gains`; ``options`` go to its constructor."""
    gains = matched_gains(law, omega)
    cls = {"tik": TIK, "sosmik": SOSMIK, "csosm-aik": CSOSMAIK, "clik": CLIK}[law]
    return cls(**gains, **options)  # type: ignore[arg-type]

"""Every law with gains that put its nominal poles near -20 1/s, as the example files do."""

from __future__ import annotations

import aik_pin
from aik_pin import CLIK, CSOSMAIK, SOSMIK, TIK


def laws_near_20() -> dict[str, aik_pin.Controller]:
    """TIK ``(s + 20)^2``; SOSMIK and CSOSM-AIK ``Kd s^2 + Kp s + Ki = 400 (s + 20)^2``;
    CLIK ``K = 20`` [1/s]."""
    return {
        "tik": TIK(Kp=400.0, Kd=40.0),
        "sosmik": SOSMIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0, Kr=900.0),
        "csosm-aik": CSOSMAIK(Kp=16000.0, Kd=400.0, Ki=160000.0, K1=40.0),
        "clik": CLIK(K=20.0),
    }

"""Numbers published in the paper, quoted for comparison (not produced by aik_pin).

Keys are aik_pin law names; each value maps a metric to one number per task axis.
"""

from __future__ import annotations

#: Table 2: three-link arm, eq. (45) from t = 2 s; axes (x, y).
TABLE2 = {
    "tik": {"ISE": (3.75, 1.995), "IAE": (4.5878, 5.7294), "ITAE": (7.8871, 7.8772)},
    "sosmik": {"ISE": (0.85, 0.79), "IAE": (2.9450, 3.6575), "ITAE": (4.5473, 4.0754)},
    "csosm-aik": {"ISE": (0.0632, 0.0478), "IAE": (0.8645, 1.0122), "ITAE": (2.2461, 2.2039)},
}

#: Table 4: anthropomorphic arm, eq. (50) from t = 4 s; axes (x, y, z).
TABLE4 = {
    "tik": {"IAE": (8.9885, 9.5896, 8.9884), "ITAE": (13.8687, 13.4564, 13.6091)},
    "sosmik": {"IAE": (4.6553, 4.5142, 5.9203), "ITAE": (8.2853, 7.5632, 8.6541)},
    "csosm-aik": {"IAE": (2.6988, 2.4674, 2.2541), "ITAE": (3.6554, 3.1592, 3.5628)},
}

#: Section 4.3: approximate tracking-error bands read from Figs. 35-39 [m].
TWO_LINK_BAND = {"csosm-aik": 0.002, "compared method [40]": 0.01}

"""Anti-windup for the laws' states while a joint limit holds the arm back."""

from __future__ import annotations

import numpy as np


def freeze_windup(
    rates: np.ndarray, rhs: np.ndarray, realized: np.ndarray, rtol: float = 1e-3
) -> np.ndarray:
    """Anti-windup: the law's state rates, zero on the task axes a limit holds back.

    While a bound holds the arm, the task error grows because the command could not be
    realized, not because of the model error that the integral, the sliding surface ``s``
    and ``zeta_hat`` are there to learn (eqs. 12 and 38). Integrating that error only stores
    a demand the arm will overshoot to pay back once the bound releases. Three remedies:

    - integrate what was realized: the states depend on the *measured* error, which already
      is what was realized, so this does not stop the accumulation;
    - back-calculation: a feedback ``(realized - requested) / T_t`` on each state, which
      needs a tracking time ``T_t`` per law and per gain set;
    - conditional integration (chosen): on each task axis where the realized command falls
      short of the requested one, the states stop; elsewhere they run as before.

    Freezing has no gain to tune and leaves the law untouched whenever the redundancy
    absorbs the limit (the shortfall is then zero and nothing changes, the common case for
    a redundant arm), and the states resume from their pre-saturation values at release.

    Args:
        rates: The states' rates (or increments), shape (S, m) (S states of the task's m
            axes); not modified.
        rhs: The right-hand side the law asked for (``J y = rhs``), shape (m,).
        realized: ``J y`` for the command actually sent, shape (m,).
        rtol: An axis is held back when ``|rhs - realized|`` exceeds ``rtol`` times
            ``max(|rhs|_inf, 1)`` (the QP's ``mu`` term moves the residual by far less).

    Returns:
        The rates with the held-back axes zeroed, shape (S, m).
    """
    rates = np.asarray(rates, dtype=float)
    shortfall = np.abs(np.asarray(rhs, dtype=float) - realized)
    held = shortfall > rtol * max(float(np.max(np.abs(rhs), initial=0.0)), 1.0)
    return np.where(held, 0.0, rates)

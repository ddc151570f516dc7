"""The exponential and logarithm maps of SO(3) as plain functions on arrays.

The frame tasks' readable code calls them, and the compiled step runs them compiled by
numba (:mod:`aik_pin.ik.compiled`), so both paths compute an orientation error the same
way. ``tests/test_tasks.py`` checks them against Pinocchio's ``exp3`` and ``log3``.
"""

from __future__ import annotations

import math

import numpy as np

#: Below this angle [rad] the maps use their Taylor series.
SMALL = 1e-6


def exp3(w: np.ndarray) -> np.ndarray:
    """``R = exp([w]_x)`` (Rodrigues), shape (3, 3), for a rotation vector ``w`` [rad]."""
    theta = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if theta < SMALL:
        a, b = 1.0 - theta * theta / 6.0, 0.5 - theta * theta / 24.0
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / (theta * theta)
    return np.eye(3) + a * k + b * (k @ k)


def log3(r: np.ndarray) -> np.ndarray:
    """The rotation vector ``w`` [rad] with ``exp3(w) = r``, ``|w| <= pi``, shape (3,).

    With ``v = vee(r - r^T) = 2 sin(theta) a`` and ``c = cos(theta)``: ``theta = atan2(|v| / 2,
    c)`` (accurate at every angle, unlike ``acos``); ``w = theta v / |v|`` up to 2.5 rad
    (the series of ``theta / sin theta`` near 0); beyond, where ``v`` shrinks, the axis
    ``a`` from the diagonal of ``(r + r^T) / 2 = c I + (1 - c) a a^T``, signed by ``v``.
    """
    c = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    vee = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    s = 0.5 * math.sqrt(vee[0] * vee[0] + vee[1] * vee[1] + vee[2] * vee[2])
    theta = math.atan2(s, c)
    if theta < SMALL:
        return (0.5 + theta * theta / 12.0) * vee
    if theta < 2.5:
        return (0.5 * theta / s) * vee
    sym = 0.5 * (r + r.T)
    one_minus = 1.0 - c
    i = 0
    if sym[1, 1] > sym[i, i]:
        i = 1
    if sym[2, 2] > sym[i, i]:
        i = 2
    axis = np.empty(3)
    axis[i] = math.sqrt(max((sym[i, i] - c) / one_minus, 0.0))
    for j in range(3):
        if j != i:
            axis[j] = sym[i, j] / (one_minus * axis[i])
    axis = axis / math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    if axis[0] * vee[0] + axis[1] * vee[1] + axis[2] * vee[2] < 0.0:
        axis = -axis
    return theta * axis


def frame_error(p: np.ndarray, r: np.ndarray, x_d: np.ndarray, out: np.ndarray) -> None:
    """``out = [p_d - p, log3(R_d r^T)]`` for the target ``x_d = [p_d, log3(R_d)]`` (6,)."""
    out[:3] = x_d[:3] - p
    out[3:] = log3(exp3(x_d[3:]) @ r.T)


def frame_coordinates(p: np.ndarray, r: np.ndarray, out: np.ndarray) -> None:
    """``out = [p, log3(r)]`` (6,)."""
    out[:3] = p
    out[3:] = log3(r)


def frame_measure(
    p: np.ndarray,
    r: np.ndarray,
    twist: np.ndarray,
    x_d: np.ndarray,
    rows: np.ndarray,
    x: np.ndarray,
    xdot: np.ndarray,
    e: np.ndarray,
) -> None:
    """A frame task's rows of ``[p, log3(r)]``, the ``twist`` (6,) and the error against
    ``x_d`` (6,), written into ``x``, ``xdot``, ``e`` (each (dim,))."""
    full = np.empty(6)
    frame_coordinates(p, r, full)
    err = np.empty(6)
    frame_error(p, r, x_d, err)
    for i in range(rows.size):
        x[i] = full[rows[i]]
        xdot[i] = twist[rows[i]]
        e[i] = err[rows[i]]


def frame_model(
    jac6: np.ndarray,
    jdot6: np.ndarray,
    v: np.ndarray,
    rows: np.ndarray,
    jac: np.ndarray,
    drift: np.ndarray,
) -> None:
    """A frame task's rows of ``J`` (6, nv) and ``Jdot v``, written into ``jac`` (dim, nv)
    and ``drift`` (dim,)."""
    full = jdot6 @ v
    for i in range(rows.size):
        jac[i] = jac6[rows[i]]
        drift[i] = full[rows[i]]

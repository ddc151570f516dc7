"""Orientations moved through a rotation vector: ``R(t) = exp3(phi(t)) R_ref``.

A motion generator works on plain coordinates; an orientation is carried by the rotation
vector ``phi`` (world axes) of the rotation from a reference ``R_ref``. The world angular
velocity and acceleration then follow exactly from the left Jacobian ``J_l`` of SO(3):
``w = J_l(phi) phidot`` and ``alpha = J_l(phi) phiddot + (d/dt J_l(phi)) phidot``. Back at a
section's start, ``phidot = J_l(phi)^-1 w`` continues a motion with the same ``w``.
"""

from __future__ import annotations

import math

import numpy as np

#: Below this angle [rad] the Jacobian uses its Taylor series.
SMALL = 1e-5


def skew(v: np.ndarray) -> np.ndarray:
    """``[v]_x``, shape (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def left_jacobian(phi: np.ndarray) -> np.ndarray:
    """``J_l(phi) = I + (1 - cos t) / t^2 K + (t - sin t) / t^3 K^2``, ``K = [phi]_x``,
    ``t = |phi|`` [rad]; shape (3, 3)."""
    theta = math.sqrt(float(phi @ phi))
    k = skew(phi)
    if theta < SMALL:
        a, b = 0.5 - theta * theta / 24.0, 1.0 / 6.0 - theta * theta / 120.0
    else:
        a = (1.0 - math.cos(theta)) / (theta * theta)
        b = (theta - math.sin(theta)) / theta**3
    return np.eye(3) + a * k + b * (k @ k)


def world_rates(
    phi: np.ndarray, phidot: np.ndarray, phiddot: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World angular velocity [rad/s] and acceleration [rad/s^2] of ``exp3(phi) R_ref``.

    ``d/dt J_l`` is taken by a central difference along ``phidot`` (step ``1e-6`` rad: its
    error is about 1e-12 relative).
    """
    jac = left_jacobian(phi)
    speed = math.sqrt(float(phidot @ phidot))
    omega = jac @ phidot
    alpha = jac @ phiddot
    if speed > 0.0:
        eps = 1e-6 / speed
        djac = (left_jacobian(phi + eps * phidot) - left_jacobian(phi - eps * phidot)) / (2 * eps)
        alpha = alpha + djac @ phidot
    return omega, alpha


def chart_rates(phi: np.ndarray, omega: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, ...]:
    """``phidot`` and ``phiddot`` that give the world ``omega`` and ``alpha`` at ``phi``."""
    jac = left_jacobian(phi)
    phidot = np.linalg.solve(jac, omega)
    _, alpha0 = world_rates(phi, phidot, np.zeros(3))
    return phidot, np.linalg.solve(jac, alpha - alpha0)

"""The frames of Cortes-Martinez, Kumar & Rodriguez-Cortes (2021), Sec. 2, in mjlander's terms.

Inertial frame O-X_i Y_i Z_i (Fig. 2), X_i along the Moon's spin axis: X_i = pci z, Y_i = pci x,
Z_i = pci y (right-handed). Cylindrical coordinates p = (x, r, theta): x along X_i, r the distance
from the X_i axis, theta from Y_i toward Z_i; the local frame O-X_L Y_L Z_L (Fig. 3) has the unit
vectors (x_hat, r_hat, theta_hat). Both are the cylindrical frame of `mjlander_controllers.frames`.
Attitude: Eq. (1), R = R_z(gamma) R_y(phi) R_x(alpha), the matrices as printed (local components
to body components): `mjlander_controllers.frames.euler123_matrix`. Body x is the thrust axis
(Eq. 12). Here: the rate matrix of Eq. (6), which only this paper's attitude law needs.
"""

from __future__ import annotations

import math

import numpy as np


def rate_matrix(phi: float, gamma: float) -> np.ndarray:
    """W of Eq. (6) for the R of Eq. (1): Omega = W (Phi' + e1 theta'), body components.

    (Eq. (8) prints W(alpha + theta) of a 3-2-1 sequence; it is not the rate matrix of Eq. (1),
    and it is not the identity at Phi = 0 that the linearisation, Eq. (26), uses.)"""
    cp, sp = math.cos(phi), math.sin(phi)
    cg, sg = math.cos(gamma), math.sin(gamma)
    return np.array([[cg * cp, sg, 0.0], [-sg * cp, cg, 0.0], [sp, 0.0, 1.0]])


def euler_rates(euler, omega_body) -> tuple[float, float, float]:
    """W^{-1} Omega = Phi' + e1 theta' (Eq. 6), closed form of the inverse of `rate_matrix`."""
    _, phi, gamma = euler
    w1, w2, w3 = omega_body
    cp, sp = math.cos(phi), math.sin(phi)
    cg, sg = math.cos(gamma), math.sin(gamma)
    a = (cg * w1 - sg * w2) / cp
    return a, sg * w1 + cg * w2, w3 - sp * a

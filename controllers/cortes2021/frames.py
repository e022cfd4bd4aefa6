"""The frames of Cortes-Martinez, Kumar & Rodriguez-Cortes (2021), Sec. 2, in mjlander's terms.

Inertial frame O-X_i Y_i Z_i (Fig. 2), X_i along the Moon's spin axis: X_i = pci z, Y_i = pci x,
Z_i = pci y (right-handed). Cylindrical coordinates p = (x, r, theta): x along X_i, r the distance
from the X_i axis, theta from Y_i toward Z_i. Local frame O-X_L Y_L Z_L (Fig. 3): unit vectors
(x_hat, r_hat, theta_hat). Attitude: Eq. (1), R = R_z(gamma) R_y(phi) R_x(alpha), the matrices as
printed (they take local components to body components). Body x is the thrust axis (Eq. 12).

Pure numpy; the plant (initial state, sensor noise) and the controller both use this module.
"""

from __future__ import annotations

import math

import numpy as np


def local_axes_pci(theta: float) -> np.ndarray:
    """Columns x_hat, r_hat, theta_hat of the local frame, pci components."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[0.0, c, -s], [0.0, s, c], [1.0, 0.0, 0.0]])


def cylindrical_from_pci(r_pci_m, v_pci_mps) -> tuple[np.ndarray, np.ndarray]:
    """(x, r, theta) [m, m, rad] and (x', r', theta') [m/s, m/s, rad/s] of a pci state."""
    px, py, pz = (float(a) for a in r_pci_m)
    vx, vy, vz = (float(a) for a in v_pci_mps)
    rho2 = px * px + py * py
    rho = math.sqrt(rho2)
    return (np.array([pz, rho, math.atan2(py, px)]),
            np.array([vz, (px * vx + py * vy) / rho, (px * vy - py * vx) / rho2]))


def pci_from_cylindrical(p, p_dot) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of `cylindrical_from_pci`: v = x' x_hat + r' r_hat + r theta' theta_hat."""
    x, r, theta = (float(a) for a in p)
    xd, rd, thd = (float(a) for a in p_dot)
    axes = local_axes_pci(theta)
    return axes @ np.array([x, r, 0.0]), axes @ np.array([xd, rd, r * thd])


def euler_matrix(alpha: float, phi: float, gamma: float) -> np.ndarray:
    """Eq. (1): R = R_z(gamma) R_y(phi) R_x(alpha), local components -> body components."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    cp, sp = math.cos(phi), math.sin(phi)
    cg, sg = math.cos(gamma), math.sin(gamma)
    return np.array([
        [cg * cp, cg * sp * sa + sg * ca, -cg * sp * ca + sg * sa],
        [-sg * cp, -sg * sp * sa + cg * ca, sg * sp * ca + cg * sa],
        [sp, -cp * sa, cp * ca]])


def euler_from_matrix(rot: np.ndarray) -> np.ndarray:
    """(alpha, phi, gamma) [rad] of Eq. (1) from R (singular at phi = +-90 deg, Sec. 2)."""
    return np.array([math.atan2(-rot[2, 1], rot[2, 2]),
                     math.asin(max(-1.0, min(1.0, rot[2, 0]))),
                     math.atan2(-rot[1, 0], rot[0, 0])])


def rate_matrix(phi: float, gamma: float) -> np.ndarray:
    """W of Eq. (6) for the R of Eq. (1): Omega = W (Phi' + e1 theta'), body components.

    (Eq. (8) prints W(alpha + theta) of a 3-2-1 sequence; it is not the rate matrix of Eq. (1),
    and it is not the identity at Phi = 0 that the linearisation, Eq. (26), uses.)"""
    cp, sp = math.cos(phi), math.sin(phi)
    cg, sg = math.cos(gamma), math.sin(gamma)
    return np.array([[cg * cp, sg, 0.0], [-sg * cp, cg, 0.0], [sp, 0.0, 1.0]])


def euler_rates(euler, omega_body) -> np.ndarray:
    """W^{-1} Omega = Phi' + e1 theta' (Eq. 6), closed form of the inverse of `rate_matrix`."""
    _, phi, gamma = euler
    w1, w2, w3 = omega_body
    cp, sp = math.cos(phi), math.sin(phi)
    cg, sg = math.cos(gamma), math.sin(gamma)
    a = (cg * w1 - sg * w2) / cp
    return np.array([a, sg * w1 + cg * w2, w3 - sp * a])


def body_to_pci(theta: float, euler) -> np.ndarray:
    """Rotation matrix taking body components to pci components."""
    return local_axes_pci(theta) @ euler_matrix(*euler).T


def euler_from_body_to_pci(theta: float, rot_body_to_pci: np.ndarray) -> np.ndarray:
    """(alpha, phi, gamma) of a body -> pci rotation seen from the local frame at theta."""
    return euler_from_matrix(rot_body_to_pci.T @ local_axes_pci(theta))

"""Quaternion-based nonlinear reduced-attitude control (Pontani et al. 2023, Section 5).

Frames: ``N`` the inertial frame (pci), ``B`` the body frame (x = thrust axis iota), ``C`` the
commanded frame of Eq. (37). R_X<-Y maps Y components to X components. Quaternions here are the
paper's (scalar q0 first, vector q), whose attitude matrix is Eq. (40):
R(q) = (q0^2 - q.q) I + 2 q q^T - 2 q0 [q x].
"""

from __future__ import annotations

import math

import numpy as np


def gains(natural_frequency_radps: float, damping_ratio: float) -> tuple[float, float]:
    """Eq. (57): c1 = 2 wn^2, c2 = zeta / wn (A^-1 = c1 I, B = c2 I of Eq. 55)."""
    return 2.0 * natural_frequency_radps ** 2, damping_ratio / natural_frequency_radps


def attitude_matrix(q0: float, q: np.ndarray) -> np.ndarray:
    """Eq. (40): the rotation matrix of the Euler parameters {q0, q}."""
    qx = np.array([[0.0, -q[2], q[1]], [q[2], 0.0, -q[0]], [-q[1], q[0], 0.0]])
    return (q0 * q0 - q @ q) * np.eye(3) + 2.0 * np.outer(q, q) - 2.0 * q0 * qx


def quaternion_from_matrix(R: np.ndarray) -> tuple[float, np.ndarray]:
    """Inverse of Eq. (40) (Shepperd's method: the largest of 4 q_i^2 first), q0 >= 0."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    four_sq = (1.0 + tr, 1.0 + 2.0 * R[0, 0] - tr, 1.0 + 2.0 * R[1, 1] - tr, 1.0 + 2.0 * R[2, 2] - tr)
    i = max(range(4), key=four_sq.__getitem__)
    d = 2.0 * math.sqrt(max(four_sq[i], 0.0))  # = 4 |q_i|
    # 4 q0 q = (R23 - R32, R31 - R13, R12 - R21); 4 qi qj = Rij + Rji (Eq. 40)
    a = (R[1, 2] - R[2, 1], R[2, 0] - R[0, 2], R[0, 1] - R[1, 0])
    if i == 0:
        q = np.array([d / 4.0, a[0] / d, a[1] / d, a[2] / d])
    elif i == 1:
        q = np.array([a[0] / d, d / 4.0, (R[0, 1] + R[1, 0]) / d, (R[0, 2] + R[2, 0]) / d])
    elif i == 2:
        q = np.array([a[1] / d, (R[0, 1] + R[1, 0]) / d, d / 4.0, (R[1, 2] + R[2, 1]) / d])
    else:
        q = np.array([a[2] / d, (R[0, 2] + R[2, 0]) / d, (R[1, 2] + R[2, 1]) / d, d / 4.0])
    if q[0] < 0.0:
        q = -q
    return float(q[0]), q[1:]


def f_vector(q0: float, q: np.ndarray) -> np.ndarray:
    """Eq. (48): f(q0, q) = [0, q0 q2 + q1 q3, q0 q3 - q1 q2]."""
    return np.array([0.0, q0 * q[1] + q[0] * q[2], q0 * q[2] - q[0] * q[1]])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors: np.cross's result, without its generality's cost (it runs at every
    control tick)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def lyapunov(omega_E: np.ndarray, q: np.ndarray, c1: float) -> float:
    """Eq. (49) with A = I / c1: V = omega_E^T A omega_E / 2 + q2^2 + q3^2."""
    return 0.5 * float(omega_E @ omega_E) / c1 + q[1] ** 2 + q[2] ** 2


def control_torque(omega_body: np.ndarray, J: np.ndarray, J_dot: np.ndarray, R_BC: np.ndarray,
                   omega_C: np.ndarray, omega_dot_C: np.ndarray, c1: float, c2: float
                   ) -> tuple[np.ndarray, dict]:
    """Eq. (47) with A^-1 = c1 I, B = c2 I (Eq. 55), body components [N m].

    ``omega_body``: rate of B w.r.t. N in B; ``J``, ``J_dot``: 3x3 inertia and its rate about the
    CoM in B; ``R_BC``: R_B<-C = R_B<-N R_C<-N^T (Eq. 40); ``omega_C``, ``omega_dot_C``: commanded
    rate and its time derivative in C (Eq. 38). Returns the torque and the terms of Eqs. (40)-(49)
    (error quaternion, omega_E, f, V)."""
    q0, q = quaternion_from_matrix(R_BC)
    w_c_b = R_BC @ omega_C
    omega_E = omega_body - w_c_b                                   # Sec. 5.1: omega_E
    f = f_vector(q0, q)                                            # Eq. (48)
    torque = (cross3(omega_body, J @ omega_body) + J_dot @ omega_body
              + J @ (R_BC @ omega_dot_C - cross3(omega_E, w_c_b))
              - J @ (c1 * (c2 * omega_E + f)))                     # Eq. (47)
    return torque, {"q0": q0, "q": q, "omega_E": omega_E, "f": f, "V": lyapunov(omega_E, q, c1)}


def misalignment_rad(R_BC: np.ndarray) -> float:
    """Angle between iota and iota_C: acos of {R_B<-C}_11 (Eq. 41)."""
    return math.acos(max(-1.0, min(1.0, float(R_BC[0, 0]))))

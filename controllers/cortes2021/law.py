"""The high-order sliding-mode law of Cortes-Martinez 2021, Sec. 3.4 (Eqs. 12-14, 43-50).

U = (F, beta1, beta2) is the integral of U_d = -Theta^-1 (eta sigma + psi) (Eqs. 43-44), with
sigma = S' + zeta S (Eq. 48) and psi = rho tanh(rho sigma / delta) (Eq. 50).
"""

from __future__ import annotations

import math

import numpy as np


def thrust_body(u: np.ndarray) -> np.ndarray:
    """Eq. (12): F_a = F (c1 c2, c1 s2, s1), body components [N]."""
    f, b1, b2 = u
    return f * np.array([math.cos(b1) * math.cos(b2), math.cos(b1) * math.sin(b2), math.sin(b1)])


def torque_body(u: np.ndarray, lever_arm_m: float) -> np.ndarray:
    """Eq. (14): tau_a = F (0, l s1, -l c1 s2) for chi = (-l, 0, 0) [N m]."""
    f, b1, b2 = u
    return f * lever_arm_m * np.array([0.0, math.sin(b1), -math.cos(b1) * math.sin(b2)])


def jacobian_force(u: np.ndarray) -> np.ndarray:
    """J_T of Eq. (46) = d F_a / d U."""
    f, b1, b2 = u
    c1, s1, c2, s2 = math.cos(b1), math.sin(b1), math.cos(b2), math.sin(b2)
    return np.array([[c1 * c2, -s1 * c2 * f, -c1 * s2 * f],
                     [c1 * s2, -s1 * s2 * f, c1 * c2 * f],
                     [s1, c1 * f, 0.0]])


def jacobian_torque(u: np.ndarray, lever_arm_m: float) -> np.ndarray:
    """J_R of Eqs. (47)/(57) = d tau_a / d U (the paper's l = 1 m made explicit)."""
    f, b1, b2 = u
    c1, s1, c2, s2 = math.cos(b1), math.sin(b1), math.cos(b2), math.sin(b2)
    return lever_arm_m * np.array([[0.0, 0.0, 0.0],
                                   [s1, c1 * f, 0.0],
                                   [-c1 * s2, s1 * s2 * f, -c1 * c2 * f]])


def theta_matrix(k1t: np.ndarray, k1r: np.ndarray, mass_kg: float, r_m: float,
                 rot_local_to_body: np.ndarray, inertia_kgm2: np.ndarray, u: np.ndarray,
                 lever_arm_m: float) -> np.ndarray:
    """Eq. (45): Theta = (1/m_hat) K_1T K_r R^T J_T + K_1R J^-1 J_R, K_r = diag(1, 1, 1/r)."""
    trans = rot_local_to_body.T @ jacobian_force(u)
    trans[2] /= r_m
    return k1t @ trans / mass_kg + k1r @ (jacobian_torque(u, lever_arm_m) / inertia_kgm2[:, None])


def input_rate(theta: np.ndarray, sigma: np.ndarray, eta: float, rho: float,
               delta: float, thrust_N: float) -> np.ndarray:
    """Eqs. (44), (50): U_d = -Theta^-1 (eta sigma + rho tanh(rho sigma / delta)).

    Remark 2(b): at F = 0 Theta is singular (its gimbal columns carry F, Eqs. 46-47) and the law is
    not used: the gimbal is held, and F' is the least-squares solution of Theta U_d = -(eta sigma +
    psi) on Theta's F column alone, so that the thruster comes back on (and Eq. 44 with it) as soon
    as the F channel asks for thrust. The paper leaves the restart unspecified ("the controller could
    be turned on again once F != 0"): this rule is ours."""
    rhs = eta * sigma + rho * np.tanh(rho * sigma / delta)
    if thrust_N > 0.0:
        return -np.linalg.solve(theta, rhs)
    col = theta[:, 0]
    return np.array([-float(col @ rhs) / float(col @ col), 0.0, 0.0])

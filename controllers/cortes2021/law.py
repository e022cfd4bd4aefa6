"""The high-order sliding-mode law of Cortes-Martinez 2021, Sec. 3.4 (Eqs. 12-14, 43-50).

U = (F, beta1, beta2) is the integral of U_d = -Theta^-1 (eta sigma + psi) (Eqs. 43-44), with
sigma = S' + zeta S (Eq. 48) and psi = rho tanh(rho sigma / delta) (Eq. 50).
"""

from __future__ import annotations

import math

import numpy as np


def thrust_body(u) -> tuple[float, float, float]:
    """Eq. (12): F_a = F (c1 c2, c1 s2, s1), body components [N]."""
    f, b1, b2 = u
    c1 = math.cos(b1)
    return f * (c1 * math.cos(b2)), f * (c1 * math.sin(b2)), f * math.sin(b1)


def torque_body(u, lever_arm_m: float) -> tuple[float, float, float]:
    """Eq. (14): tau_a = F (0, l s1, -l c1 s2) for chi = (-l, 0, 0) [N m]."""
    f, b1, b2 = u
    fl = f * lever_arm_m
    return 0.0, fl * math.sin(b1), fl * (-math.cos(b1) * math.sin(b2))


def jacobian_force(u) -> list:
    """J_T of Eq. (46) = d F_a / d U (rows)."""
    f, b1, b2 = u
    c1, s1, c2, s2 = math.cos(b1), math.sin(b1), math.cos(b2), math.sin(b2)
    return [[c1 * c2, -s1 * c2 * f, -c1 * s2 * f],
            [c1 * s2, -s1 * s2 * f, c1 * c2 * f],
            [s1, c1 * f, 0.0]]


def jacobian_torque(u, lever_arm_m: float) -> list:
    """J_R of Eqs. (47)/(57) = d tau_a / d U (rows; the paper's l = 1 m made explicit)."""
    f, b1, b2 = u
    c1, s1, c2, s2 = math.cos(b1), math.sin(b1), math.cos(b2), math.sin(b2)
    lv = lever_arm_m
    return [[0.0, 0.0, 0.0],
            [lv * s1, lv * (c1 * f), 0.0],
            [lv * (-c1 * s2), lv * (s1 * s2 * f), lv * (-c1 * c2 * f)]]


def theta_matrix(k1t, k1r, mass_kg: float, r_m: float, rot_local_to_body, inertia_kgm2, u,
                 lever_arm_m: float) -> list:
    """Eq. (45): Theta = (1/m_hat) K_1T K_r R^T J_T + K_1R J^-1 J_R, K_r = diag(1, 1, 1/r); 3 x 3
    matrices as rows, in plain arithmetic (it runs at every tick)."""
    trans = _matmul(list(zip(*rot_local_to_body)), jacobian_force(u))
    t0, t1, t2 = trans[2]
    trans[2] = [t0 / r_m, t1 / r_m, t2 / r_m]
    torque = [[x / j, y / j, z / j]
              for (x, y, z), j in zip(jacobian_torque(u, lever_arm_m), inertia_kgm2)]
    return [[x / mass_kg + y for x, y in zip(rt, rr)]
            for rt, rr in zip(_matmul(k1t, trans), _matmul(k1r, torque))]


def _matmul(a, b) -> list:
    """a b of 3 x 3 matrices given as rows."""
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b
    return [[x * b00 + y * b10 + z * b20, x * b01 + y * b11 + z * b21, x * b02 + y * b12 + z * b22]
            for x, y, z in a]


def input_rate(theta, sigma, eta: float, rho: float, delta: float,
               thrust_N: float) -> tuple[float, float, float]:
    """Eqs. (44), (50): U_d = -Theta^-1 (eta sigma + rho tanh(rho sigma / delta)).

    Remark 2(b): at F = 0 Theta is singular (its gimbal columns carry F, Eqs. 46-47) and the law is
    not used: the gimbal is held, and F' is the least-squares solution of Theta U_d = -(eta sigma +
    psi) on Theta's F column alone, so that the thruster comes back on (and Eq. 44 with it) as soon
    as the F channel asks for thrust. The paper leaves the restart unspecified ("the controller could
    be turned on again once F != 0"): this rule is ours."""
    a = theta.tolist() if isinstance(theta, np.ndarray) else theta
    rhs = [-(eta * x + rho * math.tanh(rho * x / delta)) for x in sigma]
    if thrust_N > 0.0:
        return solve3(a, rhs)
    col = [row[0] for row in a]
    return (col[0] * rhs[0] + col[1] * rhs[1] + col[2] * rhs[2]) / (
        col[0] * col[0] + col[1] * col[1] + col[2] * col[2]), 0.0, 0.0


def solve3(a, b) -> tuple[float, float, float]:
    """x of a x = b for a 3 x 3 a (rows), by Gaussian elimination with partial pivoting (as LAPACK's
    gesv), in plain arithmetic."""
    m = [[*row, v] for row, v in zip(a, b)]
    for k in range(3):
        p = k
        for i in range(k + 1, 3):
            if abs(m[i][k]) > abs(m[p][k]):
                p = i
        m[k], m[p] = m[p], m[k]
        pivot = m[k]
        if pivot[k] == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        for i in range(k + 1, 3):
            row = m[i]
            f = row[k] / pivot[k]
            for j in range(k, 4):
                row[j] -= f * pivot[j]
    x2 = m[2][3] / m[2][2]
    x1 = (m[1][3] - m[1][2] * x2) / m[1][1]
    return (m[0][3] - m[0][1] * x1 - m[0][2] * x2) / m[0][0], x1, x2

"""The LQR-based sliding surface of Cortes-Martinez 2021, Secs. 3.3-3.3.2 (Eqs. 25-42).

Error state (Eq. 28): X1 = (x, r, theta, r', theta', alpha, phi, gamma, omega1) unactuated, X2 =
(x', omega2, omega3) actuated, each the measured (or estimated) value minus the reference.

Linear model, from Eqs. (25)-(27) about the hover point (Eq. 23) with alpha_r = 0 after the change of
variables (32): r'' = (F_r/m) gamma_L, theta'' = -(F_r/(m r_r)) phi_L, alpha' = -theta' + omega1, and
X2L = (x', omega2L, omega3L) the virtual input of (35). Its controllable part (rank 7) has the states
of Sec. 3.3.1, z3..z9 = T_hat X1L, with

    z3 = r, z4 = (alpha - theta)/sqrt(2), z5 = -theta', z6 = -r', z7 = gamma_L, z8 = phi_L, z9 = x.

The paper prints z4 = (theta - alpha/sqrt 2) and a matrix A_c whose signs do not all agree with these
z's (or with any one choice of signs): the sign of each z only flips the matching column of K_lqr, and
the feedback K_lqr T_hat is the same whatever the signs. T_hat's rows are orthonormal (MATLAB's
ctrbf, which the printed 2^(-3/2) entries of A_uc suggest, gives such a basis).

Sliding surface, Eqs. (38)-(41): S = K_a X2 + R_x(alpha) K_lqr T_hat X1L, X1L with (phi_L, gamma_L) =
R_alpha^T (phi, gamma) (Eq. 32); Eq. (39) prints X1 where Eq. (38), from which it comes, has X1L.

Eq. (39) does not give Eq. (38) on S = 0 unless K_a = I: it gives X2 = -K_a^-1 R_x K_lqr T_hat X1L,
the LQR feedback with its rows divided by (5, 14, 2), a loop the LQR did not design (`reduced_loop`).
``form = "eq38"`` (deviation C7) weighs the whole surface instead, S = K_a (X2 + R_x K_lqr T_hat X1L),
on which X2 is Eq. (38)'s feedback (`row_weights`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

N_X1, N_X = 9, 12
# index of each error component in X = (X1, X2)
IX, IR, ITH, IRD, ITHD, IAL, IPH, IGA, IW1, IXD, IW2, IW3 = range(N_X)


def linear_model(thrust_ref_N: float, mass_kg: float, r_ref_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A_11L (9 x 9) and A_12L (9 x 3) of Eq. (35), alpha_r = 0."""
    a = np.zeros((N_X1, N_X1))
    a[IR, IRD] = 1.0
    a[ITH, ITHD] = 1.0
    a[IRD, IGA] = thrust_ref_N / mass_kg  # Eq. (30): A_2 with alpha_r = 0
    a[ITHD, IPH] = -thrust_ref_N / (mass_kg * r_ref_m)  # Eq. (30): A_3
    a[IAL, ITHD] = -1.0  # Eq. (26)
    a[IAL, IW1] = 1.0
    b = np.zeros((N_X1, 3))
    b[IX, 0] = 1.0
    b[IPH, 1] = 1.0
    b[IGA, 2] = 1.0
    return a, b


def controllable_basis() -> np.ndarray:
    """T_hat (7 x 9): the controllable states z3..z9 of Sec. 3.3.1 (see the module text)."""
    t = np.zeros((7, N_X1))
    t[0, IR] = 1.0
    t[1, IAL], t[1, ITH] = 1.0 / math.sqrt(2.0), -1.0 / math.sqrt(2.0)
    t[2, ITHD] = -1.0
    t[3, IRD] = -1.0
    t[4, IGA] = 1.0
    t[5, IPH] = 1.0
    t[6, IX] = 1.0
    return t


def lqr_gain(thrust_ref_N: float, mass_kg: float, r_ref_m: float, q_diag, r_diag) -> np.ndarray:
    """K_lqr (3 x 7) of Eq. (37) for the controllable pair (T_hat A_11L T_hat^T, T_hat A_12L)."""
    a, b = linear_model(thrust_ref_N, mass_kg, r_ref_m)
    t = controllable_basis()
    a_c, b_c = t @ a @ t.T, t @ b
    q, r = np.diag(np.asarray(q_diag, float)), np.diag(np.asarray(r_diag, float))
    p = scipy.linalg.solve_continuous_are(a_c, b_c, q, r)
    return np.linalg.solve(r, b_c.T @ p)


SURFACE_FORMS = ("eq39", "eq38")


def row_weights(form: str, k_a) -> tuple[tuple, tuple]:
    """(the K_a inside Gamma, the weights of S's rows outside it) for the surface form: "eq39" as
    printed, S = K_a X2 + R_x K_lqr T_hat X1L; "eq38" (C7), S = K_a (X2 + R_x K_lqr T_hat X1L)."""
    if form not in SURFACE_FORMS:
        raise ValueError(f"surface_form must be one of {SURFACE_FORMS}, got {form!r}")
    k_a = tuple(float(k) for k in k_a)
    return (k_a, (1.0, 1.0, 1.0)) if form == "eq39" else ((1.0, 1.0, 1.0), k_a)


def reduced_loop(k_lqr: np.ndarray, k_a, thrust_ref_N: float, mass_kg: float,
                 r_ref_m: float) -> np.ndarray:
    """The controllable part on S = 0 (alpha = 0) of the form with K_a inside: T_hat (A_11L -
    A_12L K_a^-1 K_lqr T_hat) T_hat^T (7 x 7); K_a = I gives Eq. (38)'s loop A_c - B_c K_lqr."""
    a, b = linear_model(thrust_ref_N, mass_kg, r_ref_m)
    t = controllable_basis()
    return t @ (a - b @ np.linalg.solve(np.diag(np.asarray(k_a, float)), k_lqr @ t)) @ t.T


def gamma_matrix(k_t: np.ndarray, k_a, alpha: float) -> np.ndarray:
    """Gamma (3 x 12) of Eq. (41) at roll alpha, acting on X1 (not X1L): S = Gamma X.

    k_t = K_lqr T_hat (3 x 9, on X1L)."""
    c, s = math.cos(alpha), math.sin(alpha)
    g1 = k_t.copy()
    # X1L = L(alpha) X1: phi_L = c phi - s gamma, gamma_L = s phi + c gamma (Eq. 32)
    g1[:, IPH] = c * k_t[:, IPH] + s * k_t[:, IGA]
    g1[:, IGA] = -s * k_t[:, IPH] + c * k_t[:, IGA]
    # R_x(alpha) = blockdiag(1, R_alpha), R_alpha = [[c, s], [-s, c]] (Eq. 34)
    out = np.zeros((3, N_X))
    out[0, :N_X1] = g1[0]
    out[1, :N_X1] = c * g1[1] + s * g1[2]
    out[2, :N_X1] = -s * g1[1] + c * g1[2]
    out[(0, 1, 2), (IXD, IW2, IW3)] = k_a
    return out


def surface_and_rate(k_t: np.ndarray, k_a, alpha: float, x, x_dot) -> tuple[list, list]:
    """S = Gamma X and S' = Gamma X' (Eq. 41) without forming Gamma: R_x(alpha) K_t L(alpha) X1 +
    K_a X2 for both 12-vectors at once (`gamma_matrix`'s product, in plain arithmetic beside one
    matrix product)."""
    c, s = math.cos(alpha), math.sin(alpha)
    x1l = []
    for v in (x, x_dot):
        v1 = list(v[:N_X1])
        v1[IPH], v1[IGA] = c * v[IPH] - s * v[IGA], s * v[IPH] + c * v[IGA]  # Eq. (32)
        x1l.append(v1)
    (t0, t0d), (t1, t1d), (t2, t2d) = (k_t @ np.array(x1l).T).tolist()
    k1, k2, k3 = k_a
    return ([t0 + k1 * x[IXD], c * t1 + s * t2 + k2 * x[IW2], c * t2 - s * t1 + k3 * x[IW3]],
            [t0d + k1 * x_dot[IXD], c * t1d + s * t2d + k2 * x_dot[IW2],
             c * t2d - s * t1d + k3 * x_dot[IW3]])


def input_gains(k_t_columns, k_a, alpha: float) -> tuple[list, list]:
    """`split` of `gamma_matrix` (K_1T, K_1R of Eq. 49, as rows) from the columns of K_t it needs,
    ``k_t[:, (IRD, ITHD, IW1)]`` as rows: those of r', theta', omega1, which L(alpha) does not
    touch, turned by R_x(alpha) (Eq. 34)."""
    c, s = math.cos(alpha), math.sin(alpha)
    (a0, b0, w0), (a1, b1, w1), (a2, b2, w2) = k_t_columns
    k1, k2, k3 = k_a
    return ([[k1, a0, b0], [0.0, c * a1 + s * a2, c * b1 + s * b2], [0.0, c * a2 - s * a1, c * b2 - s * b1]],
            [[w0, 0.0, 0.0], [c * w1 + s * w2, k2, 0.0], [c * w2 - s * w1, 0.0, k3]])


def split(gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """K_1T = [c10, c4, c5] and K_1R = [c9, c11, c12] of Eq. (49) (the rest is K_2)."""
    return gamma[:, (IXD, IRD, ITHD)], gamma[:, (IW1, IW2, IW3)]

"""Embedded Model Control of the horizontal and vertical motion, Canuto et al. (2013) Sec. 2.

Horizontal, per axis (Eqs. 50-51): x_c = [x, v, q, w], x_c' = A x_c + B u + H d_m with
A = [[0,1,0,0],[0,0,a_bz,0],[0,0,0,1],[0,0,0,0]], B = [0, b_m, 0, 1], H = [0, 0, 0, 1], and the
disturbance d_m = x_m + w_m, x_m' = w_d a random drift (epsilon -> 0 in Eq. 50).

The noise estimator (ours: the paper leaves it to its Refs. [19-20, 22]) is the discrete-time
embedded model of the 5-state (x_c, x_m) at the control period T, exact zero-order-hold
discretisation, driven by the command and by the noise estimated from the measurement residual:

    xi(k+1) = F(a, b) xi(k) + G(a, b) u(k) + L (y(k) - C xi(k)),    y = [x, v, q, w] (navigation),

L placed once (design a_bz = g, b_m at the initial mass) so that F - L C has the eigenvalues
exp(-2 pi f_i T) of the scenario's ``estimator_frequencies_hz``. The control law (54) uses the model
state: u = u_ref + K e - p x_m, e = x_ref - x - Q x_m (Eq. 52), Q = [0, 0, q3, 0], q3 = -b_m/a_bz,
p = 1 (Eq. 57 with the paper's p ~ 1, q3' dropped), K from Eq. (64) for the eigenvalues (68).

Vertical (ours, with the paper's Eq. 49 random drift x_d): z' = v_z, v_z' = nu + x_d with nu the
known acceleration c a_bz - B_z a_bx - g of Eq. (26); the same estimator structure on (z, v_z, x_d)
and a PD law around the guidance reference with x_d cancelled.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import place_poles


def gains_eq64(a_bz: float, b_m: float, coeffs: np.ndarray) -> np.ndarray:
    """K = [k1..k4] of Eq. (64) for P(lambda) = lambda^4 + c3 lambda^3 + ... + c0 (Eq. 63)."""
    c3, c2, c1, c0 = coeffs[1:]
    return np.array([c0 / a_bz, c1 / a_bz, c2 - c0 * b_m / a_bz, c3 - c1 * b_m / a_bz])


def eigenvalues_eq68(f_u_hz: float) -> np.ndarray:
    lam = -2.0 * math.pi * f_u_hz
    return np.array([lam, lam, lam / 10.0, lam / 10.0])  # Eq. (68)


def chain_matrices(a_bz: float, b_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A and B of Eq. (51)."""
    a = np.zeros((4, 4))
    a[0, 1], a[1, 2], a[2, 3] = 1.0, a_bz, 1.0
    return a, np.array([0.0, b_m, 0.0, 1.0])


def discretise(a: np.ndarray, b: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold F = exp(A T), G = int_0^T exp(A s) ds B, for a nilpotent A (the chains
    here are strictly upper triangular): the series end after n terms, so both are exact."""
    n = a.shape[0]
    f, g = np.eye(n), np.zeros(n)
    term = np.eye(n)  # A^k T^k / k!
    for k in range(n):
        g += term @ b * (period_s / (k + 1))
        term = term @ a * (period_s / (k + 1))
        f = f + term
    if np.any(term):
        raise ValueError("discretise: A is not nilpotent")
    return f, g


def _extended(a_bz: float, b_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(x_c, x_m): Eq. (50) with the drift state appended (H = [0, 0, 0, 1])."""
    a4, b4 = chain_matrices(a_bz, b_m)
    a = np.zeros((5, 5))
    a[:4, :4], a[3, 4] = a4, 1.0
    return a, np.append(b4, 0.0)


def estimator_gain(f: np.ndarray, c: np.ndarray, period_s: float, freqs_hz) -> np.ndarray:
    """L such that F - L C has the eigenvalues exp(-2 pi f_i T)."""
    poles = np.exp(-2.0 * math.pi * np.asarray(freqs_hz, float) * period_s)
    return place_poles(f.T, c.T, poles).gain_matrix.T


class HorizontalAxis:
    """One horizontal axis: embedded model, noise estimator and control law (54)."""

    C = np.hstack([np.eye(4), np.zeros((4, 1))])

    def __init__(self, period_s: float, f_u_hz: float, estimator_freqs_hz, a_design: float,
                 b_design: float, u_limit: float):
        self.T = float(period_s)
        self.coeffs = np.real(np.poly(eigenvalues_eq68(f_u_hz)))  # [1, c3, c2, c1, c0]
        f, _ = discretise(*_extended(a_design, b_design), self.T)
        self.L = estimator_gain(f, self.C, self.T, estimator_freqs_hz)
        self.u_limit = float(u_limit)
        self.xi = np.zeros(5)

    def start(self, y: np.ndarray) -> None:
        self.xi = np.append(np.asarray(y, float), 0.0)

    def step(self, y: np.ndarray, ref: np.ndarray, u_ref: float, a_bz: float, b_m: float) -> float:
        """Command u (angular acceleration of q) for this period; advances the model to k + 1."""
        k = gains_eq64(a_bz, b_m, self.coeffs)
        q3 = -b_m / a_bz  # Eq. (57)
        x_m = self.xi[4]
        e = ref - self.xi[:4] - np.array([0.0, 0.0, q3, 0.0]) * x_m  # Eq. (52)
        u = u_ref + k @ e - 1.0 * x_m  # Eq. (54), p = 1
        u = min(max(u, -self.u_limit), self.u_limit)
        self.advance(y, u, a_bz, b_m)
        return u

    def advance(self, y: np.ndarray, u: float, a_bz: float, b_m: float) -> None:
        f, g = discretise(*_extended(a_bz, b_m), self.T)
        residual = np.asarray(y, float) - self.C @ self.xi
        self.xi = f @ self.xi + g * u + self.L @ residual


class VerticalAxis:
    """z' = v, v' = nu + x_d, x_d' = w: estimator on (z, v), PD law with x_d cancelled."""

    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

    def __init__(self, period_s: float, f_hz: float, estimator_freqs_hz):
        self.T = float(period_s)
        self.F = np.array([[1.0, self.T, 0.5 * self.T ** 2], [0.0, 1.0, self.T], [0.0, 0.0, 1.0]])
        self.G = np.array([0.5 * self.T ** 2, self.T, 0.0])
        self.L = estimator_gain(self.F, self.C, self.T, estimator_freqs_hz)
        w = 2.0 * math.pi * f_hz
        self.k_z, self.k_v = w * w, 2.0 * w  # critically damped pair
        self.xi = np.zeros(3)

    def start(self, z: float, v: float) -> None:
        self.xi = np.array([z, v, 0.0])

    def command(self, z_ref: float, v_ref: float, u_ref: float) -> float:
        """nu: the known vertical acceleration to ask for (x_d cancelled)."""
        return u_ref + self.k_z * (z_ref - self.xi[0]) + self.k_v * (v_ref - self.xi[1]) - self.xi[2]

    def advance(self, z: float, v: float, nu: float) -> None:
        residual = np.array([z, v]) - self.C @ self.xi
        self.xi = self.F @ self.xi + self.G * nu + self.L @ residual

"""Closed-form terminal guidance laws in a flat local frame with constant gravity.

Frame: any right-handed frame with z up at the target (the controllers use east-north-up at the
landing site). ``r``, ``v``: position and velocity relative to the ground [m, m/s]; ``r_t``, ``v_t``
the aim state; ``g`` gravity's magnitude [m/s^2] (acting along -z). Each law returns the
acceleration the engines must give (gravity already taken out) [m/s^2].
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY_DIR = np.array([0.0, 0.0, -1.0])


def zem_zev_accel(r, v, r_t, v_t, g: float, t_go: float) -> np.ndarray:
    """Guo, Hawkins & Wie (2013) Eq. (9)-(11), the energy-optimal feedback law:
    a = 6 ZEM / t_go^2 - 2 ZEV / t_go, ZEM = r_t - (r + v t_go + g t_go^2 / 2), ZEV = v_t - (v + g t_go)."""
    g_vec = g * GRAVITY_DIR
    zem = np.asarray(r_t) - (np.asarray(r) + np.asarray(v) * t_go + 0.5 * g_vec * t_go ** 2)
    zev = np.asarray(v_t) - (np.asarray(v) + g_vec * t_go)
    return 6.0 * zem / t_go ** 2 - 2.0 * zev / t_go


def zem_zev_time_to_go(r, v, r_t, g: float) -> float:
    """Energy-optimal free final time (D'Souza 1997, as used by Guo, Hawkins & Wie 2013 Eq. 14):
    the largest real root of g^2 t^4 - 4 |v|^2 t^2 - 24 (v . dr) t - 36 |dr|^2 = 0, dr = r - r_t
    (derived for a rest target; used here with the aim point's small descent rate)."""
    dr = np.asarray(r, float) - np.asarray(r_t, float)
    v = np.asarray(v, float)
    roots = np.roots([g * g, 0.0, -4.0 * (v @ v), -24.0 * (v @ dr), -36.0 * (dr @ dr)])
    real = [z.real for z in roots if abs(z.imag) <= 1e-9 * max(1.0, abs(z)) and z.real > 0.0]
    return max(real) if real else 0.0


def polynomial_accel(r, v, r_t, v_t, a_t, g: float, t_go: float) -> np.ndarray:
    """Klumpp (1974) Apollo descent guidance with a quadratic acceleration profile in time to go
    meeting the target position, velocity and acceleration: the total acceleration now is
    a_t - 6 (v + v_t) / t_go + 12 (r_t - r) / t_go^2; the engines give it less gravity."""
    a_total = (np.asarray(a_t) - 6.0 * (np.asarray(v) + np.asarray(v_t)) / t_go
               + 12.0 * (np.asarray(r_t) - np.asarray(r)) / t_go ** 2)
    return a_total - g * GRAVITY_DIR


def polynomial_time_to_go(r_z: float, v_z: float, r_tz: float, v_tz: float, a_tz: float,
                          j_tz: float) -> float:
    """Klumpp (1974): t_go from the target jerk on one axis: the quadratic profile's jerk at t_go
    is j_t = (6 a_t t^2 - (6 v + 18 v_t) t + 24 (r_t - r)) / t^3, solved for the smallest positive
    t (with j_t = 0 a quadratic, else a cubic). Here applied to the vertical axis."""
    coeffs = [j_tz, -6.0 * a_tz, 6.0 * v_z + 18.0 * v_tz, -24.0 * (r_tz - r_z)]
    while coeffs and coeffs[0] == 0.0:
        coeffs = coeffs[1:]
    roots = np.roots(coeffs) if len(coeffs) > 1 else []
    real = [z.real for z in roots if abs(z.imag) <= 1e-9 * max(1.0, abs(z)) and z.real > 0.0]
    return min(real) if real else math.inf

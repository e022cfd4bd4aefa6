"""Reference trajectories (ours: the paper leaves guidance out, Sec. 0 and 2.2).

Vertical: quartic polynomial braking from (z0, v0, u_z = 0) to (z_f, v_f, u_z = 0) in
T = 2 (z0 - z_f) / |v0 + v_f|: v(s) = v0 + (v_f - v0)(3 s^2 - 2 s^3), s = t / T, so the braking
acceleration u_z = 6 (v_f - v0) s (1 - s) / T peaks at 1.5 (v_f - v0) / T, kept inside Eq. (32).
After T the reference descends at v_f.

Horizontal, per P-rotated axis: the degree-7 polynomial x(t) from the initial position, velocity,
acceleration and jerk to rest at T: x = x_f (the site O, x_f = 0, or a site the hazard chain
chose) and v = a = j = 0; the tilt reference is q = x'' / a_bz, w = x''' / a_bz,
u = x'''' / a_bz (Eq. 27 with a_q neglected), zero after T. The end is the paper's terminal
state: zero tilt (q_f of Eq. 69, Tab. 1), hence a = a_bz q = 0, zero velocity (v_f of Eq. 69),
and j = a_bz w = 0 (no tilt rate left).
"""

from __future__ import annotations

import math

import numpy as np


class VerticalQuartic:
    def __init__(self, z0: float, v0: float, z_f: float, v_f: float):
        if not (v0 < 0.0 and v_f < 0.0 and z0 > z_f):
            raise ValueError(f"vertical guidance needs a descent: z0 {z0:.1f} > z_f {z_f:.1f} m, "
                             f"v0 {v0:.2f} and v_f {v_f:.2f} m/s < 0")
        self.z0, self.v0, self.z_f, self.v_f = z0, v0, z_f, v_f
        self.T = 2.0 * (z0 - z_f) / -(v0 + v_f)
        self.dv = v_f - v0

    def at(self, t: float) -> tuple[float, float, float]:
        """(z, v_z, u_z) at t from the start."""
        if t >= self.T:
            return self.z_f + self.v_f * (t - self.T), self.v_f, 0.0
        s = max(t, 0.0) / self.T
        z = self.z0 + self.v0 * t + self.dv * self.T * (s ** 3 - 0.5 * s ** 4)
        return z, self.v0 + self.dv * (3 * s * s - 2 * s ** 3), 6.0 * self.dv * s * (1 - s) / self.T


class HorizontalSeptic:
    """x(t) = sum c_i t^i, i = 0..7, per axis (columns), at rest at x_f (default 0) at T."""

    def __init__(self, x0: np.ndarray, v0: np.ndarray, a0: np.ndarray, j0: np.ndarray, T: float,
                 x_f: np.ndarray | None = None):
        self.T = float(T)
        rows = [_derivative_row(0.0, d) for d in range(4)] + [_derivative_row(T, d) for d in range(4)]
        self.rest = np.zeros((5, len(x0)))  # x_f and zero derivatives: the reference after T
        if x_f is not None:
            self.rest[0] = x_f
        rhs = np.vstack([x0, v0, a0, j0, self.rest[:4]])
        self.coef = np.linalg.solve(np.array(rows), rhs)

    def at(self, t: float) -> np.ndarray:
        """(5, n_axes): x and its derivatives 1..4 at t (at rest at x_f after T)."""
        if t >= self.T:
            return self.rest.copy()
        return np.array([_derivative_row(t, d) for d in range(5)]) @ self.coef


def _derivative_row(t: float, d: int) -> list[float]:
    """d-th time derivative of [1, t, ..., t^7]."""
    return [math.perm(i, d) * t ** (i - d) if i >= d else 0.0 for i in range(8)]

"""Phase 1: locally-flat near-optimal guidance (Pontani, Celani & Carletta 2023, Section 3, Appendix).

Every Delta t_S the state is projected to locally flat coordinates (Eqs. 12-15), the minimum-time
problem (19) with the boundary conditions (18) is reduced to the five equations (33) in t_go and the
four scaled costates, which are solved with scipy from the guess (34), using the closed-form state
solution of the Appendix (Eqs. 61-76). The thrust direction (36), the commanded frame (37) and its
angular velocity and acceleration (38) follow in closed form inside the guidance interval.

Frames: ``pci`` Moon-centred inertial (c1, c2, c3), c3 the spin axis; ``flat`` the locally flat
frame (x_k, y_k, z_k) of the sampling time t_k, obtained from pci by R3(xi_k) (Sec. 3.3): x_k the
projection of the position on the equatorial plane, y_k the transverse direction, z_k = c3.
Time inside the closed form is measured from t_k (t_0 = 0 in the Appendix). SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from .attitude import cross3

# ---- Eqs. (12)-(15): local projection ---------------------------------------------------------


@dataclass(frozen=True)
class FlatState:
    """Locally flat state at t_k (Eqs. 14-15) and the angles that define the flat frame."""

    x_m: float
    y_m: float
    z_m: float
    vx_mps: float
    vy_mps: float
    vz_mps: float
    xi_rad: float  # right ascension xi_k
    phi_rad: float  # declination phi_k

    @property
    def vector(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m, self.vx_mps, self.vy_mps, self.vz_mps])


def spherical(r_pci_m: np.ndarray, v_pci_mps: np.ndarray) -> tuple[float, float, float, float,
                                                                      float, float]:
    """(r, xi, phi, v_r, v_t, v_n) of Sec. 2.1 from a pci position and velocity."""
    x, y, z = (float(c) for c in r_pci_m)
    r = math.sqrt(x * x + y * y + z * z)
    xi = math.atan2(y, x)
    phi = math.asin(z / r)
    r_hat = np.array([math.cos(phi) * math.cos(xi), math.cos(phi) * math.sin(xi), math.sin(phi)])
    t_hat = np.array([-math.sin(xi), math.cos(xi), 0.0])  # parallel to the (c1, c2) plane
    n_hat = np.cross(r_hat, t_hat)
    v = np.asarray(v_pci_mps, float)
    return r, xi, phi, float(v @ r_hat), float(v @ t_hat), float(v @ n_hat)


def project(r_pci_m: np.ndarray, v_pci_mps: np.ndarray) -> FlatState:
    """Eqs. (12)-(15): position and velocity in the locally flat frame of t_k."""
    r, xi, phi, v_r, v_t, v_n = spherical(r_pci_m, v_pci_mps)
    cp, sp = math.cos(phi), math.sin(phi)
    return FlatState(
        x_m=r * cp, y_m=0.0, z_m=r * sp,                       # Eq. (14)
        vx_mps=v_r * cp - v_n * sp, vy_mps=v_t, vz_mps=v_r * sp + v_n * cp,  # Eqs. (13), (15)
        xi_rad=xi, phi_rad=phi)


def flat_to_pci(xi_rad: float) -> np.ndarray:
    """Columns: x_k, y_k, z_k in pci components (the transpose of R3(xi_k), Eq. 36)."""
    c, s = math.cos(xi_rad), math.sin(xi_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ---- Eq. (35): thrust acceleration over the guidance interval ---------------------------------

def mean_thrust_acceleration(n_k_mps2: float, exhaust_velocity_mps: float, dt_s: float) -> float:
    """Eq. (35): average of n_k c / (c - n_k (t - t_k)) over [t_k, t_k + dt]."""
    c = exhaust_velocity_mps
    return -c / dt_s * math.log(1.0 - n_k_mps2 / c * dt_s)


# ---- Appendix, Eqs. (61)-(76): closed-form state solution ---------------------------------------

class ClosedForm:
    """State (32) under the costate-defined thrust angles (29)-(31), with a_T and g constant.

    ``lam`` = (l1, l3, l4, l6): the scaled initial costates lambda~_{j,0} = lambda_{j,0} /
    lambda_{5,0} (lambda~_{5,0} = 1, lambda_{5,0} > 0: the minus sign of Eq. 30).
    """

    def __init__(self, lam: tuple[float, float, float, float], a_T_mps2: float, g_mps2: float):
        l1, l3, l4, l6 = (float(v) for v in lam)
        self.l1, self.l3, self.l4, self.l6 = l1, l3, l4, l6
        self.a, self.g = float(a_T_mps2), float(g_mps2)
        self.c1 = l1 * l1 + l3 * l3                       # Eq. (64)
        self.c2 = -2.0 * l1 * l4 - 2.0 * l3 * l6          # Eq. (64)
        self.c3 = l4 * l4 + 1.0 + l6 * l6                 # Eq. (64), lambda~_{5,0} = 1
        if not self.c1 > 0.0:
            raise ValueError("closed form needs lambda~_1,0 or lambda~_3,0 nonzero (c1 > 0)")
        self.sq1 = math.sqrt(self.c1)
        # S^2 = c1 t^2 + c2 t + c3 = c1 (u^2 + kappa) with u = (c2 + 2 c1 t) / (2 c1): kappa > 0
        self.kappa = (l1 * l6 - l3 * l4) ** 2 / self.c1 + 1.0  # = c3 - c2^2 / (4 c1), exactly
        # constant parts of Eqs. (68), (70), (74), (76)
        self.k1 = (self.c2 * l1 + 2.0 * self.c1 * l4) / (2.0 * self.c1 ** 1.5)
        self.k3 = (self.c2 * l3 + 2.0 * self.c1 * l6) / (2.0 * self.c1 ** 1.5)
        # The term Eqs. (74) and (76) lack as printed: integrating m1 of Eq. (68) term by term,
        #   int S dt = (2 c1 t + c2) S / (4 c1) + (4 c1 c3 - c2^2) / (8 c1^1.5) ln[...],
        #   int ln[...] dt = (2 c1 t + c2) ln[...] / (2 c1) - S / sqrt(c1),
        # gives the printed n1 plus l1 (4 c1 c3 - c2^2) / (8 c1^2.5) ln[...] = l1 kappa / (2 c1^1.5)
        # ln[...] (and the same with l3 in n3). Without it x(t), z(t) disagree with a numerical
        # integration of Eqs. (16)-(17) (tests/controllers/test_pontani2023.py); with it they agree to 1e-10.
        self.k_missing = self.kappa / (2.0 * self.c1 ** 1.5)

    def _s_log(self, t: float) -> tuple[float, float]:
        """sqrt(c1 t^2 + c2 t + c3) and ln[(c2 + 2 c1 t) / (2 sqrt c1) + sqrt(...)].

        The logarithm's argument u + sqrt(u^2 + kappa) (u = (c2 + 2 c1 t) / (2 sqrt c1)) is written
        as kappa / (sqrt(u^2 + kappa) - u) for u < 0: the same number, without cancellation."""
        c1, c2, c3 = self.c1, self.c2, self.c3
        s = math.sqrt(max(c1 * t * t + c2 * t + c3, 0.0))
        u = (c2 + 2.0 * c1 * t) / (2.0 * self.sq1)
        arg = u + s if u >= 0.0 else self.kappa / (s - u)
        return s, math.log(arg)

    def m_n(self, t: float) -> tuple[float, float, float, float, float, float]:
        """m1, m2, m3 (Eqs. 68-70) and n1, n2, n3 (Eqs. 74-76) at time t from t_k."""
        c1, c2 = self.c1, self.c2
        l1, l3, l4, l6 = self.l1, self.l3, self.l4, self.l6
        s, lg = self._s_log(t)
        w = c2 + 2.0 * c1 * t
        m1 = l1 / c1 * s - self.k1 * lg                                                 # Eq. (68)
        m2 = -lg / self.sq1                                                             # Eq. (69)
        m3 = l3 / c1 * s - self.k3 * lg                                                 # Eq. (70)
        n1 = ((3.0 * l1 * c2 + 4.0 * l4 * c1 + 2.0 * l1 * c1 * t) / (4.0 * c1 * c1) * s
              - (l1 * c2 + 2.0 * l4 * c1) * w / (4.0 * c1 ** 2.5) * lg
              + l1 * self.k_missing * lg)                                # Eq. (74), corrected
        n2 = s / c1 - w / (2.0 * c1 ** 1.5) * lg                                        # Eq. (75)
        n3 = ((3.0 * l3 * c2 + 4.0 * l6 * c1 + 2.0 * l3 * c1 * t) / (4.0 * c1 * c1) * s
              - (l3 * c2 + 2.0 * l6 * c1) * w / (4.0 * c1 ** 2.5) * lg
              + l3 * self.k_missing * lg)                                # Eq. (76), corrected
        return m1, m2, m3, n1, n2, n3

    def state(self, x0: np.ndarray, t: float) -> np.ndarray:
        """(x, y, z, v_x, v_y, v_z) at t from the flat state x0 at t = 0 (Eqs. 65-67, 71-73)."""
        return np.array(self.state_floats(x0, t))

    def state_floats(self, x0, t: float) -> tuple[float, float, float, float, float, float]:
        """`state` as a tuple of floats (the residuals' inner loop: no array built)."""
        a, g = self.a, self.g
        m1, m2, m3, n1, n2, n3 = self.m_n(t)
        m10, m20, m30, n10, n20, n30 = self._at0
        x00, x01, x02, x03, x04, x05 = x0
        return (
            x00 + (x03 - a * m10) * t - 0.5 * g * t * t + a * (n1 - n10),  # Eq. (71), t0 = 0
            x01 + (x04 - a * m20) * t + a * (n2 - n20),                    # Eq. (72)
            x02 + (x05 - a * m30) * t + a * (n3 - n30),                    # Eq. (73)
            x03 - g * t + a * (m1 - m10),                                  # Eq. (65)
            x04 + a * (m2 - m20),                                          # Eq. (66)
            x05 + a * (m3 - m30),                                          # Eq. (67)
        )

    @property
    def _at0(self) -> tuple[float, ...]:
        cached = self.__dict__.get("_cache0")
        if cached is None:
            cached = self.__dict__["_cache0"] = self.m_n(0.0)
        return cached


def thrust_direction_flat(lam: tuple[float, float, float, float], t: float) -> np.ndarray:
    """Eqs. (29)-(31) with the minus sign of Eq. (30): the unit thrust vector
    [cos th2 sin th1, cos th2 cos th1, sin th2] in the flat frame, = -(A, 1, B) / S with
    A = l4 - l1 t, B = l6 - l3 t, S = sqrt(A^2 + 1 + B^2) (cf. Eqs. 61-63)."""
    l1, l3, l4, l6 = lam
    A, B = l4 - l1 * t, l6 - l3 * t
    return -np.array([A, 1.0, B]) / math.sqrt(A * A + 1.0 + B * B)


def thrust_angles(lam: tuple[float, float, float, float], t: float) -> tuple[float, float]:
    """(theta1, theta2) of Eqs. (30)-(31) [rad], theta1 in (-pi, pi], theta2 in (-pi/2, pi/2]."""
    u = thrust_direction_flat(lam, t)
    return math.atan2(u[0], u[1]), math.asin(max(-1.0, min(1.0, u[2])))


# ---- Eqs. (33)-(34): the five boundary conditions and their guess ---------------------------------

def residuals(p: np.ndarray, x0: np.ndarray, a_T: float, g: float, x_f: float, vy_f: float
              ) -> np.ndarray:
    """Eq. (33) at p = (t_f, l1, l3, l4, l6): [x - (R_M + h_i), z, v_x, v_y - w_M R_M, v_z] at t_f."""
    return np.array(_residual_floats(p, x0, a_T, g, x_f, vy_f))


def _residual_floats(p, x0, a_T: float, g: float, x_f: float, vy_f: float
                     ) -> tuple[float, float, float, float, float]:
    tf = float(p[0])
    x, _, z, v_x, v_y, v_z = ClosedForm((p[1], p[2], p[3], p[4]), a_T, g).state_floats(x0, tf)
    return x - x_f, z, v_x, v_y - vy_f, v_z


def initial_guess(vy0: float, vy_f: float, a_T: float, theta10_rad: float, theta1f_rad: float
                  ) -> np.ndarray:
    """Eq. (34), with lambda~_3,0 = lambda~_6,0 = 0 (Sec. 3.2).

    The printed 'sinh' is the inverse hyperbolic sine: m2 of Eq. (69) is -asinh(...)/l1 in the
    planar case, and Eq. (34) is Eq. (66) solved for t_f (checked in the tests)."""
    tan0, tanf = math.tan(theta10_rad), math.tan(theta1f_rad)
    tf = (vy_f - vy0) / a_T * (tan0 - tanf) / (math.asinh(tanf) - math.asinh(tan0))
    return np.array([tf, (tan0 - tanf) / tf, 0.0, tan0, 0.0])


@dataclass(frozen=True)
class Solution:
    """A solved phase-1 problem: t_go and lambda_0 at the sampling time t_k (absolute, s)."""

    t_k_s: float
    t_go_s: float
    lam: tuple[float, float, float, float]  # (l1, l3, l4, l6)
    xi_rad: float  # right ascension at t_k: the flat frame of this solution
    residual: np.ndarray  # Eq. (33) at the solution (m, m, m/s, m/s, m/s)
    nfev: int


def solve(x0: np.ndarray, a_T: float, g: float, x_f: float, vy_f: float, guess: np.ndarray,
          xtol: float = 1e-10) -> tuple[np.ndarray, bool, int]:
    """Solve Eq. (33) with MINPACK's hybrid method (scipy.optimize.root 'hybr', as Matlab's fsolve).

    Unknowns are scaled by the guess's time (t_f / T, l1 T, l3 T, l4, l6) and the residuals by
    a_T T^2 (positions) and a_T T (velocities), so that every entry is of order one."""
    T = max(abs(float(guess[0])), 1e-3)
    pos, vel = a_T * T * T, a_T * T
    scale_p = (T, 1.0 / T, 1.0 / T, 1.0, 1.0)
    scale_r = (pos, pos, vel, vel, vel)
    x0 = np.asarray(x0, float).tolist()  # float arithmetic in the loop, the same numbers
    nfev = 0

    def fun(q: np.ndarray) -> np.ndarray:
        nonlocal nfev
        nfev += 1
        try:
            r = _residual_floats([a * b for a, b in zip(q.tolist(), scale_p)], x0, a_T, g, x_f, vy_f)
            return np.array([a / b for a, b in zip(r, scale_r)])
        except (ValueError, ZeroDivisionError, OverflowError):
            return np.full(5, 1e6)

    sol = root(fun, np.asarray(guess, float) / np.array(scale_p), method="hybr",
               options={"xtol": xtol})
    p = sol.x * np.array(scale_p)
    ok = bool(sol.success) and np.all(np.isfinite(p)) and p[0] > 0.0
    return p, ok, nfev


# ---- Eqs. (37)-(38): commanded frame, angular velocity and acceleration ---------------------------

def commanded_frame(iota_c: np.ndarray, iota_dot: np.ndarray | None = None,
                    iota_ddot: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (37): R_C<-N (rows iota_C, j_C, k_C in N components), and from Eq. (38) the commanded
    angular velocity omega_C and its time derivative in C components, with omega_C,1 = 0 and
    omega_dot_C,1 = 0 (Sec. 3.3). With iota_dot = None the direction is held: omega_C = 0.

    For a frame rotating at omega (C components), d iota / dt = omega x iota gives
    omega_C,2 = -(d iota/dt).k_C and omega_C,3 = (d iota/dt).j_C, the (2, 3) entries of
    -R_dot R^T of Eq. (38); their derivatives use the analytic d k_C/dt and d j_C/dt."""
    c3 = np.array([0.0, 0.0, 1.0])
    nvec = cross3(c3, iota_c)
    nn = math.sqrt(float(nvec @ nvec))
    k = nvec / nn
    j = cross3(k, iota_c)
    R = np.array([iota_c, j, k])
    if iota_dot is None:
        return R, np.zeros(3), np.zeros(3)
    ndot = cross3(c3, iota_dot)
    kdot = ndot / nn - nvec * float(nvec @ ndot) / nn ** 3
    jdot = cross3(kdot, iota_c) + cross3(k, iota_dot)
    omega = np.array([0.0, -float(iota_dot @ k), float(iota_dot @ j)])
    omega_dot = np.array([0.0, -float(iota_ddot @ k + iota_dot @ kdot),
                          float(iota_ddot @ j + iota_dot @ jdot)])
    return R, omega, omega_dot


def thrust_direction_derivatives(lam: tuple[float, float, float, float], t: float
                                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u = -(A, 1, B)/S of Eqs. (29)-(31) and its first two time derivatives (flat frame)."""
    l1, l3, l4, l6 = lam
    A, B = l4 - l1 * t, l6 - l3 * t
    w = np.array([A, 1.0, B])
    wd = np.array([-l1, 0.0, -l3])
    S2 = A * A + 1.0 + B * B
    S = math.sqrt(S2)
    Sd = (A * -l1 + B * -l3) / S
    Sdd = (l1 * l1 + l3 * l3) / S - Sd * Sd / S
    u = -w / S
    ud = -wd / S + w * Sd / S2
    udd = 2.0 * wd * Sd / S2 + w * (Sdd / S2 - 2.0 * Sd * Sd / (S2 * S))
    return u, ud, udd


def commanded_attitude(sol: Solution, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R_C<-N, omega_C, omega_dot_C at absolute time t_s from a phase-1 solution (Eqs. 36-38)."""
    u, ud, udd = thrust_direction_derivatives(sol.lam, t_s - sol.t_k_s)
    M = flat_to_pci(sol.xi_rad)
    return commanded_frame(M @ u, M @ ud, M @ udd)

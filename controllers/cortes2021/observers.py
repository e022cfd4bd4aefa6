"""The two observers of Cortes-Martinez 2021: Immersion-and-Invariance mass observer (Sec. 3.1,
Eqs. 15-19) and 'broken' super-twisting angular-rate observer (Sec. 3.2, Eqs. 20-21).

Both are integrated by explicit Euler at the control period.
"""

from __future__ import annotations

import math

from . import frames


class MassObserver:
    """I&I estimate of the inverse mass m_i = 1/m (Eqs. 15-18).

    With u the thrust force and v the velocity (inertial, pci), the plant is v' = g + m_i u. Eq. (15)
    estimates m_i as k_m [1 + tanh(m_hat_i - beta)] with beta = -k_beta u^T v (Eq. 17). Choosing

        m_hat_i' = -k_beta u^T (g + m_i,est u) - k_beta v^T u'

    makes the error obey m_tilde_i' = -k_m2 k_beta |u|^2 m_tilde_i, k_m2 = k_m [1 - tanh^2(.)]: the
    decay that Eqs. (16), (52)-(61) use. Eq. (19) as printed is not dimensionally consistent (a
    |u|^2 multiplies the whole bracket, and the gravity term has the mass in it: -F_g + R^T F_a); this
    is the law Eqs. (15)-(17) define. Discretised so that the cancellation is exact for a force held
    over each period: with u_k the force over (t_k-1, t_k] and v_k the velocity at t_k,
    m_hat_i += -dt k_beta u_k^T (g + m_i,est u_k) - k_beta v_k-1^T (u_k - u_k-1).
    """

    def __init__(self, k_m: float, k_beta: float, mass0_kg: float):
        if not 1.0 / mass0_kg < 2.0 * k_m:
            raise ValueError(f"the initial mass estimate must exceed 1/(2 k_m) = {0.5 / k_m} kg")
        self.k_m, self.k_beta = float(k_m), float(k_beta)
        self.s0 = math.atanh(1.0 / (self.k_m * mass0_kg) - 1.0)  # the argument of tanh at start
        self.m_hat_i = self.s0
        self.u_prev = (0.0, 0.0, 0.0)
        self.v_prev: tuple[float, float, float] | None = None

    def inverse_mass(self, u, v) -> float:
        """Eq. (15)/(18): k_m [1 + tanh(m_hat_i + k_beta u^T v)] [1/kg]."""
        return self.k_m * (1.0 + math.tanh(self.m_hat_i + self.k_beta * _dot(u, v)))

    def update(self, dt: float, u, v, g) -> float:
        """Advance over the period just ended: u [N] the thrust that acted over it, v [m/s] the
        velocity at its end, g [m/s^2] the gravity over it (three numbers each); return the new
        inverse-mass estimate."""
        u, v = tuple(u), tuple(v)
        if self.v_prev is None:  # first call: start from the initial estimate
            self.m_hat_i = self.s0 - self.k_beta * _dot(u, v)
        else:
            m_i = self.inverse_mass(self.u_prev, self.v_prev)
            (u1, u2, u3), (p1, p2, p3) = u, self.u_prev
            self.m_hat_i += -dt * self.k_beta * _dot(u, (g[0] + m_i * u1, g[1] + m_i * u2,
                                                         g[2] + m_i * u3)) \
                - self.k_beta * _dot(self.v_prev, (u1 - p1, u2 - p2, u3 - p3))
        self.u_prev, self.v_prev = u, v
        return self.inverse_mass(u, v)


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class RateObserver:
    """Eq. (20) with sgn -> tanh(./delta_o): estimates (Phi_hat, Omega_hat) from measured Phi.

    Phi_hat' = W^-1(Phi_hat) Omega_hat - e1 theta' + zeta_o1,
    Omega_hat' = J^-1 (J Omega_hat x Omega_hat + tau_a) + zeta_o2,
    zeta_o1 = lambda_o sqrt(|Phi - Phi_hat|) tanh((Phi - Phi_hat)/delta_o),
    zeta_o2 = alpha_o tanh((Phi - Phi_hat)/delta_o).

    The -e1 theta' term is Eq. (6)'s, of which the first line of Eq. (20) is the copy; Eq. (20)
    omits it (measured theta' is available), which would bias omega1_hat by theta'.
    """

    def __init__(self, inertia_kgm2, lambda_o: float, alpha_o: float, delta_o: float):
        self.J = tuple(float(a) for a in inertia_kgm2)
        self.lambda_o, self.alpha_o, self.delta_o = float(lambda_o), float(alpha_o), float(delta_o)
        self.euler: tuple[float, float, float] | None = None
        self.omega = (0.0, 0.0, 0.0)

    def omega_dot(self, omega, torque) -> tuple[float, float, float]:
        """Eq. (7) without tau_g: J^-1 (J Omega x Omega + tau_a)."""
        (j1, j2, j3), (w1, w2, w3) = self.J, omega
        return (((j2 - j3) * w2 * w3 + torque[0]) / j1, ((j3 - j1) * w3 * w1 + torque[1]) / j2,
                ((j1 - j2) * w1 * w2 + torque[2]) / j3)

    def update(self, dt: float, euler_measured, theta_rate: float, torque) -> None:
        if self.euler is None:  # first measurement: Phi_hat = Phi, Omega_hat = 0 (Table 3)
            self.euler = tuple(float(a) for a in euler_measured)
            return
        two_pi, d = 2.0 * math.pi, self.delta_o
        (m1, m2, m3), (h1, h2, h3) = euler_measured, self.euler
        e1, e2, e3 = ((m1 - h1 + math.pi) % two_pi - math.pi, (m2 - h2 + math.pi) % two_pi - math.pi,
                      (m3 - h3 + math.pi) % two_pi - math.pi)
        s1, s2, s3 = math.tanh(e1 / d), math.tanh(e2 / d), math.tanh(e3 / d)
        g1 = self.lambda_o * math.sqrt(math.sqrt(e1 * e1 + e2 * e2 + e3 * e3))
        r1, r2, r3 = frames.euler_rates(self.euler, self.omega)
        self.euler = (h1 + dt * (r1 - theta_rate + g1 * s1), h2 + dt * (r2 + g1 * s2),
                      h3 + dt * (r3 + g1 * s3))
        (w1, w2, w3), (d1, d2, d3), g2 = self.omega, self.omega_dot(self.omega, torque), self.alpha_o
        self.omega = (w1 + dt * (d1 + g2 * s1), w2 + dt * (d2 + g2 * s2), w3 + dt * (d3 + g2 * s3))

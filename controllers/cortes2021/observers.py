"""The two observers of Cortes-Martinez 2021: Immersion-and-Invariance mass observer (Sec. 3.1,
Eqs. 15-19) and 'broken' super-twisting angular-rate observer (Sec. 3.2, Eqs. 20-21).

Both are integrated by explicit Euler at the control period.
"""

from __future__ import annotations

import math

import numpy as np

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
        self.u_prev = np.zeros(3)
        self.v_prev: np.ndarray | None = None

    def inverse_mass(self, u: np.ndarray, v: np.ndarray) -> float:
        """Eq. (15)/(18): k_m [1 + tanh(m_hat_i + k_beta u^T v)] [1/kg]."""
        return self.k_m * (1.0 + math.tanh(self.m_hat_i + self.k_beta * float(u @ v)))

    def update(self, dt: float, u: np.ndarray, v: np.ndarray, g: np.ndarray) -> float:
        """Advance over the period just ended: u [N] the thrust that acted over it, v [m/s] the
        velocity at its end, g [m/s^2] the gravity over it; return the new inverse-mass estimate."""
        if self.v_prev is None:  # first call: start from the initial estimate
            self.m_hat_i = self.s0 - self.k_beta * float(u @ v)
        else:
            m_i = self.inverse_mass(self.u_prev, self.v_prev)
            self.m_hat_i += -dt * self.k_beta * float(u @ (g + m_i * u)) \
                - self.k_beta * float(self.v_prev @ (u - self.u_prev))
        self.u_prev, self.v_prev = u.copy(), v.copy()
        return self.inverse_mass(u, v)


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
        self.J = np.asarray(inertia_kgm2, float)
        self.lambda_o, self.alpha_o, self.delta_o = float(lambda_o), float(alpha_o), float(delta_o)
        self.euler: np.ndarray | None = None
        self.omega = np.zeros(3)

    def omega_dot(self, omega: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Eq. (7) without tau_g: J^-1 (J Omega x Omega + tau_a)."""
        return np.cross(self.J * omega, omega) / self.J + torque / self.J

    def update(self, dt: float, euler_measured: np.ndarray, theta_rate: float,
               torque: np.ndarray) -> None:
        if self.euler is None:  # first measurement: Phi_hat = Phi, Omega_hat = 0 (Table 3)
            self.euler = euler_measured.copy()
            return
        e = euler_measured - self.euler
        e = (e + math.pi) % (2.0 * math.pi) - math.pi
        sw = np.tanh(e / self.delta_o)
        zeta1 = self.lambda_o * math.sqrt(math.sqrt(float(e @ e))) * sw
        zeta2 = self.alpha_o * sw
        rates = frames.euler_rates(self.euler, self.omega)
        rates[0] -= theta_rate
        self.euler = self.euler + dt * (rates + zeta1)
        self.omega = self.omega + dt * (self.omega_dot(self.omega, torque) + zeta2)

"""Cortes-Martinez, Kumar & Rodriguez-Cortes (2021) as an mjlander controller plugin.

Single double-gimballed, throttled thruster; unknown mass (I&I observer, Sec. 3.1), no angular-rate
measurement (super-twisting observer, Sec. 3.2); high-order sliding-mode law on an LQR-based sliding
surface (Secs. 3.3-3.4) tracking the straight-line descent of Table 2. Flight software only: numpy,
scipy and mjlander_controllers.api. It reads position, velocity and attitude from the sensor packet and never
its angular rate or mass.

Implementation choices where the paper is silent or inconsistent (reports/cortes2021_mc.md):

* the attitude in the law and in the mass observer is the observer's Phi_hat (measured Phi is noisy);
* S' is evaluated from the models: Eqs. (3)-(5) with m_hat and the applied input for p'', Eq. (6)
  with Omega_hat for Phi', Eq. (7) without tau_g for Omega'; the reference accelerations of Table 2
  are subtracted (Sec. 3.5 assumes them zero);
* the observers use the input the actuators apply: this controller keeps a copy of the plant's
  first-order 5 Hz input filter (Sec. 3.4), ``input_time_constant_s``;
* U is integrated by explicit Euler and held inside the thrust and gimbal limits (the paper gives none);
  at F = 0 the law follows Remark 2(b) (`law.input_rate`): gimbal held, F restarted by its own channel.

Gimbal mapping: Eq. (12)'s direction [c1 c2, c1 s2, s1] is R_z(beta2) R_y(-beta1) e_x, so
``gimbal_rad = (-beta1, beta2)`` on the vehicle of assets/cortes2021 (outer hinge about z).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from mjlander_controllers import frames as fr
from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo

from . import frames, law, surface
from .observers import MassObserver, RateObserver
from .reference import Table2

# Cortes-Martinez 2021 Table 5: Q_lqr and R_lqr of Sec. 4 (for z3..z9 and X2L)
Q_LQR = (1e2, 1e9, 4e12, 1e3, 7e6, 7e6, 1e2)
R_LQR = (1e3, 5e6, 1e8)


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class Cortes2021:
    """Sliding-mode control of a single gimballed thruster with mass and rate observers."""

    ERROR_FRAMES = ("cylindrical", "target_fixed")

    def __init__(self, *, mu_m3ps2: float = 4.902e12, moon_radius_m: float = 1738e3,
                 design_mass_kg: float = 100.0, inertia_kgm2=(100.0, 90.0, 80.0),
                 lever_arm_m: float = 1.0, thrust_ref_N: float = 160.0, r_ref_m: float = 10000.0,
                 rho: float = 1.0, eta: float = 0.1, k_a=(5.0, 14.0, 2.0), delta: float = 50.0,
                 zeta: float = 2.0, k_m: float = 5.0, k_beta: float = 1e-3, lambda_o: float = 2.0,
                 alpha_o: float = 0.2, delta_o: float = 0.01, q_lqr=Q_LQR, r_lqr=R_LQR,
                 descent_time_s: float = 200.0, x_drop_m: float = 1000.0, r_drop_m: float = 2500.0,
                 theta_d_rad: float = 0.6435, initial_input=(160.0, -0.02, -0.001),
                 mass_estimate0_kg: float = 80.0, input_time_constant_s: float = 0.031831,
                 error_frame: str = "cylindrical", reference_end_height_m: float = 0.0):
        inertia = np.asarray(inertia_kgm2, float)
        if inertia.shape != (3,) or inertia.min() <= 0.0:
            raise ValueError("inertia_kgm2 must be three positive principal moments")
        if len(k_a) != 3 or min(k_a) <= 0.0:
            raise ValueError("k_a must be three positive gains (Eq. 39)")
        if len(q_lqr) != 7 or len(r_lqr) != 3:
            raise ValueError("q_lqr needs 7 and r_lqr 3 diagonal entries (Eq. 37)")
        if len(initial_input) != 3:
            raise ValueError("initial_input is (F [N], beta1 [rad], beta2 [rad]) (Table 4)")
        self.mu = float(mu_m3ps2)
        self.J = inertia
        self.lever = float(lever_arm_m)
        self.eta, self.rho, self.delta, self.zeta = float(eta), float(rho), float(delta), float(zeta)
        self.k_a = tuple(float(k) for k in k_a)
        self.k_lqr = surface.lqr_gain(thrust_ref_N, design_mass_kg, r_ref_m, q_lqr, r_lqr)
        self.k_t = self.k_lqr @ surface.controllable_basis()
        self.table2 = Table2(self.mu, float(moon_radius_m), float(descent_time_s), float(x_drop_m),
                             float(r_drop_m), float(theta_d_rad), float(reference_end_height_m))
        self.u0 = np.asarray(initial_input, float)
        self.obs_params = (float(k_m), float(k_beta), float(mass_estimate0_kg),
                           float(lambda_o), float(alpha_o), float(delta_o))
        self.tau_in = float(input_time_constant_s)
        if error_frame not in self.ERROR_FRAMES:
            raise ValueError(f"error_frame must be one of {self.ERROR_FRAMES}, got {error_frame!r}")
        self.r_ref = float(r_ref_m)
        self.fixed_frame = error_frame == "target_fixed"

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.dt = float(control_period_s)
        self.f_max = vehicle.main_thrust_N
        self.beta_max = vehicle.gimbal_limit_rad
        k_m, k_beta, m0, lambda_o, alpha_o, delta_o = self.obs_params
        self.mass_obs = MassObserver(k_m, k_beta, m0)
        self.rate_obs = RateObserver(self.J, lambda_o, alpha_o, delta_o)
        self.u = self.u0.copy()
        self.u_applied = np.zeros(3)  # the plant's filtered input starts at rest
        self.filter_gain = 1.0 - math.exp(-self.dt / self.tau_in)

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        r_pci, v_pci = sensors.r_pci_m, sensors.v_pci_mps
        p, pd = fr.cylindrical_from_pci(r_pci, v_pci)
        ref = self.table2.at(t_s)
        # the frame of the errors: the local cylindrical frame at theta (as printed) or, deviation C1,
        # the fixed frame (x_hat, r_hat, theta_hat) at theta_d, which does not turn (theta' = 0)
        th_f, th_rate = (ref.p[2], 0.0) if self.fixed_frame else (p[2], pd[2])
        axes = fr.cylindrical_axes_pci(th_f)
        rot_bp = Rotation.from_quat(sensors.q_pci_wxyz, scalar_first=True).as_matrix()
        euler_m = fr.euler123_cylindrical(th_f, rot_bp)
        torque = law.torque_body(self.u_applied, self.lever)
        self.rate_obs.update(self.dt, euler_m, th_rate, torque)
        euler, omega = self.rate_obs.euler, self.rate_obs.omega
        rot = fr.euler123_matrix(*euler)  # frame -> body
        force_body = law.thrust_body(self.u_applied)
        u_pci = axes @ (rot.T @ force_body)
        g_pci = -self.mu * r_pci / math.sqrt(float(r_pci @ r_pci)) ** 3
        m_i = self.mass_obs.update(self.dt, u_pci, v_pci, g_pci)
        if self.fixed_frame:
            x_err, x_dot = self._errors_fixed(axes, r_pci, v_pci, g_pci + m_i * u_pci, euler, omega,
                                              ref, torque)
            r_theta = self.r_ref  # K_r = diag(1, 1, 1/r_r): the theta errors are b / r_r
        else:
            x_err, x_dot = self._errors(p, pd, euler, omega, ref, rot, force_body, m_i, torque)
            r_theta = p[1]  # K_r = diag(1, 1, 1/r), Eq. (45)
        gam = surface.gamma_matrix(self.k_t, self.k_a, euler[0])
        s, s_dot = gam @ x_err, gam @ x_dot
        sigma = s_dot + self.zeta * s  # Eq. (48)
        k1t, k1r = surface.split(gam)
        theta = law.theta_matrix(k1t, k1r, 1.0 / m_i, r_theta, rot, self.J, self.u, self.lever)
        u_d = law.input_rate(theta, sigma, self.eta, self.rho, self.delta, self.u[0])
        self.u = self.u + self.dt * u_d  # Eq. (43)
        self.u[0] = min(max(self.u[0], 0.0), self.f_max)
        self.u[1:] = np.clip(self.u[1:], -self.beta_max, self.beta_max)
        self.u_applied = self.u_applied + self.filter_gain * (self.u - self.u_applied)
        return ActuatorCommand(
            main_throttle=float(self.u[0] / self.f_max),
            gimbal_rad=(float(-self.u[1]), float(self.u[2])),
            telemetry={"mass_estimate_kg": 1.0 / m_i, "omega_hat_1": float(omega[0]),
                       "omega_hat_2": float(omega[1]), "omega_hat_3": float(omega[2]),
                       "det_theta": float(np.linalg.det(theta)),
                       "sigma_norm": float(np.linalg.norm(sigma)), "thrust_N": float(self.u[0]),
                       "beta1_rad": float(self.u[1]), "beta2_rad": float(self.u[2])})

    def _errors(self, p, pd, euler, omega, ref, rot, force_body, m_i, torque):
        """X (Eq. 28 order) and its time derivative from the models (see the module text)."""
        x, r, th = p
        xd, rd, thd = pd
        k = self.mu / (x * x + r * r) ** 1.5
        f_local = rot.T @ force_body
        acc = np.array([-k * x + m_i * f_local[0],  # Eq. (3)
                        -k * r + r * thd * thd + m_i * f_local[1],  # Eq. (4)
                        (-2.0 * rd * thd + m_i * f_local[2]) / r])  # Eq. (5), with R^T F_a
        acc -= ref.a
        euler_dot = frames.euler_rates(euler, omega)
        euler_dot[0] -= thd  # Eq. (6)
        omega_dot = self.rate_obs.omega_dot(omega, torque)
        x_err = np.array([x - ref.p[0], r - ref.p[1], wrap(th - ref.p[2]), rd - ref.v[1],
                          thd - ref.v[2], wrap(euler[0] - ref.euler[0]), euler[1] - ref.euler[1],
                          euler[2] - ref.euler[2], omega[0], xd - ref.v[0], omega[1], omega[2]])
        x_dot = np.array([xd - ref.v[0], rd - ref.v[1], thd - ref.v[2], acc[1], acc[2],
                          0.0, euler_dot[1], euler_dot[2], omega_dot[0], acc[0],
                          omega_dot[1], omega_dot[2]])
        return x_err, x_dot

    def _errors_fixed(self, axes, r_pci, v_pci, acc_pci, euler, omega, ref, torque):
        """Deviation C1: X and X' in the fixed frame at theta_d, p = (x, a, b) = axes^T r: r -> a,
        theta -> b / r_r (the design's unit of theta, Eqs. 25 and 29, is r_r metres). The frame does
        not turn, so alpha' = omega1 (no -theta' of Eq. 26): alpha is as uncontrollable as omega1
        and its error is left out of the surface (0 in z4 = (alpha - theta)/sqrt 2)."""
        pos, vel, acc = axes.T @ r_pci, axes.T @ v_pci, axes.T @ acc_pci
        acc = acc - ref.a
        euler_dot = frames.euler_rates(euler, omega)  # Eq. (6) with theta' = 0
        omega_dot = self.rate_obs.omega_dot(omega, torque)
        rr = self.r_ref
        x_err = np.array([pos[0] - ref.p[0], pos[1] - ref.p[1], pos[2] / rr, vel[1] - ref.v[1],
                          vel[2] / rr, 0.0, euler[1] - ref.euler[1],
                          euler[2] - ref.euler[2], omega[0], vel[0] - ref.v[0], omega[1], omega[2]])
        x_dot = np.array([vel[0] - ref.v[0], vel[1] - ref.v[1], vel[2] / rr, acc[1], acc[2] / rr,
                          0.0, euler_dot[1], euler_dot[2], omega_dot[0], acc[0],
                          omega_dot[1], omega_dot[2]])
        return x_err, x_dot

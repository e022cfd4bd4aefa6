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

The law runs at every 100-Hz tick in plain float arithmetic (3-vectors as tuples, 3 x 3 matrices as
rows): numpy's cost per call exceeds the work on arrays this small; the equations are the same.

Gimbal mapping: Eq. (12)'s direction [c1 c2, c1 s2, s1] is R_z(beta2) R_y(-beta1) e_x, so
``gimbal_rad = (-beta1, beta2)`` on the vehicle of assets/cortes2021 (outer hinge about z).
"""

from __future__ import annotations

import math

import numpy as np

from mjlander_controllers import frames as fr
from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo

from . import frames, law, reference, surface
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
                 error_frame: str = "cylindrical", reference_end_height_m: float = 0.0,
                 surface_form: str = "eq39", reference_at_roll: bool = False):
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
        self.J = tuple(inertia.tolist())
        self.lever = float(lever_arm_m)
        self.eta, self.rho, self.delta, self.zeta = float(eta), float(rho), float(delta), float(zeta)
        self.k_a, self.s_weights = surface.row_weights(surface_form, k_a)  # C7: "eq38"
        self.k_lqr = surface.lqr_gain(thrust_ref_N, design_mass_kg, r_ref_m, q_lqr, r_lqr)
        self.k_t = self.k_lqr @ surface.controllable_basis()
        self.k_t_inputs = self.k_t[:, (surface.IRD, surface.ITHD, surface.IW1)].tolist()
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
        self.reference_at_roll = bool(reference_at_roll)  # deviation C8

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.dt = float(control_period_s)
        self.f_max = vehicle.main_thrust_N
        self.beta_max = vehicle.gimbal_limit_rad
        k_m, k_beta, m0, lambda_o, alpha_o, delta_o = self.obs_params
        self.mass_obs = MassObserver(k_m, k_beta, m0)
        self.rate_obs = RateObserver(self.J, lambda_o, alpha_o, delta_o)
        self.u = tuple(self.u0.tolist())
        self.u_applied = (0.0, 0.0, 0.0)  # the plant's filtered input starts at rest
        self.filter_gain = 1.0 - math.exp(-self.dt / self.tau_in)

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        r_pci, v_pci = sensors.r_pci_m.tolist(), sensors.v_pci_mps.tolist()
        ref = self.table2.at(t_s)
        # the frame of the errors: the local cylindrical frame at theta (as printed) or, deviation C1,
        # the fixed frame (x_hat, r_hat, theta_hat) at theta_d, which does not turn (theta' = 0)
        if self.fixed_frame:
            th_f, th_rate = ref.p[2], 0.0
        else:
            p, pd = fr.cylindrical_from_pci_floats(r_pci, v_pci)
            th_f, th_rate = p[2], pd[2]
        axes = _Axes(th_f)
        euler_m = fr.euler123_cylindrical_quat(th_f, sensors.q_pci_wxyz)
        torque = law.torque_body(self.u_applied, self.lever)
        self.rate_obs.update(self.dt, euler_m, th_rate, torque)
        euler, omega = self.rate_obs.euler, self.rate_obs.omega
        if self.reference_at_roll:  # C8: Table 2's thrust direction at the estimated roll
            ref = ref._replace(euler=(0.0, *reference.at_roll(ref.euler[2], euler[0])))
        rot = fr.euler123_rows(*euler)  # frame -> body
        force_body = law.thrust_body(self.u_applied)
        f_local = _transpose_times(rot, force_body)
        u_pci = axes.to_pci(f_local)
        rx, ry, rz = r_pci
        k = -self.mu / math.sqrt(rx * rx + ry * ry + rz * rz) ** 3
        g_pci = (k * rx, k * ry, k * rz)
        m_i = self.mass_obs.update(self.dt, u_pci, v_pci, g_pci)
        if self.fixed_frame:
            acc_pci = (g_pci[0] + m_i * u_pci[0], g_pci[1] + m_i * u_pci[1], g_pci[2] + m_i * u_pci[2])
            x_err, x_dot = self._errors_fixed(axes, r_pci, v_pci, acc_pci, euler, omega, ref, torque)
            r_theta = self.r_ref  # K_r = diag(1, 1, 1/r_r): the theta errors are b / r_r
        else:
            x_err, x_dot = self._errors(p, pd, euler, omega, ref, f_local, m_i, torque)
            r_theta = p[1]  # K_r = diag(1, 1, 1/r), Eq. (45)
        s, s_dot = surface.surface_and_rate(self.k_t, self.k_a, euler[0], x_err, x_dot)
        z, w = self.zeta, self.s_weights
        sigma = tuple(wi * (sd + z * si) for wi, si, sd in zip(w, s, s_dot))  # Eq. (48)
        k1t, k1r = surface.input_gains(self.k_t_inputs, self.k_a, euler[0])
        k1t, k1r = ([[wi * c for c in row] for wi, row in zip(w, k)] for k in (k1t, k1r))
        theta = law.theta_matrix(k1t, k1r, 1.0 / m_i, r_theta, rot, self.J, self.u, self.lever)
        u_d = law.input_rate(theta, sigma, self.eta, self.rho, self.delta, self.u[0])
        (f, b1, b2), (fd, b1d, b2d), dt, bm = self.u, u_d, self.dt, self.beta_max
        f, b1, b2 = (min(max(f + dt * fd, 0.0), self.f_max), min(max(b1 + dt * b1d, -bm), bm),
                     min(max(b2 + dt * b2d, -bm), bm))  # Eq. (43)
        self.u = (f, b1, b2)
        (fa, b1a, b2a), g = self.u_applied, self.filter_gain
        self.u_applied = (fa + g * (f - fa), b1a + g * (b1 - b1a), b2a + g * (b2 - b2a))
        return ActuatorCommand(
            main_throttle=f / self.f_max, gimbal_rad=(-b1, b2),
            telemetry={"mass_estimate_kg": 1.0 / m_i, "omega_hat_1": omega[0],
                       "omega_hat_2": omega[1], "omega_hat_3": omega[2],
                       "det_theta": _det(theta),
                       "sigma_norm": math.sqrt(sigma[0] ** 2 + sigma[1] ** 2 + sigma[2] ** 2),
                       "thrust_N": f, "beta1_rad": b1, "beta2_rad": b2})

    def _errors(self, p, pd, euler, omega, ref, f_local, m_i, torque):
        """X (Eq. 28 order) and its time derivative from the models (see the module text)."""
        x, r, th = p
        xd, rd, thd = pd
        k = self.mu / (x * x + r * r) ** 1.5
        acc = (-k * x + m_i * f_local[0] - ref.a[0],  # Eq. (3)
               -k * r + r * thd * thd + m_i * f_local[1] - ref.a[1],  # Eq. (4)
               (-2.0 * rd * thd + m_i * f_local[2]) / r - ref.a[2])  # Eq. (5), with R^T F_a
        euler_dot = frames.euler_rates(euler, omega)
        omega_dot = self.rate_obs.omega_dot(omega, torque)
        x_err = [x - ref.p[0], r - ref.p[1], wrap(th - ref.p[2]), rd - ref.v[1],
                          thd - ref.v[2], wrap(euler[0] - ref.euler[0]), euler[1] - ref.euler[1],
                          euler[2] - ref.euler[2], omega[0], xd - ref.v[0], omega[1], omega[2]]
        x_dot = [xd - ref.v[0], rd - ref.v[1], thd - ref.v[2], acc[1], acc[2],
                          0.0, euler_dot[1], euler_dot[2], omega_dot[0], acc[0],
                          omega_dot[1], omega_dot[2]]
        return x_err, x_dot

    def _errors_fixed(self, axes, r_pci, v_pci, acc_pci, euler, omega, ref, torque):
        """Deviation C1: X and X' in the fixed frame at theta_d, p = (x, a, b) = axes^T r: r -> a,
        theta -> b / r_r (the design's unit of theta, Eqs. 25 and 29, is r_r metres). The frame does
        not turn, so alpha' = omega1 (no -theta' of Eq. 26): alpha is as uncontrollable as omega1
        and its error is left out of the surface (0 in z4 = (alpha - theta)/sqrt 2)."""
        pos, vel, acc = axes.to_local(r_pci), axes.to_local(v_pci), axes.to_local(acc_pci)
        euler_dot = frames.euler_rates(euler, omega)  # Eq. (6) with theta' = 0
        omega_dot = self.rate_obs.omega_dot(omega, torque)
        rr = self.r_ref
        x_err = [pos[0] - ref.p[0], pos[1] - ref.p[1], pos[2] / rr, vel[1] - ref.v[1],
                          vel[2] / rr, 0.0, euler[1] - ref.euler[1],
                          euler[2] - ref.euler[2], omega[0], vel[0] - ref.v[0], omega[1], omega[2]]
        x_dot = [vel[0] - ref.v[0], vel[1] - ref.v[1], vel[2] / rr, acc[1] - ref.a[1],
                          (acc[2] - ref.a[2]) / rr, 0.0, euler_dot[1], euler_dot[2], omega_dot[0],
                          acc[0] - ref.a[0], omega_dot[1], omega_dot[2]]
        return x_err, x_dot


class _Axes:
    """The cylindrical axes at theta (`mjlander_controllers.frames.cylindrical_axes_pci`: columns
    x_hat = (0, 0, 1), r_hat = (c, s, 0), theta_hat = (-s, c, 0)) applied in plain arithmetic."""

    def __init__(self, theta: float):
        self.c, self.s = math.cos(theta), math.sin(theta)

    def to_pci(self, v):
        c, s = self.c, self.s
        return c * v[1] - s * v[2], s * v[1] + c * v[2], v[0]

    def to_local(self, v):
        c, s = self.c, self.s
        return v[2], c * v[0] + s * v[1], c * v[1] - s * v[0]


def _transpose_times(m, v):
    """m^T v for a 3 x 3 m given as rows."""
    (a, b, c), (d, e, f), (g, h, i) = m
    x, y, z = v
    return a * x + d * y + g * z, b * x + e * y + h * z, c * x + f * y + i * z


def _det(m) -> float:
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))

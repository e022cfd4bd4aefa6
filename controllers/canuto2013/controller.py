"""The Canuto et al. (2013) lander control as an mjlander controller plugin.

Per control tick (10 Hz, Tab. 2): navigation in the paper's frames (`frames`), vertical guidance and
control (ours, `guidance`, `emc.VerticalAxis`) giving the axial acceleration a_bz of Eq. (28),
horizontal EMC per axis (`emc.HorizontalAxis`, Eqs. 50-68) giving the commanded angular
acceleration u_x, the torque M_x = J_x S^-1 u_x (Eqs. 34, 43), the dispatch of F_bz = m a_bz, M_x,
M_y to the four thrusters (`dispatch`, Eq. 38), and the despin of w_bz (assumption V: spin is not
controlled, only damped). At ``cutoff_altitude_m`` (CoM height) every thruster is switched off.

The controller models the vehicle with J = J0 m / m0 (homogeneous depletion) and b_m of Eq. (39):
J_x s / (2 m sigma) as printed with the printed dispatch, J_x s / (m sigma) with the consistent one
(the lateral acceleration per realised angular acceleration of the thruster geometry).
Flight software only: numpy, scipy and mjlander_controllers.api.
"""

from __future__ import annotations

import math

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.frames import aim_site_rad

from . import dispatch as dsp
from .emc import HorizontalAxis, VerticalAxis
from .frames import LocalFrame, b_z, s_matrix
from .guidance import HorizontalSeptic, VerticalQuartic


class Canuto2013:
    """Vertical braking guidance, horizontal Embedded Model Control, four-thruster dispatch."""

    def __init__(self, *, target_latitude_deg: float | None = None,
                 target_longitude_deg: float | None = None,
                 design_frequency_hz: float = 0.3, control_period_s: float = 0.1,
                 estimator_frequencies_hz=(0.8, 0.9, 1.0, 1.1, 1.2),
                 vertical_frequency_hz: float = 0.2,
                 vertical_estimator_frequencies_hz=(0.5, 0.6, 0.7),
                 angular_acceleration_limit_radps2: float = 1.0,
                 cutoff_altitude_m: float = 1.75, cutoff_vertical_speed_mps: float = 0.5,
                 despin_gain_radps: float = 2.0, dispatch: str = dsp.AS_PRINTED):
        if dispatch not in (dsp.AS_PRINTED, dsp.CONSISTENT):
            raise ValueError(f"dispatch must be '{dsp.AS_PRINTED}' or '{dsp.CONSISTENT}', got {dispatch!r}")
        if len(tuple(estimator_frequencies_hz)) != 5 or len(tuple(vertical_estimator_frequencies_hz)) != 3:
            raise ValueError("need 5 horizontal and 3 vertical estimator frequencies")
        self.target_deg = (target_latitude_deg, target_longitude_deg)  # None: VehicleInfo.target
        self.f_u = float(design_frequency_hz)
        self.design_period = float(control_period_s)
        self.est_freqs = tuple(float(f) for f in estimator_frequencies_hz)
        self.f_z = float(vertical_frequency_hz)
        self.vert_freqs = tuple(float(f) for f in vertical_estimator_frequencies_hz)
        self.u_limit = float(angular_acceleration_limit_radps2)
        self.z_cut, self.v_cut = float(cutoff_altitude_m), -abs(float(cutoff_vertical_speed_mps))
        self.k_spin = float(despin_gain_radps)
        self.law = dispatch

    # ---- set-up ------------------------------------------------------------------------------
    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        if abs(control_period_s - self.design_period) > 1e-12:
            raise ValueError(f"control period {control_period_s} s, designed for "
                             f"{self.design_period} s (Tab. 2: 10 Hz)")
        self.vehicle = vehicle
        self.T = float(control_period_s)
        planet = vehicle.planet
        lat, lon = aim_site_rad(vehicle, *self.target_deg)
        r_o = planet.radius_m * np.array([math.cos(lat) * math.cos(lon),
                                          math.cos(lat) * math.sin(lon), math.sin(lat)])
        self.frame = LocalFrame(r_o, planet.radius_m, planet.rotation_radps)
        self.mu, self.radius = planet.mu_m3ps2, planet.radius_m
        eng = vehicle.engines
        self.assembly = dsp.Assembly.from_engines(np.array([e.position_body_m for e in eng]),
                                                  np.array([e.direction_body for e in eng]))
        self.f_max = vehicle.main_thrust_N
        # paper J_x (transverse, our y/z) and J_z (thrust axis, our x)
        self.J0x = 0.5 * (vehicle.inertia0_body_kgm2[1] + vehicle.inertia0_body_kgm2[2])
        self.J0z = vehicle.inertia0_body_kgm2[0]
        self.m0 = vehicle.mass0_kg
        g0 = self.mu / self.radius ** 2
        self.axes = [HorizontalAxis(self.T, self.f_u, self.est_freqs, g0, self.b_m(self.m0),
                                    self.u_limit) for _ in range(2)]
        self.vertical = VerticalAxis(self.T, self.f_z, self.vert_freqs)
        self.t0 = None
        self.cut = False
        self.m_cmd = np.zeros(2)

    def b_m(self, mass_kg: float) -> float:
        """Eq. (39), see the module docstring; J_x / m is constant under homogeneous depletion."""
        a = self.assembly
        return self.J0x / self.m0 * a.s / ((2.0 if self.law == dsp.AS_PRINTED else 1.0) * a.sigma)

    def _start(self, t: float, nav) -> None:
        self.t0 = t
        self.vguid = VerticalQuartic(nav.z, nav.v_z, self.z_cut, self.v_cut)
        c = math.cos(nav.theta) * math.cos(nav.phi)
        g = self.mu / (self.radius + nav.z) ** 2
        self.hguid = HorizontalSeptic(nav.x, nav.v, g * nav.q / c, g * nav.w / c, self.vguid.T)
        for i, ax in enumerate(self.axes):
            ax.start(np.array([nav.x[i], nav.v[i], nav.q[i], nav.w[i]]))
        self.vertical.start(nav.z, nav.v_z)

    # ---- one tick ------------------------------------------------------------------------------
    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        nav = self.frame.navigate(t_s, sensors.r_pci_m, sensors.v_pci_mps, sensors.q_pci_wxyz,
                                  sensors.omega_body_radps, sensors.mass_kg)
        if self.t0 is None:
            self._start(t_s, nav)
        if self.cut or self.vertical.xi[0] <= self.z_cut:  # the model's height: filtered
            self.cut = True
            return ActuatorCommand(engine_throttle=(0.0,) * 4, telemetry={"cutoff": 1.0})
        tau = t_s - self.t0
        m = nav.mass_kg
        jx, jz = self.J0x * m / self.m0, self.J0z * m / self.m0
        b_m = self.b_m(m)
        g = self.mu / (self.radius + nav.z) ** 2
        c = math.cos(nav.theta) * math.cos(nav.phi)
        # vertical: nu = c a_bz - B_z a_bx - g (Eq. 26), a_bz from Eq. (28)
        z_ref, v_ref, u_ref = self.vguid.at(tau)
        nu = self.vertical.command(z_ref, v_ref, u_ref)
        bz_abx = float(b_z(nav.phi, nav.theta, nav.psi) @ (b_m * self.m_cmd / jx))
        a_bz = max((nu + g + bz_abx) / c, 0.1 * g)
        # horizontal EMC per axis (Eq. 54) around the reference
        href = self.hguid.at(tau) / a_bz  # rows x'', x''', x'''' -> q, w, u references
        href[:2] *= a_bz
        u = np.array([ax.step(np.array([nav.x[i], nav.v[i], nav.q[i], nav.w[i]]), href[:4, i],
                              href[4, i], a_bz, b_m) for i, ax in enumerate(self.axes)])
        s_mat = s_matrix(nav.phi, nav.theta, nav.psi)
        m_x = jx * np.linalg.solve(s_mat, u)  # Eq. (34), m_x dropped into x_m
        u_t = self.assembly.dispatch(m * a_bz, m_x[0], m_x[1], self.law)
        throttle = np.clip(self.assembly.to_engines(u_t) / self.f_max, 0.0, 1.0)
        # what the thrusters deliver, for the vertical model (saturation included)
        f_real = self.assembly.matrix @ np.clip(u_t, 0.0, self.f_max)
        self.m_cmd = f_real[3:5]
        nu_real = c * f_real[2] / m - bz_abx - g
        self.vertical.advance(nav.z, nav.v_z, nu_real)
        despin = 0.0
        if self.vehicle.despin_torque_Nm > 0.0:
            despin = float(np.clip(-self.k_spin * jz * nav.w_bz / self.vehicle.despin_torque_Nm,
                                   -1.0, 1.0))
        tilt = math.asin(min(1.0, float(np.hypot(*nav.q))))
        return ActuatorCommand(
            engine_throttle=tuple(float(x) for x in throttle), despin=despin,
            telemetry={"tilt_rad": tilt, "a_bz_mps2": a_bz, "u_x0": float(u[0]), "u_x1": float(u[1]),
                       "x_m0": float(self.axes[0].xi[4]), "x_m1": float(self.axes[1].xi[4]),
                       "x_d": float(self.vertical.xi[2]), "z_ref_m": z_ref,
                       "bz_abx_mps2": bz_abx, "mu": u_ref / g})

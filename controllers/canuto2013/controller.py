"""The Canuto et al. (2013) lander control as an mjlander controller plugin.

Per control tick (10 Hz, Tab. 2): navigation in the paper's frames (`frames`), vertical guidance and
control (ours, `guidance`, `emc.VerticalAxis`) giving the axial acceleration a_bz of Eq. (28),
horizontal EMC per axis (`emc.HorizontalAxis`, Eqs. 50-68) giving the commanded angular
acceleration u_x, the torque M_x = J_x S^-1 u_x (Eqs. 34, 43), the dispatch of F_bz = m a_bz, M_x,
M_y to the four thrusters (`dispatch`, Eq. 38), and the despin of w_bz (assumption V: spin is not
controlled, only damped). At ``cutoff_altitude_m`` (CoM height) every thruster is switched off.

With a ``hazard`` table (`mjlander_controllers.hazard.HazardSettings`) the stack flies the hazard
chain of the guidance baselines (`mjlander_controllers.baselines.divert.Divert`: the scan gate, the
map, the site choice, the re-scan) in the local frame at O (east, north, up; x = P [east, north]),
and a chosen site retargets the horizontal guidance: the degree-7 reference is rebuilt from the
navigated state then, (x, v) and (a, j) = a_bz (q, w) of Eq. (27), to rest at the site at the
vertical profile's end (`guidance`); the vertical profile is unchanged. The divert's reach is
judged with the side acceleration at the tilt bound |q| <= pi/4 of Eq. (60) while holding the
vertical (a_max = g / cos(pi/4), so sqrt(a_max^2 - g^2) = g tan(pi/4)).

The controller models the vehicle with J = J0 m / m0 (homogeneous depletion) and b_m of Eq. (39):
J_x s / (2 m sigma) as printed with the printed dispatch, J_x s / (m sigma) with the consistent one
(the lateral acceleration per realised angular acceleration of the thruster geometry).
Flight software only: numpy, scipy and mjlander_controllers.api.
"""

from __future__ import annotations

import math

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.baselines.divert import Divert
from mjlander_controllers.frames import aim_site_rad
from mjlander_controllers.hazard import HazardSettings

from . import dispatch as dsp
from .emc import HorizontalAxis, VerticalAxis
from .frames import P, LocalFrame, b_z, s_matrix
from .guidance import HorizontalSeptic, VerticalQuartic

TILT_MAX_RAD = math.pi / 4.0  # Eq. (60): |theta|, |phi| <= pi/4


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
                 despin_gain_radps: float = 2.0, dispatch: str = dsp.AS_PRINTED,
                 hazard: dict | None = None):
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
        self.hazard = None if hazard is None else HazardSettings.from_params(dict(hazard))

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
        self.divert = None if self.hazard is None else Divert(self.hazard, vehicle)
        self.pad_depth = -min(p[0] for p in vehicle.pads_body_m)  # pads below the CoM [m]
        self.aim_xy = np.zeros(2)  # the horizontal reference's end, east and north of O [m]
        self.h_start = 0.0  # the horizontal reference's start, from t0 [s]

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

    def _scan(self, t_s: float, sensors: SensorPacket, nav, tau: float, a_bz: float, g: float) -> None:
        """The hazard gate (`Divert`); a chosen site rebuilds the horizontal reference to it."""
        t_go = self.vguid.T - tau
        reach = self.divert.rest_to_rest(t_go, g / math.cos(TILT_MAX_RAD), g, sensors.mass_kg)
        choice = self.divert.update(t_s, sensors, self.frame.to_site, nav.z - self.pad_depth,
                                    self.aim_xy, reach)
        if choice is None:
            return
        self.aim_xy = np.array(choice.xy_m, float)
        self.h_start = tau
        # Eq. (27), a_q neglected: a = a_bz q, and its rate a_bz w (a_bz' neglected)
        self.hguid = HorizontalSeptic(nav.x, nav.v, a_bz * nav.q, a_bz * nav.w, t_go,
                                      x_f=P @ self.aim_xy)

    # ---- one tick ------------------------------------------------------------------------------
    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        nav = self.frame.navigate(t_s, sensors.r_pci_m, sensors.v_pci_mps, sensors.q_pci_wxyz,
                                  sensors.omega_body_radps, sensors.mass_kg)
        if self.t0 is None:
            self._start(t_s, nav)
        if self.cut or self.vertical.xi[0] <= self.z_cut:  # the model's height: filtered
            self.cut = True
            telemetry = {"cutoff": 1.0}
            if self.divert is not None:
                telemetry.update(self.divert.telemetry())
            return ActuatorCommand(engine_throttle=(0.0,) * 4, telemetry=telemetry)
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
        if self.divert is not None and tau < self.vguid.T:
            self._scan(t_s, sensors, nav, tau, a_bz, g)
        # horizontal EMC per axis (Eq. 54) around the reference
        href = self.hguid.at(tau - self.h_start) / a_bz  # rows x'', x''', x'''' -> q, w, u references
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
        telemetry = {"tilt_rad": tilt, "a_bz_mps2": a_bz, "u_x0": float(u[0]), "u_x1": float(u[1]),
                     "x_m0": float(self.axes[0].xi[4]), "x_m1": float(self.axes[1].xi[4]),
                     "x_d": float(self.vertical.xi[2]), "z_ref_m": z_ref,
                     "bz_abx_mps2": bz_abx, "mu": u_ref / g}
        if self.divert is not None:
            telemetry.update(self.divert.telemetry())
        return ActuatorCommand(engine_throttle=tuple(float(x) for x in throttle), despin=despin,
                               telemetry=telemetry)

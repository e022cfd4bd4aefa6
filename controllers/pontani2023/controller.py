"""The Pontani, Celani & Carletta (2023) stack as an mjlander controller plugin.

Phase 1 (Sec. 3): locally-flat near-optimal guidance every ``guidance_period_phase1_s``, main engine
on, reduced-attitude control (Sec. 5) pulse-width modulated at ``duty_cycle_phase1_s``. It ends
``t_go`` after the first solve with t_go <= Delta t_S (Sec. 3.4), at the hover point of Eq. (18).
Phase 2 (Sec. 4): predictive bang-off-bang guidance every ``guidance_period_phase2_s`` (main engine
and side-jet allocation), attitude control toward the local vertical at ``duty_cycle_phase2_s``.

The plant's control period must divide every guidance period and duty cycle: they are counted in
control periods. Each command asks for the next tick at the next duty-cycle or guidance start (or
at the end of phase 1), through ``ActuatorCommand.tick_period_s``: 0.2 s in phase 1, 0.05 s in
phase 2. Called more often (the fixed reference stepping calls every control period), a duty cycle
spanning several calls is realised by commanding, at each call, the part of each jet's on-time that
is left. Flight software only: numpy, scipy and mjlander_controllers.api.

Defaults are the paper as printed. Four parameters are documented deviations (evidence:
reports/pontani2023_mc.md, "The law as printed"); the pontani2023 scenario flies D3 and D4. D1
is retired: it worked around a jet layout that could not push along body z.

* D2 ``final_interval_tgo_s``: the last guidance interval starts at t_go <= this (as printed: Delta t_S);
* D3 ``pwm_impulse_carry``: Eq. (58) on the commanded impulse plus what earlier duty cycles did not
  deliver (removes the T_min dead band, ~5 deg of misalignment in phase 2);
* D4 ``main_engine_lag_s``: phase-2 step (2) lets the thrust act from t_k+1 + the engine's build-up;
* D5 ``lowest_pad_touchdown``: phase-2 step (2) predicts the touchdown at the lowest pad's contact
  (attitude propagated at the sensed rate to the contact), not at the upright CoM height: a tilted
  vehicle touches earlier, while still braking;
* D6 ``orbit_frame``: the law runs in the frame in which the initial orbit is equatorial (x along
  the first sensed position, z along the orbit's angular momentum), not in pci, so it flies an
  orbit of any inclination; the ground's velocity is then the planet's spin vector in that frame
  crossed with the position (Eq. 18's v_y,f = omega_M R_M along the flat y axis at the current
  position; phase 2 step (4)-(5) on the velocity relative to the ground). Off as printed: the
  paper's orbit is equatorial, where the frame is pci's.

Horizontal-velocity correction (step 6 b, c) fires the pure-force jet pairs found in the layout
(`pwm.transverse_force_pairs`), mixed by non-negative least squares (the paper does not say how).

The attitude law uses ``inertia0_body_kgm2`` (default: the paper's 1827, 819, 819 kg m^2) scaled by
m / ``mass0_kg``, not the plant's inertia.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.spatial.transform import Rotation

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.frames import quat_mul, rotation_matrix

from . import attitude, guidance_phase1 as g1, guidance_phase2 as g2, pwm

PAPER_INERTIA0_KGM2 = (1827.0, 819.0, 819.0)  # Pontani 2023 Sec. 2 (not physical: see the README)


class Pontani2023:
    """Two-phase explicit guidance, reduced-attitude control and PWM side jets (Pontani 2023)."""

    def __init__(self, *, guidance_period_phase1_s: float = 1.0, guidance_period_phase2_s: float = 0.1,
                 duty_cycle_phase1_s: float = 0.2, duty_cycle_phase2_s: float = 0.05,
                 min_on_time_s: float = 0.02, torque_arm_m: float = 1.0,
                 hover_altitude_m: float = 50.0, theta1_guess_initial_deg: float = 180.0,
                 theta1_guess_final_deg: float = 120.0, natural_frequency_radps: float = 2.0,
                 damping_ratio: float = 1.0, inertia0_body_kgm2=PAPER_INERTIA0_KGM2,
                 mass0_kg: float = 1283.0, r11_lower: float = 0.9, r11_upper: float = 0.999,
                 v_r_threshold_mps: float = -1.0, v_hor_max_mps: float = 0.1,
                 touchdown_com_height_m: float = 0.95, solver_xtol: float = 1e-10,
                 solver_residual_tol: float = 1e-6, final_interval_tgo_s: float | None = None,
                 pwm_impulse_carry: bool = False, main_engine_lag_s: float = 0.0,
                 lowest_pad_touchdown: bool = False, orbit_frame: bool = False):
        if main_engine_lag_s < 0.0:
            raise ValueError("main_engine_lag_s must be >= 0")
        if not 0.0 < min_on_time_s <= min(duty_cycle_phase1_s, duty_cycle_phase2_s):
            raise ValueError("min_on_time_s must be positive and not longer than a duty cycle")
        if not r11_lower < r11_upper <= 1.0:
            raise ValueError("need r11_lower < r11_upper <= 1")
        inertia = tuple(float(v) for v in inertia0_body_kgm2)
        if len(inertia) != 3 or min(inertia) <= 0.0:
            raise ValueError("inertia0_body_kgm2 must be three positive principal moments")
        self.p = dict(guidance_period_phase1_s=guidance_period_phase1_s,
                      guidance_period_phase2_s=guidance_period_phase2_s,
                      duty_cycle_phase1_s=duty_cycle_phase1_s, duty_cycle_phase2_s=duty_cycle_phase2_s)
        self.min_on_time = float(min_on_time_s)
        self.torque_arm = float(torque_arm_m)
        self.hover_altitude = float(hover_altitude_m)
        self.theta1_guess = (math.radians(theta1_guess_initial_deg), math.radians(theta1_guess_final_deg))
        self.c1, self.c2 = attitude.gains(natural_frequency_radps, damping_ratio)  # Eq. (57)
        self.J0 = np.diag(inertia)
        self.mass0 = float(mass0_kg)
        self.r11_L, self.r11_U = float(r11_lower), float(r11_upper)
        self.v_r_th, self.v_hor_max = float(v_r_threshold_mps), float(v_hor_max_mps)
        self.touchdown_com_height = float(touchdown_com_height_m)
        self.solver_xtol, self.solver_residual_tol = float(solver_xtol), float(solver_residual_tol)
        self.lowest_pad_touchdown = bool(lowest_pad_touchdown)
        self.main_engine_lag = float(main_engine_lag_s)
        # Sec. 3.4: the last guidance interval starts at the first solve with t_go <= Delta t_S; a
        # larger value (deviation D2) stops re-solving earlier and flies the last solution to its end
        self.final_interval_tgo = (float(guidance_period_phase1_s) if final_interval_tgo_s is None
                                   else float(final_interval_tgo_s))
        self.pwm_impulse_carry = bool(pwm_impulse_carry)
        self.orbit_frame = bool(orbit_frame)

    # ---- set-up ------------------------------------------------------------------------------
    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.vehicle = vehicle
        self.period = float(control_period_s)
        self.ticks = {}
        for name, value in self.p.items():
            n = value / self.period
            if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
                raise ValueError(f"{name} = {value} s is not a whole number of control periods "
                                 f"({self.period} s)")
            self.ticks[name] = int(round(n))
        axes = vehicle.jet_torque_axes()
        self.n_jets = len(axes)
        self.torque_pairs = pwm.torque_pairs(axes)
        self.force_pairs = pwm.transverse_force_pairs(
            np.array([j.direction_body for j in vehicle.jets]), axes)
        self.pads_body = np.array(vehicle.pads_body_m, float).reshape(-1, 3)
        planet = vehicle.planet
        self.mu, self.R, self.w_M = planet.mu_m3ps2, planet.radius_m, planet.rotation_radps
        self.thrust, self.c_main = vehicle.main_thrust_N, vehicle.main_exhaust_velocity_mps
        # state
        self.phase = 1
        self.tick = 0  # control periods since the first call
        self.t0: float | None = None  # time of the first call [s]
        self.frame: OrbitFrame | None = None  # D6: set at the first call
        self.last_tick_s = self.period  # length of the tick that ends at this call [s]
        self.phase2_tick0 = None
        self.solution: g1.Solution | None = None
        self.phase1_end_s: float | None = None
        self.solver_calls = self.solver_failures = 0
        self.pulse_end = np.zeros(self.n_jets)  # absolute closing time of each jet's pulse [s]
        self.pwm_carry = np.zeros(3)  # D3: unrealised impulse per axis [N m s]
        self.main_on = True
        self.last_on = np.zeros(self.n_jets)
        self.decision: g2.Decision | None = None
        self.hor_need = np.zeros(len(self.force_pairs))  # phase-2 horizontal: time left per pair [s]
        self.t_go = math.nan
        self.aux: dict = {}
        self.iota_c = None

    # ---- the tick ------------------------------------------------------------------------------
    def step(self, t_s: float, s: SensorPacket) -> ActuatorCommand:
        solves = self.solver_calls
        if self.t0 is None:
            self.t0, previous = t_s, -1
            if self.orbit_frame:
                self.frame = OrbitFrame(s.r_pci_m, s.v_pci_mps, self.w_M)
        else:
            previous = self.tick
        self.tick = round((t_s - self.t0) / self.period)
        self.last_tick_s = (self.tick - previous) * self.period
        if self.frame is not None:
            s = self.frame.packet(s)
        R_NB = rotation_matrix(s.q_pci_wxyz)
        iota = R_NB[:, 0]
        if self.phase == 1:
            if self.tick % self.ticks["guidance_period_phase1_s"] == 0 and self.phase1_end_s is None:
                self._guidance_phase1(t_s, s)
            if self.phase1_end_s is not None and t_s >= self.phase1_end_s - 0.5 * self.period:
                self.phase, self.phase2_tick0 = 2, self.tick
        if self.phase == 1:
            self.main_on = True
            if self.tick % self.ticks["duty_cycle_phase1_s"] == 0:
                R_CN, w_C, wd_C = g1.commanded_attitude(self.solution, t_s)
                self._start_pulse(t_s, s, R_NB, R_CN, w_C, wd_C, self.p["duty_cycle_phase1_s"], 1.0)
            on = np.clip(self.pulse_end - t_s, 0.0, None)
        else:
            k2 = self.tick - self.phase2_tick0
            if k2 % self.ticks["guidance_period_phase2_s"] == 0:
                self._guidance_phase2(s, iota)
            on = self._phase2_jets(t_s, s, R_NB)
        self.last_on = on
        ticks = self._periods_to_next_tick(t_s)
        tel = {"phase": float(self.phase), "t_go_s": float(self.t_go),
               "solver_calls": float(self.solver_calls), "solver_failures": float(self.solver_failures),
               "misalignment_deg": math.degrees(math.acos(max(-1.0, min(1.0, float(iota @ self.iota_c)))))
               if self.iota_c is not None else math.nan,
               "guidance_solve": float(self.solver_calls > solves)}
        tel.update(self.aux)
        return ActuatorCommand(main_throttle=1.0 if self.main_on else 0.0, gimbal_rad=(0.0, 0.0),
                               jet_on_time_s=tuple(on.tolist()), tick_period_s=ticks * self.period,
                               telemetry=tel)

    def _periods_to_next_tick(self, t_s: float) -> int:
        """Control periods to the next duty-cycle or guidance start of the phase, or (phase 1,
        last interval) to the first control period at which `step` enters phase 2."""
        if self.phase == 1:
            k, names = self.tick, ("duty_cycle_phase1_s", "guidance_period_phase1_s")
        else:
            k, names = self.tick - self.phase2_tick0, ("duty_cycle_phase2_s", "guidance_period_phase2_s")
        n = min(self.ticks[name] - k % self.ticks[name] for name in names)
        if self.phase == 1 and self.phase1_end_s is not None:
            to_phase2 = (self.phase1_end_s - 0.5 * self.period - t_s) / self.period
            n = min(n, max(1, math.ceil(to_phase2 - 1e-9)))
        return n

    # ---- phase 1 -------------------------------------------------------------------------------
    def _guidance_phase1(self, t_s: float, s: SensorPacket) -> None:
        """Sec. 3.4 steps (1)-(4); a failed solve keeps the last good solution (counted)."""
        dt = self.p["guidance_period_phase1_s"]
        fs = g1.project(s.r_pci_m, s.v_pci_mps)                                  # Eqs. (12)-(15)
        x0 = fs.vector
        r_k = math.sqrt(fs.x_m ** 2 + fs.z_m ** 2)
        g = self.mu / r_k ** 2                                                   # Sec. 3.2
        a_T = g1.mean_thrust_acceleration(self.thrust / s.mass_kg, self.c_main, dt)  # Eq. (35)
        x_f, vy_f = self.R + self.hover_altitude, self.w_M * self.R              # Eq. (18)
        if self.frame is not None:  # D6: the ground's velocity along the flat y axis
            vy_f = self.frame.ground_speed_along_track_mps(s.r_pci_m, self.R)
        guess = g1.initial_guess(fs.vy_mps, vy_f, a_T, *self.theta1_guess)      # Eq. (34)
        self.solver_calls += 1
        p, ok, nfev = g1.solve(x0, a_T, g, x_f, vy_f, guess, self.solver_xtol)  # Eq. (33)
        res = None
        if ok:
            res = g1.residuals(p, x0, a_T, g, x_f, vy_f)
            scale = np.array([a_T * p[0] ** 2] * 2 + [a_T * p[0]] * 3)
            ok = bool(np.all(np.abs(res) / scale < self.solver_residual_tol))
        if ok:
            self.solution = g1.Solution(t_s, float(p[0]), tuple(float(v) for v in p[1:]), fs.xi_rad,
                                        res, nfev)
        else:
            self.solver_failures += 1
            if self.solution is None:  # nothing to fall back on yet: fly the guess
                self.solution = g1.Solution(t_s, float(guess[0]), tuple(float(v) for v in guess[1:]),
                                            fs.xi_rad, np.full(5, np.nan), nfev)
        self.t_go = self.solution.t_go_s - (t_s - self.solution.t_k_s)
        if self.t_go <= self.final_interval_tgo:  # Sec. 3.4: the last guidance interval
            self.phase1_end_s = t_s + self.t_go
        self.aux = {"solver_ok": float(ok), "solver_nfev": float(nfev)}

    # ---- attitude + PWM --------------------------------------------------------------------------
    def _inertia(self, s: SensorPacket) -> tuple[np.ndarray, np.ndarray]:
        """J(t) = J0 m / m0 and J_dot (homogeneous depletion, Sec. 2.2), the mass flow estimated from
        the commands of the last tick (Eq. 1)."""
        F = pwm.jet_thrust(s.t_s, self.vehicle.jet_thrust0_N, self.vehicle.jet_blowdown_time_s)
        tick = self.last_tick_s
        m_dot = -(self.thrust / self.c_main if self.main_on else 0.0) - F * float(
            np.sum(np.minimum(self.last_on, tick))) / tick / self.vehicle.jet_exhaust_velocity_mps
        return self.J0 * (s.mass_kg / self.mass0), self.J0 * (m_dot / self.mass0)

    def _start_pulse(self, t_s: float, s: SensorPacket, R_NB: np.ndarray, R_CN: np.ndarray,
                     w_C: np.ndarray, wd_C: np.ndarray, dc: float, allowance_s: float | None = None
                     ) -> np.ndarray:
        """Eq. (47) torque and Eq. (58) on-times over a duty cycle dc. ``allowance_s``: the part of
        this duty cycle given to attitude maneuvering in phase-2 case (6c); a pulse cut by it below
        t_ON,min is dropped (the minimum on-time of Table 2 is a technological constraint)."""
        J, J_dot = self._inertia(s)
        R_BC = R_NB.T @ R_CN.T                                                   # Eq. (40)
        torque, terms = attitude.control_torque(np.asarray(s.omega_body_radps, float), J, J_dot,
                                                R_BC, w_C, wd_C, self.c1, self.c2)  # Eq. (47)
        F = pwm.jet_thrust(t_s, self.vehicle.jet_thrust0_N, self.vehicle.jet_blowdown_time_s)
        t_max = 2.0 * self.torque_arm * F                                        # Sec. 5.4
        if self.pwm_impulse_carry:
            on, _, self.pwm_carry = pwm.jet_on_times_carry(
                torque, self.pwm_carry, self.torque_pairs, t_max, dc, self.min_on_time, self.n_jets)
        else:
            on, _ = pwm.jet_on_times(torque, self.torque_pairs, t_max, dc, self.min_on_time,
                                     self.n_jets)                                # Eq. (58)
        if allowance_s is not None and allowance_s < dc:
            on = np.minimum(on, allowance_s)
            on[on < self.min_on_time] = 0.0
        self.pulse_end = t_s + on
        self.iota_c = R_CN[0]
        self.aux.update({"torque_x_Nm": float(torque[0]), "torque_y_Nm": float(torque[1]),
                         "torque_z_Nm": float(torque[2]), "lyapunov_V": terms["V"]})
        return on

    # ---- phase 2 -------------------------------------------------------------------------------
    def _guidance_phase2(self, s: SensorPacket, iota: np.ndarray) -> None:
        R_NB = rotation_matrix(s.q_pci_wxyz)
        v, w_M = np.asarray(s.v_pci_mps, float), self.w_M
        if self.frame is not None:  # D6: steps (4)-(5) on the velocity relative to the ground
            v, w_M = v - self.frame.ground_velocity_mps(s.r_pci_m), 0.0
        d = g2.decide(np.asarray(s.r_pci_m, float), v, iota, self.main_on,
                      s.mass_kg, mu=self.mu, radius_m=self.R, rotation_radps=w_M,
                      thrust_N=self.thrust, touchdown_com_height_m=self.touchdown_com_height,
                      pad_drop_m=self._pad_drop(s, R_NB) if self.lowest_pad_touchdown else 0.0,
                      dt_s=self.p["guidance_period_phase2_s"], lag_s=self.main_engine_lag,
                      v_r_th=self.v_r_th, r11_L=self.r11_L,
                      r11_U=self.r11_U, v_hor_max=self.v_hor_max)
        self.decision = d
        self.phase2_t_k = s.t_s
        self.main_on = d.main_on
        self.hor_need[:] = 0.0
        if d.case in (g2.CASE_HORIZONTAL, g2.CASE_SPLIT):
            # the pure-force pairs whose impulses null the horizontal velocity (assumption)
            F = pwm.jet_thrust(s.t_s, self.vehicle.jet_thrust0_N, self.vehicle.jet_blowdown_time_s)
            self.hor_need[:] = pwm.horizontal_firing_times(-(R_NB.T @ d.v_hor_pci_mps),
                                                           self.force_pairs, s.mass_kg, F)
        self.t_go = math.nan
        self.aux = {"r11": d.r11, "eta_M_mps": d.eta_M, "v_r_f_expected_mps": d.v_r_f_expected_mps,
                    "jet_case": float(d.case), "main_rule": float(d.rule),
                    "v_hor_mps": float(np.linalg.norm(d.v_hor_pci_mps))}

    def _pad_drop(self, s: SensorPacket, R_NB: np.ndarray) -> float:
        """D5: how much lower than upright the lowest pad will hang along the local vertical at
        contact [m]: the attitude propagated at the sensed body rate over the coasting time to the
        upright contact height."""
        r = float(np.linalg.norm(s.r_pci_m))
        r_hat = np.asarray(s.r_pci_m, float) / r
        g = self.mu / (r * r)
        h = max(r - self.R - self.touchdown_com_height, 0.0)
        v_r = float(np.asarray(s.v_pci_mps, float) @ r_hat)
        t_c = (v_r + math.sqrt(v_r * v_r + 2.0 * g * h)) / g  # h + v_r t - g t^2 / 2 = 0
        R_at_contact = R_NB @ Rotation.from_rotvec(np.asarray(s.omega_body_radps, float) * t_c).as_matrix()
        return float(np.min(self.pads_body[:, 0]) - np.min(self.pads_body @ (R_at_contact.T @ r_hat)))

    def _phase2_jets(self, t_s: float, s: SensorPacket, R_NB: np.ndarray) -> np.ndarray:
        """Step (6) realised over the sampling interval [t_k, t_k + dt]: attitude maneuvering in
        its first ``attitude_fraction`` (PWM at the phase-2 duty cycle), horizontal-velocity pairs
        in the rest, one pair after the other. Jets open at the start of each control period, so
        within one period the shares are realised as on-times that add per jet (the same impulse
        as firing them one after the other)."""
        d = self.decision
        dc = self.p["duty_cycle_phase2_s"]
        k2 = self.tick - self.phase2_tick0
        on = np.clip(self.pulse_end - t_s, 0.0, None)
        if k2 % self.ticks["duty_cycle_phase2_s"] == 0:
            t_k, dt_g = self.phase2_t_k, self.p["guidance_period_phase2_s"]
            split = t_k + d.attitude_fraction * dt_g  # end of the attitude share
            att = max(0.0, min(t_s + dc, split) - t_s)
            hor = max(0.0, min(t_s + dc, t_k + dt_g) - max(t_s, split))
            R_CN, w_C, wd_C = g1.commanded_frame(d.iota_c_pci)  # held direction: omega_C = 0
            on = self._start_pulse(t_s, s, R_NB, R_CN, w_C, wd_C, dc, att) if att > 0.0 \
                else np.zeros(self.n_jets)
            for k, pair in enumerate(self.force_pairs):
                t_h = min(hor, self.hor_need[k])
                if t_h > 0.0:
                    self.hor_need[k] -= t_h
                    hor -= t_h
                    for j in pair.jets:
                        on[j] = min(on[j] + t_h, dc)
            self.pulse_end = t_s + on
        return on


class OrbitFrame:
    """D6: the frame O in which the initial orbit is equatorial (x along r_0, z along r_0 x v_0);
    the packet's position, velocity and attitude are turned into it, rates stay in body axes."""

    def __init__(self, r_pci_m, v_pci_mps, rotation_radps: float):
        r, v = np.asarray(r_pci_m, float), np.asarray(v_pci_mps, float)
        x = r / np.linalg.norm(r)
        z = np.cross(r, v)
        z /= np.linalg.norm(z)
        self.R_OP = np.array([x, np.cross(z, x), z])  # rows: O's axes in pci
        self.q_OP = Rotation.from_matrix(self.R_OP).as_quat(scalar_first=True)
        self.spin_O = rotation_radps * self.R_OP[:, 2]  # the planet's spin vector in O [rad/s]

    def packet(self, s: SensorPacket) -> SensorPacket:
        return dataclasses.replace(s, r_pci_m=self.R_OP @ np.asarray(s.r_pci_m, float),
                                   v_pci_mps=self.R_OP @ np.asarray(s.v_pci_mps, float),
                                   q_pci_wxyz=quat_mul(self.q_OP, s.q_pci_wxyz))

    def ground_velocity_mps(self, r_O_m) -> np.ndarray:
        return np.cross(self.spin_O, r_O_m)

    def ground_speed_along_track_mps(self, r_O_m, radius_m: float) -> float:
        """The ground's velocity at radius_m under r_O_m along O z x r_hat (the flat y axis)."""
        r_hat = np.asarray(r_O_m, float) / np.linalg.norm(r_O_m)
        y = np.cross([0.0, 0.0, 1.0], r_hat)
        return float(self.ground_velocity_mps(radius_m * r_hat) @ (y / np.linalg.norm(y)))

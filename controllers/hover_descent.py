"""The example controller plugin (built-in ``hover_descent``), written only against the public door
`mjlander_controllers.api` (and its frame maths, `mjlander_controllers.frames`), as a user's plugin
would be.

Vertical descent with attitude hold: the main engine is throttled to follow a sink-rate profile,
the thrust axis is held on the local vertical (tipped a little to null the horizontal velocity
relative to the ground), and the side jets are fired by pulse-width modulation.

Run it:  mjlander run hover50   (the scenario names it as its controller)
"""

from __future__ import annotations

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.frames import cross, quat_rotate


class HoverDescent:
    def __init__(self, descent_rate_mps: float = 1.5, touchdown_rate_mps: float = 0.5,
                 flare_altitude_m: float = 10.0, max_tilt_deg: float = 5.0,
                 natural_frequency_radps: float = 2.0, min_on_time_s: float = 0.005):
        self.descent_rate = descent_rate_mps
        self.touchdown_rate = touchdown_rate_mps
        self.flare_altitude = flare_altitude_m
        self.max_tilt = np.radians(max_tilt_deg)
        self.wn = natural_frequency_radps
        self.min_on_time = min_on_time_s

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.vehicle = vehicle
        self.period = control_period_s
        self.inertia = np.array(vehicle.inertia0_body_kgm2)
        self.torque_axes = vehicle.jet_torque_axes()  # (n_jets, 3) [m]
        self.pad_depth = -min(p[0] for p in vehicle.pads_body_m)  # pad centres below the CoM [m]
        self.spin = np.array([0.0, 0.0, vehicle.planet.rotation_radps])
        # per torque axis and sign: the jets whose torque is mostly about that axis with that sign,
        # and the sum of their torque arms about it [m]
        self.jets = {}
        for axis in range(3):
            for sign in (-1.0, 1.0):
                jets = [j for j in np.flatnonzero(np.sign(self.torque_axes[:, axis]) == sign)
                        if np.argmax(np.abs(self.torque_axes[j])) == axis]
                self.jets[axis, sign] = jets, sum(abs(self.torque_axes[j, axis]) for j in jets)

    def step(self, t_s: float, s: SensorPacket) -> ActuatorCommand:
        r = np.linalg.norm(s.r_pci_m)
        up = s.r_pci_m / r
        v_rel = s.v_pci_mps - cross(self.spin, s.r_pci_m)
        v_up = v_rel @ up
        v_hor = v_rel - v_up * up
        height = r - self.vehicle.planet.radius_m - self.pad_depth  # pad centres above the ground
        sink = self.descent_rate if height > self.flare_altitude else max(
            self.touchdown_rate, self.descent_rate * height / self.flare_altitude)
        g = self.vehicle.planet.mu_m3ps2 / r**2
        a_up = g + 1.0 * (-sink - v_up)
        a_hor = -0.5 * v_hor
        limit = np.tan(self.max_tilt) * max(a_up, 0.0)  # a fall asked for (a_up <= 0): no tilt
        if np.linalg.norm(a_hor) > limit:
            a_hor *= limit / np.linalg.norm(a_hor)
        a_cmd = a_up * up + a_hor
        # with the engine off (a_up <= 0) the thrust axis is held on the vertical, not turned down
        thrust_dir = a_cmd / np.linalg.norm(a_cmd) if a_up > 0.0 else up
        x_body = quat_rotate(s.q_pci_wxyz, np.array([1.0, 0.0, 0.0]))
        throttle = s.mass_kg * (a_cmd @ x_body) / self.vehicle.main_thrust_N
        return ActuatorCommand(main_throttle=float(np.clip(throttle, 0.0, 1.0)),
                               jet_on_time_s=self._pwm(t_s, self._torque(s, x_body, thrust_dir)))

    def _torque(self, s: SensorPacket, x_body: np.ndarray, target: np.ndarray) -> np.ndarray:
        """PD on the thrust-axis pointing error, critically damped at wn [N m, body axes]."""
        q_conj = s.q_pci_wxyz * np.array([1.0, -1.0, -1.0, -1.0])
        err_body = quat_rotate(q_conj, cross(x_body, target))
        omega_ref = quat_rotate(q_conj, self.spin)
        return self.inertia * (self.wn**2 * err_body - 2.0 * self.wn * (s.omega_body_radps - omega_ref))

    def _pwm(self, t_s: float, torque: np.ndarray) -> tuple[float, ...]:
        """Per axis: the jets whose torque has the wanted sign fire for |T| / T_max of the period."""
        thrust = self.vehicle.jet_thrust0_N * np.exp(-t_s / self.vehicle.jet_blowdown_time_s)
        on = np.zeros(len(self.torque_axes))
        for axis in range(3):
            jets, arms = self.jets.get((axis, float(np.sign(torque[axis]))), ([], 0))  # 0, nan: none
            t_max = thrust * arms
            if not jets or t_max <= 0.0:
                continue
            t_on = min(1.0, abs(torque[axis]) / t_max) * self.period
            if t_on >= self.min_on_time:
                on[jets] = t_on
        return tuple(on)

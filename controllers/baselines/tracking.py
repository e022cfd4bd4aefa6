"""From a commanded engine acceleration (pci) to actuator commands, on either kind of vehicle.

Attitude: the thrust axis is pointed along the command by Pontani et al. (2023)'s reduced-attitude
law (Eq. 47, gains of Eq. 57; `mjlander_controllers.pontani2023.attitude`), with a commanded frame
whose x is the wanted thrust direction, reached from the body by the smallest rotation, and no
commanded rate (omega_C = 0).

- Vehicle with a main engine and side jets (Peregrine): the torque is realised by the side jets'
  pulse-width modulation (Pontani 2023 Eq. 58, `pontani2023.pwm`). The main engine has one thrust
  level, so its thrust is modulated at the control tick: a first-order sigma-delta modulator keeps
  the engine on for whole ticks such that the delivered impulse follows the commanded one (the
  carried error is bounded by one tick's impulse). The engine stays off while the thrust axis is
  more than ``max_misalignment_deg`` from the command.
- Vehicle with four throttled thrusters on a cone (canuto4000): force along the axis and the two
  transverse torques are dispatched by Canuto et al. (2013) Eq. (38) (consistent gamma,
  `mjlander_controllers.canuto2013.dispatch`); the torque about the thrust axis goes to the despin
  assembly.
"""

from __future__ import annotations

import math

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.canuto2013 import dispatch as dsp
from mjlander_controllers.frames import rotation_matrix
from mjlander_controllers.pontani2023 import attitude, pwm


def commanded_frame(x_body_pci: np.ndarray, y_body_pci: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """R_C<-N: rows the commanded axes in pci, x_C = direction, y_C the body y turned with it."""
    x_c = direction / np.linalg.norm(direction)
    z_c = np.cross(x_c, y_body_pci)
    if np.linalg.norm(z_c) < 1e-9:  # body y along the command: keep body x in the plane
        z_c = np.cross(x_c, x_body_pci)
    z_c /= np.linalg.norm(z_c)
    return np.array([x_c, np.cross(z_c, x_c), z_c])


class ThrustTracker:
    def __init__(self, vehicle: VehicleInfo, control_period_s: float, natural_frequency_radps: float,
                 damping_ratio: float, min_on_time_s: float, max_misalignment_deg: float):
        self.vehicle = vehicle
        self.period = control_period_s
        self.c1, self.c2 = attitude.gains(natural_frequency_radps, damping_ratio)
        self.J0 = np.diag(vehicle.inertia0_body_kgm2)
        self.min_on_time = min_on_time_s
        self.cos_max = math.cos(math.radians(max_misalignment_deg))
        self.carry_Ns = 0.0
        self.assembly = None
        if len(vehicle.engines) == 4 and all(e.name != "main_engine" for e in vehicle.engines):
            self.assembly = dsp.Assembly.from_engines(
                np.array([e.position_body_m for e in vehicle.engines]),
                np.array([e.direction_body for e in vehicle.engines]))
        else:
            axes = vehicle.jet_torque_axes()
            self.pairs = pwm.torque_pairs(axes)
            # the weakest axis' couple per newton of jet thrust [m] (Sec. 5.4: T_max = 2 b F)
            self.arm = min(sum(abs(axes[j, i]) for j in jets) for (i, _), jets in self.pairs.items())

    def max_accel(self, mass_kg: float) -> float:
        """Largest engine acceleration along the thrust axis [m/s^2]."""
        if self.assembly is not None:
            return 4.0 * self.assembly.c * self.vehicle.main_thrust_N / mass_kg
        return self.vehicle.main_thrust_N / mass_kg

    def off(self) -> ActuatorCommand:
        if self.assembly is not None:
            return ActuatorCommand(engine_throttle=(0.0,) * 4)
        return ActuatorCommand()

    def command(self, t_s: float, s: SensorPacket, accel_pci: np.ndarray, telemetry: dict) -> ActuatorCommand:
        R_NB = rotation_matrix(s.q_pci_wxyz)  # columns: body axes in pci
        a_mag = float(np.linalg.norm(accel_pci))
        direction = accel_pci / a_mag if a_mag > 1e-9 else R_NB[:, 0]
        R_CN = commanded_frame(R_NB[:, 0], R_NB[:, 1], direction)
        R_BC = R_NB.T @ R_CN.T
        J = self.J0 * s.mass_kg / self.vehicle.mass0_kg
        torque, _ = attitude.control_torque(s.omega_body_radps, J, np.zeros((3, 3)), R_BC,
                                            np.zeros(3), np.zeros(3), self.c1, self.c2)
        along = float(accel_pci @ R_NB[:, 0])  # the part the thrust axis can give now
        cos_err = float(R_BC[0, 0])
        force = s.mass_kg * max(along, 0.0) if cos_err >= self.cos_max else 0.0
        telemetry.update(misalignment_deg=math.degrees(attitude.misalignment_rad(R_BC)),
                         accel_cmd_mps2=a_mag)
        if self.assembly is not None:
            return self._dispatch(force, torque, telemetry)
        return self._main_and_jets(t_s, force, torque, telemetry)

    def _dispatch(self, force: float, torque: np.ndarray, telemetry: dict) -> ActuatorCommand:
        u_t = self.assembly.dispatch(force, float(torque[1]), float(torque[2]), dsp.CONSISTENT)
        throttle = np.clip(self.assembly.to_engines(u_t) / self.vehicle.main_thrust_N, 0.0, 1.0)
        despin = 0.0
        if self.vehicle.despin_torque_Nm > 0.0:
            despin = float(np.clip(torque[0] / self.vehicle.despin_torque_Nm, -1.0, 1.0))
        return ActuatorCommand(engine_throttle=tuple(float(x) for x in throttle), despin=despin,
                               telemetry=telemetry)

    def _main_and_jets(self, t_s: float, force: float, torque: np.ndarray, telemetry: dict
                       ) -> ActuatorCommand:
        thrust = self.vehicle.main_thrust_N
        self.carry_Ns += force * self.period  # sigma-delta on the main engine's impulse
        on = self.carry_Ns >= 0.5 * thrust * self.period
        if on:
            self.carry_Ns -= thrust * self.period
        self.carry_Ns = min(max(self.carry_Ns, -thrust * self.period), thrust * self.period)
        t_max = pwm.jet_thrust(t_s, self.vehicle.jet_thrust0_N, self.vehicle.jet_blowdown_time_s) * self.arm
        jets, _ = pwm.jet_on_times(torque, self.pairs, t_max, self.period, self.min_on_time,
                                   len(self.vehicle.jets))
        telemetry["main_on"] = 1.0 if on else 0.0
        return ActuatorCommand(main_throttle=1.0 if on else 0.0,
                               jet_on_time_s=tuple(float(x) for x in jets), telemetry=telemetry)

"""Your own controller plugin: a sink-rate loop on the main engine and attitude hold by the side
jets, written only against `mjlander_controllers.api`, flown on hover50 from Python.

    python examples/my_controller.py [--sink-rate MPS] [--quick]
    mjlander run hover50 --controller examples/my_controller.py:SoftLander     # the same, from the shell

The class needs no base class: ``reset(vehicle, control_period_s, seed)`` once, then
``step(t_s, sensors) -> ActuatorCommand`` at each control tick (docs/tutorial.md builds it step by
step; docs/api.md lists every field). Asserts that hover50 lands. ``--quick`` is accepted for the
test's sake (hover50 is short either way).
"""

from __future__ import annotations

import argparse

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.frames import rotation_matrix


class SoftLander:
    """Hold a sink rate on the main engine (slowing over the last 10 m), and the thrust axis on
    the local vertical with the side jets (PD law, pulse-width modulated)."""

    def __init__(self, sink_rate_mps: float = 1.5, touchdown_rate_mps: float = 0.5,
                 flare_height_m: float = 10.0, natural_frequency_radps: float = 2.0):
        self.sink_rate_mps = sink_rate_mps
        self.touchdown_rate_mps = touchdown_rate_mps
        self.flare_height_m = flare_height_m
        self.wn = natural_frequency_radps

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.vehicle, self.period_s = vehicle, control_period_s
        self.spin_pci = np.array([0.0, 0.0, vehicle.planet.rotation_radps])  # [rad/s]
        self.pad_depth_m = -min(p[0] for p in vehicle.pads_body_m)  # pads below the CoM [m]
        self.inertia = np.array(vehicle.inertia0_body_kgm2)  # [kg m^2]
        self.torque_axes = vehicle.jet_torque_axes()  # (n_jets, 3) torque per newton [m]

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        r = np.linalg.norm(sensors.r_pci_m)
        up = sensors.r_pci_m / r
        v_ground = sensors.v_pci_mps - np.cross(self.spin_pci, sensors.r_pci_m)  # [m/s]
        height = r - self.vehicle.planet.radius_m - self.pad_depth_m  # pads above ground [m]
        sink = self.sink_rate_mps if height > self.flare_height_m else max(
            self.touchdown_rate_mps, self.sink_rate_mps * height / self.flare_height_m)
        a_up = self.vehicle.planet.mu_m3ps2 / r**2 + (-sink - v_ground @ up)  # [m/s^2]
        rot = rotation_matrix(sensors.q_pci_wxyz)  # R_pci<-body
        thrust = sensors.mass_kg * a_up / (rot[:, 0] @ up)  # [N]
        error_body = rot.T @ np.cross(rot[:, 0], up)  # pointing error [rad], small angles
        torque = self.inertia * (self.wn**2 * error_body - 2.0 * self.wn * sensors.omega_body_radps)
        return ActuatorCommand(main_throttle=float(np.clip(thrust / self.vehicle.main_thrust_N, 0, 1)),
                               jet_on_time_s=self.pulse_widths(t_s, torque))

    def pulse_widths(self, t_s: float, torque_body_Nm: np.ndarray) -> tuple[float, ...]:
        """Per body axis, the jets that push that way open for |torque| / their full torque of
        the period (their thrust decays by blowdown)."""
        v = self.vehicle
        thrust = v.jet_thrust0_N * np.exp(-t_s / v.jet_blowdown_time_s)  # [N]
        on = np.zeros(len(v.jets))
        for axis in range(3):
            mine = [j for j, arm in enumerate(self.torque_axes)
                    if np.argmax(np.abs(arm)) == axis and arm[axis] * torque_body_Nm[axis] > 0]
            if mine:
                full = thrust * sum(abs(self.torque_axes[j, axis]) for j in mine)  # [N m]
                on[mine] = min(1.0, abs(torque_body_Nm[axis]) / full) * self.period_s
        return tuple(on)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sink-rate", type=float, default=1.5, help="sink rate above 10 m [m/s]")
    ap.add_argument("--quick", action="store_true", help="(hover50 is short either way)")
    args = ap.parse_args(argv)
    from mjlander import scenario
    from mjlander.sim.simulation import Simulation

    sim = Simulation(scenario.load("hover50"), seed=0, controller=SoftLander(args.sink_rate),
                     controller_name="SoftLander")
    report = sim.run().report
    td = report["touchdown"]
    print(f"hover50 with SoftLander: {report['outcome']} ({report['reason']}); touchdown at "
          f"{td['t_s']:.1f} s, {td['com_velocity_surface_mps']['vertical']:+.2f} m/s")
    assert report["outcome"] == "landed", report["reason"]
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The frame of the terminal-descent baselines and their shared phases.

Each law (`ZemZev`, `Polynomial`, `Lcvx`) gives an engine acceleration in east-north-up at the
landing site; this base class does the rest, the same for all of them:

1. navigation: position and velocity relative to the rotating ground, in ENU at the site;
   gravity mu / r^2 along -up (flat-planet model of the laws);
2. the law flies to the aim point ``gate_height_m`` above the site (pads' height) at
   ``touchdown_speed_mps`` downward; when the law's time to go falls under
   ``terminal_time_s`` or the pads are under the gate height, the terminal phase holds the descent
   rate at ``touchdown_speed_mps`` and nulls the horizontal velocity (Apollo's rate-of-descent
   mode after the approach phase, Klumpp 1974); with hazard avoidance (``hazard``, `Divert`) the
   scan at its gate retargets the law to the chosen site, and a law with ``gate_hold`` first
   flies to the scan gate over the target, holds the descent rate there while the scan's images
   are taken, and then flies to the site chosen (or, none chosen, to the target);
3. at the first pad contact the engines are cut;
4. the commanded acceleration, bounded by the engines' maximum, goes to `tracking.ThrustTracker`.
"""

from __future__ import annotations

import math

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.frames import aim_site_rad, enu_basis
from mjlander_controllers.hazard import HazardSettings

from .divert import Divert
from .tracking import ThrustTracker


class TerminalDescent:
    """Shared phases; a law implements ``law(t_s, r_enu, v_enu, g, mass_kg) -> (accel_enu, t_go_s)``."""

    telemetry_units = {"phase": "1", "main_on": "1", "accel_cmd_mps2": "m/s^2"}
    gate_hold = False  # with hazard avoidance, the law first flies to the scan gate and holds there

    def __init__(self, *, target_latitude_deg: float | None = None,
                 target_longitude_deg: float | None = None,
                 gate_height_m: float = 10.0, touchdown_speed_mps: float = 0.7,
                 terminal_time_s: float = 2.0, terminal_gain_per_s: float = 1.0,
                 natural_frequency_radps: float = 2.0, damping_ratio: float = 1.0,
                 min_on_time_s: float = 0.02, max_misalignment_deg: float = 20.0,
                 hazard: dict | None = None):
        self.hazard = None if hazard is None else HazardSettings.from_params(dict(hazard))
        self.target_deg = (target_latitude_deg, target_longitude_deg)  # None: VehicleInfo.target
        if gate_height_m <= 0.0 or touchdown_speed_mps <= 0.0 or terminal_time_s < 0.0:
            raise ValueError("gate_height_m and touchdown_speed_mps must be > 0, terminal_time_s >= 0")
        self.gate = float(gate_height_m)
        self.v_td = float(touchdown_speed_mps)
        self.t_terminal = float(terminal_time_s)
        self.k_terminal = float(terminal_gain_per_s)
        self.attitude = (float(natural_frequency_radps), float(damping_ratio), float(min_on_time_s),
                         float(max_misalignment_deg))

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.vehicle = vehicle
        self.period = control_period_s
        self.tracker = ThrustTracker(vehicle, control_period_s, *self.attitude)
        lat, lon = aim_site_rad(vehicle, *self.target_deg)
        self.site_pcpf = vehicle.planet.radius_m * np.array(
            [math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
        self.pad_depth = -min(p[0] for p in vehicle.pads_body_m)  # pads below the CoM [m]
        self.aim_r = np.array([0.0, 0.0, self.pad_depth + self.gate])  # CoM at the gate
        self.aim_v = np.array([0.0, 0.0, -self.v_td])
        self.terminal = False
        self.cut = False
        self.ground_m = 0.0  # the ground's height at the aim point over the site's sphere [m]
        self.t_go = math.inf  # the law's last time to go [s]
        self.divert = None if self.hazard is None else Divert(self.hazard, vehicle)
        self.approach = self.divert is not None and self.gate_hold  # flying to the scan gate
        self.holding = False  # the rate-of-descent hold at the scan gate, until the scan is done
        if self.approach:  # the CoM at the scan gate over the target
            self.aim_r = np.array([0.0, 0.0, self.pad_depth + self.hazard.gate_height_m])

    def _site_frame(self, t_s: float):
        """ENU rows at the site and the site's pci position at time t_s."""
        w = self.vehicle.planet.rotation_radps
        c, sn = math.cos(w * t_s), math.sin(w * t_s)
        site = np.array([c * self.site_pcpf[0] - sn * self.site_pcpf[1],
                         sn * self.site_pcpf[0] + c * self.site_pcpf[1], self.site_pcpf[2]])
        return enu_basis(site), site

    def _to_site(self, t_s: float, points_pci: np.ndarray) -> np.ndarray:
        E, site = self._site_frame(t_s)
        return (points_pci - site) @ E.T

    def retarget(self, east_m: float, north_m: float, ground_m: float) -> None:
        """Aim at a new point of the site frame: the CoM at the gate over ground at ground_m."""
        self.ground_m = float(ground_m)
        self.aim_r = np.array([east_m, north_m, self.ground_m + self.pad_depth + self.gate])

    def _navigate(self, t_s: float, s: SensorPacket):
        """Site position in pci now, ENU rows there, and the state relative to the ground."""
        w = self.vehicle.planet.rotation_radps
        E, site = self._site_frame(t_s)
        v_ground = s.v_pci_mps - np.cross([0.0, 0.0, w], s.r_pci_m)
        # the site's up is the local vertical; heights are along it (flat-planet model)
        return E, E @ (s.r_pci_m - site), E @ v_ground

    def step(self, t_s: float, s: SensorPacket) -> ActuatorCommand:
        if self.cut or any(s.pad_contact):
            self.cut = True
            cmd = self.tracker.off()
            if self.divert is not None:
                cmd.telemetry.update(self.divert.telemetry())
            return cmd
        E, r, v = self._navigate(t_s, s)
        g = self.vehicle.planet.mu_m3ps2 / float(s.r_pci_m @ s.r_pci_m)
        height = float(r[2] - self.pad_depth)
        if self.divert is not None and not self.terminal:
            scans = self.divert.scans
            choice = self.divert.update(t_s, s, self._to_site, height, self.aim_r[:2],
                                        *self._site_reach(t_s, r, v, g, s.mass_kg),
                                        must_see=self.aim_r[:2] if self.approach else None)
            if choice is not None or (self.approach and self.divert.scans > scans):
                self.approach = self.holding = False
                self._after_scan(t_s, r, v, g, s.mass_kg, choice)
        t_go = 0.0
        if not self.terminal and not self.holding:
            accel, t_go = self.law(t_s, r, v, g, s.mass_kg)
            self.t_go = t_go
            if self.approach:
                self.holding = t_go <= self.t_terminal or height <= self.hazard.gate_height_m
            else:
                self.terminal = t_go <= self.t_terminal or height - self.ground_m <= self.gate
        if self.terminal or self.holding:  # rate-of-descent hold, horizontal velocity nulled
            accel = np.array([-self.k_terminal * v[0], -self.k_terminal * v[1],
                              g + self.k_terminal * (-self.v_td - v[2])])
        a_max = self.tracker.max_accel(s.mass_kg)
        norm = float(np.linalg.norm(accel))
        if norm > a_max:
            accel = accel * (a_max / norm)
        telemetry = {"phase": 2.0 if self.terminal else 1.0, "t_go_s": t_go, "height_m": height}
        if self.divert is not None:
            telemetry.update(self.divert.telemetry())
        return self.tracker.command(t_s, s, E.T @ accel, telemetry)

    def _after_scan(self, t_s, r, v, g, mass_kg, choice) -> None:
        """Aim at the site the scan chose; after a hold at the scan gate that chose none, at the
        target, over the ground the map measured there (the reference sphere where it has no
        return: the aim of a blind descent)."""
        if choice is not None:
            self.retarget(*choice.xy_m, choice.height_m)
        else:
            self.retarget(0.0, 0.0, self._target_ground())

    def _target_ground(self) -> float:
        """The map's ground height at the target (0, the reference sphere, where it has none)."""
        ground = self.divert.ground_at(np.zeros(2))
        return 0.0 if ground is None else ground

    def _site_reach(self, t_s: float, r: np.ndarray, v: np.ndarray, g: float, mass_kg: float):
        """The divert's reachability (`Divert.update`'s ``reach``, ``verify``, ``checks``): the
        rest-to-rest estimate over the law's time to go (`Divert.rest_to_rest`), no site check."""
        return self.divert.rest_to_rest(self.t_go, self.tracker.max_accel(mass_kg), g, mass_kg), None, 0

    def law(self, t_s: float, r: np.ndarray, v: np.ndarray, g: float, mass_kg: float):
        raise NotImplementedError

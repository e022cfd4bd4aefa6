"""The guidance baselines' hazard-detection gate and divert (`mjlander_controllers.hazard`).

Below ``gate_height_m`` over the site the lidar's images go into an elevation map; after
``images_per_scan`` of them the hazard map is made and a site chosen, and the law is retargeted to
it (`TerminalDescent.retarget`: the aim point moves over the chosen cell, at the map's ground height
there). A re-scan below ``rescan_height_m`` adds its images and moves the aim only if the site chosen
before is no longer safe within the landing margin, or a reachable site costs ``switch_cost``
less. A law may test a site with its own model (LCvx: its programme solved to it, `verify`): the
cheapest candidates are then tried in order of cost and the first it passes is chosen.
"""

from __future__ import annotations

import numpy as np

from mjlander_controllers import hazard as hz
from mjlander_controllers.api import SensorPacket, VehicleInfo


class Divert:
    """The scan-and-divert state of one run."""

    def __init__(self, settings: hz.HazardSettings, vehicle: VehicleInfo):
        if "lidar" not in vehicle.instruments:
            raise ValueError("hazard: the scenario has no [sensors.lidar]")
        self.s = settings
        self.vehicle = vehicle
        self.limits = hz.Limits.of(vehicle, settings)
        self.map: hz.ElevationMap | None = None
        self.hmap: hz.HazardMap | None = None
        self.choice: hz.Choice | None = None
        self.states: list[tuple[float, np.ndarray, np.ndarray]] = []  # (t, r_pci, q) of recent ticks
        self.scans_due = [settings.gate_height_m] + ([settings.rescan_height_m]
                                                      if settings.rescan_height_m > 0.0 else [])
        self.points: list[np.ndarray] = []  # each image's returns in the site frame (for recordings)
        self.images = 0
        self.scans = 0
        self.divert_m = 0.0

    def _state_at(self, t_s: float):
        t, r, q = min(self.states, key=lambda st: abs(st[0] - t_s))
        return r, q

    def update(self, t_s: float, s: SensorPacket, to_site, height_m: float, aim_xy: np.ndarray,
               reach, verify=None, checks: int = 0, must_see: np.ndarray | None = None
               ) -> hz.Choice | None:
        """A new site to aim at, or None. ``to_site(t, p_pci) -> (n, 3)`` puts pci points at time t
        in the site frame; ``height_m`` is the pads' height over the site. ``reach(delta_m, left_kg)``
        gives the cells (by their divert from the aim point) the law can reach with ``left_kg`` of
        propellant (None: no check); a law that has its own test of a site, ``verify(xy_m,
        ground_m, left_kg) -> bool`` (LCvx: its programme solved to it), gets the ``checks`` cheapest
        candidates in order of cost, and the first it passes is chosen. With ``must_see`` (a
        horizontal point of the site frame) an image goes into the map only if one of its returns
        falls within half a cell of that point (the scan from a hold waits until its field holds
        the aim)."""
        self.states = [st for st in self.states if st[0] > t_s - 2.0] + [
            (t_s, np.asarray(s.r_pci_m, float), np.asarray(s.q_pci_wxyz, float))]
        if not self.scans_due or height_m > self.scans_due[0] or s.lidar is None:
            return None
        r, q = self._state_at(s.lidar.t_s)
        points = to_site(s.lidar.t_s, hz.lidar_points(s.lidar, r, q))
        if must_see is not None and not np.any(np.all(np.abs(points[:, :2] - must_see) <= 0.5 * self.s.cell_m,
                                                     axis=1)):
            return None
        if self.map is None:
            sub = to_site(t_s, np.asarray(s.r_pci_m, float)[None])[0, :2]
            self.map = hz.ElevationMap(sub, self.s.map_half_m, self.s.cell_m)
        self.map.add(points)
        self.points.append(points)
        self.images += 1
        if self.images < self.s.images_per_scan * (self.scans + 1):
            return None
        self.scans_due.pop(0)
        self.scans += 1
        self.hmap = hz.hazard_map(self.map, self.limits, self.s.min_coverage)
        s_m = hz.margin_score(self.hmap, self.s.cell_m, self.s.landing_margin_m)
        left = None
        if self.s.propellant_kg > 0.0:
            left = self.s.propellant_kg - (self.vehicle.mass0_kg - s.mass_kg) - self.s.propellant_reserve_kg
        choice = self._choose(s_m, aim_xy, lambda d: reach(d, left), verify, checks, left)
        if choice is None:
            return None
        self.choice = choice
        self.divert_m = float(np.hypot(*choice.xy_m))
        return choice

    def rest_to_rest(self, t_go_s: float, a_max_mps2: float, g_mps2: float, mass_kg: float):
        """``update``'s ``reach`` by the rest-to-rest estimate over the remaining time t_go
        (`hazard.reachable`)."""
        c_e, frac = self.vehicle.main_exhaust_velocity_mps, self.s.divert_accel_fraction
        return lambda d, left_kg: hz.reachable(d, t_go_s, a_max_mps2, g_mps2, mass_kg, c_e, left_kg, frac)

    def _choose(self, s_m, aim_xy, reach, verify, checks, left) -> hz.Choice | None:
        """The least-cost reachable site that beats the kept one by ``switch_cost``; with
        ``verify``, the first of the ``checks`` cheapest that it passes (a failed one is struck
        off the candidates)."""
        kept = self._kept_cost(s_m)
        struck = np.zeros(s_m.shape, bool)
        for _ in range(checks if verify is not None else 1):
            choice = hz.choose(self.hmap, s_m, np.zeros(2), aim_xy, lambda d: reach(d) & ~struck,
                               self.s.distance_scale_m)
            if choice is None or choice.cost >= kept - self.s.switch_cost:
                return None
            if verify is None or verify(choice.xy_m, choice.height_m, left):
                return choice
            col, row = self.map.cells(choice.xy_m)
            struck[row, col] = True
        return None

    def ground_at(self, xy_m: np.ndarray) -> float | None:
        """The map's ground height at a point: its cell's footprint plane where scored, else the
        mean of its cell's returns; None where the map has no return there."""
        if self.hmap is None:
            return None
        col, row = self.map.cells(xy_m)
        if not (0 <= col < self.map.n and 0 <= row < self.map.n):
            return None
        z = self.hmap.height_m[row, col]
        return float(z) if np.isfinite(z) else (float(self.map.means()[2, row, col])
                                                if self.map.count[row, col] > 0 else None)

    def _kept_cost(self, s_margin: np.ndarray) -> float:
        """The cost of the site chosen before, on the new map (inf: none, or no longer safe)."""
        if self.choice is None:
            return np.inf
        m = self.map
        col, row = m.cells(self.choice.xy_m)
        s = float(s_margin[row, col])
        return s + float(np.hypot(*self.choice.xy_m)) / self.s.distance_scale_m if s <= 1.0 else np.inf

    def telemetry(self) -> dict:
        """Scans, images and divert distance; the chosen site (site frame) once there is one."""
        out = {"hda_scans": float(self.scans), "hda_images": float(self.images),
               "hda_divert_m": self.divert_m}
        if self.choice is not None:
            c = self.choice
            out.update(hda_site_east_m=float(c.xy_m[0]), hda_site_north_m=float(c.xy_m[1]),
                       hda_site_height_m=c.height_m, hda_site_score=c.score,
                       hda_safe_cells=float(c.safe_cells))
        return out

"""Hazard detection and avoidance: from flash-lidar range images to a safe landing site.

The chain (flight software: the packet's navigation state and the lidar's geometry as its reading
states them, `LidarReading`; no plant access):

1. points: each pixel's return p = r + R(q) (m + rho d), r the centre of mass and q the attitude
   at the image's time (the packets' state, kept for the lidar's latency), m the mount point and d
   the pixel's ray in body axes; put in the landing site's east-north-up frame (flat-planet model
   of the guidance laws: the site's up is the local vertical, x east, y north, z up from the
   reference sphere at the site);
2. elevation map: a square grid of ``cell_m`` cells in that frame, centred on the vehicle's ground
   point at the first image; each cell keeps its returns' count, mean (x, y, z) and highest z,
   z, over every image of every scan;
3. hazard map: at each cell, over the cells within the footprint radius (the pads' reach plus
   ``footprint_margin_m``), the least-squares plane z = a + b x + c y through the cells' mean
   points, and from it
   - slope: atan(sqrt(b^2 + c^2)),
   - protrusion: the highest return above the plane (a rock under the hull),
   - roughness: the RMS of the cells' mean residuals,
   - step: the highest cell-mean residual less the lowest (peak to valley in the footprint);
   each over its limit (`Limits`, from `VehicleInfo` and the settings) gives the cell's hazard
   score s = max(slope / slope_limit, protrusion / protrusion_limit, roughness / roughness_limit,
   step / step_limit); s <= 1 is safe. A cell whose footprint is less than ``min_coverage``
   observed has no score (unsafe);
4. site choice: the landing-error margin takes the largest score within ``landing_margin_m`` of
   a cell (s_m); among the cells with s_m <= 1 that are reachable, the one of least cost

       J = s_m + |c - target| / distance_scale_m

   (the target the scenario's site), reachable when the divert Delta = c - aim (aim: the aim
   point now) fits the remaining time t_go: the energy-optimal rest-to-rest shift's peak
   acceleration 6 |Delta| / t_go^2 <= divert_accel_fraction x sqrt(a_max^2 - g^2), and its
   propellant m (1 - exp(-3 |Delta| / (c_e t_go))) (its delta-v the L1 norm of that profile,
   3 |Delta| / t_go) within the remaining propellant less ``propellant_reserve_kg``.

A re-scan at ``rescan_height_m`` adds its images to the map and keeps the chosen site while its
s_m stays <= 1, unless a reachable site costs ``switch_cost`` less. Without a safe reachable cell
the aim is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from mjlander_controllers.api import LidarReading, VehicleInfo
from mjlander_controllers.frames import rotation_matrix


@dataclass(frozen=True)
class HazardSettings:
    """``[controller.params.hazard]`` of the guidance baselines (`mjlander_controllers.baselines`)
    and canuto2013 (`mjlander_controllers.canuto2013`): hazard detection and avoidance
    (`mjlander_controllers.hazard`). The table's presence turns it on; the scenario needs
    ``[sensors.lidar]`` with ``enabled = true`` (without it, loading the scenario fails naming
    ``controller.params.hazard``).

    Attributes:
        gate_height_m: the scan starts when the pads come below this height over the site.
        images_per_scan: lidar images gathered into the map before a site is chosen.
        rescan_height_m: a second scan at this height refines the choice (0: none).
        cell_m: the elevation map's cell side.
        map_half_m: half the elevation map's side.
        footprint_margin_m: the footprint's radius beyond the pads' reach from the axis.
        landing_margin_m: radius of the landing error a site must be safe within.
        max_slope_deg: slope limit (the lesser of it and `VehicleInfo.tip_over_rad`).
        clearance_margin_m: the protrusion limit is `VehicleInfo.hull_clearance_m` less this.
        max_roughness_m: limit of the RMS residual about the footprint's plane.
        min_coverage: fraction of a footprint's cells with returns for the cell to be scored
            (1: the whole footprint observed; less lets a site be chosen beside unseen ground).
        distance_scale_m: distance from the target that costs as much as the whole hazard margin.
        divert_accel_fraction: share of the engines' horizontal acceleration a divert may use.
        propellant_kg: usable propellant at t = 0 (not in `VehicleInfo`; 0: no propellant check).
        propellant_reserve_kg: propellant a divert must leave.
        switch_cost: a re-scan moves the aim to a new site only if it costs this much less.
    """

    gate_height_m: float = 60.0
    images_per_scan: int = 3
    rescan_height_m: float = 0.0
    cell_m: float = 0.5
    map_half_m: float = 16.0
    footprint_margin_m: float = 0.5
    landing_margin_m: float = 1.0
    max_slope_deg: float = 10.0
    clearance_margin_m: float = 0.1
    max_roughness_m: float = 0.1
    min_coverage: float = 1.0
    distance_scale_m: float = 10.0
    divert_accel_fraction: float = 0.5
    propellant_kg: float = 0.0
    propellant_reserve_kg: float = 0.0
    switch_cost: float = 0.2

    @classmethod
    def from_params(cls, params: dict) -> "HazardSettings":
        """From the scenario's table; a ValueError names a key it does not know or a bad value."""
        known = {f.name: f for f in fields(cls)}
        for key in params:
            if key not in known:
                raise ValueError(f"hazard.{key}: not a hazard setting (one of {', '.join(known)})")
        s = cls(**{k: (int(v) if known[k].type in ("int", int) else float(v)) for k, v in params.items()})
        positive = ("gate_height_m", "cell_m", "map_half_m", "distance_scale_m", "images_per_scan")
        for key in positive:
            if getattr(s, key) <= 0:
                raise ValueError(f"hazard.{key}: must be > 0, got {getattr(s, key)}")
        if not 0.0 <= s.rescan_height_m < s.gate_height_m:
            raise ValueError(f"hazard.rescan_height_m: 0 or below gate_height_m, got {s.rescan_height_m}")
        if not 0.0 < s.min_coverage <= 1.0 or not 0.0 < s.divert_accel_fraction <= 1.0:
            raise ValueError("hazard.min_coverage and hazard.divert_accel_fraction: in (0, 1]")
        return s


@dataclass(frozen=True)
class Limits:
    """What the vehicle can land on [rad, m], and the footprint they are judged over [m]."""

    slope_rad: float
    protrusion_m: float
    roughness_m: float
    step_m: float
    footprint_radius_m: float

    @classmethod
    def of(cls, vehicle: VehicleInfo, s: HazardSettings) -> "Limits":
        """Slope: the lesser of the setting and the tip-over angle; protrusion: the hull's
        clearance less the margin; step: the height under one pad that tilts the vehicle by the
        slope limit over the shortest span between two pads; footprint: the pads' reach plus the
        margin."""
        if vehicle.hull_clearance_m <= s.clearance_margin_m:
            raise ValueError(f"hazard: the vehicle's hull clearance {vehicle.hull_clearance_m} m is "
                             f"not above clearance_margin_m {s.clearance_margin_m}")
        pads = np.array(vehicle.pads_body_m)[:, 1:]  # across the thrust axis
        slope = min(math.radians(s.max_slope_deg), vehicle.tip_over_rad or math.inf)
        span = min(float(np.linalg.norm(a - b)) for i, a in enumerate(pads) for b in pads[i + 1:])
        reach = float(np.max(np.linalg.norm(pads, axis=1)))
        return cls(slope, vehicle.hull_clearance_m - s.clearance_margin_m, s.max_roughness_m,
                   span * math.tan(slope), reach + s.footprint_margin_m)


def lidar_points(reading: LidarReading, r_pci_m: np.ndarray, q_pci_wxyz: np.ndarray) -> np.ndarray:
    """(n, 3) pci positions of the image's returns (NaN pixels dropped)."""
    rho = reading.range_m.reshape(-1)
    ok = np.isfinite(rho)
    rays = reading.directions_body.reshape(-1, 3)[ok] * rho[ok, None] + reading.position_body_m
    return np.asarray(r_pci_m, float) + rays @ rotation_matrix(q_pci_wxyz).T


class ElevationMap:
    """Per-cell sums of the returns in the site frame (x east, y north, z up)."""

    def __init__(self, centre_xy: np.ndarray, half_m: float, cell_m: float):
        self.cell = float(cell_m)
        self.n = int(round(2.0 * half_m / cell_m))
        self.origin = np.round(np.asarray(centre_xy, float) / cell_m) * cell_m - 0.5 * self.n * cell_m
        shape = (self.n, self.n)  # [row: north, column: east]
        self.count = np.zeros(shape)
        self.sum = np.zeros((3,) + shape)
        self.top = np.full(shape, -np.inf)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of the cell centres, each (n, n)."""
        axis = self.origin[:, None] + (np.arange(self.n) + 0.5) * self.cell
        return np.meshgrid(axis[0], axis[1])

    def cells(self, xy_m: np.ndarray) -> np.ndarray:
        """(column, row) of the cell holding each horizontal point (..., 2) [m] (off the map
        where either is outside [0, n))."""
        return np.floor((np.asarray(xy_m, float) - self.origin) / self.cell).astype(int)

    def add(self, points_site_m: np.ndarray) -> int:
        """Bin points (n, 3) into their cells; returns how many fell on the map."""
        ij = self.cells(points_site_m[:, :2])
        on = np.all((ij >= 0) & (ij < self.n), axis=1)
        p, col, row = points_site_m[on], ij[on, 0], ij[on, 1]
        flat = row * self.n + col
        size = self.n * self.n
        self.count += np.bincount(flat, minlength=size).reshape(self.n, self.n)
        for k in range(3):
            self.sum[k] += np.bincount(flat, p[:, k], minlength=size).reshape(self.n, self.n)
        np.maximum.at(self.top.reshape(-1), flat, p[:, 2])
        return int(on.sum())

    def means(self) -> np.ndarray:
        """(3, n, n) mean point of each cell (NaN: no return)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.count > 0, self.sum / self.count, np.nan)


@dataclass
class HazardMap:
    """Per cell of an `ElevationMap` (NaN where unscored): the footprint plane's slope [rad] and
    height at the cell [m], protrusion, roughness, step [m], observed fraction and score."""

    x_m: np.ndarray
    y_m: np.ndarray
    slope_rad: np.ndarray
    height_m: np.ndarray
    protrusion_m: np.ndarray
    roughness_m: np.ndarray
    step_m: np.ndarray
    coverage: np.ndarray
    score: np.ndarray
    residual_m: np.ndarray  # each cell's highest return above its own footprint plane [m]


def disc(radius_cells: float) -> np.ndarray:
    """Boolean (2k+1, 2k+1) mask of the cells within a radius (in cells) of the centre."""
    k = int(math.ceil(radius_cells))
    i = np.arange(-k, k + 1)
    return np.hypot(*np.meshgrid(i, i)) <= radius_cells + 1e-9


def _windows(a: np.ndarray, k: int, fill: float) -> np.ndarray:
    """(n, n, 2k+1, 2k+1) views of the (2k+1)^2 cells about each cell, padded with ``fill``."""
    return sliding_window_view(np.pad(a, k, constant_values=fill), (2 * k + 1, 2 * k + 1))


def hazard_map(emap: ElevationMap, limits: Limits, min_coverage: float) -> HazardMap:
    """The footprint's plane fit and its hazard measures at every cell (module docstring, 3)."""
    mask = disc(limits.footprint_radius_m / emap.cell)
    k = mask.shape[0] // 2
    mean = emap.means()
    xc, yc = emap.centres()
    valid = np.isfinite(mean[2])
    w = _windows(valid.astype(float), k, 0.0) * mask
    dx = _windows(np.nan_to_num(mean[0] - xc), k, 0.0)  # offsets from each cell's own centre
    dy = _windows(np.nan_to_num(mean[1] - yc), k, 0.0)
    off = (np.arange(-k, k + 1) * emap.cell)
    dx = dx + off[None, None, None, :]
    dy = dy + off[None, None, :, None]
    z = _windows(np.nan_to_num(mean[2]), k, 0.0)
    basis = np.stack([np.ones_like(dx), dx, dy], axis=-1)  # (n, n, w, w, 3)
    A = np.einsum("...ij,...ija,...ijb->...ab", w, basis, basis)
    b = np.einsum("...ij,...ija,...ij->...a", w, basis, z)
    coverage = w.sum(axis=(-1, -2)) / mask.sum()
    ok = (coverage >= min_coverage) & (np.abs(np.linalg.det(A)) > 1e-9)
    coef = np.full(A.shape[:-1], np.nan)
    coef[ok] = np.linalg.solve(A[ok], b[ok][..., None])[..., 0]
    plane = coef[..., 0, None, None] + coef[..., 1, None, None] * dx + coef[..., 2, None, None] * dy
    use = w > 0
    top = _windows(np.where(valid, emap.top, np.nan), k, np.nan) - plane
    res = z - plane
    with np.errstate(invalid="ignore"):
        protrusion = np.max(np.where(use, top, -np.inf), axis=(-1, -2))
        step = (np.max(np.where(use, res, -np.inf), axis=(-1, -2))
                - np.min(np.where(use, res, np.inf), axis=(-1, -2)))
        rough = np.sqrt(np.sum(np.where(use, res * res, 0.0), axis=(-1, -2)) / np.maximum(w.sum(axis=(-1, -2)), 1))
    slope = np.arctan(np.hypot(coef[..., 1], coef[..., 2]))
    nan = lambda a: np.where(ok, a, np.nan)
    score = np.maximum.reduce([slope / limits.slope_rad, protrusion / limits.protrusion_m,
                               rough / limits.roughness_m, step / limits.step_m])
    own = np.where(valid, emap.top - coef[..., 0], np.nan)
    return HazardMap(xc, yc, nan(slope), nan(coef[..., 0]), nan(protrusion), nan(rough), nan(step),
                     coverage, nan(score), nan(own))


def margin_score(hmap: HazardMap, cell_m: float, margin_m: float) -> np.ndarray:
    """The largest score within ``margin_m`` of each cell (an unscored cell counts as unsafe)."""
    mask = disc(margin_m / cell_m)
    k = mask.shape[0] // 2
    s = _windows(np.where(np.isfinite(hmap.score), hmap.score, np.inf), k, np.inf)
    return np.max(np.where(mask, s, -np.inf), axis=(-1, -2))


@dataclass(frozen=True)
class Choice:
    """The chosen site (site frame) and what it was chosen from."""

    xy_m: np.ndarray
    height_m: float
    score: float
    cost: float
    safe_cells: int
    reachable_cells: int


def reachable(delta_m: np.ndarray, t_go_s: float, a_max_mps2: float, g_mps2: float, mass_kg: float,
              exhaust_mps: float, propellant_left_kg: float | None, fraction: float) -> np.ndarray:
    """Diverts (by |Delta| [m]) the remaining time allows (module docstring, 4)."""
    a_side = fraction * math.sqrt(max(a_max_mps2 ** 2 - g_mps2 ** 2, 0.0))
    ok = 6.0 * delta_m / max(t_go_s, 1e-3) ** 2 <= a_side
    if propellant_left_kg is not None:
        dv = 3.0 * delta_m / max(t_go_s, 1e-3)
        ok &= mass_kg * (1.0 - np.exp(-dv / exhaust_mps)) <= propellant_left_kg
    return ok


def choose(hmap: HazardMap, s_margin: np.ndarray, target_xy: np.ndarray, aim_xy: np.ndarray,
           can_reach, distance_scale_m: float) -> Choice | None:
    """The least-cost safe reachable cell, J = s_m + |c - target| / distance_scale_m; None: none."""
    d_target = np.hypot(hmap.x_m - target_xy[0], hmap.y_m - target_xy[1])
    ok_reach = can_reach(np.hypot(hmap.x_m - aim_xy[0], hmap.y_m - aim_xy[1]))
    safe = (s_margin <= 1.0) & np.isfinite(hmap.height_m)
    cand = safe & ok_reach
    if not cand.any():
        return None
    cost = np.where(cand, s_margin + d_target / distance_scale_m, np.inf)
    i = np.unravel_index(int(np.argmin(cost)), cost.shape)
    return Choice(np.array([hmap.x_m[i], hmap.y_m[i]]), float(hmap.height_m[i]), float(s_margin[i]),
                  float(cost[i]), int(safe.sum()), int(cand.sum()))

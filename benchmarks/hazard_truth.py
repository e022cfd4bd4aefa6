"""Ground truth for the hazard-detection chain (`mjlander_controllers.hazard`): the planet
terrain's own surface (heights and rock caps) binned and scored with the flight software's own
map and limits, a lidar image taken by the plant over a chosen point, and the rock-detection ROC
against the terrain's rock list.

The true surface at a horizontal point of a site frame (x east, y north from the site on the
reference sphere) is the terrain function's height there (`PlanetTerrain.height_m`) or, where
higher, the cap of a rock: a sphere of diameter D centred on the ground at its centre, so its top
stands D/2 over that ground and its cap sqrt(D^2/4 - d^2) at a distance d from its centre.
"""

from __future__ import annotations

import numpy as np

from mjlander_controllers import hazard as hz
from mjlander_controllers.frames import enu_basis

from mjlander.plant.planet_terrain import PlanetTerrain


class SiteFrame:
    """A site's east-north-up frame on the reference sphere, planet-fixed."""

    def __init__(self, site_unit: np.ndarray, radius_m: float):
        self.unit = np.asarray(site_unit, float) / np.linalg.norm(site_unit)
        self.radius_m = float(radius_m)
        self.E = enu_basis(self.unit)  # rows: east, north, up

    def units(self, xy_m: np.ndarray) -> np.ndarray:
        """Unit vectors of the sphere points beneath site-frame horizontal points (n, 2)."""
        p = self.radius_m * self.unit + xy_m[:, :1] * self.E[0] + xy_m[:, 1:2] * self.E[1]
        return p / np.linalg.norm(p, axis=1, keepdims=True)

    def to_site(self, points_pcpf_m: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(points_pcpf_m) - self.radius_m * self.unit) @ self.E.T


def rocks_site(terrain: PlanetTerrain, frame: SiteFrame, centre_xy: np.ndarray, half_m: float
               ) -> np.ndarray:
    """(n, 4) rocks about a site-frame point: x, y of the centre, ground height there, diameter."""
    centre = frame.units(np.asarray(centre_xy, float)[None])[0]
    rocks = terrain.rocks_in(centre, half_m)
    if not len(rocks):
        return np.zeros((0, 4))
    xy = frame.to_site(rocks[:, :3] * frame.radius_m)[:, :2]
    return np.column_stack([xy, terrain.height_m(rocks[:, :3]), rocks[:, 3]])


def surface_m(terrain: PlanetTerrain, frame: SiteFrame, xy_m: np.ndarray, rocks: np.ndarray
              ) -> np.ndarray:
    """True surface height [m] at site-frame points (n, 2): ground or rock cap, the higher."""
    z = terrain.height_m(frame.units(xy_m))
    for x, y, ground, d in rocks:
        d2 = (xy_m[:, 0] - x) ** 2 + (xy_m[:, 1] - y) ** 2
        z = np.where(d2 < 0.25 * d * d, np.maximum(z, ground + np.sqrt(np.maximum(0.25 * d * d - d2, 0.0))), z)
    return z


def truth_map(terrain: PlanetTerrain, frame: SiteFrame, like: hz.ElevationMap,
              spacing_m: float = 0.05) -> hz.ElevationMap:
    """An elevation map on the grid of ``like`` filled from the true surface sampled every
    ``spacing_m`` (no noise, no shadows)."""
    m = hz.ElevationMap(np.zeros(2), 0.5 * like.n * like.cell, like.cell)
    m.origin = like.origin.copy()
    side = like.n * like.cell
    s = np.arange(0.5 * spacing_m, side, spacing_m)
    x, y = np.meshgrid(like.origin[0] + s, like.origin[1] + s)
    xy = np.column_stack([x.ravel(), y.ravel()])
    centre = like.origin + 0.5 * side
    rocks = rocks_site(terrain, frame, centre, 0.5 * side + 1.0)
    m.add(np.column_stack([xy, surface_m(terrain, frame, xy, rocks)]))
    return m


def site_safe(terrain: PlanetTerrain, frame: SiteFrame, xy_m: np.ndarray, limits: hz.Limits,
              settings: hz.HazardSettings) -> tuple[bool, float]:
    """Is a site-frame point truly safe: the truth map's score within the landing margin of its
    cell (the flight software's definitions, `hazard.hazard_map`, `hazard.margin_score`)?"""
    half = limits.footprint_radius_m + settings.landing_margin_m + 2.0 * settings.cell_m
    grid = hz.ElevationMap(np.asarray(xy_m, float), half, settings.cell_m)
    truth = truth_map(terrain, frame, grid)
    hmap = hz.hazard_map(truth, limits, settings.min_coverage)
    s_m = hz.margin_score(hmap, settings.cell_m, settings.landing_margin_m)
    col, row = grid.cells(xy_m)
    return bool(s_m[row, col] <= 1.0), float(s_m[row, col])


def rock_statistics(hmap: hz.HazardMap, rocks: np.ndarray, cell_m: float,
                    truth: hz.HazardMap | None = None) -> tuple[np.ndarray, ...]:
    """Per rock on the scored map (the cell holding its centre, its top, scored): its height
    (D/2); the largest residual of the scored cells its disc (radius D/2) overlaps, where its
    returns lie (the detection statistic); its true top (ground + D/2) above the footprint plane
    the map fitted at its cell and above the plane fitted there to the true surface (``truth``,
    the same grid; NaN without it); and the residuals of the cells clear of every rock."""
    x, y, res = hmap.x_m, hmap.y_m, hmap.residual_m
    scored = np.isfinite(res)
    clear = scored.copy()
    heights, stats, tops, true_tops = [], [], [], []
    for rx, ry, ground, d in rocks:
        near = np.hypot(x - rx, y - ry)
        clear &= near > 0.5 * d + cell_m
        gap = np.hypot(np.maximum(np.abs(x - rx) - 0.5 * cell_m, 0.0),  # rock centre to cell
                       np.maximum(np.abs(y - ry) - 0.5 * cell_m, 0.0))
        own = np.unravel_index(int(np.argmin(gap)), gap.shape)
        if gap[own] == 0.0 and scored[own]:
            heights.append(0.5 * d)
            stats.append(float(res[scored & (gap < 0.5 * d)].max()))
            tops.append(ground + 0.5 * d - hmap.height_m[own])
            true_tops.append(np.nan if truth is None else ground + 0.5 * d - truth.height_m[own])
    return (np.array(heights), np.array(stats), np.array(tops), np.array(true_tops), res[clear])


def roc(heights: np.ndarray, stats: np.ndarray, clear: np.ndarray, min_height_m: float,
        thresholds: np.ndarray) -> list[tuple[float, float, float]]:
    """(threshold, recall of rocks taller than min_height_m, false-alarm rate of clear cells)."""
    tall = stats[heights > min_height_m]
    return [(float(t), float(np.mean(tall > t)) if len(tall) else float("nan"),
             float(np.mean(clear > t)) if len(clear) else float("nan")) for t in thresholds]


def lidar_image(physics, spec, frame: SiteFrame, xy_m, height_m: float, rng: np.random.Generator):
    """A lidar image (`mjlander.plant.instruments.Lidar`) taken at t = 0 with the vehicle's centre
    of mass ``height_m`` over the site-frame point ``xy_m`` (over the sphere), thrust axis up, the
    planet's patch loaded beneath it: (reading, r_pci, q_pci), pci = pcpf at t = 0."""
    from mjlander.plant.instruments import Lidar
    from mjlander.rotations import Rotation
    import mujoco

    r = frame.radius_m * frame.units(np.asarray(xy_m, float)[None])[0]
    r = r + height_m * frame.E[2]
    q = Rotation.from_matrix(np.column_stack([frame.E[2], frame.E[0], frame.E[1]])).as_quat(
        scalar_first=True)
    physics.set_state(r, np.zeros(3), q, np.zeros(3))
    physics.patch.load(r)
    mujoco.mj_forward(physics.model, physics.data)
    return Lidar(spec, rng).sample(physics, 0.0, 0.0), r, q

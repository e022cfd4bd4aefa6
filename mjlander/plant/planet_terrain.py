"""Terrain over the whole planet: a deterministic function of (planet radius, terrain settings,
seed, position). Pure numpy and scipy; `mjlander.plant.terrain.Patch` loads a window of it into the model
under the vehicle.

The sphere is cut into tiles on an equiangular cube-sphere grid: a unit vector's largest component
picks one of six faces, and its two other components over the largest give the angles (alpha, beta)
in [-pi/4, pi/4], cut into ``n`` equal steps per face edge, ``n`` the whole number nearest a
`TILE_M` tile at the face centre. Each tile (face, i, j) draws its own craters and rocks from a PRNG
seeded by (seed, stream, face, i, j), so whoever asks for the ground at a point (a drop test at a
site, an orbital descent coming down there, a test) gets the same answer; a crater reaches at most
its own diameter from its centre, and a query gathers every tile within that reach.

* Craters: the cumulative number per unit area of the lunar small-crater steady state (Trask 1966,
  from the Ranger photographs: log10 N = 10.9 - 2 log10 D, N per 10^6 km^2 with D in metres), i.e.
  N(>D) = 10^-1.1 D^-2 per m^2, times ``crater_density_scale``, between ``crater_diameter_min_m``
  and ``crater_diameter_max_m``. A tile's count is Poisson with the mean N x its exact area, the
  centres uniform in (alpha, beta) within it (the area element varies by < 1e-4 across a tile),
  the diameters from the truncated law's inverse CDF. Profile (assumption): a paraboloid bowl
  ``depth_ratio`` D deep below a rim crest of 0.2 x that depth at r = D/2, the rim falling as
  (2 - rho)^2 to the level at r = D.
* Rocks: the cumulative fractional area covered by rocks of diameter >= D of Golombek & Rapp (1997),
  F_k(D) = k exp(-q(k) D), q(k) = 1.79 + 0.152 / k (D in m), used for Viking, Pathfinder and later
  landing-site rock counts; the number per unit area of diameters in [D, D + dD] is then
  -dF/dD / (pi D^2 / 4), whose integral is `rock_cumulative_per_m2` (closed form with E1). A rock
  is a sphere of diameter D centred on the ground at its centre (assumption: half of it exposed;
  the heights of the measured rocks are about half their diameters). Rocks are not in the height
  function: they are collision spheres of their own.
* Mean slope (optional, ``slope_deg``): ramps of that slope rising and falling along the meridians
  with period ``slope_wavelength_m`` (a triangle wave in the arc length north, mean 0), so that the
  ground has that slope everywhere but on the ridge and valley lines; the equator lies mid-ramp
  (height 0, rising to the north), the ridges a quarter wavelength north of it.

Heights are clipped to +/- `relief_m` (the mean slope's amplitude plus twice the largest crater's
depth), so the model's heightfield holds every point of the function.
"""

from __future__ import annotations

import math

import numpy as np

from mjlander_controllers.frames import enu_basis

TILE_M = 100.0  # [m] nominal tile side (assumption: a few times the largest crater considered)
SNAP_PER_TILE = 50  # patch centres lie on a grid this many times finer than the tiles (~2 m)
TRASK_N1_PER_M2 = 10.0 ** -1.1  # Trask 1966: N(>D) = 10^10.9 D^-2 per 10^6 km^2, D in m
RIM_FRACTION = 0.2  # assumption: rim crest height over the bowl depth
MAX_ROCKS = 2000  # rock spheres the model may carry (the patch's expected count + 6 sigma)
MIN_ROCK_ABUNDANCE = 1e-6  # below it q(k) = 0.152 / k overflows the arithmetic of the law
MAX_RESOLUTION = 401  # heightfield samples per side of the planet's patch
# crater-samples one patch fill may evaluate (`crater_sample_pairs`): about 1 s at the ~85 ns a
# pair measured (3.2e3 craters on 97^2 samples: 2.5 s); droptest_planet's own settings: 1.3e5; the
# keys' ranges alone allowed 8e9 (339 s for a 2-s drop)
CRATER_SAMPLE_BUDGET = 1e7
CRATER_STREAM, ROCK_STREAM = 0, 1
_AXES = ((0, 1, 2), (1, 2, 0), (2, 0, 1))  # per major axis: (major, alpha's axis, beta's axis)


def golombek_q(k: float) -> float:
    """Golombek & Rapp (1997): q(k) = 1.79 + 0.152 / k [1/m]."""
    return 1.79 + 0.152 / k


def rock_cumulative_per_m2(k: float, d_m):
    """Rocks of diameter >= D per m^2 for F_k(D) = k exp(-q D): the integral from D to infinity of
    k q exp(-q x) / (pi x^2 / 4) dx = (4 k q / pi) (exp(-q D) / D - q E1(q D))."""
    if k <= 0.0:
        return np.zeros_like(np.asarray(d_m, float))
    q = golombek_q(k)
    d = np.asarray(d_m, float)
    from scipy.special import exp1  # local: scipy.special takes a third of a second to import

    return 4.0 * k * q / math.pi * (np.exp(-q * d) / d - q * exp1(q * d))


def crater_cumulative_per_m2(scale: float, d_m):
    """Craters of diameter >= D per m^2: scale x 10^-1.1 D^-2 (Trask 1966)."""
    return scale * TRASK_N1_PER_M2 * np.asarray(d_m, float) ** -2.0


def problem(cfg) -> str | None:
    """What is wrong with a ``planet`` terrain's settings ("key: why"), or None."""
    if cfg.seed < 0:
        return f"seed: must be >= 0, got {cfg.seed}"
    if cfg.crater_diameter_min_m >= cfg.crater_diameter_max_m:
        return (f"crater_diameter_min_m: {cfg.crater_diameter_min_m} must be below "
                f"crater_diameter_max_m {cfg.crater_diameter_max_m}")
    if cfg.crater_diameter_max_m > TILE_M:
        return f"crater_diameter_max_m: at most the {TILE_M:g}-m tile, got {cfg.crater_diameter_max_m}"
    if cfg.rock_diameter_min_m >= cfg.rock_diameter_max_m:
        return (f"rock_diameter_min_m: {cfg.rock_diameter_min_m} must be below "
                f"rock_diameter_max_m {cfg.rock_diameter_max_m}")
    if 0.0 < cfg.rock_abundance < MIN_ROCK_ABUNDANCE:
        return (f"rock_abundance: 0 (no rocks) or {MIN_ROCK_ABUNDANCE:g} to 0.5, got "
                f"{cfg.rock_abundance}")
    if cfg.resolution > MAX_RESOLUTION:
        return (f"resolution: at most {MAX_RESOLUTION} samples per side for the planet's patch "
                f"(it is refilled as the vehicle moves), got {cfg.resolution}")
    if cfg.size_m > TILE_M:
        return f"size_m: the loaded patch is at most one {TILE_M:g}-m tile across, got {cfg.size_m}"
    if (pairs := crater_sample_pairs(cfg)) > CRATER_SAMPLE_BUDGET:
        return (f"crater_density_scale: {cfg.crater_density_scale} with craters of "
                f"{cfg.crater_diameter_min_m}-{cfg.crater_diameter_max_m} m puts "
                f"{crater_reach_count(cfg):.3g} craters over the {cfg.size_m:g}-m patch of "
                f"{cfg.resolution}^2 samples: {pairs:.3g} crater-samples a patch, at most "
                f"{CRATER_SAMPLE_BUDGET:.0e} (fewer or larger craters, a smaller patch or a coarser "
                "resolution)")
    if (n := rock_pool_size(cfg)) > MAX_ROCKS:
        return (f"rock_abundance: {cfg.rock_abundance} puts up to {n} rocks of "
                f">= {cfg.rock_diameter_min_m} m on the {cfg.size_m:g}-m patch (at most {MAX_ROCKS})")
    return None


def crater_reach_count(cfg) -> float:
    """Expected craters that reach a patch (`PlanetTerrain.height_m` evaluates each at every
    sample): centres within r + D of its centre, r the patch's half diagonal, over the size law,
    2 pi s N1 [r^2 (lo^-2 - hi^-2) / 2 + 2 r (1/lo - 1/hi) + ln(hi / lo)] (the integral of
    pi (r + D)^2 dN(>D))."""
    r, lo, hi = cfg.size_m / math.sqrt(2.0), cfg.crater_diameter_min_m, cfg.crater_diameter_max_m
    return 2.0 * math.pi * cfg.crater_density_scale * TRASK_N1_PER_M2 * (
        0.5 * r * r * (lo ** -2 - hi ** -2) + 2.0 * r * (1.0 / lo - 1.0 / hi) + math.log(hi / lo))


def crater_sample_pairs(cfg) -> float:
    """The work of filling one patch: craters reaching it times its samples."""
    return crater_reach_count(cfg) * cfg.resolution ** 2


def rock_pool_size(cfg) -> int:
    """Rock spheres to compile: the patch's expected count plus six standard deviations."""
    mean = rock_rate_per_m2(cfg) * cfg.size_m ** 2
    return int(math.ceil(mean + 6.0 * math.sqrt(mean))) if mean > 0.0 else 0


def rock_rate_per_m2(cfg) -> float:
    """Rocks per m^2 with diameters in [rock_diameter_min_m, rock_diameter_max_m]."""
    k = cfg.rock_abundance
    return float(rock_cumulative_per_m2(k, cfg.rock_diameter_min_m)
                 - rock_cumulative_per_m2(k, cfg.rock_diameter_max_m)) if k > 0.0 else 0.0


def crater_rate_per_m2(cfg) -> float:
    """Craters per m^2 with diameters in [crater_diameter_min_m, crater_diameter_max_m]."""
    lo, hi = cfg.crater_diameter_min_m, cfg.crater_diameter_max_m
    return float(crater_cumulative_per_m2(cfg.crater_density_scale, lo)
                 - crater_cumulative_per_m2(cfg.crater_density_scale, hi))


def face_coords(units: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face 0..5, alpha, beta) of unit vectors (n, 3): face = 2 x major axis (+1 if negative)."""
    u = np.atleast_2d(units)
    major = np.argmax(np.abs(u), axis=1)
    rows = np.arange(len(u))
    top = u[rows, major]
    face = 2 * major + (top < 0.0)
    ia = np.array([_AXES[m][1] for m in range(3)])[major]
    ib = np.array([_AXES[m][2] for m in range(3)])[major]
    return face, np.arctan(u[rows, ia] / np.abs(top)), np.arctan(u[rows, ib] / np.abs(top))


def unit_from(face: np.ndarray, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Unit vectors (n, 3) of cube-sphere coordinates (the inverse of `face_coords`)."""
    face = np.atleast_1d(face)
    major = face // 2
    out = np.zeros((len(face), 3))
    rows = np.arange(len(face))
    out[rows, major] = np.where(face % 2 == 1, -1.0, 1.0)
    out[rows, np.array([_AXES[m][1] for m in range(3)])[major]] = np.tan(alpha)
    out[rows, np.array([_AXES[m][2] for m in range(3)])[major]] = np.tan(beta)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


class PlanetTerrain:
    """The ground of one planet for one ``[terrain]`` table of kind ``planet``."""

    def __init__(self, cfg, radius_m: float):
        self.cfg, self.radius_m = cfg, float(radius_m)
        self.n = max(1, round(0.5 * math.pi * self.radius_m / TILE_M))  # tiles per face edge
        self.step = 0.5 * math.pi / self.n  # tile width in alpha or beta [rad]
        self.crater_rate = crater_rate_per_m2(cfg)
        self.rock_rate = rock_rate_per_m2(cfg)
        grid = np.geomspace(cfg.rock_diameter_min_m, cfg.rock_diameter_max_m, 4096)
        above = rock_cumulative_per_m2(cfg.rock_abundance, grid) - rock_cumulative_per_m2(
            cfg.rock_abundance, cfg.rock_diameter_max_m)
        self._rock_table = (above[::-1], grid[::-1])  # increasing count -> diameter
        self.slope_amplitude_m = math.tan(math.radians(cfg.slope_deg)) * cfg.slope_wavelength_m / 4.0
        self.relief_m = self.slope_amplitude_m + 2.0 * cfg.crater_depth_ratio * cfg.crater_diameter_max_m
        self.top_bound_m = self.relief_m + 0.5 * cfg.rock_diameter_max_m  # no ground above this
        self._tiles: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}

    # ---- tiles ----------------------------------------------------------------------------
    def tile_of(self, units: np.ndarray) -> np.ndarray:
        """(n, 3) integer (face, i, j) of the tiles holding unit vectors."""
        face, a, b = face_coords(units)
        idx = lambda x: np.clip(np.floor((x + 0.25 * math.pi) / self.step), 0, self.n - 1)
        return np.column_stack([face, idx(a), idx(b)]).astype(np.int64)

    def tile_area_m2(self, face: int, i: int, j: int) -> float:
        """Exact area of a tile on the sphere: the gnomonic rectangle's corner sums of
        atan(x y / sqrt(1 + x^2 + y^2)), x, y the tangents of its edge angles, times R^2."""
        x = np.tan(-0.25 * math.pi + self.step * np.array([i, i + 1]))
        y = np.tan(-0.25 * math.pi + self.step * np.array([j, j + 1]))
        corner = lambda p, q: math.atan(p * q / math.sqrt(1.0 + p * p + q * q))
        return self.radius_m ** 2 * (corner(x[1], y[1]) - corner(x[0], y[1]) - corner(x[1], y[0])
                                     + corner(x[0], y[0]))

    def tile(self, face: int, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        """The tile's craters and rocks: (n, 4) arrays of centre unit vectors and diameters [m]."""
        key = (int(face), int(i), int(j))
        if key not in self._tiles:
            if len(self._tiles) > 4096:
                self._tiles.clear()
            self._tiles[key] = (self._draw(key, CRATER_STREAM), self._draw(key, ROCK_STREAM))
        return self._tiles[key]

    def _draw(self, key: tuple[int, int, int], stream: int) -> np.ndarray:
        rate = self.crater_rate if stream == CRATER_STREAM else self.rock_rate
        if rate <= 0.0:
            return np.zeros((0, 4))
        rng = np.random.default_rng([self.cfg.seed, stream, *key])
        count = rng.poisson(rate * self.tile_area_m2(*key))
        face, i, j = key
        a = -0.25 * math.pi + self.step * (i + rng.random(count))
        b = -0.25 * math.pi + self.step * (j + rng.random(count))
        u = rng.random(count)
        if stream == CRATER_STREAM:  # inverse CDF of N(>D) ~ D^-2 truncated to [lo, hi]
            lo, hi = self.cfg.crater_diameter_min_m ** -2.0, self.cfg.crater_diameter_max_m ** -2.0
            diameter = (lo - u * (lo - hi)) ** -0.5
        else:
            counts, diameters = self._rock_table
            diameter = np.interp(u * counts[-1], counts, diameters)
        return np.column_stack([unit_from(np.full(count, face), a, b), diameter])

    def tiles_near(self, centre_unit: np.ndarray, half_m: float) -> list[tuple[int, int, int]]:
        """Every tile meeting the square of half-side ``half_m`` about a point (tangent plane),
        sorted: sampled at a quarter tile, finer than any tile is narrow."""
        east, north, _ = enu_basis(np.asarray(centre_unit, float))
        k = max(1, math.ceil(half_m / (0.25 * TILE_M)))
        s = np.linspace(-half_m, half_m, 2 * k + 1)
        x, y = np.meshgrid(s, s)
        pts = (self.radius_m * np.asarray(centre_unit, float) + x.reshape(-1, 1) * east
               + y.reshape(-1, 1) * north)
        pts /= np.linalg.norm(pts, axis=1, keepdims=True)
        return sorted({tuple(t) for t in self.tile_of(pts).tolist()})

    # ---- the ground -------------------------------------------------------------------------
    def features_near(self, centre_unit: np.ndarray, half_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Craters and rocks of every tile meeting the square, in tile order."""
        tiles = [self.tile(*t) for t in self.tiles_near(centre_unit, half_m)]
        craters = np.concatenate([c for c, _ in tiles]) if tiles else np.zeros((0, 4))
        rocks = np.concatenate([r for _, r in tiles]) if tiles else np.zeros((0, 4))
        return craters, rocks

    def height_m(self, units: np.ndarray) -> np.ndarray:
        """Height [m] of the ground above the reference sphere at unit vectors (n, 3), rocks aside.
        Each crater adds in tile order, one after the other (no pairwise sum), so a point's height
        does not depend on which other points are asked with it."""
        units = np.atleast_2d(np.asarray(units, float))
        centre = units.mean(axis=0)
        centre /= np.linalg.norm(centre)
        reach = float(np.max(np.linalg.norm(units - centre, axis=1))) * self.radius_m
        craters, _ = self.features_near(centre, reach + self.cfg.crater_diameter_max_m)
        craters = craters[np.linalg.norm(craters[:, :3] - centre, axis=1) * self.radius_m
                          <= reach + craters[:, 3]]  # the rest cannot reach any of the points
        h = self.slope_height_m(units)
        depth_ratio = self.cfg.crater_depth_ratio
        for c in craters:
            radius = 0.5 * c[3]
            rho = np.linalg.norm(units - c[:3], axis=1) * (self.radius_m / radius)  # chord / radius
            depth = depth_ratio * c[3]
            rim = RIM_FRACTION * depth
            h = h + np.where(rho < 1.0, rim - depth * (1.0 - rho * rho),
                             np.where(rho < 2.0, rim * (2.0 - rho) ** 2, 0.0))
        return np.clip(h, -self.relief_m, self.relief_m)

    def slope_height_m(self, units: np.ndarray) -> np.ndarray:
        """The mean slope's ramps: tan(slope) (L/4 - |(s + L/4) mod L - L/2|), s the arc length
        north of the equator [m], L the wavelength: 0 at the equator, rising to the north."""
        if self.slope_amplitude_m == 0.0:
            return np.zeros(len(units))
        wave = self.cfg.slope_wavelength_m
        s = self.radius_m * np.arcsin(np.clip(units[:, 2], -1.0, 1.0))
        return math.tan(math.radians(self.cfg.slope_deg)) * (
            0.25 * wave - np.abs(np.mod(s + 0.25 * wave, wave) - 0.5 * wave))

    def rocks_in(self, centre_unit: np.ndarray, half_m: float) -> np.ndarray:
        """Rocks whose centres lie in the square of half-side ``half_m`` about a point (tangent
        plane): (n, 4) centre unit vectors and diameters, in tile order."""
        _, rocks = self.features_near(centre_unit, half_m)
        if not len(rocks):
            return rocks
        east, north, _ = enu_basis(np.asarray(centre_unit, float))
        rel = rocks[:, :3] * self.radius_m
        inside = (np.abs(rel @ east) <= half_m) & (np.abs(rel @ north) <= half_m) & (
            rocks[:, :3] @ centre_unit > 0.0)
        return rocks[inside]

    def snap(self, unit: np.ndarray) -> np.ndarray:
        """The patch-centre grid node nearest a point: (alpha, beta) rounded to 1/SNAP_PER_TILE of
        a tile, so where a patch lies depends only on which node is nearest."""
        face, a, b = face_coords(np.asarray(unit, float))
        fine = self.step / SNAP_PER_TILE
        lim = 0.25 * math.pi
        return unit_from(face, np.clip(np.round(a / fine) * fine, -lim, lim),
                         np.clip(np.round(b / fine) * fine, -lim, lim))[0]

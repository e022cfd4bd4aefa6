"""The ground: the planet sphere, a slope or a seeded heightfield at the landing site, or the
planet's own terrain (`mjlander.plant.planet_terrain`) loaded under the vehicle. A patch is static
geometry in the planet-fixed world, so it turns with the planet.

A slope or heightfield patch replaces the sphere as the ground (the sphere's collisions are switched
off): outside the patch there is no ground, so those patches are for landing-site studies, not for
flights that may come down anywhere. The ``planet`` kind compiles a heightfield of fixed size and
resolution and a pool of rock spheres, each in a mocap body of its own (MuJoCo's collision tree of
a body holding many geoms is built at compile time, so a geom moved within the world body is no
longer found; a mocap body's pose is read at every step), and `Patch` fills them from the terrain
function where the vehicle comes low (``model.hfield_data``, the bodies' poses, the rocks' sizes
with their bounding radius and box).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjlander_controllers.frames import enu_basis

from mjlander.plant.planet_terrain import PlanetTerrain, rock_pool_size
from mjlander.plant.planets import Planet, surface_point
from mjlander.scenario import Terrain

SLAB_HALF_THICKNESS_M = 1.0
HFIELD_MARGIN_M = 0.01  # [m] the planet heightfield's range beyond the terrain's relief (curvature)
GROUND_GROUP = 0  # geom group of the collision ground (what `Physics.pad_ground_gaps_m` rays hit)


@dataclass(frozen=True)
class Ground:
    """What the plant needs to know about the ground it built."""

    geoms: tuple[str, ...]  # collision geoms of the ground
    top_m: float  # highest point above the reference sphere [m]
    normal_pcpf: np.ndarray | None  # fixed upward normal (slope), or None: the local vertical
    terrain: PlanetTerrain | None = None  # the planet's terrain (kind "planet"), loaded by Patch


def heightmap(cfg: Terrain, n: int) -> np.ndarray:
    """(n, n) heights [m] on a square of side cfg.size_m centred on the site, rows south->north,
    columns west->east: parabolic craters with raised rims and Gaussian rocks, from cfg.seed.
    The centre of the patch is kept at height 0 (the site sits on the reference sphere)."""
    rng = np.random.default_rng(cfg.seed)
    half = 0.5 * cfg.size_m
    axis = np.linspace(-half, half, n)
    east, north = np.meshgrid(axis, axis)
    h = np.zeros((n, n))
    for _ in range(cfg.crater_count):
        c = rng.uniform(-half, half, 2)
        radius = rng.uniform(0.2, 1.0) * cfg.crater_max_radius_m
        depth = cfg.crater_depth_ratio * 2.0 * radius  # depth / diameter
        rho = np.hypot(east - c[0], north - c[1]) / radius
        h += np.where(rho < 1.0, -depth * (1.0 - rho**2), 0.0)
        h += 0.2 * depth * np.exp(-((rho - 1.0) / 0.3) ** 2)  # rim
    for _ in range(cfg.rock_count):
        c = rng.uniform(-half, half, 2)
        size = rng.uniform(0.3, 1.0) * cfg.rock_max_height_m
        h += size * np.exp(-((east - c[0]) ** 2 + (north - c[1]) ** 2) / (2.0 * (0.8 * size) ** 2))
    return h - h[n // 2, n // 2]


def build(spec: mujoco.MjSpec, cfg: Terrain, planet: Planet, lat_rad: float, lon_rad: float) -> Ground:
    """Add the terrain patch of ``cfg`` at the site to the world of ``spec``."""
    if cfg.kind == "flat":
        return Ground(("surface",), 0.0, None)
    if cfg.kind == "planet":
        return _build_planet(spec, cfg, planet)
    site = surface_point(planet, lat_rad, lon_rad, 0.0)
    east, north, up = enu_basis(site)
    surface = spec.geom("surface")
    surface.contype, surface.conaffinity = 0, 0
    surface.group = 2  # out of the ground group (0) that pad rays see
    half = 0.5 * cfg.size_m
    if cfg.kind == "slope":
        az, tilt = np.radians(cfg.downhill_azimuth_deg), np.radians(cfg.slope_deg)
        downhill = np.cos(az) * north + np.sin(az) * east
        normal = np.cos(tilt) * up + np.sin(tilt) * downhill
        x_axis = np.cross(normal, up)
        x_axis = x_axis / np.linalg.norm(x_axis) if np.linalg.norm(x_axis) > 1e-12 else east
        y_axis = np.cross(normal, x_axis)
        geom = spec.worldbody.add_geom(
            name="terrain", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half, half, SLAB_HALF_THICKNESS_M], pos=site - SLAB_HALF_THICKNESS_M * normal)
        geom.quat = _quat_from_axes(x_axis, y_axis, normal)
        top = half * np.tan(tilt) + 1e-3  # the uphill edge
        _ground_material(geom, cfg)
        return Ground(("terrain",), float(top), normal)
    n = cfg.resolution
    h = heightmap(cfg, n)
    lo, hi = float(h.min()), float(h.max())
    span = max(hi - lo, 1e-6)
    field = spec.add_hfield(name="terrain", nrow=n, ncol=n,
                            size=[half, half, span, SLAB_HALF_THICKNESS_M])
    field.userdata = ((h - lo) / span).ravel().tolist()
    geom = spec.worldbody.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD,
                                   hfieldname="terrain", pos=site + lo * up)
    geom.quat = _quat_from_axes(east, north, up)
    _ground_material(geom, cfg)
    return Ground(("terrain",), hi, None)


def _build_planet(spec: mujoco.MjSpec, cfg: Terrain, planet: Planet) -> Ground:
    """The heightfield and the rock pool of the ``planet`` kind, parked at the planet's centre with
    their collisions off until `Patch` places them."""
    surface = spec.geom("surface")
    surface.contype, surface.conaffinity = 0, 0
    surface.group = 2
    terrain = PlanetTerrain(cfg, planet.radius_m)
    half = 0.5 * cfg.size_m
    span = 2.0 * (terrain.relief_m + HFIELD_MARGIN_M)
    field = spec.add_hfield(name="terrain", nrow=cfg.resolution, ncol=cfg.resolution,
                            size=[half, half, span, SLAB_HALF_THICKNESS_M])
    field.userdata = [0.0] * (cfg.resolution * cfg.resolution)
    body = spec.worldbody.add_body(name="terrain", mocap=True)
    geom = body.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain")
    _ground_material(geom, cfg)
    names = ["terrain"]
    rocks = spec.worldbody.add_body(name="rocks", mocap=True)
    rocks.explicitinertial = True  # its inertial frame is its own (the collision tree's frame)
    rocks.mass, rocks.inertia = 1.0, [1.0, 1.0, 1.0]
    for k in range(rock_pool_size(cfg)):
        rock = rocks.add_geom(name=f"rock_{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                              size=[0.1, 0.0, 0.0], pos=[0.0, 0.0, 0.2 * k])
        _ground_material(rock, cfg)
        names.append(f"rock_{k}")
    for name in names:  # meet the lander's geoms (contype 1), never each other
        g = spec.geom(name)
        g.contype, g.conaffinity, g.group = 0, 1, GROUND_GROUP
    return Ground(tuple(names), terrain.top_bound_m, None, terrain)


class Patch:
    """Loads the window of the planet's terrain under a point into the compiled model: the
    heightfield centred on the patch-grid node nearest the point (`PlanetTerrain.snap`), in that
    node's east-north-up frame, each sample the terrain's height at the sphere point beneath it,
    and the rocks whose centres lie on it (the largest first, as many as the pool holds)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, ground: Ground):
        self.model, self.data, self.terrain = model, data, ground.terrain
        cfg = self.terrain.cfg
        self.half_m, self.n = 0.5 * cfg.size_m, cfg.resolution
        self.hfield = model.hfield("terrain").id
        self.body = model.body("terrain").id
        self.rock_geoms = [model.geom(n).id for n in ground.geoms[1:]]
        self.rock_body = model.body("rocks").id
        model.geom_sameframe[self.rock_geoms] = 0  # else MuJoCo skips geom_pos of a geom at 0
        self.base_m = -(self.terrain.relief_m + HFIELD_MARGIN_M)  # the heightfield's zero
        self.span_m = float(model.hfield_size[self.hfield, 2])
        self.centre: np.ndarray | None = None  # unit vector of the loaded patch's centre
        self.rocks = np.zeros((0, 4))  # the placed rocks: centre unit vectors, diameters [m]
        self.top_m = self.terrain.top_bound_m

    def nodes(self, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The heightfield's samples for a patch centre: unit vectors of the sphere points beneath
        them (rows south to north, columns west to east), the east-north-up basis, and each
        sample's distance from the planet's centre over R (|c R + x e + y n| / R)."""
        east, north, up = enu_basis(centre)
        axis = np.linspace(-self.half_m, self.half_m, self.n)
        x, y = np.meshgrid(axis, axis)
        pts = (self.terrain.radius_m * centre + x.reshape(-1, 1) * east + y.reshape(-1, 1) * north)
        norm = np.linalg.norm(pts, axis=1)
        return pts / norm[:, None], np.array([east, north, up]), norm / self.terrain.radius_m

    def load(self, point_pcpf_m: np.ndarray) -> bool:
        """Place the patch on the grid node nearest the point's direction; False if it is there."""
        centre = self.terrain.snap(np.asarray(point_pcpf_m, float) / np.linalg.norm(point_pcpf_m))
        if self.centre is not None and np.array_equal(centre, self.centre):
            return False
        m, R = self.model, self.terrain.radius_m
        units, basis, stretch = self.nodes(centre)
        h = self.terrain.height_m(units)
        z = (R + h) / stretch - R  # the ground point's height over the tangent plane at the centre
        adr = int(m.hfield_adr[self.hfield])
        m.hfield_data[adr:adr + self.n * self.n] = np.clip((z - self.base_m) / self.span_m, 0.0, 1.0)
        self._pose(self.body, R * centre + self.base_m * basis[2], _quat_from_axes(*basis))
        self.centre = centre
        self._place_rocks(centre)
        self.top_m = float(max(h.max(), ((self.rocks[:, 3] * 0.5) + self._rock_ground).max()
                               if len(self.rocks) else -np.inf))
        return True

    def _place_rocks(self, centre: np.ndarray) -> None:
        """The rocks as spheres of the one ``rocks`` body, placed at the patch centre; the unused
        ones shrunk to 1 mm below the deepest ground (their collisions off: `contact_bits`)."""
        m, R = self.model, self.terrain.radius_m
        rocks = self.terrain.rocks_in(centre, self.half_m)
        rocks = rocks[np.argsort(-rocks[:, 3], kind="stable")][:len(self.rock_geoms)]
        self.rocks = rocks
        self._rock_ground = self.terrain.height_m(rocks[:, :3]) if len(rocks) else np.zeros(0)
        if not self.rock_geoms:
            return
        origin = R * centre
        self._pose(self.rock_body, origin)
        pos = np.tile(-(self.terrain.relief_m + 1.0) * centre, (len(self.rock_geoms), 1))
        radius = np.full(len(self.rock_geoms), 1e-3)
        pos[:len(rocks)] = (R + self._rock_ground)[:, None] * rocks[:, :3] - origin
        radius[:len(rocks)] = 0.5 * rocks[:, 3]
        g = np.array(self.rock_geoms, int)
        m.geom_pos[g], m.geom_size[g, 0], m.geom_rbound[g] = pos, radius, radius
        m.geom_aabb[g] = np.column_stack([np.zeros((len(g), 3)), np.repeat(radius[:, None], 3, 1)])
        self._refit_tree(pos, radius)

    def _refit_tree(self, pos: np.ndarray, radius: np.ndarray) -> None:
        """The rocks body's collision tree (bounding boxes in its frame, built at compile) fitted
        to the moved spheres: each leaf its sphere's box, each inner node its children's union,
        deepest first. The tree's shape is kept; every node still holds its subtree."""
        m = self.model
        a, n = int(m.body_bvhadr[self.rock_body]), int(m.body_bvhnum[self.rock_body])
        child, depth = m.bvh_child[a:a + n], m.bvh_depth[a:a + n]
        leaf = m.bvh_nodeid[a:a + n]  # the geom's id; -1 for inner nodes
        index = {g: j for j, g in enumerate(self.rock_geoms)}
        lo, hi = np.zeros((n, 3)), np.zeros((n, 3))
        for k in np.argsort(-depth, kind="stable"):
            if leaf[k] >= 0:
                j = index[int(leaf[k])]
                lo[k], hi[k] = pos[j] - radius[j], pos[j] + radius[j]
            else:
                c1, c2 = child[k]
                lo[k], hi[k] = np.minimum(lo[c1], lo[c2]), np.maximum(hi[c1], hi[c2])
        m.bvh_aabb[a:a + n] = np.column_stack([0.5 * (lo + hi), 0.5 * (hi - lo)])

    def _pose(self, body: int, pos: np.ndarray, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        """A mocap body's pose, in the model (what mj_resetData restores) and in the data."""
        k = int(self.model.body_mocapid[body])
        self.model.body_pos[body] = self.data.mocap_pos[k] = pos
        self.model.body_quat[body] = self.data.mocap_quat[k] = quat

    def unused_rocks(self) -> list[int]:
        """Geom ids of the pool's rocks the placed patch does not use."""
        return self.rock_geoms[len(self.rocks):]

    def contact_bits(self) -> list[tuple[int, int]]:
        """(contype, conaffinity) of the ground geoms with the patch placed: the unused rocks off."""
        n_rocks = len(self.rocks)
        return [(0, 1)] + [(0, 1) if k < n_rocks else (0, 0) for k in range(len(self.rock_geoms))]


def _ground_material(geom, cfg: Terrain) -> None:
    geom.friction = [cfg.friction, 0.005, 0.0001]
    geom.condim = 3
    geom.rgba = [0.55, 0.55, 0.55, 1.0]


def _quat_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x, y, z]).ravel())
    return quat

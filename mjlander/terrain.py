"""The landing site's ground: the planet sphere, a slope, or a seeded heightfield with craters and
rocks. A patch is static geometry in the planet-fixed world, so it turns with the planet.

A slope or heightfield patch replaces the sphere as the ground (the sphere's collisions are switched
off): outside the patch there is no ground, so patches are for landing-site studies, not for flights
that may come down anywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjlander_controllers.frames import enu_basis

from .planets import Planet, surface_point
from .scenario import Terrain

SLAB_HALF_THICKNESS_M = 1.0
GROUND_GROUP = 0  # geom group of the collision ground (what `Physics.pad_ground_gaps_m` rays hit)


@dataclass(frozen=True)
class Ground:
    """What the plant needs to know about the ground it built."""

    geoms: tuple[str, ...]  # collision geoms of the ground
    top_m: float  # highest point above the reference sphere [m]
    normal_pcpf: np.ndarray | None  # fixed upward normal (slope), or None: the local vertical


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


def _ground_material(geom, cfg: Terrain) -> None:
    geom.friction = [cfg.friction, 0.005, 0.0001]
    geom.condim = 3
    geom.rgba = [0.55, 0.55, 0.55, 1.0]


def _quat_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x, y, z]).ravel())
    return quat

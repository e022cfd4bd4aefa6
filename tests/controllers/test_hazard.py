"""The hazard-detection chain's parts (`mjlander_controllers.hazard`) against independent
references: the footprint's plane fit and its measures against numpy's least squares cell by cell,
the landing margin against a brute-force maximum, the site choice against an exhaustive search,
the divert's reachability at its analytic bounds, and the lidar points against the geometry
written out."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mjlander_controllers import hazard as hz
from mjlander_controllers.api import LidarReading, PlanetInfo, VehicleInfo

PADS = ((-0.8, 1.0607, 1.0607), (-0.8, -1.0607, 1.0607), (-0.8, -1.0607, -1.0607), (-0.8, 1.0607, -1.0607))


def vehicle(clearance=0.4, tip=math.radians(48.2)) -> VehicleInfo:
    return VehicleInfo("peregrine", 1283.0, (1.0, 1.0, 1.0), 4730.0, 3000.0, 0.0, 1.0, 1.0, (), 0.0,
                       PADS, PlanetInfo("moon", 4.9e12, 1737400.0, 0.0), hull_clearance_m=clearance,
                       tip_over_rad=tip)


def surface_map(z_of, half=6.0, cell=0.5, per_cell=4, seed=0) -> hz.ElevationMap:
    """A map filled with ``per_cell``^2 points per cell at random spots of the surface z_of(x, y)."""
    rng = np.random.default_rng(seed)
    emap = hz.ElevationMap(np.zeros(2), half, cell)
    n = emap.n * per_cell
    x = emap.origin[0] + rng.uniform(0, emap.n * cell, n * n)
    y = emap.origin[1] + rng.uniform(0, emap.n * cell, n * n)
    emap.add(np.column_stack([x, y, z_of(x, y)]))
    return emap


def test_a_tilted_plane_is_read_exactly():
    slope, azimuth = math.radians(10.0), math.radians(30.0)
    g = math.tan(slope) * np.array([math.sin(azimuth), math.cos(azimuth)])
    emap = surface_map(lambda x, y: 0.3 + g[0] * x + g[1] * y)
    limits = hz.Limits.of(vehicle(), hz.HazardSettings(max_slope_deg=15.0))
    hmap = hz.hazard_map(emap, limits, 1.0)
    full = np.isfinite(hmap.slope_rad)
    assert full.sum() > 100
    np.testing.assert_allclose(hmap.slope_rad[full], slope, atol=1e-9)
    np.testing.assert_allclose(hmap.height_m[full], 0.3 + g[0] * hmap.x_m[full] + g[1] * hmap.y_m[full],
                               atol=1e-9)
    for name in ("roughness_m", "step_m"):
        assert np.abs(getattr(hmap, name)[full]).max() < 1e-9
    # a cell's highest return lies above the plane at the cell's mean point by at most the
    # plane's rise across the cell's diagonal
    assert hmap.protrusion_m[full].max() <= math.tan(slope) * math.sqrt(2) * 0.5 + 1e-9


def test_the_footprint_measures_match_least_squares_cell_by_cell():
    rng = np.random.default_rng(3)
    bumps = rng.uniform(-6, 6, (12, 2))
    z_of = lambda x, y: 0.05 * x - 0.02 * y + sum(
        0.3 * np.exp(-((x - bx) ** 2 + (y - by) ** 2) / 0.2) for bx, by in bumps)
    emap = surface_map(z_of, seed=4)
    limits = hz.Limits.of(vehicle(), hz.HazardSettings())
    hmap = hz.hazard_map(emap, limits, 0.6)
    mean, (xc, yc) = emap.means(), emap.centres()
    radius = limits.footprint_radius_m / emap.cell
    checked = 0
    for row, col in rng.integers(0, emap.n, (40, 2)):
        inside = (np.hypot(*np.meshgrid(np.arange(emap.n) - col, np.arange(emap.n) - row)) <= radius + 1e-9)
        inside &= np.isfinite(mean[2])
        if inside.sum() < 0.6 * hz.disc(radius).sum():
            assert np.isnan(hmap.score[row, col])
            continue
        X = np.column_stack([np.ones(inside.sum()), mean[0][inside] - xc[row, col],
                             mean[1][inside] - yc[row, col]])
        coef = np.linalg.lstsq(X, mean[2][inside], rcond=None)[0]
        res = mean[2][inside] - X @ coef
        top = emap.top[inside] - X @ coef
        assert hmap.slope_rad[row, col] == pytest.approx(math.atan(math.hypot(coef[1], coef[2])), abs=1e-9)
        assert hmap.protrusion_m[row, col] == pytest.approx(top.max(), abs=1e-9)
        assert hmap.step_m[row, col] == pytest.approx(res.max() - res.min(), abs=1e-9)
        assert hmap.roughness_m[row, col] == pytest.approx(math.sqrt(np.mean(res ** 2)), abs=1e-9)
        want = max(hmap.slope_rad[row, col] / limits.slope_rad, top.max() / limits.protrusion_m,
                   math.sqrt(np.mean(res ** 2)) / limits.roughness_m, (res.max() - res.min()) / limits.step_m)
        assert hmap.score[row, col] == pytest.approx(want, abs=1e-9)
        checked += 1
    assert checked > 20


def test_the_limits_come_from_the_vehicle():
    s = hz.HazardSettings(max_slope_deg=12.0, clearance_margin_m=0.1, footprint_margin_m=0.5)
    lim = hz.Limits.of(vehicle(clearance=0.4), s)
    assert lim.slope_rad == pytest.approx(math.radians(12.0))
    assert lim.protrusion_m == pytest.approx(0.3)
    assert lim.step_m == pytest.approx(2 * 1.0607 * math.tan(math.radians(12.0)))  # adjacent pads
    assert lim.footprint_radius_m == pytest.approx(1.0607 * math.sqrt(2) + 0.5)
    steep = hz.Limits.of(vehicle(tip=math.radians(8.0)), s)  # the tip-over angle bounds the slope
    assert steep.slope_rad == pytest.approx(math.radians(8.0))
    with pytest.raises(ValueError, match="hull clearance"):
        hz.Limits.of(vehicle(clearance=0.05), s)


def test_the_margin_is_the_largest_score_within_it():
    rng = np.random.default_rng(5)
    emap = surface_map(lambda x, y: 0.0 * x)
    hmap = hz.hazard_map(emap, hz.Limits.of(vehicle(), hz.HazardSettings()), 0.6)
    hmap.score = np.where(rng.random(hmap.score.shape) < 0.1, np.nan, rng.random(hmap.score.shape))
    s_m = hz.margin_score(hmap, 0.5, 1.0)
    n = hmap.score.shape[0]
    for row, col in rng.integers(0, n, (30, 2)):
        rr, cc = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        near = np.hypot(rr - row, cc - col) <= 2.0 + 1e-9
        vals = np.where(np.isfinite(hmap.score[near]), hmap.score[near], np.inf)
        edge = min(row, col, n - 1 - row, n - 1 - col) < 2  # off the map counts as unsafe
        assert s_m[row, col] == (np.inf if edge else vals.max())


def test_the_choice_is_the_least_cost_safe_reachable_cell():
    rng = np.random.default_rng(6)
    emap = surface_map(lambda x, y: 0.0 * x)
    hmap = hz.hazard_map(emap, hz.Limits.of(vehicle(), hz.HazardSettings()), 0.6)
    s_m = rng.uniform(0.0, 2.0, hmap.score.shape)
    target, aim = np.array([1.0, -2.0]), np.array([3.0, 0.5])
    reach = lambda d: d <= 4.0
    c = hz.choose(hmap, s_m, target, aim, reach, 10.0)
    cost = s_m + np.hypot(hmap.x_m - target[0], hmap.y_m - target[1]) / 10.0
    ok = (s_m <= 1.0) & (np.hypot(hmap.x_m - aim[0], hmap.y_m - aim[1]) <= 4.0) & np.isfinite(hmap.height_m)
    best = np.unravel_index(np.argmin(np.where(ok, cost, np.inf)), cost.shape)
    assert c.xy_m.tolist() == [hmap.x_m[best], hmap.y_m[best]]
    assert c.cost == pytest.approx(cost[best]) and c.reachable_cells == ok.sum()
    assert hz.choose(hmap, s_m + 1.5, target, aim, reach, 10.0) is None  # nothing safe


def test_a_divert_is_reachable_up_to_its_analytic_bounds():
    a_max, g, t_go = 3.7, 1.62, 10.0
    a_side = 0.5 * math.sqrt(a_max ** 2 - g ** 2)
    d_acc = a_side * t_go ** 2 / 6.0  # 6 d / t^2 = the allowed side acceleration
    d = np.array([0.99 * d_acc, 1.01 * d_acc])
    assert hz.reachable(d, t_go, a_max, g, 1000.0, 3000.0, None, 0.5).tolist() == [True, False]
    m, c = 1000.0, 3000.0
    left = m * (1.0 - math.exp(-3.0 * 5.0 / t_go / c))  # the propellant of a 5-m divert
    d = np.array([4.9, 5.1])
    assert hz.reachable(d, t_go, a_max, g, m, c, left, 0.5).tolist() == [True, False]


def test_lidar_returns_are_placed_by_the_state_and_the_mount():
    dirs = np.array([[[-1.0, 0.0, 0.0], [-0.8, 0.6, 0.0]]])
    reading = LidarReading(0.0, np.array([[10.0, np.nan]]), np.array([-0.5, 0.0, 0.0]), dirs)
    q = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])  # 90 deg about pci z
    p = hz.lidar_points(reading, np.array([100.0, 0.0, 0.0]), q)
    # body x -> pci y: the mount 0.5 m and the ray 10 m along body -x are 10.5 m along pci -y
    np.testing.assert_allclose(p, [[100.0, -10.5, 0.0]], atol=1e-12)


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="hazard.gate_hieght_m"):
        hz.HazardSettings.from_params({"gate_hieght_m": 60.0})
    with pytest.raises(ValueError, match="hazard.rescan_height_m"):
        hz.HazardSettings.from_params({"gate_height_m": 60.0, "rescan_height_m": 80.0})
    assert hz.HazardSettings.from_params({"images_per_scan": 2}).images_per_scan == 2


def test_a_site_check_takes_the_cheapest_candidates_in_order_and_strikes_the_failed():
    """`Divert` with a law's own site test (LCvx's programme): the candidates reach it in the
    order of an exhaustive ranking by cost, each one failed is struck off, and after ``checks``
    failures nothing is chosen."""
    from mjlander_controllers.baselines.divert import Divert

    rng = np.random.default_rng(8)
    d = Divert(hz.HazardSettings(), dataclasses.replace(vehicle(), instruments={"lidar": {}}))
    d.map = surface_map(lambda x, y: 0.0 * x)
    d.hmap = hz.hazard_map(d.map, d.limits, 0.6)
    s_m = rng.uniform(0.0, 2.0, d.hmap.score.shape)
    cost = np.where((s_m <= 1.0) & np.isfinite(d.hmap.height_m), s_m + np.hypot(d.hmap.x_m, d.hmap.y_m) / 10.0,
                    np.inf)
    ranked = [(d.hmap.x_m.flat[i], d.hmap.y_m.flat[i]) for i in np.argsort(cost, axis=None)[:3]]
    asked = []

    def verify(xy, ground, left):
        asked.append(tuple(xy))
        return len(asked) == 3  # the third passes

    every = lambda delta: np.ones(np.shape(delta), bool)  # noqa: E731
    choice = d._choose(s_m, np.zeros(2), every, verify, 3, None)
    assert asked == ranked and tuple(choice.xy_m) == ranked[2]
    asked.clear()
    assert d._choose(s_m, np.zeros(2), every, verify, 2, None) is None and asked == ranked[:2]


def test_the_ground_at_a_point_is_the_footprint_plane_else_the_cell_mean():
    """`Divert.ground_at` on a tilted plane z = 0.3 + 0.1 x: the plane's height at a scored cell's
    centre, the cell's mean return where the footprint is not wholly observed (the map's edge),
    None off the map."""
    from mjlander_controllers.baselines.divert import Divert

    d = Divert(hz.HazardSettings(), dataclasses.replace(vehicle(), instruments={"lidar": {}}))
    d.map = surface_map(lambda x, y: 0.3 + 0.1 * x)
    d.hmap = hz.hazard_map(d.map, d.limits, 1.0)
    col, row = d.map.cells(np.array([0.1, 0.1]))
    assert d.ground_at(np.array([0.1, 0.1])) == pytest.approx(0.3 + 0.1 * d.hmap.x_m[row, col], abs=1e-9)
    edge = np.array([d.map.origin[0] + 0.1, 0.1])  # first column: its footprint runs off the map
    col, row = d.map.cells(edge)
    assert not np.isfinite(d.hmap.height_m[row, col])
    assert d.ground_at(edge) == pytest.approx(d.map.means()[2, row, col])
    assert d.ground_at(np.array([100.0, 0.0])) is None

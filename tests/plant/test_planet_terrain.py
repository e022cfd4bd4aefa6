"""The planet-wide terrain (mjlander/plant/planet_terrain.py) and its patch under the vehicle
(mjlander/plant/terrain.py Patch): the counts against the published distributions, the patch against
the function, the same ground by drop test and by orbital descent, rocks that are hit."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from scipy import integrate, stats

from mjlander import scenario
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.plant.planet_terrain import PlanetTerrain, face_coords, unit_from
from mjlander.scenario import ScenarioError, Terrain
from mjlander.sim.simulation import Simulation

MOON_R = 1.738e6
ALPHA = 1e-3  # false-alarm rate of each statistical test below


def planet_cfg(**kw) -> Terrain:
    base = dict(kind="planet", seed=3, crater_density_scale=1.0, crater_diameter_min_m=2.0,
                crater_diameter_max_m=40.0, crater_depth_ratio=0.1, rock_abundance=0.1,
                rock_diameter_min_m=0.2, rock_diameter_max_m=2.0, size_m=24.0, resolution=97)
    return Terrain(**{**base, **kw})


def some_tiles(terrain: PlanetTerrain, count: int) -> list[tuple[int, int, int]]:
    """Tiles spread over the six faces (random indices, fixed seed)."""
    rng = np.random.default_rng(11)
    return [(int(f), int(i), int(j)) for f, i, j in zip(rng.integers(0, 6, count),
                                                       rng.integers(0, terrain.n, count),
                                                       rng.integers(0, terrain.n, count))]


def test_tile_areas_sum_to_the_sphere():
    terrain = PlanetTerrain(planet_cfg(), 1000.0)  # 16 tiles per face edge
    total = sum(terrain.tile_area_m2(f, i, j) for f in range(6) for i in range(terrain.n)
                for j in range(terrain.n))
    assert total == pytest.approx(4.0 * math.pi * 1000.0 ** 2, rel=1e-12)


def test_cube_sphere_coordinates_round_trip():
    rng = np.random.default_rng(0)
    u = rng.normal(size=(1000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    assert np.allclose(unit_from(*face_coords(u)), u, atol=1e-15)


def poisson_two_sided_p(observed: int, mean: float) -> float:
    return float(min(1.0, 2.0 * min(stats.poisson.cdf(observed, mean),
                                    stats.poisson.sf(observed - 1, mean))))


def test_crater_counts_per_area_follow_trask_1966():
    """N(>D) = 10^-1.1 D^-2 per m^2 (Trask 1966), written out here: the total over 60 tiles is
    Poisson with the law's mean (two-sided test), and the diameters fall in five bins as the law
    says (chi-square), each at a false-alarm rate of 1e-3."""
    cfg = planet_cfg(crater_density_scale=0.7)
    terrain = PlanetTerrain(cfg, MOON_R)
    tiles = some_tiles(terrain, 60)
    area = sum(terrain.tile_area_m2(*t) for t in tiles)
    diameters = np.concatenate([terrain.tile(*t)[0][:, 3] for t in tiles])
    n_above = lambda d: 0.7 * 10.0 ** -1.1 * d ** -2.0
    assert poisson_two_sided_p(len(diameters), (n_above(2.0) - n_above(40.0)) * area) > ALPHA
    edges = np.array([2.0, 3.0, 5.0, 8.0, 15.0, 40.0])
    expected = (n_above(edges[:-1]) - n_above(edges[1:])) * area
    observed = np.histogram(diameters, edges)[0]
    chi2 = float(((observed - expected) ** 2 / expected).sum())
    assert stats.chi2.sf(chi2, len(expected)) > ALPHA  # Poisson bins: len(expected) dof


def test_rock_counts_per_area_follow_golombek_rapp_1997():
    """F_k(D) = k exp(-q D), q = 1.79 + 0.152 / k: the number density is -dF/dD / (pi D^2 / 4),
    integrated here with scipy's quad (the code uses the closed form with E1); total and bins as
    for the craters."""
    k = 0.08
    cfg = planet_cfg(rock_abundance=k)
    terrain = PlanetTerrain(cfg, MOON_R)
    tiles = some_tiles(terrain, 4)
    area = sum(terrain.tile_area_m2(*t) for t in tiles)
    diameters = np.concatenate([terrain.tile(*t)[1][:, 3] for t in tiles])
    q = 1.79 + 0.152 / k
    density = lambda d: k * q * math.exp(-q * d) / (math.pi * d * d / 4.0)
    count = lambda a, b: integrate.quad(density, a, b, epsabs=0.0, epsrel=1e-10)[0] * area
    assert poisson_two_sided_p(len(diameters), count(0.2, 2.0)) > ALPHA
    edges = [0.2, 0.25, 0.3, 0.4, 0.6, 2.0]
    expected = np.array([count(a, b) for a, b in zip(edges[:-1], edges[1:])])
    observed = np.histogram(diameters, edges)[0]
    chi2 = float(((observed - expected) ** 2 / expected).sum())
    assert stats.chi2.sf(chi2, len(expected)) > ALPHA


def test_same_point_same_height_whoever_asks():
    cfg = planet_cfg()
    a, b = PlanetTerrain(cfg, MOON_R), PlanetTerrain(cfg, MOON_R)
    rng = np.random.default_rng(5)
    centre = np.array([0.3, -0.5, 0.8])
    centre /= np.linalg.norm(centre)
    pts = centre + rng.normal(scale=20.0 / MOON_R, size=(200, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    batch = a.height_m(pts)
    alone = np.array([b.height_m(p[None])[0] for p in pts[:20]])
    assert np.array_equal(batch[:20], alone)
    assert np.ptp(batch) > 0.1  # there is relief to compare
    other = PlanetTerrain(dataclasses.replace(cfg, seed=4), MOON_R).height_m(pts)
    assert not np.allclose(batch, other)


def test_mean_slope_is_the_ramps_slope():
    """Craters off: the ground's gradient along north is tan(10 deg) in magnitude away from the
    ridge and valley lines (central differences over 1 cm)."""
    terrain = PlanetTerrain(planet_cfg(crater_density_scale=0.0, rock_abundance=0.0,
                                       slope_deg=10.0, slope_wavelength_m=100.0), MOON_R)
    lat = np.radians(np.linspace(0.01, 0.2, 50))
    lon = 0.3
    d = 0.01 / MOON_R
    unit = lambda la: np.column_stack([np.cos(la) * np.cos(lon), np.cos(la) * np.sin(lon), np.sin(la)])
    grad = (terrain.height_m(unit(lat + d)) - terrain.height_m(unit(lat - d))) / 0.02
    phase = np.mod(MOON_R * lat + 25.0, 50.0)  # ridges and valleys at 25 m + k 50 m north
    away = (phase > 0.1) & (phase < 49.9)
    assert away.sum() > 40
    assert np.allclose(np.abs(grad[away]), math.tan(math.radians(10.0)), rtol=1e-6)
    equator = terrain.height_m(unit(np.array([0.0, 1.0 / MOON_R])))
    assert equator[0] == 0.0 and equator[1] == pytest.approx(math.tan(math.radians(10.0)), rel=1e-6)


def loaded(name: str = "droptest_planet", **initial) -> Physics:
    sc = scenario.load(name)
    if initial:
        sc = dataclasses.replace(sc, initial_state=dataclasses.replace(sc.initial_state, **initial))
    ph = Physics(PlantConfig.of(sc))
    init = sc.initial_state.build(ph.planet, ph.gravity.mu, ph.rotation_radps)
    ph.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
    assert ph.follow_terrain(0.15)
    return ph


def test_loaded_patch_heights_match_the_terrain_function():
    """The heightfield's samples are the terrain function at the sphere points beneath them
    (exactly, in MuJoCo's float32), and a ray down the local vertical through a sample meets the
    ground at that height (within 1e-4 m: the sample's vertex and the ground point differ by
    h x / R horizontally, 4e-5 m at most here)."""
    ph = loaded()
    patch, m = ph.patch, ph.model
    units, _, stretch = patch.nodes(patch.centre)
    h = patch.terrain.height_m(units)
    adr, n = int(m.hfield_adr[patch.hfield]), patch.n
    data = m.hfield_data[adr:adr + n * n]
    z = (MOON_R + h) / stretch - MOON_R
    assert np.array_equal(data, ((z - patch.base_m) / patch.span_m).astype(np.float32))
    mujoco.mj_forward(m, ph.data)
    groups = np.zeros(6, np.uint8)
    groups[0] = 1
    hit = np.array([-1], np.int32)
    inner = [i * n + j for i in range(1, n - 1, 4) for j in range(1, n - 1, 4)]  # a ray exactly
    rock_free = [k for k in inner if not _under_a_rock(patch, units[k])]  # on the edge may miss
    assert len(rock_free) > 400
    for k in rock_free:
        top = (MOON_R + h[k] + 5.0) * units[k]
        dist = mujoco.mj_ray(m, ph.data, top, -units[k], groups, 1, -1, hit)
        assert hit[0] == m.geom("terrain").id
        assert abs((MOON_R + h[k] + 5.0 - dist) - (MOON_R + h[k])) < 1e-4


def _under_a_rock(patch, unit: np.ndarray) -> bool:
    return bool(len(patch.rocks)) and bool(np.any(
        np.linalg.norm(patch.rocks[:, :3] - unit, axis=1) * MOON_R < 0.5 * patch.rocks[:, 3] + 0.01))


@pytest.mark.slow
def test_orbital_descent_and_drop_test_meet_the_same_ground():
    """pontani2023_terrain flies from orbit; a drop test on the same terrain at the last patch's
    centre loads the same patch: heights and rocks bit for bit."""
    sc = scenario.load("pontani2023_terrain")
    result = Simulation(sc).run()
    flown = result.physics.patch
    assert result.report["touchdown"] is not None and flown.centre is not None
    lat, lon = np.degrees(np.arcsin(flown.centre[2])), np.degrees(np.arctan2(*flown.centre[1::-1]))
    dropped = loaded(latitude_deg=float(lat), longitude_deg=float(lon)).patch
    assert np.array_equal(dropped.centre, flown.centre)
    a, b = flown.model, dropped.model
    assert np.array_equal(a.hfield_data, b.hfield_data)
    assert np.array_equal(a.body_pos[flown.body], b.body_pos[dropped.body])
    assert np.array_equal(flown.rocks, dropped.rocks) and len(flown.rocks) > 10
    assert np.array_equal(a.geom_pos[flown.rock_geoms], b.geom_pos[dropped.rock_geoms])


@pytest.mark.slow
def test_a_drop_onto_a_rock_touches_it():
    """The hull dropped over a rock taller than its clearance (a rockier draw, k = 0.2): the
    report names the hull's rock contact and the verdict says so."""
    ph = loaded()
    terrain = PlanetTerrain(dataclasses.replace(ph.config.terrain, rock_abundance=0.2), MOON_R)
    rocks = terrain.features_near(ph.patch.centre, 50.0)[1]
    big = rocks[np.argmax(rocks[:, 3])]
    assert big[3] > 1.3  # its top 0.65 m up: above the hull's 0.55-m clearance over the pads
    lat, lon = math.degrees(math.asin(big[2])), math.degrees(math.atan2(big[1], big[0]))
    report = _drop(lat, lon, rock_abundance=0.2)
    assert report["touchdown"]["rock_contact"]["hull"]
    assert report["touchdown"]["terms"]["hull_rock_contact"] and report["outcome"] != "landed"


def test_the_verdict_names_a_hull_on_a_rock():
    from mjlander.sim.touchdown import verdict

    limits = scenario.load("droptest_planet").touchdown
    terms = {"vertical_speed_mps": 0.5, "horizontal_speed_mps": 0.0, "tilt_deg": 1.0,
             "final_tilt_deg": 2.0, "support_margin_m": 0.8, "hull_contact": True,
             "hull_rock_contact": True, "max_stroke_m": 0.1, "stroke_limit_m": 0.3}
    assert verdict(terms, limits) == ("crashed", "the hull touched a rock")
    assert verdict({**terms, "hull_rock_contact": False}, limits) == (
        "crashed", "the hull touched the ground")


def _drop(lat: float, lon: float, **terrain) -> dict:
    sc = scenario.load("droptest_planet")
    sc = dataclasses.replace(sc, initial_state=dataclasses.replace(
        sc.initial_state, latitude_deg=lat, longitude_deg=lon),
        terrain=dataclasses.replace(sc.terrain, **terrain))
    return Simulation(sc).run().report


@pytest.mark.slow
def test_a_pad_dropped_onto_a_rock_touches_it():
    ph = loaded()
    com = ph.position_pcpf_m()
    pad = ph.pad_positions_pcpf_m()[0]
    rocks = ph.patch.rocks
    mid = rocks[(rocks[:, 3] > 0.4) & (rocks[:, 3] < 0.9)][0]
    up = com / np.linalg.norm(com)
    offset = (pad - com) - ((pad - com) @ up) * up  # pad_1's horizontal offset from the CoM
    unit = mid[:3] * MOON_R - offset  # the site that puts pad_1 over the rock
    unit /= np.linalg.norm(unit)
    report = _drop(math.degrees(math.asin(unit[2])), math.degrees(math.atan2(unit[1], unit[0])))
    assert "pad_1" in report["touchdown"]["rock_contact"]["pads"]


@pytest.mark.slow
def test_smooth_ground_reports_no_rock_block():
    report = Simulation(scenario.load("droptest")).run().report
    assert report["touchdown"]["rock_contact"] is None


@pytest.mark.parametrize("key, value, message", [
    ("crater_diameter_min_m", 50.0, "terrain.crater_diameter_min_m: 50.0 must be below"),
    ("rock_diameter_max_m", 0.1, "terrain.rock_diameter_min_m: 0.2 must be below"),
    ("rock_diameter_min_m", 0.05, "terrain.rock_abundance: 0.05 puts up to"),
    ("size_m", 150.0, "terrain.size_m: the loaded patch is at most"),
    ("seed", -1, "terrain.seed: must be >= 0"),
    ("rock_abundance", 1e-300, "terrain.rock_abundance: 0 (no rocks) or 1e-06 to 0.5"),
    ("resolution", 1001, "terrain.resolution: at most 401 samples"),
    ("load_altitude_m", 50.0, "terrain.load_altitude_m"),
])
def test_bad_planet_terrain_is_one_line(tmp_path, key, value, message):
    text = scenario.scenario_path("pontani2023_terrain").read_text()
    lines = [f"{key} = {value}" if line.split("=")[0].strip() == key else line
             for line in text.splitlines()]
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines))
    with pytest.raises(ScenarioError) as exc:
        scenario.load(path)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_load_altitude_floor_is_the_contact_margin():
    from mjlander.sim.stepping import GROUND_CONTACT_MARGIN_M

    field = {f.name: f for f in dataclasses.fields(Terrain)}["load_altitude_m"]
    assert field.metadata["range"][0] == GROUND_CONTACT_MARGIN_M


def test_craters_reaching_a_patch_match_the_estimate_the_budget_uses():
    """`crater_reach_count` (the integral of pi (r + D)^2 dN(>D)) against the craters
    `PlanetTerrain.height_m` evaluates, counted at 40 patch centres: Poisson, two-sided test."""
    from mjlander.plant.planet_terrain import crater_reach_count

    cfg = planet_cfg(crater_density_scale=5.0, crater_diameter_min_m=1.0, rock_abundance=0.0)
    terrain = PlanetTerrain(cfg, MOON_R)
    rng = np.random.default_rng(5)
    reach = cfg.size_m / math.sqrt(2.0)
    counted = 0
    for u in rng.normal(size=(40, 3)):
        centre = u / np.linalg.norm(u)
        craters, _ = terrain.features_near(centre, reach + cfg.crater_diameter_max_m)
        counted += int(np.sum(np.linalg.norm(craters[:, :3] - centre, axis=1) * MOON_R
                              <= reach + craters[:, 3]))
    expected = 40 * crater_reach_count(cfg)
    p = 2.0 * min(stats.poisson.cdf(counted, expected), stats.poisson.sf(counted - 1, expected))
    print(f"craters reaching 40 patches: {counted}, estimate {expected:.1f} (p = {p:.2f})")
    assert p > ALPHA


def test_a_terrain_beyond_the_work_budget_is_refused_at_load(tmp_path):
    """The issue's case: density 10, craters 0.5-100 m, a 100-m patch of 401^2 samples took 339 s
    for a 2-s drop; refused, naming the key, with the figures."""
    text = scenario.scenario_path("droptest_planet").read_text()
    for key, value in (("crater_density_scale", 10.0), ("crater_diameter_min_m", 0.5),
                       ("crater_diameter_max_m", 100.0), ("size_m", 100.0), ("resolution", 401),
                       ("rock_abundance", 0.0)):
        text = "\n".join(f"{key} = {value}" if line.split("=")[0].strip() == key else line
                         for line in text.splitlines())
    path = tmp_path / "dense.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=r"terrain\.crater_density_scale: .* crater-samples a "
                                            r"patch, at most 1e\+07"):
        scenario.load(path)

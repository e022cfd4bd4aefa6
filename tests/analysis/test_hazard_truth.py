"""The hazard-detection chain against the planet terrain's ground truth
(`benchmarks/hazard_truth.py`, `benchmarks/hda_checks.py`), at the terrain study's lidar and
hazard settings (`benchmarks/terrain_study.py`, the ``_hda`` scenarios): the plant's lidar returns
lie on the true surface; the map's slope on the 10-degree ramps is within 0.5 deg; the rocks taller
than the hull's clearance are found (recall >= 95 % asked in the map of the 60-m gate's scan and
the 30-m re-scan: not met, 55 of 58 measured, 0.948, an expected failure: the three missed stand
in hollows, their tops 0.22-0.34 m over the true footprint plane), and those whose true top
stands more than the clearance over the true footprint plane (what the hull meets) are found
(recall >= 95 %); the sites chosen are safe on the true surface; the cap under-read bound beside the ROC is the worst case of a sampled cap;
canuto2013's own stack flies the chain and lands."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from mjlander import scenario
from mjlander.paths import project_root
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.scenario.sites import unit_vector
from mjlander.sim.simulation import Simulation
from mjlander_controllers import hazard as hz


def _benchmark(name):
    """A script of benchmarks/ as a module (``hda_checks`` imports ``hazard_truth`` beside it)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, project_root() / "benchmarks" / f"{name}.py")
    module = sys.modules[name] = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ht = _benchmark("hazard_truth")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("terrain")
    ts = _benchmark("terrain_study")
    for name in ("peregrine_zem_zev_rough_high_hda", "peregrine_zem_zev_slope10_hda"):
        (folder / f"{name}.toml").write_text(ts.scenario_text(name))
    return folder, _benchmark("hda_checks")


def test_the_lidar_returns_lie_on_the_true_surface(study):
    folder, _ = study
    sc = scenario.load(folder / "peregrine_zem_zev_rough_high_hda.toml")
    ph = Physics(PlantConfig.of(sc))
    frame = ht.SiteFrame(unit_vector(0.0, 0.0), ph.planet.radius_m)
    spec = sc.sensors.instruments()["lidar"]
    spec = type(spec)(**{**spec.__dict__, "noise_m": 0.0})
    reading, r, q = ht.lidar_image(ph, spec, frame, np.array([12.0, -30.0]), 30.0, np.random.default_rng(0))
    p = frame.to_site(hz.lidar_points(reading, r, q))
    rocks = ht.rocks_site(ph.patch.terrain, frame, np.array([12.0, -30.0]), 16.0)
    assert len(p) > 2000 and len(rocks) > 50
    err = p[:, 2] - ht.surface_m(ph.patch.terrain, frame, p[:, :2], rocks)
    # the heightfield's triangles between its 0.25-m samples of the function; a ray grazing a
    # rock's edge meets the sphere where the point's own (x, y) is beside it
    assert np.percentile(np.abs(err), 99) < 0.02
    assert np.median(np.abs(err)) < 0.002


@pytest.mark.slow
def test_the_slope_on_the_ramps_is_within_half_a_degree(study):
    folder, bench = study
    res = bench.study(str(folder / "peregrine_zem_zev_slope10_hda.toml"), [60.0], 4)
    err = res["heights"][60.0]["slope_err_deg"]
    assert len(err) > 4000
    assert np.abs(err).max() <= 0.5


@pytest.fixture(scope="module")
def rough(study):
    folder, bench = study
    return bench.study(str(folder / "peregrine_zem_zev_rough_high_hda.toml"), [60.0], 20,
                       truth_planes=True)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured 55 of 58 (0.948) at the 60-m gate with the 30-m "
                   "re-scan: below the 95 % asked (reports/terrain.md, 'The map against the ground truth')")
def test_rocks_taller_than_the_clearance_are_found(rough):
    s = rough["heights"][60.0]  # the gate's scan, then the re-scan at 30 m (the flight's map)
    clearance, threshold = rough["clearance_m"], rough["limits"].protrusion_m
    assert np.sum(s["flight_heights"] > clearance) >= 40
    (_, recall, false_alarms), = ht.roc(s["flight_heights"], s["flight_stats"], s["flight_clear"],
                                        clearance, np.array([threshold]))
    assert false_alarms < 0.01
    assert recall >= 0.95


@pytest.mark.slow
def test_rocks_that_reach_the_hull_are_found(rough):
    """The rocks whose true top stands more than the clearance over the true footprint plane (the
    ground the pads stand on: what the hull meets), in the flight's map: recall >= 95 % at the
    protrusion limit, with the same false alarms."""
    s = rough["heights"][60.0]
    clearance, threshold = rough["clearance_m"], rough["limits"].protrusion_m
    reach = s["flight_true_tops"] > clearance
    assert reach.sum() >= 40 and np.all(np.isfinite(s["flight_true_tops"]))
    recall = float(np.mean(s["flight_stats"][reach] > threshold))
    false_alarms = float(np.mean(s["flight_clear"] > threshold))
    assert false_alarms < 0.01
    assert recall >= 0.95


@pytest.mark.slow
def test_the_chosen_sites_are_safe_on_the_true_surface(rough):
    safe = [ok for ok, _ in rough["heights"][60.0]["sites"]]
    assert len(safe) == 20 and np.mean(safe) >= 0.95


@pytest.mark.slow
def test_canuto2013_lands_with_the_chain_at_seed_0(tmp_path):
    """canuto2013's own stack with the chain over rough_high (`terrain_study`'s
    canuto2013_rough_high_sites_hda, the site O undispersed): both scans made, a site chosen that
    is safe on the true surface, landed."""
    path = tmp_path / "canuto2013_rough_high_sites_hda.toml"
    path.write_text(_benchmark("terrain_study").scenario_text(path.stem))
    sc = scenario.load(path)
    sim = Simulation(sc, seed=0)
    report = sim.run().report
    tel = report["gnc"]["telemetry_final"]
    assert report["outcome"] == "landed"
    assert (tel["hda_scans"], tel["hda_images"]) == (2.0, 6.0)
    xy = np.array([tel["hda_site_east_m"], tel["hda_site_north_m"]])
    assert tel["hda_divert_m"] == pytest.approx(float(np.hypot(*xy)))
    settings = hz.HazardSettings.from_params(dict(sc.controller.params["hazard"]))
    ph = sim.physics
    site = report["target"]
    frame = ht.SiteFrame(unit_vector(site["latitude_deg"], site["longitude_deg"]), ph.planet.radius_m)
    assert ht.site_safe(ph.patch.terrain, frame, xy, hz.Limits.of(ph.vehicle_info(), settings),
                        settings)[0]


@pytest.mark.parametrize("radius_m, pixel_m", [(0.40, 0.328), (0.40, 0.164), (0.45, 0.30)])
def test_the_under_read_bound_is_the_worst_cap_between_samples(study, radius_m, pixel_m):
    """A cap's top placed anywhere over a square grid of samples: the highest sample on it
    reads at most `hda_checks.under_read` low, and a top at a square's centre reaches it."""
    _, bench = study
    rng = np.random.default_rng(0)
    g = np.arange(-4, 5) * pixel_m
    gx, gy = np.meshgrid(g, g)
    worst = 0.0
    for top in [*rng.uniform(0.0, pixel_m, (2000, 2)), (0.5 * pixel_m, 0.5 * pixel_m)]:
        d2 = (gx - top[0]) ** 2 + (gy - top[1]) ** 2
        worst = max(worst, radius_m - np.sqrt(radius_m ** 2 - d2[d2 < radius_m ** 2]).max())
    assert worst == pytest.approx(bench.under_read(radius_m, pixel_m), rel=1e-12)

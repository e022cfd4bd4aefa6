"""Landing sites and target errors: the great-circle error against the haversine formula and the
initial bearing written out here, the [target] table's checks, the target in VehicleInfo and in the
run report, and a campaign's landing-point statistics and map."""

from __future__ import annotations

import importlib.util

import json
import math
import tomllib

import numpy as np
import pytest

from mjlander import campaign, scenario
from mjlander.analysis import report
from mjlander.scenario import sites
from mjlander.paths import asset_path
from mjlander.plant.planets import MOON
from mjlander.sim.simulation import Simulation

DROPTEST = asset_path("scenarios", "droptest.toml").read_text()


def _haversine(lat1, lon1, lat2, lon2, radius):
    """Distance and initial bearing (from north, toward east) from point 1 to point 2 [deg in]."""
    p1, p2, dl = math.radians(lat1), math.radians(lat2), math.radians(lon2 - lon1)
    h = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    d = 2.0 * radius * math.asin(math.sqrt(h))
    bearing = math.atan2(math.sin(dl) * math.cos(p2),
                         math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl))
    return d, bearing


@pytest.mark.parametrize("site, point", [
    ((0.67416, 23.47314), (0.70, 23.40)),            # Apollo 11, a few km off
    ((-45.4446, 177.5991), (-45.30, -179.90)),       # across the antimeridian
    ((10.0, 20.0), (-30.0, 100.0)),                  # thousands of km
    ((60.0, -40.0), (60.0, -39.999)),                # a few metres
    ((-89.5, 30.0), (-89.4, -150.0)),                # over the pole
])
def test_target_error_matches_the_haversine_distance_and_bearing(site, point):
    r = MOON.radius_m
    d_hand, bearing = _haversine(*site, *point, r)
    got = sites.surface_error(sites.Site("", "moon", *site), sites.unit_vector(*point), r)
    assert got[0] == pytest.approx(d_hand, rel=1e-9, abs=1e-6)
    assert got[1] == pytest.approx(d_hand * math.sin(bearing), rel=1e-9, abs=1e-6)
    assert got[2] == pytest.approx(d_hand * math.cos(bearing), rel=1e-9, abs=1e-6)
    assert math.hypot(got[1], got[2]) == pytest.approx(got[0], rel=1e-12)


def test_target_at_the_south_pole_takes_north_toward_longitude_0():
    """At a pole every direction is north; the components are those of frames.enu_basis there:
    east along pci +y, north along pci +x at the south pole."""
    pole = sites.table()["shackleton_rim"]
    r = MOON.radius_m
    d, east, north = sites.surface_error(pole, sites.unit_vector(-89.9, 0.0), r)
    assert d == pytest.approx(r * math.radians(0.1), rel=1e-12)
    assert north == pytest.approx(d, rel=1e-12) and abs(east) < 1e-6
    d, east, north = sites.surface_error(pole, sites.unit_vector(-89.9, 90.0), r)
    assert east == pytest.approx(d, rel=1e-12) and abs(north) < 1e-6
    assert sites.surface_error(pole, sites.unit_vector(-90.0, 0.0), r) == pytest.approx((0, 0, 0), abs=1e-6)


def test_the_shipped_table_cites_every_site():
    text = asset_path(*sites.SITES_FILE).read_text()
    data = tomllib.loads(text)
    assert {"apollo11", "change4", "shackleton_rim"} <= set(data)
    for name, row in data.items():
        assert row["planet"] in ("moon", "mars") and -90 <= row["latitude_deg"] <= 90
        for key in ("latitude_deg", "longitude_deg"):
            line = next(ln for ln in text.splitlines() if ln.startswith(f"{key} = {row[key]}")
                        and text.index(ln) > text.index(f"[{name}]"))
            assert "#" in line, f"{name}.{key}: no source"


def _scenario_with(tmp_path, target: str, name="t.toml"):
    path = tmp_path / name
    path.write_text(DROPTEST + "\n[target]\n" + target + "\n")
    return path


@pytest.mark.parametrize("target, message", [
    ('site = "atlantis"', "target.site: 'atlantis' not one of"),
    ('site = "jezero"', "target.site: 'jezero' is on mars, the scenario flies over moon"),
    ('site = "apollo11"\nlatitude_deg = 1.0', "give a site or a latitude and longitude, not both"),
    ("latitude_deg = 1.0", "target.longitude_deg: required key missing"),
    ("latitude_deg = 91.0\nlongitude_deg = 0.0", "target.latitude_deg: 91.0 outside"),
    ("latitude_deg = 1.0\nlongitude_deg = 0.0\nheight_m = 2e5", "target.height_m: 200000.0 outside"),
    ('site = "apollo11"\nheight_m = "high"', "target.height_m: expected a number"),
    ('latitude_deg = "north"\nlongitude_deg = 0.0', "target.latitude_deg: expected a number"),
    ("altitude_m = 3.0", "target.altitude_m: unknown key"),
])
def test_a_bad_target_is_one_line_naming_the_key(tmp_path, target, message):
    with pytest.raises(scenario.ScenarioError, match=message) as info:
        scenario.load(_scenario_with(tmp_path, target))
    assert "\n" not in str(info.value)


def test_vehicle_info_carries_the_target():
    sim = Simulation(scenario.load("pontani2023_polar"))
    sim.physics.set_state(sim.initial.r_pci_m, sim.initial.v_pci_mps, sim.initial.q_pci_wxyz,
                          sim.initial.omega_body_radps)
    info = sim.physics.vehicle_info()
    assert info.target.name == "shackleton_rim"
    assert info.target.latitude_rad == -math.pi / 2 and info.target.longitude_rad == 0.0
    np.testing.assert_allclose(info.target.position_pcpf_m, [0.0, 0.0, -MOON.radius_m], atol=1e-9)
    assert Simulation(scenario.load("pontani2023")).physics.vehicle_info().target is None


@pytest.mark.slow
def test_run_report_target_error_is_the_hand_great_circle_distance(tmp_path):
    """droptest at (0, 0) with a target 0.001 deg north-east: the report's error is the haversine
    distance from the target to its own touchdown latitude and longitude."""
    path = _scenario_with(tmp_path, "latitude_deg = 0.001\nlongitude_deg = 0.001")
    rep = Simulation(scenario.load(path)).run().report
    td = rep["touchdown"]
    assert rep["target"] == {"site": None, "latitude_deg": 0.001, "longitude_deg": 0.001,
                             "height_m": 0.0}
    d, bearing = _haversine(0.001, 0.001, td["latitude_deg"], td["longitude_deg"], MOON.radius_m)
    err = td["target_error_m"]
    assert err["surface"] == pytest.approx(d, rel=1e-9)
    np.testing.assert_allclose([err["east"], err["north"]],
                               [d * math.sin(bearing), d * math.cos(bearing)], rtol=1e-9)
    assert 40.0 < d < 45.0  # 0.001 deg each way: 30.33 m x sqrt(2)
    plain = Simulation(scenario.load("droptest")).run().report
    assert plain["target"] is None and plain["touchdown"]["target_error_m"] is None


@pytest.mark.slow
def test_campaign_report_shows_the_landing_points_about_the_target(tmp_path):
    path = _scenario_with(tmp_path, 'latitude_deg = 0.0005\nlongitude_deg = -0.0005')
    text = path.read_text() + ('\n[dispersions.initial_state.velocity_enu_mps]\nkind = "sphere"\n'
                               'sigma = 0.5\n')
    path.write_text(text)
    out = tmp_path / "mc"
    campaign.run_campaign(path, 4, seed=3, out=out, workers=1, progress=False)
    md = report.write_report(out).read_text()
    assert "## Landing points" in md
    if importlib.util.find_spec("matplotlib") is not None:  # the plots extra
        assert (out / "plots" / "scatter_landing.png").is_file()
    reps = [json.loads(campaign.run_json_path(out, k).read_text()) for k in range(4)]
    east = np.array([r["touchdown"]["target_error_m"]["east"] for r in reps])
    dist = np.array([r["touchdown"]["target_error_m"]["surface"] for r in reps])
    row = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| ")}
    assert report._g(float(east.mean())) in row["mean"]
    assert report._g(float(np.std(dist, ddof=1))) in row["σ"]
    assert f"50 % (CEP) {report._g(float(np.median(dist)))} m" in md


def test_report_without_a_target_has_no_landing_section():
    assert report._landing_md([{"outcome": "landed", "touchdown.t_s": 1.0}], None) == []


@pytest.mark.slow
def test_a_controller_that_aims_takes_the_target_from_vehicle_info():
    """baseline_peregrine_zem_zev aims at its parameters' site; the same site given as [target]
    instead (no parameters) flies the same run, bit for bit; with neither, reset says so."""
    sc = scenario.load("baseline_peregrine_zem_zev").with_duration(20.0)
    params = dict(sc.controller.params)
    lat, lon = params.pop("target_latitude_deg"), params.pop("target_longitude_deg")
    aimed = sc.with_overrides(controller=scenario.ControllerSpec(sc.controller.name, params),
                              target=sites.Site("", "moon", lat, lon))
    a, b = Simulation(sc).run().report, Simulation(aimed).run().report
    assert a["final_state"] == b["final_state"] and a["outcome"] == b["outcome"] == "timeout"
    blind = aimed.with_overrides(target=None)
    rep = Simulation(blind).run().report
    assert rep["outcome"] == "error" and "no landing site" in rep["reason"]

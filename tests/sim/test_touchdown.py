"""Touchdown assessment: verdict against its terms, landing gear, terrain, tip-over."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from helpers import with_tables
from mjlander import scenario as scenario_mod
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.plant.planets import MOON
from mjlander.scenario.sites import Site
from mjlander.sim.simulation import Simulation
from mjlander.plant.terrain import heightmap
from mjlander.sim.touchdown import OUTCOMES, verdict


# ---- the verdict is a function of the terms ------------------------------------------------------

def test_verdict_is_consistent_with_its_terms_over_random_term_sets():
    rng = np.random.default_rng(5)
    limits = scenario_mod.load("droptest").touchdown
    seen = set()
    for _ in range(5000):
        t = {
            "vertical_speed_mps": rng.uniform(0, 8), "horizontal_speed_mps": rng.uniform(0, 2),
            "tilt_deg": rng.uniform(0, 20), "angular_rate_degps": rng.uniform(0, 30),
            "max_pad_vertical_speed_mps": rng.uniform(0, 8), "max_stroke_m": rng.uniform(0, 0.3),
            "stroke_limit_m": 0.3, "final_tilt_deg": rng.choice([rng.uniform(0, 10), rng.uniform(0, 90)]),
            "support_margin_m": rng.choice([None, rng.uniform(-0.5, 1.0)]),
            "hull_contact": bool(rng.random() < 0.1),
        }
        outcome, reason = verdict(t, limits)
        seen.add(outcome)
        assert outcome in OUTCOMES and reason
        impact = t["vertical_speed_mps"] > limits.crash_vertical_speed_mps
        tipped = (t["final_tilt_deg"] > limits.tipped_tilt_deg or t["support_margin_m"] is None
                  or t["support_margin_m"] < 0)
        hard = (t["vertical_speed_mps"] > limits.max_vertical_speed_mps
                or t["horizontal_speed_mps"] > limits.max_horizontal_speed_mps
                or t["tilt_deg"] > limits.max_tilt_deg or t["max_stroke_m"] >= 0.3 - 1e-3)
        expected = ("crashed" if impact else "tipped_over" if tipped else
                    "crashed" if t["hull_contact"] else "hard_landing" if hard else "landed")
        assert outcome == expected, (t, outcome, reason)
    assert seen == set(OUTCOMES)


def test_report_carries_terms_and_thresholds():
    rep = Simulation(scenario_mod.load("droptest")).run().report
    td = rep["touchdown"]
    limits = dataclasses.asdict(scenario_mod.load("droptest").touchdown)
    assert td["thresholds"] == {k: v for k, v in limits.items() if k != "target"}  # numbers only
    assert verdict(td["terms"], scenario_mod.load("droptest").touchdown)[0] == rep["outcome"]
    for pad in td["pads"]:
        assert {"first_contact_t_s", "velocity_surface_mps", "peak_normal_force_N", "impulse_Ns",
                "max_stroke_m"} <= set(pad)


# ---- landing gear --------------------------------------------------------------------------------

def _drop(speed_mps: float, **tables):
    """Release the lander so that the pads meet flat ground at speed_mps (free fall from rest)."""
    sc = scenario_mod.load("droptest")
    g = 1.6232  # local lunar gravity at the equator [m/s^2] (point mass + J2..J30), for the height only
    height = speed_mps**2 / (2 * g)
    sc = with_tables(sc, initial_state={"altitude_m": 0.95 + height}, **tables)
    return Simulation(sc).run()


def test_two_mps_vertical_drop_is_absorbed_within_the_stroke_without_hull_contact():
    result = _drop(2.0)
    td = result.report["touchdown"]
    strokes = [p["max_stroke_m"] for p in td["pads"]]
    print(f"2 m/s drop: pad speeds {[-p['velocity_surface_mps']['vertical'] for p in td['pads']]}, "
          f"max strokes {strokes}, peak forces {[p['peak_normal_force_N'] for p in td['pads']]}")
    assert abs(td["terms"]["max_pad_vertical_speed_mps"] - 2.0) < 0.02
    assert not td["hull_contact"]
    assert 0.02 < max(strokes) < td["terms"]["stroke_limit_m"] - 0.05  # used, with margin left
    assert result.report["outcome"] == "hard_landing"  # 2 m/s > Pontani's 1 m/s limit, not a crash


def test_pad_impulses_balance_the_momentum_of_the_drop():
    result = _drop(2.0)
    rep, ph = result.report, result.physics
    td = rep["touchdown"]
    mass = rep["final_state"]["mass_kg"]
    g = np.linalg.norm(ph.gravity.acceleration(ph.position_pcpf_m()))
    contact_time = rep["sim_time_s"] - min(p["first_contact_t_s"] for p in td["pads"])
    v_end = np.linalg.norm(ph.velocity_pcpf_mps())
    expected = mass * (2.0 - v_end) + mass * g * contact_time  # stop the fall, then carry the weight
    total = sum(p["impulse_Ns"] for p in td["pads"])
    assert abs(total - expected) / expected < 0.01


@pytest.mark.slow
def test_target_error_is_the_com_at_touchdown_less_the_aim_point():
    """A 2-m drop from rest at (lat 0, lon 0) aimed at its release point (a [target] there,
    ``height_m`` the release height): at first contact the CoM is 2 m (the pads' drop) below it
    along the local vertical and on the vertical through it (Coriolis moves it ~1e-5 m in the
    1.6-s fall); the planet-fixed components and the surface distance say the same. No target, no
    error."""
    assert _drop(2.0).report["touchdown"]["target_error_m"] is None
    sc = scenario_mod.load("droptest")
    site = Site("", "moon", 0.0, 0.0, height_m=2.95)  # droptest's CoM 0.95 m over its pads + 2 m
    err = Simulation(sc.with_overrides(target=site)).run().report["touchdown"]["target_error_m"]
    step = 2.55 * sc.sim.timestep_s  # one step's travel at the impact speed sqrt(2 g 2 m)
    assert -2.0 - step <= err["up"] <= -2.0 + 1e-3  # the first step with a pad in contact
    assert err["pcpf"][0] == pytest.approx(err["up"], abs=1e-9)
    assert abs(err["pcpf"][1]) < 1e-3 and abs(err["pcpf"][2]) < 1e-3
    assert err["surface"] < 1e-3 and err["surface"] == pytest.approx(
        np.hypot(err["east"], err["north"]), rel=1e-12)
    # the surface distance is the angle the CoM is off the site's vertical, on the sphere
    angle = np.arctan2(np.hypot(err["pcpf"][1], err["pcpf"][2]), err["pcpf"][0] + MOON.radius_m + 2.95)
    assert err["surface"] == pytest.approx(MOON.radius_m * angle, rel=1e-6, abs=1e-9)


def test_rigid_gear_lands_on_the_pads_too():
    rep = _drop(0.8, vehicle={"landing_gear": "rigid"}).report
    terms = rep["touchdown"]["terms"]
    assert terms["max_stroke_m"] == terms["stroke_limit_m"] == 0.0 and not terms["hull_contact"]
    assert abs(terms["max_pad_vertical_speed_mps"] - 0.8) < 0.02  # the free fall's speed
    assert rep["outcome"] == "landed"  # 0.8 m/s below droptest's 1.0 m/s, upright, on four pads


# ---- terrain -------------------------------------------------------------------------------------

def _on_slope(slope_deg: float, settle_s: float = 6.0):
    """Released 2 cm above a slope with the body x along the slope normal, at rest."""
    sc = scenario_mod.load("droptest")
    gap = 0.02
    sc = with_tables(sc, terrain={"kind": "slope", "slope_deg": slope_deg, "downhill_azimuth_deg": 0.0,
                            "friction": 1.5},  # assumption: footpads dug into regolith: no sliding
               initial_state={"altitude_m": (0.95 + gap) / np.cos(np.radians(slope_deg)),
                              "tilt_deg": slope_deg, "tilt_azimuth_deg": 0.0},
               sim={"settle_time_s": settle_s})
    return Simulation(sc).run()


def static_tipover_angle_deg(physics, downhill_body: np.ndarray) -> float:
    """Slope angle [deg] at which the vehicle, standing on a plane with its x axis along the plane's
    normal, tips over toward ``downhill_body`` (a body-frame direction normal to x): the weight's
    line leaves the support polygon when tan(angle) = d / h, with h the CoM height above the pads'
    contact plane and d the reach of the pad contact points toward downhill. From the model at rest
    (struts extended)."""
    u = np.asarray(downhill_body, float)
    u = u - u[0] * np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    radius = physics.model.geom_size[physics.index.pad_geoms, 0]
    contacts = physics.index.pad_points_body - np.outer(radius, [1.0, 0.0, 0.0])
    height = -float(contacts[:, 0].min())
    reach = float(np.max(contacts @ u))
    return float(np.degrees(np.arctan2(reach, height)))

def test_static_tipover_angle_from_the_model():
    ph = Physics(PlantConfig.of(scenario_mod.load("droptest")))
    # tilted toward north, body z points downhill along the slope: the two north pads form the edge
    edge = static_tipover_angle_deg(ph, [0.0, 0.0, 1.0])
    corner = static_tipover_angle_deg(ph, [0.0, 1.0, 1.0])
    assert edge == pytest.approx(np.degrees(np.arctan2(1.0607, 0.95)), abs=1e-6)
    assert corner > edge


@pytest.mark.slow
@pytest.mark.parametrize("margin_deg, tips", [(-8.0, False), (8.0, True)], ids=["gentler", "steeper"])
def test_slope_steeper_than_the_static_tipover_angle_tips_and_gentler_stands(margin_deg, tips):
    ph = Physics(PlantConfig.of(scenario_mod.load("droptest")))
    critical = static_tipover_angle_deg(ph, [0.0, 0.0, 1.0])
    result = _on_slope(critical + margin_deg)
    rep = result.report
    print(f"slope {critical + margin_deg:.1f} deg (critical {critical:.1f}): {rep['outcome']}, "
          f"final tilt {rep['touchdown']['terms']['final_tilt_deg']:.1f} deg")
    assert (rep["outcome"] == "tipped_over") is tips
    if not tips:  # standing on the slope: the body axis stays along the slope normal
        assert rep["touchdown"]["terms"]["final_tilt_deg"] == pytest.approx(critical + margin_deg, abs=2.0)


@pytest.mark.slow
def test_heightfield_is_seeded_and_landed_on():
    cfg = scenario_mod.load("droptest_rough").terrain
    a, b = heightmap(cfg, 51), heightmap(cfg, 51)
    c = heightmap(dataclasses.replace(cfg, seed=cfg.seed + 1), 51)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a[25, 25] == 0.0 and a.min() < -0.1 and a.max() > 0.05  # craters and rocks
    result = Simulation(scenario_mod.load("droptest_rough")).run()
    td = result.report["touchdown"]
    assert all(p["first_contact_t_s"] is not None for p in td["pads"])
    assert len({round(p["first_contact_t_s"], 3) for p in td["pads"]}) > 1  # uneven ground
    assert result.report["mujoco_warnings"] == {}

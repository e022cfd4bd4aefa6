"""The atmosphere (mjlander.plant.atmosphere) and the plant's drag: density, gust statistics, the compiled
drag against the numpy model at a state, and a drag-only coast against its closed form."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from mjlander_controllers.api import NoneController
from mjlander.plant import atmosphere, callbacks as cb
from mjlander import scenario
from mjlander.scenario import Atmosphere
from mjlander.sim.simulation import Simulation

ATM = Atmosphere(model="exponential", density0_kgpm3=0.020, scale_height_m=11100.0,
                 gust_sigma_mps=2.0, gust_time_constant_s=5.0, gust_sample_s=2.5)


def test_exponential_density():
    assert atmosphere.density(ATM, 0.0) == pytest.approx(0.020)
    assert atmosphere.density(ATM, 11100.0) == pytest.approx(0.020 / math.e)
    assert atmosphere.density(Atmosphere(), 100.0) == 0.0


def test_gust_is_gauss_markov_with_the_stated_sigma_and_correlation():
    g = atmosphere.gust_samples_enu(np.random.default_rng(1), ATM, 100000.0)
    a = math.exp(-ATM.gust_sample_s / ATM.gust_time_constant_s)
    for row in g:  # n = 40000, effective ~9700 independent samples: std to ~1 %, lag-1 to ~0.005
        assert row.std() == pytest.approx(2.0, rel=0.03)
        assert np.corrcoef(row[:-1], row[1:])[0, 1] == pytest.approx(a, abs=0.015)
    assert abs(np.corrcoef(g[0], g[1])[0, 1]) < 0.03  # the axes are independent


def _mars(**atm) -> scenario.Scenario:
    sc = scenario.load("canuto2013")
    env = dataclasses.replace(sc.environment, atmosphere=dataclasses.replace(
        sc.environment.atmosphere, **atm))
    return sc.with_overrides(environment=env, controller=scenario.ControllerSpec("none"))


def test_compiled_drag_force_and_torque_equal_the_numpy_model():
    sim = Simulation(_mars(), seed=3, controller=NoneController())
    ph = sim.physics
    sim._draw_disturbances()
    with ph.callbacks():
        rng = np.random.default_rng(0)
        r = ph.site_enu_basis()[2] * (ph.planet.radius_m + 3000.0)
        q = rng.normal(size=4)
        ph.set_state(r, rng.normal(size=3) * 30.0 + [0, 0, -90.0], q / np.linalg.norm(q),
                     rng.normal(size=3) * 0.1)
        ph.data.time = 12.34  # between gust samples
        ci = ph.context.ints
        assert ci[cb.I.FLAGS] & cb.FLAG_AERO
        mujoco.mj_forward(ph.model, ph.data)
        with_aero = ph.data.xfrc_applied[ph.index.root].copy()
        expected = ph.aero_force_pcpf_N()
        ci[cb.I.FLAGS] &= ~cb.FLAG_AERO
        mujoco.mj_forward(ph.model, ph.data)
        without = ph.data.xfrc_applied[ph.index.root].copy()
        d = ph.data
        root = ph.index.root
        arm = (d.xpos[root] - d.xipos[root]
               + d.xmat[root].reshape(3, 3) @ ph.config.vehicle.aero.center_of_pressure_body_m)
    assert np.linalg.norm(expected) > 100.0
    np.testing.assert_allclose(with_aero[:3] - without[:3], expected, rtol=1e-12)
    np.testing.assert_allclose(with_aero[3:] - without[3:], np.cross(arm, expected), rtol=1e-10,
                               atol=1e-9)


def test_drag_only_coast_matches_the_closed_form():
    """No gravity, no rotation, still air, uniform density: v' = -k v^2, v = v0 / (1 + k v0 t)."""
    sc = _mars(scale_height_m=1e12, wind_enu_mps=(0.0, 0.0, 0.0), gust_sigma_mps=0.0)
    sc = sc.with_overrides(
        environment=dataclasses.replace(sc.environment, gravity_model="none", rotation=False),
        initial_state=dataclasses.replace(sc.initial_state, altitude_m=1000.0, tilt_deg=0.0,
                                          velocity_enu_mps=(100.0, 0.0, 0.0),
                                          omega_body_degps=(0.0, 0.0, 0.0)),
        sensors=dataclasses.replace(sc.sensors, model="ideal"),
        sim=dataclasses.replace(sc.sim, duration_s=2.0))
    result = Simulation(sc, controller=NoneController()).run()
    ph = result.physics
    aero = sc.vehicle.aero
    k = 0.020 * aero.drag_coefficient * aero.reference_area_m2 / (2.0 * ph.mass_kg())
    v = 100.0 / (1.0 + k * 100.0 * 2.0)
    assert 100.0 - v > 0.1  # the effect is measurable
    assert np.linalg.norm(ph.velocity_pcpf_mps()) == pytest.approx(v, rel=2e-5)

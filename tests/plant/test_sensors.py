"""Sensor models: the ideal packet is the truth, the gaussian model's noise has the stated
statistics and a constant per-run attitude error, a seed fixes the noise, and a controller without
a rate gyro sees NaN rates."""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.stats
import pytest
from scipy.spatial.transform import Rotation

from mjlander_controllers.api import ActuatorCommand
from mjlander import scenario as scenario_mod
from mjlander.plant import sensors
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.scenario import ScenarioError, Sensors
from mjlander.sim.simulation import Simulation


@pytest.fixture(scope="module")
def physics():
    ph = Physics(PlantConfig.of(scenario_mod.load("hover50")))
    q = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_quat(scalar_first=True)
    ph.set_state([1.7e6, 2.0e5, -3.0e5], [10.0, -1600.0, 20.0], q, [0.01, -0.02, 0.03])
    return ph


def _angle_body(q_meas, q_true):
    """Rotation vector of dq with q_meas = q_true * dq (body frame) [rad]."""
    r_true = Rotation.from_quat(q_true, scalar_first=True)
    return (r_true.inv() * Rotation.from_quat(q_meas, scalar_first=True)).as_rotvec()


def test_ideal_packet_is_the_true_state(physics):
    st = physics.state()
    p = sensors.make(Sensors(), np.random.default_rng(0)).read(physics)
    for name in ("r_pci_m", "v_pci_mps", "q_pci_wxyz", "omega_body_radps"):
        np.testing.assert_array_equal(getattr(p, name), getattr(st, name))
    assert p.mass_kg == st.mass_kg and p.t_s == st.t_s


def test_without_a_rate_gyro_the_rate_is_nan_in_every_model(physics):
    for model in ("ideal", "gaussian"):
        p = sensors.make(Sensors(model=model, angular_rate=False), np.random.default_rng(0)).read(physics)
        assert np.isnan(p.omega_body_radps).all()
        assert np.isfinite(p.r_pci_m).all()


@pytest.mark.slow
def test_gaussian_noise_has_the_stated_sigma_and_zero_mean(physics):
    spec = Sensors(model="gaussian", position_sigma_m=5.0, velocity_sigma_mps=0.2,
                   attitude_sigma_rad=1e-3, rate_sigma_radps=2e-4)
    model = sensors.make(spec, np.random.default_rng(7))
    st = physics.state()
    n = 4000
    errs = {"r": [], "v": [], "q": [], "w": []}
    for _ in range(n):
        p = model.read(physics)
        errs["r"].append(p.r_pci_m - st.r_pci_m)
        errs["v"].append(p.v_pci_mps - st.v_pci_mps)
        errs["q"].append(_angle_body(p.q_pci_wxyz, st.q_pci_wxyz))
        errs["w"].append(p.omega_body_radps - st.omega_body_radps)
    # sample sigma of n normal draws: relative standard error 1/sqrt(2n) = 1.1 %; 4 % is 3.5 of it
    for key, sigma in (("r", 5.0), ("v", 0.2), ("q", 1e-3), ("w", 2e-4)):
        e = np.asarray(errs[key])
        np.testing.assert_allclose(e.std(axis=0, ddof=1), sigma, rtol=0.04, err_msg=key)
        assert np.all(np.abs(e.mean(axis=0)) < 4.0 * sigma / np.sqrt(n)), key
        assert abs(np.corrcoef(e[:-1, 0], e[1:, 0])[0, 1]) < 4.0 / np.sqrt(n), key  # white


def test_attitude_error_is_constant_over_a_run_and_its_axis_varies_with_the_seed(physics):
    st = physics.state()
    spec = Sensors(model="gaussian", attitude_error_rad=0.02)
    axes = []
    for seed in range(3):
        model = sensors.make(spec, np.random.default_rng(seed))
        vecs = np.array([_angle_body(model.read(physics).q_pci_wxyz, st.q_pci_wxyz) for _ in range(5)])
        np.testing.assert_allclose(np.linalg.norm(vecs, axis=1), 0.02, rtol=1e-9)
        np.testing.assert_allclose(vecs, np.broadcast_to(vecs[0], vecs.shape), rtol=0, atol=1e-14)
        axes.append(vecs[0] / 0.02)
    assert min(np.linalg.norm(axes[i] - axes[j]) for i in range(3) for j in range(i)) > 1e-3


class _Recorder:
    def __init__(self):
        self.packets = []

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        self.packets.append(sensors)
        return ActuatorCommand()


def _run(sc, seed):
    rec = _Recorder()
    ph = Simulation(sc, seed=seed, controller=rec).run().physics
    return rec.packets, ph


def test_a_seed_fixes_the_noise_and_the_noise_leaves_the_physics_alone():
    base = scenario_mod.load("hover50")
    sc = base.with_overrides(sensors=Sensors(model="gaussian", position_sigma_m=3.0,
                                             attitude_error_rad=0.01),
                             sim=dataclasses.replace(base.sim, duration_s=1.0))
    a, ph_a = _run(sc, 5)
    b, _ = _run(sc, 5)
    c, ph_c = _run(sc, 6)
    ideal, ph_i = _run(sc.with_overrides(sensors=Sensors()), 5)
    assert len(a) == len(ideal) > 5
    np.testing.assert_array_equal([p.r_pci_m for p in a], [p.r_pci_m for p in b])
    assert not np.allclose([p.r_pci_m for p in a], [p.r_pci_m for p in c])
    # the commands are the same (all off), so the truth is the same whatever the noise
    np.testing.assert_array_equal(ph_a.data.qpos, ph_i.data.qpos)
    np.testing.assert_array_equal(ph_c.data.qpos, ph_i.data.qpos)
    dev = np.array([p.r_pci_m for p in a]) - np.array([p.r_pci_m for p in ideal])
    # n independent N(0, 3^2) draws (3 axes per tick): the sum of squares about their mean over
    # sigma^2 is chi2(n - 1); the bounds hold with probability 1 - 1e-6 for a correct model
    n = dev.size
    lo, hi = scipy.stats.chi2.ppf([0.5e-6, 1.0 - 0.5e-6], n - 1)
    assert lo < n * dev.var() / 3.0**2 < hi
    # and the mean: N(0, 9/n); |mean| within 5 standard errors (probability 1 - 6e-7)
    assert abs(dev.mean()) < 5.0 * 3.0 / np.sqrt(n)


def test_unknown_model_is_a_one_line_scenario_error(tmp_path):
    src = scenario_mod.scenario_path("hover50").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(src + '\n[sensors]\nmodel = "lidar"\n')
    with pytest.raises(ScenarioError, match=r"bad\.toml: sensors\.model: 'lidar' not one of") as exc:
        scenario_mod.load(bad)
    assert "\n" not in str(exc.value)
    bad.write_text(src + '\n[sensors]\nposition_sigma_m = -1.0\n')
    with pytest.raises(ScenarioError, match=r"sensors\.position_sigma_m: -1\.0 outside"):
        scenario_mod.load(bad)

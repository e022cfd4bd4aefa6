"""Instruments against independent references: the altimeter's slant range over a flat patch is
h / cos(theta); the velocimeter's beams read v . b (v from the pci state, not the planet-fixed qvel
the model reads) to 1e-9; the IMU reads the contact force over the mass on the pads, ~0 in free
fall and T/m along the thrust axis in a burn; the lidar image of a sloped patch is the analytic
plane's ray intersections; the error model's mean, variance and Allan deviation are its
parameters; a seed fixes every reading, and readings leave the physics alone; schedules and
latencies hold; a plugin of today's API runs unchanged."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjlander.plant import instruments
from mjlander import scenario as scenario_mod
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander_controllers import frames
from mjlander.scenario import (Altimeter, Imu, Lidar, Sensors, StarTracker, Terrain,
                               Velocimeter)
from mjlander.sim.simulation import Simulation
from mjlander.plant.terrain import surface_point
from mjlander_controllers.api import ActuatorCommand, SensorPacket


def _patch_physics(slope_deg: float, **sensors) -> Physics:
    base = scenario_mod.load("droptest")
    sc = base.with_overrides(terrain=Terrain(kind="slope", slope_deg=slope_deg, size_m=200.0),
                             sensors=Sensors(**sensors))
    return Physics(PlantConfig.of(sc))


def _place(ph: Physics, height_m: float, tilt_rad: float, azimuth_rad: float = 0.3,
           v_ground_mps=(0.0, 0.0, 0.0), omega_body_radps=(0.0, 0.0, 0.0)):
    """The CoM height_m over the site along its normal, body x tilted from the up by tilt_rad,
    moving at v_ground_mps relative to the ground (t = 0: pci and planet-fixed axes agree)."""
    site = surface_point(ph.planet, 0.0, 0.0, 0.0)
    east, north, up = ph.site_enu_basis()
    normal = ph.ground.normal_pcpf if ph.ground.normal_pcpf is not None else up
    x_body = math.cos(tilt_rad) * normal + math.sin(tilt_rad) * (
        math.cos(azimuth_rad) * east + math.sin(azimuth_rad) * north)
    y_body = np.cross(normal, x_body) if tilt_rad else east
    y_body /= np.linalg.norm(y_body)
    rot = np.column_stack([x_body, y_body, np.cross(x_body, y_body)])
    q = Rotation.from_matrix(rot).as_quat(scalar_first=True)
    r = site + height_m * normal
    v = np.asarray(v_ground_mps, float) + np.cross([0.0, 0.0, ph.rotation_radps], r)
    ph.set_state(r, v, q, omega_body_radps)
    return site, normal


@pytest.mark.parametrize("tilt_deg", [0.0, 10.0, 35.0])
def test_altimeter_slant_range_over_a_flat_patch_is_h_over_cos_tilt(tilt_deg):
    ph = _patch_physics(0.0, altimeter=Altimeter(enabled=True))
    h = 37.5
    _place(ph, h, math.radians(tilt_deg))
    inst = instruments.Altimeter(ph.config.instruments["altimeter"], np.random.default_rng(0))
    reading = inst.tick(ph, 0.0)
    np.testing.assert_allclose(reading.range_m, h / math.cos(math.radians(tilt_deg)), rtol=1e-9)


def test_altimeter_gives_no_return_beyond_its_range_and_drops_out_at_its_rate():
    ph = _patch_physics(0.0)
    _place(ph, 80.0, 0.0)
    short = instruments.Altimeter(Altimeter(enabled=True, max_range_m=50.0), np.random.default_rng(0))
    assert math.isnan(short.tick(ph, 0.0).range_m)
    lossy = instruments.Altimeter(Altimeter(enabled=True, dropout_probability=0.3),
                                  np.random.default_rng(1))
    lost = [math.isnan(lossy.sample(ph, 0.0, 0.05).range_m) for _ in range(4000)]
    # binomial: sd sqrt(0.3 0.7 / 4000) = 0.0072; 0.03 is 4 of it
    assert abs(np.mean(lost) - 0.3) < 0.03


def test_velocimeter_beams_read_v_dot_b_with_noise_off():
    base = scenario_mod.load("hover50")
    spec = Velocimeter(enabled=True, position_body_m=(-1.2, 0.4, 0.3), beam_count=3, cant_rad=0.4)
    ph = Physics(PlantConfig.of(base.with_overrides(sensors=Sensors(velocimeter=spec))))
    _place(ph, 40.0, math.radians(12.0), v_ground_mps=(3.0, -2.0, 1.5),
           omega_body_radps=(0.05, -0.03, 0.02))
    reading = instruments.Velocimeter(spec, np.random.default_rng(0)).tick(ph, 0.0)
    st = ph.state()
    att = Rotation.from_quat(st.q_pci_wxyz, scalar_first=True)
    spin = np.array([0.0, 0.0, ph.rotation_radps])
    rho = np.array(spec.position_body_m)
    point = st.r_pci_m + att.apply(rho)
    v_ground = st.v_pci_mps + att.apply(np.cross(st.omega_body_radps, rho)) - np.cross(spin, point)
    expected = att.apply(reading.beams_body) @ v_ground
    assert ph.rotation_radps > 0.0 and np.all(np.isfinite(reading.range_m))
    np.testing.assert_allclose(reading.velocity_mps, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(reading.beams_body, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(reading.beams_body @ [-1.0, 0.0, 0.0], math.cos(0.4), rtol=1e-12)


def test_lidar_image_of_a_sloped_patch_is_the_planes_ray_intersections():
    spec = Lidar(enabled=True, rows=16, cols=12, fov_rad=0.6, position_body_m=(0.2, -0.3, 0.5),
                 max_range_m=500.0)
    ph = _patch_physics(10.0, lidar=spec)
    site, normal = _place(ph, 20.0, math.radians(15.0))
    reading = instruments.Lidar(spec, np.random.default_rng(0)).tick(ph, 0.0)
    # the patch's top face: the plane through the site with the slope's normal
    st = ph.state()
    att = Rotation.from_quat(st.q_pci_wxyz, scalar_first=True)
    origin = st.r_pci_m + att.apply(spec.position_body_m)
    dirs = att.apply(reading.directions_body.reshape(-1, 3))
    expected = ((site - origin) @ normal) / (dirs @ normal)
    assert np.all(np.isfinite(reading.range_m)) and reading.range_m.shape == (16, 12)
    np.testing.assert_allclose(reading.range_m.ravel(), expected, rtol=1e-9)


def test_a_reading_is_flight_software_s_own_writing_it_changes_no_later_reading():
    """Each instrument's reading holds arrays of its own: flight software that writes into one
    (the lidar's ray directions, the mount point) leaves the next reading as it would have been."""
    spec = Lidar(enabled=True, rows=4, cols=3, fov_rad=0.6, max_range_m=500.0)
    ph = _patch_physics(10.0, lidar=spec)
    _place(ph, 20.0, math.radians(15.0))
    lidar = instruments.Lidar(spec, np.random.default_rng(0))
    first = lidar.tick(ph, 0.0)
    directions, mount = first.directions_body.copy(), first.position_body_m.copy()
    first.directions_body[:] = 0.0
    first.position_body_m[:] = 9.0
    second = lidar.tick(ph, 0.05)
    np.testing.assert_array_equal(second.directions_body, directions)
    np.testing.assert_array_equal(second.position_body_m, mount)
    np.testing.assert_array_equal(second.range_m, first.range_m)  # noise 0: the same image


def test_imu_at_rest_on_the_pads_reads_the_contact_force_over_the_mass():
    base = scenario_mod.load("droptest")
    ph = Physics(PlantConfig.of(base.with_overrides(sensors=Sensors(imu=Imu(enabled=True)))))
    _place(ph, 0.96, 0.0)  # pads 1 cm over the flat ground (droptest: CoM 2.95 m at 2 m)
    imu = instruments.Imu(ph.config.instruments["imu"], np.random.default_rng(0))
    with ph.callbacks():
        ph.step(2000)  # 2 s: the drop and the gear's bounce die out
        mujoco.mj_forward(ph.model, ph.data)
        imu.tick(ph, float(ph.data.time))
        ph.step(50)
        mujoco.mj_forward(ph.model, ph.data)
        reading = imu.tick(ph, float(ph.data.time))
    force = np.zeros(3)
    for i in range(ph.data.ncon):  # every contact on the lander, friction included
        c = ph.data.contact[i]
        f6 = np.zeros(6)
        mujoco.mj_contactForce(ph.model, ph.data, i, f6)
        world = c.frame.reshape(3, 3).T @ f6[:3]  # on geom2
        force += world if ph.model.geom_bodyid[c.geom2] in ph.index.lander_bodies else -world
    st = ph.state()
    f_expected = Rotation.from_quat(st.q_pci_wxyz, scalar_first=True).inv().apply(
        ph.pcpf_to_pci() @ force / st.mass_kg)
    f = reading.specific_force_body_mps2
    assert reading.interval_s == pytest.approx(0.05) and f[0] > 1.6  # +g up, body x up
    np.testing.assert_allclose(f, f_expected, rtol=0, atol=2e-3 * np.linalg.norm(f_expected))
    np.testing.assert_allclose(np.linalg.norm(f), 1.62, rtol=0.01)  # lunar g at the surface


class _Throttle:
    def __init__(self, throttle):
        self.throttle, self.packets = throttle, []

    def reset(self, vehicle, control_period_s, seed):
        self.vehicle = vehicle

    def step(self, t_s, sensors):
        self.packets.append(sensors)
        return ActuatorCommand(main_throttle=self.throttle)


@pytest.mark.parametrize("throttle", [0.0, 0.6])
def test_imu_reads_zero_in_free_fall_and_thrust_over_mass_in_a_burn(throttle):
    base = scenario_mod.load("hover50")
    sc = base.with_overrides(
        sensors=Sensors(imu=Imu(enabled=True, position_body_m=(0.0, 0.0, 0.0))),
        sim=dataclasses.replace(base.sim, duration_s=1.0))
    ctl = _Throttle(throttle)
    Simulation(sc, seed=0, controller=ctl).run()
    thrust = throttle * sc.vehicle.main_engine.thrust_N
    for p, prev in zip(ctl.packets[5:], ctl.packets[4:]):  # after 0.2 s: 20 engine time constants
        f = p.imu.specific_force_body_mps2
        mass = 0.5 * (p.mass_kg + prev.mass_kg)  # the mean over the interval, to first order
        expected = np.array([thrust / mass, 0.0, 0.0])
        np.testing.assert_allclose(f, expected, rtol=0, atol=1e-6 + 1e-5 * np.linalg.norm(expected))


def _allan(y: np.ndarray, m: int) -> float:
    """Non-overlapping Allan deviation of samples y at an averaging of m samples."""
    means = y[: len(y) // m * m].reshape(-1, m).mean(axis=1)
    return math.sqrt(0.5 * np.mean(np.diff(means) ** 2))


@pytest.mark.slow
def test_error_model_mean_variance_and_allan_deviation_match_the_parameters():
    n, dt = 40000, 0.05
    white = instruments._Errors(np.random.default_rng(3), 1, 0.02, 0.0, 0.0, 0.0)
    y = np.array([white.apply(np.zeros(1), dt)[0] for _ in range(n)])
    assert abs(y.mean()) < 4.0 * 0.02 / math.sqrt(n)
    np.testing.assert_allclose(y.std(ddof=1), 0.02, rtol=0.02)  # 1/sqrt(2n) = 0.35 %
    for m in (1, 10, 100):  # white noise: sigma / sqrt(m)
        np.testing.assert_allclose(_allan(y, m), 0.02 / math.sqrt(m), rtol=0.15)
    walk = instruments._Errors(np.random.default_rng(4), 1, 0.0, 0.0, 1e-3, 0.0)
    y = np.array([walk.apply(np.zeros(1), dt)[0] for _ in range(n)])
    for m in (100, 400):  # rate random walk: K sqrt(tau / 3)
        np.testing.assert_allclose(_allan(y, m), 1e-3 * math.sqrt(m * dt / 3.0), rtol=0.25)
    biased = [instruments._Errors(np.random.default_rng(s), 3, 0.0, 0.5, 0.0, 0.01) for s in range(400)]
    bias = np.array([e.bias for e in biased]).ravel()
    scale = np.array([e.gain for e in biased]).ravel() - 1.0
    np.testing.assert_allclose([bias.std(), scale.std()], [0.5, 0.01], rtol=0.1)
    sat = instruments._Errors(np.random.default_rng(0), 3, 0.0, 0.0, 0.0, 0.0, saturation=2.0)
    np.testing.assert_array_equal(sat.apply(np.array([5.0, -9.0, 1.0]), dt), [2.0, -2.0, 1.0])


@pytest.mark.slow
def test_star_tracker_noise_is_across_and_about_its_boresight_and_stops_above_its_rate():
    base = scenario_mod.load("hover50")
    spec = StarTracker(enabled=True, boresight_body=(0.0, 1.0, 0.0), cross_boresight_noise_rad=1e-4,
                       about_boresight_noise_rad=1e-3, max_rate_radps=0.05)
    ph = Physics(PlantConfig.of(base.with_overrides(sensors=Sensors(star_tracker=spec))))
    st = ph.state()
    inst = instruments.StarTracker(spec, np.random.default_rng(5))
    axes = frames.sensor_axes(spec.boresight_body)
    truth = Rotation.from_quat(st.q_pci_wxyz, scalar_first=True)
    errs = np.array([(truth.inv() * Rotation.from_quat(inst.sample(ph, 0.0, 0.05).q_pci_wxyz,
                                                       scalar_first=True)).as_rotvec() @ axes
                     for _ in range(3000)])  # the error in the tracker's frame
    np.testing.assert_allclose(errs.std(axis=0), [1e-4, 1e-4, 1e-3], rtol=0.06)
    np.testing.assert_allclose(axes[:, 2], [0.0, 1.0, 0.0], atol=1e-15)
    ph.set_state(st.r_pci_m, st.v_pci_mps, st.q_pci_wxyz, [0.0, 0.06, 0.0])
    assert inst.sample(ph, 0.0, 0.05) is None


def _all_on(period_s=0.0, latency_s=0.0):
    kw = dict(enabled=True, period_s=period_s, latency_s=latency_s)
    return Sensors(imu=Imu(**kw, accel_noise_mps2=1e-3, gyro_noise_radps=1e-5),
                   star_tracker=StarTracker(**kw, cross_boresight_noise_rad=1e-5),
                   altimeter=Altimeter(**kw, noise_m=0.1),
                   velocimeter=Velocimeter(**kw, velocity_noise_mps=0.01),
                   lidar=Lidar(**kw, rows=8, cols=8, noise_m=0.05))


class _Recorder:
    def __init__(self):
        self.packets = []

    def reset(self, vehicle, control_period_s, seed):
        self.vehicle = vehicle

    def step(self, t_s, sensors):
        self.packets.append(sensors)
        return ActuatorCommand()


def _run(sensors, seed, duration_s=0.5):
    base = scenario_mod.load("hover50")
    sc = base.with_overrides(sensors=sensors, sim=dataclasses.replace(base.sim, duration_s=duration_s))
    rec = _Recorder()
    ph = Simulation(sc, seed=seed, controller=rec).run().physics
    return rec, ph


def _readings(packets):
    return [np.concatenate([np.ravel(getattr(getattr(p, f), name)) for f, name in (
        ("imu", "specific_force_body_mps2"), ("imu", "omega_body_radps"),
        ("star_tracker", "q_pci_wxyz"), ("altimeter", "range_m"), ("velocimeter", "velocity_mps"),
        ("lidar", "range_m"))]) for p in packets[1:]]


def test_a_seed_fixes_every_reading_and_readings_leave_the_physics_alone():
    a, ph_a = _run(_all_on(), 5)
    b, _ = _run(_all_on(), 5)
    c, _ = _run(_all_on(), 6)
    ideal, ph_i = _run(Sensors(), 5)
    np.testing.assert_array_equal(_readings(a.packets), _readings(b.packets))
    assert not np.allclose(_readings(a.packets), _readings(c.packets), equal_nan=True)
    np.testing.assert_array_equal(ph_a.data.qpos, ph_i.data.qpos)
    # the truth fields are the ideal model's, and the vehicle's datasheet reaches flight software
    np.testing.assert_array_equal([p.r_pci_m for p in a.packets], [p.r_pci_m for p in ideal.packets])
    assert set(a.vehicle.instruments) == {"imu", "star_tracker", "altimeter", "velocimeter", "lidar"}
    assert a.vehicle.instruments["lidar"]["rows"] == 8 and ideal.vehicle.instruments == {}
    assert all(p.imu is None and p.lidar is None for p in ideal.packets)


def test_each_instrument_keeps_its_period_and_latency():
    rec, _ = _run(_all_on(period_s=0.1, latency_s=0.05), 0, duration_s=0.6)
    for p in rec.packets:
        k = round(p.t_s / 0.05)
        for name in ("imu", "star_tracker", "altimeter", "velocimeter", "lidar"):
            r = getattr(p, name)
            if k % 2 == 1:  # sampled at 0, 0.1, ...; delivered 0.05 s later
                assert r is not None and r.t_s == pytest.approx(p.t_s - 0.05, abs=1e-9), (name, p.t_s)
            else:
                assert r is None, (name, p.t_s)


def test_a_plugin_of_todays_api_runs_unchanged():
    p = SensorPacket(0.0, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), 1.0, ())
    assert p.imu is None and p.navigation_fix is None
    rec, _ = _run(_all_on(), 1, duration_s=0.2)  # a controller that ignores the new fields
    assert len(rec.packets) >= 4


def test_suite_withholds_the_state_and_hands_over_a_fix():
    sensors = dataclasses.replace(_all_on(), model="suite", handover_position_sigma_m=10.0,
                                  handover_velocity_sigma_mps=0.1)
    rec, _ = _run(sensors, 2, duration_s=0.2)
    first, later = rec.packets[0], rec.packets[1:]
    assert np.isnan(first.r_pci_m).all() and np.isnan(first.q_pci_wxyz).all()
    assert first.navigation_fix is not None and first.navigation_fix.position_sigma_m == 10.0
    assert all(p.navigation_fix is None for p in later) and np.isfinite(first.mass_kg)
    truth, _ = _run(Sensors(), 2, duration_s=0.2)
    err = first.navigation_fix.r_pci_m - truth.packets[0].r_pci_m
    assert 0.0 < np.abs(err).max() < 60.0

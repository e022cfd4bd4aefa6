"""The reference navigation filter (`mjlander_controllers.navigation`, the EKF of ``navigated``) on
the raw sensor suite: its innovations are consistent, each fix's mean NIS within the chi-square
bounds of its dimension (`benchmarks/ekf_consistency.py` runs the same case over 50 whole flights
and tables NEES too; reports/sensors.md)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from scipy.stats import chi2

from mjlander.paths import project_root


def _benchmark():
    path = project_root() / "benchmarks" / "ekf_consistency.py"
    spec = importlib.util.spec_from_file_location("ekf_consistency", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_filter_s_innovations_are_consistent_on_the_raw_suite():
    bench = _benchmark()
    runs = [bench.one_run((seed, None, 10.0)) for seed in range(3)]
    assert [r[3] for r in runs] == ["timeout"] * 3  # 10 s of the descent, no error
    for name in ("star_tracker", "altimeter"):  # fixed dimensions (the velocimeter's varies)
        values = np.concatenate([[nis for _, nis in r[2][name]] for r in runs])
        dim = bench.NIS_DIMS[name]
        lo, hi = chi2.ppf([0.0005, 0.9995], dim * len(values)) / len(values)
        assert len(values) >= 500 and lo <= values.mean() <= hi, (name, len(values), values.mean())
    for r in runs:  # every tick's NEES is a finite number: the filter ran from the first tick
        assert len(r[1]) >= 190 and np.all(np.isfinite(r[1]))


def _random_points(rng, n, radius_m):
    u = rng.normal(size=(n, 3))
    return radius_m * u / np.linalg.norm(u, axis=1, keepdims=True)


def test_position_plus_keeps_the_radius_under_a_horizontal_error_and_inverts():
    from mjlander_controllers.navigation import position_minus, position_plus

    rng = np.random.default_rng(1)
    R = 1.738e6
    for r in _random_points(rng, 20, R + 50.0):
        u = r / np.linalg.norm(r)
        e = rng.normal(size=3) * 400.0
        e_h = e - (e @ u) * u
        # a horizontal error moves along the sphere: the radius is that of r exactly, while
        # the Cartesian r + e_h is higher by the chord's sag |e_h|^2 / (2 |r|) (to 1e-6 m)
        assert abs(np.linalg.norm(position_plus(r, e_h)) - np.linalg.norm(r)) < 1e-6
        sag = np.linalg.norm(r + e_h) - np.linalg.norm(r)
        assert abs(sag - (e_h @ e_h) / (2.0 * np.linalg.norm(r))) < 1e-6
        # the arc's length is |e_h|: the angle between r and r (+) e_h, times |r|
        p = position_plus(r, e)
        angle = np.arccos(np.clip(p @ r / np.linalg.norm(p) / np.linalg.norm(r), -1.0, 1.0))
        assert abs(angle * np.linalg.norm(r) - np.linalg.norm(e_h)) < 1e-5
        assert abs(np.linalg.norm(p) - np.linalg.norm(r) - e @ u) < 1e-6
        np.testing.assert_allclose(position_minus(p, r), e, atol=1e-6)
        small = 1e-3 * e  # to first order r + e
        np.testing.assert_allclose(position_plus(r, small), r + small, atol=1e-6)


def test_a_consider_update_moves_no_horizontal_position_and_keeps_p_symmetric_positive():
    from mjlander_controllers.navigation import N, ErrorStateEkf

    rng = np.random.default_rng(2)
    f = ErrorStateEkf.__new__(ErrorStateEkf)  # the update alone: no vehicle needed
    f.consider_horizontal, f.last_nis, f.last_innovation = True, {}, {}
    f.r = np.array([1.738e6 + 50.0, 0.0, 0.0])
    f.v, f.q, f.bg, f.ba = np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)
    A = rng.normal(size=(N, N))
    f.P = A @ A.T + np.eye(N)
    H = rng.normal(size=(2, N))
    r0 = f.r.copy()
    f._update("test", np.array([0.3, -0.2]), H, np.eye(2) * 0.01, gate=1e9)
    d = f.r - r0
    assert abs(d[1]) < 1e-12 and abs(d[2]) < 1e-12 and abs(d[0]) > 0.0  # only the radius moves
    assert np.allclose(f.P, f.P.T) and np.all(np.linalg.eigvalsh(f.P) > 0.0)


@pytest.mark.parametrize("name, degree", [("mars_constants", 2), ("LP165P", 2)])
def test_the_filter_s_j2_field_is_the_plant_s_degree_2_zonal_field(name, degree):
    """The filter's point mass plus J_2 (its own closed form) against the plant's spherical-
    harmonic field truncated at degree 2, order 0 (the Cunningham recursion), at random points
    from the surface to 100 km up: the same field, to rounding."""
    from mjlander.plant.gravity import load_gravity
    from mjlander.plant.planets import PLANETS
    from mjlander_controllers.api import PlanetInfo
    from mjlander_controllers.navigation import ErrorStateEkf

    planet = PLANETS["mars" if name == "mars_constants" else "moon"]
    field = load_gravity(name, degree, 0, planet)
    f = ErrorStateEkf.__new__(ErrorStateEkf)
    f.planet = PlanetInfo(planet.name, field.mu, planet.radius_m, 0.0,
                          j2=float(field.j_unnormalized()[2]), j2_radius_m=field.r_ref)
    f.pole = np.array(f.planet.pole_pci)
    rng = np.random.default_rng(3)
    points = _random_points(rng, 50, 1.0) * (planet.radius_m + rng.uniform(0.0, 1e5, (50, 1)))
    points[0] = [0.0, 0.0, planet.radius_m]  # the pole, where the spherical form is singular
    plant = field.acceleration(points)
    mine = np.array([f.gravity(r) for r in points])
    np.testing.assert_allclose(mine, plant, rtol=0.0, atol=1e-12 * np.abs(plant).max())
    # and J_2 is a visible part of it: 1e-4 to 1e-3 of the point mass
    point_mass = -field.mu * points / np.linalg.norm(points, axis=1, keepdims=True) ** 3
    assert np.abs(plant - point_mass).max() > 1e-4 * np.abs(point_mass).max()


def test_the_plant_hands_flight_software_the_field_s_j2():
    """PlanetInfo.j2 is -Cbar_20 sqrt(5) of the scenario's field file: canuto2013's the J2_mars
    line of assets/gravity/mars_constants.txt, pontani2023's LP165P's (the degree-2 row of
    assets/gravity/lunar_zonals.csv); the pole is pci z."""
    import csv

    from mjlander import scenario
    from mjlander.sim import Simulation

    text = (project_root() / "assets" / "gravity" / "mars_constants.txt").read_text()
    j2_mars = float(next(l for l in text.splitlines() if l.startswith("J2_mars")).split("=")[1].split()[0])
    with open(project_root() / "assets" / "gravity" / "lunar_zonals.csv") as fh:
        rows = [r for r in csv.reader(l for l in fh if not l.startswith("#"))]
    j2_moon = next(float(r[-1]) for r in rows if r and r[0].strip() == "2")
    for name, j2, radius in (("canuto2013_suite", j2_mars, 3396000.0),
                             ("pontani2023_suite", j2_moon, 1738000.0)):
        with Simulation(scenario.load(name), seed=0) as sim:
            sim.reset()
        planet = sim.vehicle.planet
        assert planet.j2 == pytest.approx(j2, rel=1e-12) and planet.j2_radius_m == radius
        assert planet.pole_pci == (0.0, 0.0, 1.0)


def test_each_fix_s_jacobian_is_the_derivative_of_its_predicted_reading():
    """The altimeter's and the velocimeter's H, error parameters included ((1 + s) rho + b and
    (1 + s_k) b_k . v + b_k), against central differences of the reading each predicts (the
    innovation's change) when the filter's state is moved along each error-state component."""
    import dataclasses

    from mjlander import scenario
    from mjlander.plant.instruments import velocimeter_beams
    from mjlander.sim import Simulation
    from mjlander_controllers.api import AltimeterReading, VelocimeterReading
    from mjlander_controllers.frames import quat_mul
    from mjlander_controllers.navigation import N, ErrorStateEkf, _exp_quat, position_plus

    sc = scenario.load("canuto2013_suite")
    with Simulation(sc, seed=0) as sim:
        packet = sim.reset()
    inst = {k: dict(v) for k, v in sim.vehicle.instruments.items()}
    inst["altimeter"]["bias_m"], inst["velocimeter"]["velocity_bias_mps"] = 0.5, 0.02
    f = ErrorStateEkf(dataclasses.replace(sim.vehicle, instruments=inst), consider_horizontal=False)
    assert f.start(packet)
    assert list(f.slots) == ["accel_scale", "altimeter_scale", "altimeter_bias",
                             "velocimeter_scale", "velocimeter_bias"] and len(f.P) == N + 13
    rng = np.random.default_rng(4)
    f.p = rng.normal(size=len(f.p)) * 1e-2
    f.omega_hat = np.array([0.01, -0.02, 0.03])
    seen = []
    f._update = lambda name, y, H, R, gate=25.0: seen.append((y.copy(), H.copy()))
    beams = velocimeter_beams(sc.sensors.velocimeter)
    readings = [(f.update_altimeter, AltimeterReading(0.0, 4600.0, np.zeros(3), np.array([-1.0, 0, 0]))),
                (f.update_velocimeter, VelocimeterReading(0.0, np.array([90.0, np.nan, 95.0, 99.0]),
                                                          np.full(4, 4600.0), np.zeros(3), beams))]
    steps = [0.1] * 3 + [1e-2] * 3 + [1e-5] * 3 + [0.0] * 6 + [1e-6] * len(f.p)
    base = (f.r.copy(), f.v.copy(), f.q.copy(), f.p.copy())
    for update, reading in readings:
        seen.clear()
        update(reading)
        H = seen[0][1]
        numeric = np.zeros_like(H)
        for k, step in enumerate(steps):
            if step == 0.0:
                continue
            ys = []
            for sign in (1.0, -1.0):
                dx = np.zeros(len(f.P))
                dx[k] = sign * step
                f.r, f.v = position_plus(base[0], dx[0:3]), base[1] + dx[3:6]
                f.q, f.p = quat_mul(base[2], _exp_quat(dx[6:9])), base[3] + dx[N:]
                update(reading)
                ys.append(seen[-1][0])
            numeric[:, k] = -(ys[0] - ys[1]) / (2.0 * step)  # y = z - z_hat
        f.r, f.v, f.q, f.p = base
        np.testing.assert_allclose(H, numeric, rtol=1e-5, atol=1e-7 * np.abs(H).max())
        assert np.abs(H[:, N:]).max() > 1.0  # the parameters' columns are there


def test_a_grazing_altimeter_return_is_left_out_beyond_the_off_nadir_limit():
    """altimeter_max_off_nadir_rad: a return whose estimated boresight is 84 deg from the local
    vertical (the horizon is 87 deg at canuto2013_suite's start, 4.6 km up) updates the filter by
    default and is left out under an 80-deg limit; one at 75 deg updates it under both."""
    import math

    from mjlander import scenario
    from mjlander.sim import Simulation
    from mjlander_controllers.api import AltimeterReading
    from mjlander_controllers.frames import rotation_matrix
    from mjlander_controllers.navigation import ErrorStateEkf

    with Simulation(scenario.load("canuto2013_suite"), seed=0) as sim:
        packet = sim.reset()
    updated = {}
    for limit in (math.pi, math.radians(80.0)):
        f = ErrorStateEkf(sim.vehicle, altimeter_max_off_nadir_rad=limit)
        assert f.start(packet)
        f._update = lambda name, y, H, R, gate=25.0: updated.__setitem__((limit, off), name)
        down = rotation_matrix(f.q).T @ (-f.r / np.linalg.norm(f.r))  # nadir in body axes
        across = np.cross(down, [0.0, 0.0, 1.0])
        across /= np.linalg.norm(across)
        for off in (75.0, 84.0):
            a = math.radians(off)
            bore = math.cos(a) * down + math.sin(a) * across
            f.update_altimeter(AltimeterReading(0.0, 5000.0, np.zeros(3), bore))
    assert updated == {(math.pi, 75.0): "altimeter", (math.pi, 84.0): "altimeter",
                       (math.radians(80.0), 75.0): "altimeter"}

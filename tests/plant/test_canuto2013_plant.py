"""The plant features the Canuto (2013) scenario needs: the J2 field from the Mars constants against
its closed form, several throttled engines with their mass flow, the despin torque, commands."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from helpers import Constant
from mjlander_controllers.api import ActuatorCommand
from mjlander.plant import actuators
from mjlander import scenario
from mjlander.plant.gravity import load_gravity
from mjlander.plant.gravity_kernels import zonal_acceleration_pcpf
from mjlander.plant.planets import MARS
from mjlander.sim.simulation import Simulation

GM, R_REF, J2 = 4.28283758157561e13, 3396000.0, 1.956608880540579e-03  # mars_constants.txt


def _j2_closed_form(r: np.ndarray) -> np.ndarray:
    x, y, z = r
    rn = np.linalg.norm(r)
    f = 1.5 * J2 * (R_REF / rn) ** 2
    return -GM / rn ** 3 * np.array([x * (1 + f * (1 - 5 * z * z / rn ** 2)),
                                     y * (1 + f * (1 - 5 * z * z / rn ** 2)),
                                     z * (1 + f * (3 - 5 * z * z / rn ** 2))])


def test_mars_j2_field_matches_the_closed_form():
    g = load_gravity("mars_constants", 2, 0, MARS)
    assert (g.mu, g.r_ref) == (GM, R_REF)
    rng = np.random.default_rng(2)
    out = np.empty(3)
    for _ in range(50):
        r = rng.normal(size=3)
        r *= (R_REF + rng.uniform(0.0, 2e5)) / np.linalg.norm(r)
        expected = _j2_closed_form(r)
        np.testing.assert_allclose(g.acceleration(r), expected, rtol=1e-13)
        zonal_acceleration_pcpf(*r, g.mu, g.r_ref, g.j_unnormalized(), g.degree, out)  # the plant's
        np.testing.assert_allclose(out, expected, rtol=1e-13)
    surface = np.linalg.norm(g.acceleration([R_REF, 0.0, 0.0]))
    assert 3.70 < surface < 3.75  # Canuto Eq. (75): g ~ 3.7 m/s^2


def test_constants_file_without_the_asked_degree_is_an_error():
    with pytest.raises(ValueError, match="J5"):
        load_gravity("mars_constants", 5, 0, MARS)


def _free_space(duration_s: float) -> scenario.Scenario:
    """The Canuto vehicle with no gravity, rotation, air or noise, high above the ground."""
    sc = scenario.load("canuto2013")
    veh = sc.vehicle
    return sc.with_overrides(
        vehicle=dataclasses.replace(veh, main_engine=dataclasses.replace(veh.main_engine,
                                                                         noise_fraction=0.0)),
        environment=dataclasses.replace(sc.environment, gravity_model="none", rotation=False,
                                        atmosphere=scenario.Atmosphere()),
        initial_state=dataclasses.replace(sc.initial_state, tilt_deg=0.0,
                                          velocity_enu_mps=(0.0, 0.0, 0.0),
                                          omega_body_degps=(0.0, 0.0, 0.0)),
        sensors=dataclasses.replace(sc.sensors, model="ideal"),
        sim=dataclasses.replace(sc.sim, duration_s=duration_s))


def test_one_engine_thrust_lag_and_mass_flow():
    """engine_1 alone at full throttle: first-order build-up, flow = thrust / exhaust velocity."""
    t = 1.0
    sc = _free_space(t)
    result = Simulation(sc, controller=Constant(ActuatorCommand(engine_throttle=(1.0, 0, 0, 0)))).run()
    ph, eng = result.physics, sc.vehicle.main_engine
    tau, f = eng.time_constant_s, eng.thrust_N
    lag = 1.0 - math.exp(-t / tau)
    np.testing.assert_allclose(ph.engine_force_body_N(), f * lag * ph.index.engine_axes_body[0],
                               rtol=2e-3)
    used = f / eng.exhaust_velocity_mps * (t - tau * lag)
    assert ph.propellant_used_kg() == pytest.approx(used, rel=2e-3)


def test_despin_torque_spins_up_the_thrust_axis():
    t = 1.0
    sc = _free_space(t)
    result = Simulation(sc, controller=Constant(ActuatorCommand(despin=1.0))).run()
    tau, torque = sc.vehicle.despin.time_constant_s, sc.vehicle.despin.torque_Nm
    j_x = result.physics.composite_inertia_body_kgm2()[0]
    w = torque / j_x * (t - tau * (1.0 - math.exp(-t / tau)))
    omega = result.report["final_state"]["omega_body_radps"]
    assert omega[0] == pytest.approx(w, rel=2e-3)
    assert abs(omega[1]) + abs(omega[2]) < 1e-9 * w


@pytest.mark.parametrize("cmd,match", [
    (ActuatorCommand(engine_throttle=(1.0, 0.0)), "engine_throttle must be 4"),
    (ActuatorCommand(engine_throttle=(1.5, 0.0, 0.0, 0.0)), "engine_throttle"),
    (ActuatorCommand(main_throttle=0.5, engine_throttle=(0.5, 0.0, 0.0, 0.0)), "not both"),
    (ActuatorCommand(despin=2.0), "despin"),
])
def test_bad_engine_commands_are_rejected(cmd, match):
    ph = Simulation(_free_space(1.0)).physics
    with pytest.raises(actuators.CommandError, match=match):
        actuators.apply_command(ph, cmd, 0.1)


def test_despin_asked_of_a_vehicle_without_one_is_rejected():
    ph = Simulation(scenario.load("hover50")).physics
    with pytest.raises(actuators.CommandError, match="without a despin"):
        actuators.apply_command(ph, ActuatorCommand(despin=0.5), 0.05)

"""The plant's physics against independent references: scipy DOP853 of the inertial equations,
rigid-body invariants, Tsiolkovsky, the analytic first-order lag and blowdown, free fall.

Settings: "fixed Euler" = Euler at every 1-ms step (the fixed reference stepping); "high fidelity" =
RK4 at 1 ms, fixed; "multi-rate" = the scenarios' default stepping (coarse RK4 steps of the control
period with the gear locked, Euler 1 ms near the ground: tests/sim/test_stepping.py has its own checks).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from helpers import Constant
from mjlander_controllers.api import ActuatorCommand
from mjlander import scenario as scenario_mod
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.plant.planets import MOON
from mjlander.sim.run_report import deterministic
from mjlander.sim.simulation import Simulation

DEFAULT = ("Euler", 0.001, "fixed")
HIGH_FIDELITY = ("RK4", 0.001, "fixed")
MULTIRATE = ("Euler", 0.001, "multirate")


def _scenario(name: str, integrator=DEFAULT, **tables) -> scenario_mod.Scenario:
    """A stock scenario flown by the 'none' controller (the plant alone), with some tables' fields
    replaced: _scenario("x", sim={"duration_s": 5})."""
    sc = scenario_mod.load(name)
    sc = sc.with_overrides(controller=scenario_mod.ControllerSpec("none"))
    changes = {}
    stepping = integrator[2] if len(integrator) > 2 else "fixed"
    for table, fields in dict(tables, sim={"integrator": integrator[0], "timestep_s": integrator[1],
                                           "stepping": stepping, **tables.get("sim", {})}).items():
        current = getattr(sc, table)
        nested = {k: dataclasses.replace(getattr(current, k), **v) for k, v in fields.items()
                  if isinstance(v, dict)}
        flat = {k: v for k, v in fields.items() if not isinstance(v, dict)}
        changes[table] = dataclasses.replace(current, **flat, **nested)
    return sc.with_overrides(**changes)


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ---- initial state -------------------------------------------------------------------------------

def test_pontani2023_initial_state_is_periselene_with_eq59_attitude():
    sc = scenario_mod.load("pontani2023")
    ph = Physics(PlantConfig.of(sc))
    init = sc.initial_state.build(ph.planet, ph.gravity.mu, ph.rotation_radps)
    r_p, r_a = MOON.radius_m + 15e3, MOON.radius_m + 100e3
    np.testing.assert_allclose(init.r_pci_m, [r_p, 0.0, 0.0], rtol=0, atol=1e-9)
    v_p = np.sqrt(ph.gravity.mu * 2.0 * r_a / (r_p * (r_p + r_a)))  # vis-viva at periapsis
    np.testing.assert_allclose(init.v_pci_mps, [0.0, v_p, 0.0], rtol=1e-15, atol=1e-9)
    # Eq. (59) with Psi = -90 deg: B^T = R3(Psi) N^T, so iota = -c2 (thrust against the velocity),
    # j = c1, k = c3
    dcm = Rotation.from_quat(init.q_pci_wxyz, scalar_first=True).as_matrix()
    np.testing.assert_allclose(dcm, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)


# ---- coast vs DOP853 -------------------------------------------------------------------------------

def _inertial_reference(report: dict, gravity, spin: float) -> np.ndarray:
    """DOP853 (rtol 1e-12) of r'' = g(r, t) in pci: g from the field in the rotating planet frame."""
    def rhs(t, y):
        rot = _rz(spin * t)
        return np.r_[y[3:], rot @ gravity.acceleration(rot.T @ y[:3])]

    y0 = np.r_[report["initial_state"]["r_pci_m"], report["initial_state"]["v_pci_mps"]]
    t_end = report["final_state"]["t_s"]
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-8)
    return sol.y[:, -1]


@pytest.mark.slow
@pytest.mark.parametrize("setting, limit_m", [(DEFAULT, 1.0), (HIGH_FIDELITY, 1e-3)],
                         ids=["default-1m", "high-fidelity-1mm"])
def test_377s_lunar_coast_matches_dop853(setting, limit_m):
    sc = _scenario("pontani2023", setting, sim={"duration_s": 377.0, "control_period_s": 0.2})
    result = Simulation(sc).run()
    rep = result.report
    assert rep["outcome"] == "timeout" and rep["touchdown"] is None
    assert rep["final_state"]["t_s"] == pytest.approx(377.0, abs=1e-6)
    ref = _inertial_reference(rep, result.physics.gravity, result.physics.rotation_radps)
    err = np.linalg.norm(np.array(rep["final_state"]["r_pci_m"]) - ref[:3])
    print(f"coast {setting}: position error {err:.3e} m")
    assert err < limit_m


POLAR_TO_SOUTH_POLE = {"inclination_deg": 90.0, "raan_deg": 30.0, "argument_of_periapsis_deg": -90.0}


@pytest.mark.slow
@pytest.mark.parametrize("setting", [DEFAULT, MULTIRATE], ids=["fixed-euler", "multirate"])
def test_377s_polar_coast_matches_dop853(setting):
    """The polar orbit from periapsis over the south pole: the zonal field is not symmetric about
    this orbit's plane as it is about the equatorial one, so this is a coast of its own."""
    sc = _scenario("pontani2023", setting, initial_state=POLAR_TO_SOUTH_POLE,
                   sim={"duration_s": 377.0, "control_period_s": 0.2})
    result = Simulation(sc).run()
    rep = result.report
    np.testing.assert_allclose(rep["initial_state"]["r_pci_m"], [0.0, 0.0, -(MOON.radius_m + 15e3)],
                               atol=1e-9)
    ref = _inertial_reference(rep, result.physics.gravity, result.physics.rotation_radps)
    err = np.linalg.norm(np.array(rep["final_state"]["r_pci_m"]) - ref[:3])
    print(f"polar coast {setting}: position error {err:.3e} m")
    assert err < 1.0


def _rx(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_inclined_periapsis_is_the_equatorial_state_turned_by_hand():
    """r, v and the body axes of an inclined orbit's periapsis state, with every Sec. 6 error set,
    equal R3(raan) R1(i) R3(w) times the equatorial state's (the matrices written out here); the
    periapsis lies over the latitude and longitude the docstring gives."""
    errors = {"radius_offset_m": -1500.0, "declination_deg": 0.2,
              "velocity_offset_perifocal_mps": (10.0, -20.0, 30.0),
              "euler_psi_theta_phi_deg": (-80.0, 20.0, 35.0), "omega_body_degps": (1.0, -2.0, 3.0)}
    flat = dataclasses.replace(scenario_mod.load("pontani2023").initial_state, **errors)
    raan, inc, argp = 47.0, 63.0, 111.0
    tilted = dataclasses.replace(flat, raan_deg=raan, inclination_deg=inc,
                                 argument_of_periapsis_deg=argp)
    a = flat.build(MOON, MOON.mu_m3ps2, MOON.rotation_radps)
    b = tilted.build(MOON, MOON.mu_m3ps2, MOON.rotation_radps)
    turn = _rz(np.radians(raan)) @ _rx(np.radians(inc)) @ _rz(np.radians(argp))
    np.testing.assert_allclose(b.r_pci_m, turn @ a.r_pci_m, rtol=0, atol=1e-8)
    np.testing.assert_allclose(b.v_pci_mps, turn @ a.v_pci_mps, rtol=0, atol=1e-11)
    dcm = lambda q: Rotation.from_quat(q, scalar_first=True).as_matrix()  # noqa: E731
    np.testing.assert_allclose(dcm(b.q_pci_wxyz), turn @ dcm(a.q_pci_wxyz), atol=1e-14)
    assert np.array_equal(b.omega_body_radps, a.omega_body_radps)  # body axes: unchanged
    nominal = dataclasses.replace(tilted, radius_offset_m=0.0, declination_deg=0.0)
    r = nominal.build(MOON, MOON.mu_m3ps2, MOON.rotation_radps).r_pci_m
    i, w = np.radians(inc), np.radians(argp)
    assert np.degrees(np.arcsin(r[2] / np.linalg.norm(r))) == pytest.approx(
        np.degrees(np.arcsin(np.sin(i) * np.sin(w))), abs=1e-12)
    assert np.degrees(np.arctan2(r[1], r[0])) == pytest.approx(
        raan + np.degrees(np.arctan2(np.cos(i) * np.sin(w), np.cos(w))), abs=1e-12)


def test_equatorial_periapsis_is_unchanged_bit_for_bit():
    """All three angles 0: the state pontani2023 always had (the golden files hold its runs)."""
    spec = dataclasses.replace(scenario_mod.load("pontani2023").initial_state,
                               euler_psi_theta_phi_deg=(-80.0, 20.0, 35.0), declination_deg=0.2)
    got = spec.build(MOON, MOON.mu_m3ps2, MOON.rotation_radps)
    r_p = MOON.radius_m + 15e3
    v_p = np.sqrt(MOON.mu_m3ps2 * (2.0 / r_p - 2.0 / (2.0 * MOON.radius_m + 115e3)))
    d = np.radians(0.2)
    assert np.array_equal(got.r_pci_m, r_p * np.array([np.cos(d), 0.0, np.sin(d)]))
    assert np.array_equal(got.v_pci_mps, np.array([0.0, v_p, 0.0]))
    assert np.array_equal(got.q_pci_wxyz, Rotation.from_euler(
        "ZYX", np.radians([-80.0, 20.0, 35.0])).as_quat(scalar_first=True))


@pytest.mark.slow
def test_inclined_coast_in_a_point_mass_field_is_the_equatorial_coast_turned():
    """A point-mass field is isotropic, so the coast from the turned state ends at the turned end
    state of the equatorial coast; the plant integrates in the rotating planet frame, where the
    two paths are not turned copies of each other, so this checks the frames, not only the start."""
    ends = {}
    for name, angles in (("flat", {}), ("tilted", POLAR_TO_SOUTH_POLE)):
        sc = _scenario("pontani2023", MULTIRATE, initial_state=angles,
                       environment={"degree": 0, "order": 0},
                       sim={"duration_s": 377.0, "control_period_s": 0.2})
        rep = Simulation(sc).run().report
        ends[name] = np.array(rep["final_state"]["r_pci_m"]), np.array(rep["final_state"]["v_pci_mps"])
    turn = Rotation.from_euler("ZXZ", np.radians([30.0, 90.0, -90.0])).as_matrix()
    dr = np.linalg.norm(ends["tilted"][0] - turn @ ends["flat"][0])
    dv = np.linalg.norm(ends["tilted"][1] - turn @ ends["flat"][1])
    print(f"point-mass coast, turned: position {dr:.2e} m, velocity {dv:.2e} m/s")
    assert dr < 1e-6 and dv < 1e-9  # each coast is within 1e-7 m of DOP853 (the polar test)


# ---- torque-free tumble ----------------------------------------------------------------------------

def _tumble(setting, duration_s=100.0):
    """A rigid body (struts removed: sprung feet would exchange and dissipate energy)."""
    sc = _scenario("pontani2023", setting,
                   initial_state={"omega_body_degps": (20.0, 40.0, -30.0)},
                   vehicle={"jets": {"noise": False}, "landing_gear": "rigid"},
                   sim={"duration_s": duration_s, "control_period_s": 0.2})
    result = Simulation(sc).run()
    ph = result.physics
    inertia = ph.composite_inertia_body_kgm2()

    def invariants(state):
        w = np.array(state["omega_body_radps"])
        rot = Rotation.from_quat(state["q_pci_wxyz"], scalar_first=True)
        return 0.5 * w @ (inertia * w), rot.apply(inertia * w)

    (t0, h0), (t1, h1) = invariants(result.report["initial_state"]), invariants(result.report["final_state"])
    return abs(t1 - t0) / t0, np.linalg.norm(h1 - h0) / np.linalg.norm(h0)


@pytest.mark.slow
def test_torque_free_tumble_conserves_energy_and_momentum_at_high_fidelity():
    de, dh = _tumble(HIGH_FIDELITY)
    print(f"tumble RK4 1 ms: energy {de:.2e}, momentum {dh:.2e}")
    assert de < 1e-9 and dh < 1e-9


@pytest.mark.slow
def test_torque_free_tumble_drift_at_default_shrinks_first_order():
    coarse = _tumble(("Euler", 0.001))
    fine = _tumble(("Euler", 0.0005))
    ratios = np.array(coarse) / np.array(fine)
    print(f"tumble Euler drift 1 ms {coarse}, 0.5 ms {fine}, ratios {ratios}")
    assert coarse[0] > 1e-9  # the drift is measurable, so the ratio means something
    assert np.all((ratios > 1.7) & (ratios < 2.3))  # Euler: first order


# ---- Tsiolkovsky -----------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("setting, tol", [(DEFAULT, 1e-4), (HIGH_FIDELITY, 1e-6), (MULTIRATE, 6e-8)],
                         ids=["default", "high-fidelity", "multirate-0.2s-steps"])
def test_constant_thrust_burn_matches_tsiolkovsky(setting, tol):
    """Multi-rate: 0.2-s RK4 steps, the engine lag in closed form entering each step as a thrust
    linear in time with the lag's exact impulse and first moment, each stage's mass at its time:
    the propellant is exact, and the velocity gain is off only by the second moment of the first
    step's build-up against the mass's change, below (mdot h / m)^2 = 6e-8."""
    burn_s = 200.0
    sc = _scenario("pontani2023", setting, environment={"gravity_model": "none", "rotation": False},
                   sim={"duration_s": burn_s, "control_period_s": 0.2})
    result = Simulation(sc, controller=Constant(ActuatorCommand(main_throttle=1.0))).run()
    rep, veh = result.report, sc.vehicle
    m0, m1 = rep["initial_state"]["mass_kg"], rep["final_state"]["mass_kg"]
    dv = np.linalg.norm(np.subtract(rep["final_state"]["v_pci_mps"], rep["initial_state"]["v_pci_mps"]))
    c, thrust, tau = veh.main_engine.exhaust_velocity_mps, veh.main_engine.thrust_N, veh.main_engine.time_constant_s
    # propellant: (T/c) * integral of the first-order thrust build-up 1 - exp(-t/tau)
    used = thrust / c * (burn_s - tau * (1.0 - np.exp(-burn_s / tau)))
    dv_rocket = c * np.log(m0 / (m0 - used))
    print(f"burn {setting}: mass err {abs(m1 - (m0 - used)) / m1:.2e}, dv err {abs(dv - dv_rocket) / dv_rocket:.2e}")
    assert abs(m1 - (m0 - used)) / m1 < tol
    assert abs(dv - dv_rocket) / dv_rocket < tol


@pytest.mark.slow
def test_spin_up_from_mass_loss_follows_eq11():
    """Eq. (11) with homogeneous depletion and no torque: J w = const, so w = w0 m0 / m (roll axis)."""
    sc = _scenario("pontani2023", HIGH_FIDELITY, environment={"gravity_model": "none", "rotation": False},
                   initial_state={"omega_body_degps": (5.0, 0.0, 0.0)},
                   sim={"duration_s": 100.0, "control_period_s": 0.2})
    result = Simulation(sc, controller=Constant(ActuatorCommand(main_throttle=1.0))).run()
    ph = result.physics
    w0 = result.report["initial_state"]["omega_body_radps"][0]
    w1 = result.report["final_state"]["omega_body_radps"][0]
    # J_total w is conserved; only the root body depletes: I_root(t) = I_root0 m_root(t) / m_root0
    root_mass0 = ph.index.root_mass0_kg
    root_mass1 = root_mass0 - ph.propellant_used_kg()
    roll_fixed = ph.composite_inertia_body_kgm2()[0] - ph.model.body_inertia[ph.index.root][0]
    roll0 = ph.index.root_inertia0_kgm2[0]
    expected = w0 * (roll0 + roll_fixed) / (roll0 * root_mass1 / root_mass0 + roll_fixed)
    print(f"spin-up: w1/w0 = {w1 / w0:.8f}, expected {expected / w0:.8f}, "
          f"error {abs(w1 - expected) / expected:.1e}")
    assert w1 / w0 > 1.1  # 157 kg of propellant burnt: the effect is large enough to measure
    assert abs(w1 - expected) / expected < 1e-6


# ---- side jets -------------------------------------------------------------------------------------

def _jet_run(setting, t0_s, on_s, total_s, noise):
    sc = _scenario("pontani2023", setting, environment={"gravity_model": "none", "rotation": False},
                   vehicle={"jets": {"noise": noise}}, sim={"duration_s": 1.0})
    ph = Physics(PlantConfig.of(sc))
    samples = np.random.default_rng(7).uniform(-1, 1, size=(3, int(total_s / 0.001) + 10))
    if noise:
        assert t0_s == 0.0  # the samples start at t = 0
        ph.set_jet_noise(samples)
    jet = ph.index.act_jets[0]
    dt = ph.model.opt.timestep
    times, forces = [], []
    with ph.callbacks():
        ph.set_state([2e6, 0, 0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], t_s=t0_s)
        ph.data.ctrl[jet] = 1.0
        for k in range(int(round(total_s / dt))):
            if k == int(round(on_s / dt)):
                ph.data.ctrl[jet] = 0.0
            mujoco.mj_step(ph.model, ph.data)
            mujoco.mj_forward(ph.model, ph.data)
            times.append(ph.data.time)
            forces.append(ph.data.actuator_force[jet])
    return sc, np.array(times), np.array(forces), samples


def _valve_lag_error(setting) -> float:
    """Max |F - F_analytic| / F0 over a 50-ms pulse and its tail."""
    sc, t, f, _ = _jet_run(setting, 0.0, 0.05, 0.1, noise=False)
    jets = sc.vehicle.jets
    tau, f0 = jets.valve_time_constant_s, jets.thrust0_N
    t_off = 0.05
    lag = np.where(t <= t_off + 1e-12, 1.0 - np.exp(-t / tau),
                   (1.0 - np.exp(-t_off / tau)) * np.exp(-(t - t_off) / tau))
    return float(np.max(np.abs(f - f0 * np.exp(-t / jets.blowdown_time_s) * lag)) / f0)


def test_jet_thrust_follows_first_order_valve_lag_exactly_at_default():
    err = _valve_lag_error(DEFAULT)  # Euler: the lag is integrated exactly ('filterexact')
    print(f"valve lag Euler 1 ms: max error {err:.2e} of F0")
    assert err < 1e-12


def test_jet_valve_lag_converges_at_fourth_order_under_rk4():
    coarse, fine = _valve_lag_error(HIGH_FIDELITY), _valve_lag_error(("RK4", 0.0005))
    print(f"valve lag RK4: 1 ms {coarse:.2e}, 0.5 ms {fine:.2e}, ratio {coarse / fine:.1f}")
    assert coarse < 1e-4  # dt / tau = 0.28 at 1 ms
    assert coarse / fine > 12.0  # 16 for fourth order


def test_jet_blowdown_is_exponential():
    for t0 in (0.0, 1000.0, 5000.0):
        sc, t, f, _ = _jet_run(DEFAULT, t0, 0.2, 0.2, noise=False)
        settled = f[-1] / (1.0 - np.exp(-(t[-1] - t0) / sc.vehicle.jets.valve_time_constant_s))
        expected = sc.vehicle.jets.thrust0_N * np.exp(-t[-1] / sc.vehicle.jets.blowdown_time_s)
        assert abs(settled - expected) / expected < 1e-12, t0


def test_jet_noise_is_eq60_samples_and_vanishes_when_off():
    sc, t, f, samples = _jet_run(DEFAULT, 0.0, 0.1, 0.2, noise=True)
    jets = sc.vehicle.jets
    tau = jets.valve_time_constant_s
    nominal_gain = jets.thrust0_N * np.exp(-t / jets.blowdown_time_s)
    on = t <= 0.1 + 1e-12
    act = 1.0 - np.exp(-t / tau)
    # force = gain * act with gain = F(t) + F0 * 0.01 * r(t), r the sample at this 1-ms step
    # (jet_01 torques about body x: noise channel 0); the force is read at the step's own time
    k = np.rint(t / jets.noise_sample_s).astype(int)
    expected_on = (nominal_gain + jets.thrust0_N * jets.noise_fraction * samples[0, k]) * act
    np.testing.assert_allclose(f[on], expected_on[on], rtol=1e-9)
    deviation = f[on] / act[on] - nominal_gain[on]
    assert np.max(np.abs(deviation)) <= jets.noise_fraction * jets.thrust0_N * (1 + 1e-12)
    assert np.std(deviation) > 0.4 * jets.noise_fraction * jets.thrust0_N / np.sqrt(3)
    # off: force is the decaying valve times the nominal blowdown thrust, no noise
    act_off = (1.0 - np.exp(-0.1 / tau)) * np.exp(-(t - 0.1) / tau)
    np.testing.assert_allclose(f[~on], (nominal_gain * act_off)[~on], rtol=1e-9, atol=1e-12)


# ---- drop test -------------------------------------------------------------------------------------

def test_drop_pad_velocity_at_first_contact_matches_free_fall():
    sc = scenario_mod.load("droptest")
    result = Simulation(sc).run()
    rep, ph = result.report, result.physics
    r = np.array(rep["initial_state"]["r_pci_m"])
    g = np.linalg.norm(ph.gravity.acceleration(r))  # equator at t = 0: pci = planet-fixed
    g -= ph.rotation_radps**2 * np.linalg.norm(r)  # centrifugal, planet-fixed frame
    height = sc.initial_state.altitude_m - 0.95  # pad bottoms 0.95 m below the CoM
    expected = np.sqrt(2.0 * g * height)
    for pad in rep["touchdown"]["pads"]:
        v = -pad["velocity_surface_mps"]["vertical"]
        print(f"{pad['name']}: {v:.5f} m/s vs sqrt(2gh) {expected:.5f}")
        assert abs(v - expected) / expected < 0.01


# ---- determinism -----------------------------------------------------------------------------------

def _strip(report: dict) -> dict:
    return deterministic(report)


@pytest.mark.slow
def test_same_seed_gives_identical_report_and_other_seed_differs():
    sc = scenario_mod.load("hover50")
    a = Simulation(sc, seed=3).run().report
    b = Simulation(sc, seed=3).run().report
    c = Simulation(sc, seed=4).run().report
    assert _strip(a) == _strip(b)
    assert a["final_state"] != c["final_state"]  # the seed drives the jet noise

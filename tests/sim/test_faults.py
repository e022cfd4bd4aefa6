"""Fault injection (`mjlander.sim.faults`): each plant fault measured against its definition (impulse
and mass-flow integrals of the blowdown law, Tsiolkovsky, torques from the geometry), sensor faults
changing only what flight software sees, the [[faults]] schema's bad input, same-seed determinism.
"""

from __future__ import annotations

import importlib.util

import dataclasses
import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad

from helpers import Constant
from mjlander_controllers.api import ActuatorCommand
from mjlander import scenario as scenario_mod
from mjlander.scenario.faults import Fault
from mjlander.sim.run_report import deterministic, validate
from mjlander.scenario import ScenarioError
from mjlander.sim.simulation import Listener, Simulation

from test_plant_physics import HIGH_FIDELITY, MULTIRATE, _scenario

FREE = {"gravity_model": "none", "rotation": False}  # no gravity, no planet spin: impulse is Delta v


def _run(sc, cmd_or_controller, *faults: Fault, seed: int = 0, listeners=()):
    sc = sc.with_overrides(faults=tuple(faults))
    ctl = cmd_or_controller if hasattr(cmd_or_controller, "step") else Constant(cmd_or_controller)
    return Simulation(sc, seed=seed, controller=ctl, listeners=listeners).run()


def _jets(sc, setting=MULTIRATE, duration_s=3.0):
    return _scenario(sc, setting, environment=FREE, vehicle={"jets": {"noise": False}},
                     sim={"duration_s": duration_s, "control_period_s": 0.1})


def _on(jet: int, n: int = 12, t_on: float = 0.1) -> ActuatorCommand:
    return ActuatorCommand(jet_on_time_s=tuple(t_on if k == jet else 0.0 for k in range(n)))


def _jet_propellant(sc, windows, tau_s, end_s, scale=1.0) -> float:
    """(1/c) times the integral of F0 exp(-t/t_car) x (first-order valve of ``tau_s`` opened over
    each window of ``windows``) from 0 to end_s: the blowdown law's impulse over c (Pontani Sec. 2)."""
    jets = sc.vehicle.jets

    def rise(x):  # a first-order lag's response to a unit step at x = 0
        return 1.0 - np.exp(-max(x, 0.0) / tau_s)

    def valve(t):  # superposed openings and closings
        return sum(rise(t - a) - rise(t - b) for a, b in windows)

    points = [x for w in windows for x in w if x < end_s]
    f = lambda t: jets.thrust0_N * np.exp(-t / jets.blowdown_time_s) * valve(t)  # noqa: E731
    total = sum(quad(f, a, b, epsabs=0, epsrel=1e-13, limit=200)[0]
                for a, b in zip([0.0] + sorted(points), sorted(points) + [end_s]))
    return scale * total / jets.exhaust_velocity_mps


# ---- actuators ---------------------------------------------------------------------------------

def test_jet_stuck_closed_gives_zero_impulse_over_a_commanded_burst():
    sc = _jets("pontani2023")
    nominal = _run(sc, _on(0)).report
    stuck = _run(sc, _on(0), Fault("jet_stuck_closed", "jet_01")).report
    assert nominal["propellant_used_kg"] > 1e-3  # the burst is there without the fault
    assert stuck["propellant_used_kg"] == 0.0
    for key in ("v_pci_mps", "omega_body_radps"):
        assert stuck["final_state"][key] == stuck["initial_state"][key], key


def test_jet_stuck_closed_mid_tick_cuts_the_burst_at_its_onset():
    """Onset at 0.55 s, inside a 0.1-s tick: the valve closes there (an edge), its lag tail after."""
    sc = _jets("pontani2023")
    rep = _run(sc, _on(0), Fault("jet_stuck_closed", "jet_01", start_s=0.55)).report
    expected = _jet_propellant(sc, [(0.0, 0.55)], sc.vehicle.jets.valve_time_constant_s, 3.0)
    err = abs(rep["propellant_used_kg"] - expected) / expected
    print(f"stuck closed at 0.55 s: propellant {rep['propellant_used_kg']:.12f} kg, law {expected:.12f}, "
          f"error {err:.1e}")
    assert err < 1e-9


@pytest.mark.parametrize("setting", [MULTIRATE, HIGH_FIDELITY], ids=["multirate", "high-fidelity"])
def test_jet_stuck_open_delivers_the_blowdown_impulse(setting):
    """Commanded closed throughout, stuck open over [0.55, 1.55) s: the impulse c x propellant is
    the blowdown thrust's integral over the valve's opening and closing, and the jet's torque
    turns the vehicle."""
    sc = _jets("pontani2023", setting)
    rep = _run(sc, ActuatorCommand(), Fault("jet_stuck_open", "jet_01", start_s=0.55,
                                            duration_s=1.0)).report
    expected = _jet_propellant(sc, [(0.55, 1.55)], sc.vehicle.jets.valve_time_constant_s, 3.0)
    err = abs(rep["propellant_used_kg"] - expected) / expected
    print(f"stuck open {setting}: impulse {rep['propellant_used_kg'] * sc.vehicle.jets.exhaust_velocity_mps:.6f}"
          f" N s, error {err:.1e}")
    assert err < (1e-9 if setting == MULTIRATE else 1e-6)
    assert np.linalg.norm(rep["final_state"]["omega_body_radps"]) > 1e-4


def test_jet_thrust_scale_and_valve_lag_follow_the_law():
    sc = _jets("pontani2023")
    tau = sc.vehicle.jets.valve_time_constant_s
    pulse = ActuatorCommand(jet_on_time_s=(0.03,) + (0.0,) * 11)  # 30 ms at every 0.1-s tick
    windows = [(0.1 * k, 0.1 * k + 0.03) for k in range(30)]
    half = _run(sc, pulse, Fault("jet_thrust_scale", "jet_01", magnitude=0.5)).report
    short = _jets("pontani2023", duration_s=0.3)  # held open 0.3 s: the valve's rise weighs in
    slow = _run(short, _on(0), Fault("valve_lag", "jet_01", magnitude=0.05)).report
    for rep, law, what in ((half, _jet_propellant(sc, windows, tau, 3.0, scale=0.5), "scale 0.5"),
                           (slow, _jet_propellant(sc, [(0.0, 0.3)], 0.05, 0.3), "tau 0.05 s")):
        err = abs(rep["propellant_used_kg"] - law) / law
        print(f"{what}: propellant {rep['propellant_used_kg']:.10f} kg, law {law:.10f}, error {err:.1e}")
        assert err < 1e-9, what
    nominal = _jet_propellant(sc, [(0.0, 0.3)], tau, 0.3)
    assert abs(slow["propellant_used_kg"] - nominal) / nominal > 0.1  # the lag change shows


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.95, 0.9])
def test_main_thrust_scale_changes_delta_v_as_tsiolkovsky(k):
    """A constant-thrust burn with thrust and flow x k: Delta v = c ln(m0 / (m0 - k T/c int lag)),
    within 1e-6 at the high-fidelity setting (as the unfaulted burn in test_plant_physics)."""
    burn_s = 100.0
    sc = _scenario("pontani2023", HIGH_FIDELITY, environment=FREE,
                   sim={"duration_s": burn_s, "control_period_s": 0.2})
    rep = _run(sc, ActuatorCommand(main_throttle=1.0),
               Fault("thrust_scale", "main_engine", magnitude=k)).report
    eng = sc.vehicle.main_engine
    c, tau = eng.exhaust_velocity_mps, eng.time_constant_s
    m0 = rep["initial_state"]["mass_kg"]
    used = k * eng.thrust_N / c * (burn_s - tau * (1.0 - np.exp(-burn_s / tau)))
    dv = np.linalg.norm(np.subtract(rep["final_state"]["v_pci_mps"], rep["initial_state"]["v_pci_mps"]))
    law = c * np.log(m0 / (m0 - used))
    print(f"thrust x {k}: dv {dv:.6f} m/s, Tsiolkovsky {law:.6f}, error {abs(dv - law) / law:.1e}")
    assert abs(dv - law) / law < 1e-6
    assert abs(rep["propellant_used_kg"] - used) / used < 1e-6


def _torque_body(ph) -> np.ndarray:
    """The actuators' torque on the root body about its frame origin, body axes [N m]."""
    mujoco.mj_forward(ph.model, ph.data)
    return ph.data.qfrc_actuator[ph.index.root_dof + 3:ph.index.root_dof + 6].copy()


def _lag(sc, t_s) -> float:
    return 1.0 - np.exp(-t_s / sc.vehicle.main_engine.time_constant_s)


def test_engine_out_on_canuto4000_gives_the_torque_of_the_geometry():
    """Four slanted thrusters at throttle 0.5, engine_2 out: the torque is the sum over the three
    left of r_j x F a_j (VehicleInfo's positions and axes, F the lagged thrust); zero with all four."""
    sc = _scenario("canuto2013", ("Euler", 0.001, "fixed"), environment={
        **FREE, "atmosphere": {"model": "none"}}, vehicle={"main_engine": {"noise_fraction": 0.0}},
        sim={"duration_s": 0.5})
    cmd = ActuatorCommand(engine_throttle=(0.5,) * 4)
    both = [_run(sc, cmd, *f) for f in ((), (Fault("engine_out", "engine_2"),))]
    info = both[0].physics.vehicle_info()
    thrust = sc.vehicle.main_engine.thrust_N * 0.5 * _lag(sc, 0.5)
    expected = sum(np.cross(e.position_body_m, thrust * np.array(e.direction_body))
                   for e in info.engines if e.name != "engine_2")
    nominal, out = (_torque_body(r.physics) for r in both)
    err = np.linalg.norm(out - expected) / np.linalg.norm(expected)
    print(f"engine out: torque {out.round(3).tolist()} N m, geometry {expected.round(3).tolist()}, "
          f"error {err:.1e}; all four {np.linalg.norm(nominal):.1e} N m")
    assert np.linalg.norm(expected) > 100.0
    assert err < 1e-9
    assert np.linalg.norm(nominal) < 1e-9 * np.linalg.norm(expected)
    assert both[1].report["propellant_used_kg"] == pytest.approx(
        0.75 * both[0].report["propellant_used_kg"], rel=1e-12)


def test_thrust_misalignment_turns_the_thrust_axis():
    """The fixed main engine's axis turned by 0.01 rad about body z: the torque about the CoM is
    r x F (R a), r the nozzle's position, a its nominal axis (VehicleInfo)."""
    sc = _scenario("pontani2023", ("Euler", 0.001, "fixed"), environment=FREE, sim={"duration_s": 0.1})
    res = _run(sc, ActuatorCommand(main_throttle=1.0),
               Fault("thrust_misalignment", "main_engine", vector=(0.0, 0.0, 0.01)))
    eng = res.physics.vehicle_info().engines[0]
    axis = np.array([[np.cos(0.01), -np.sin(0.01), 0.0], [np.sin(0.01), np.cos(0.01), 0.0],
                     [0.0, 0.0, 1.0]]) @ np.array(eng.direction_body)
    expected = np.cross(eng.position_body_m, sc.vehicle.main_engine.thrust_N * _lag(sc, 0.1) * axis)
    got = _torque_body(res.physics)
    err = np.linalg.norm(got - expected)
    # MuJoCo takes the lever arm from planet-fixed positions ~1.7e6 m from the planet's centre: it
    # holds to a few ulp of that distance, so the torque to (a few ulp x |r|) x F
    bound = 8.0 * np.finfo(float).eps * np.linalg.norm(res.report["final_state"]["r_pci_m"]) * (
        sc.vehicle.main_engine.thrust_N)
    print(f"misalignment: torque {got.round(4).tolist()} N m, expected {expected.round(4).tolist()}, "
          f"error {err:.1e} N m (arm-precision bound {bound:.1e})")
    assert np.linalg.norm(expected) > 1.0
    assert err < bound


class _Steps:
    """Throttle 1 before t_off_s, then 0; the gimbal commanded to ``gimbal``."""

    def __init__(self, t_off_s=np.inf, gimbal=(0.0, 0.0)):
        self.t_off_s, self.gimbal = t_off_s, gimbal

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        return ActuatorCommand(main_throttle=1.0 if t_s < self.t_off_s - 1e-9 else 0.0,
                               gimbal_rad=self.gimbal)


def test_throttle_stuck_holds_the_engine_on_after_the_command_drops():
    sc = _scenario("pontani2023", MULTIRATE, environment=FREE,
                   sim={"duration_s": 4.0, "control_period_s": 0.2})
    stuck = _run(sc, _Steps(t_off_s=2.0), Fault("throttle_stuck", "main_engine", start_s=1.1)).report
    always = _run(sc, _Steps()).report
    dropped = _run(sc, _Steps(t_off_s=2.0)).report
    err = abs(stuck["propellant_used_kg"] - always["propellant_used_kg"]) / always["propellant_used_kg"]
    print(f"throttle stuck: propellant {stuck['propellant_used_kg']:.9f} kg, all-on {always['propellant_used_kg']:.9f}, "
          f"error {err:.1e}")
    assert err < 1e-12
    assert dropped["propellant_used_kg"] < 0.6 * always["propellant_used_kg"]


class _Gimbal(Listener):
    def __init__(self):
        self.angles = []

    def on_start(self, sim):
        self.sim = sim

    def on_tick(self, t_s, sensors, command):
        self.angles.append((t_s, self.sim.physics.gimbal_angles_rad()))


def test_gimbal_stuck_holds_the_hinges_at_their_onset_angles():
    sc = _scenario("pontani2023", ("Euler", 0.001, "fixed"), environment=FREE,
                   vehicle={"main_engine": {"gimbal": True}},
                   sim={"duration_s": 3.0, "control_period_s": 0.1})
    rec, free = _Gimbal(), _Gimbal()
    ctl = _Steps(gimbal=(0.05, -0.03))
    _run(sc, ctl, Fault("gimbal_stuck", start_s=0.05), listeners=[rec])
    _run(sc, ctl, listeners=[free])
    held = np.array([a for t, a in rec.angles if t >= 0.1])
    assert len(held) >= 10, len(held)  # the window holds samples
    drift = np.max(np.abs(held - held[0]))
    print(f"gimbal stuck at {held[0].tolist()} rad: drift {drift:.1e} rad; free ends at "
          f"{free.angles[-1][1].tolist()}")
    assert drift < 1e-9
    assert np.abs(free.angles[-1][1] - (0.05, -0.03)).max() < 1e-3  # free, it follows the command
    assert np.abs(held[0] - (0.05, -0.03)).max() > 1e-3  # stuck short of the command


@pytest.mark.slow
@pytest.mark.parametrize("setting", [MULTIRATE, HIGH_FIDELITY], ids=["multirate", "high-fidelity"])
def test_propellant_leak_matches_the_mass_flow_integral(setting):
    sc = _scenario("pontani2023", setting, environment=FREE, sim={"duration_s": 40.0, "control_period_s": 0.2})
    rep = _run(sc, ActuatorCommand(), Fault("propellant_leak", start_s=10.1, duration_s=20.0,
                                            magnitude=0.5)).report
    err = abs(rep["propellant_used_kg"] - 10.0) / 10.0
    print(f"leak {setting}: {rep['propellant_used_kg']:.12f} kg of 10, error {err:.1e}")
    assert err < 1e-12
    assert rep["final_state"]["mass_kg"] == pytest.approx(rep["initial_state"]["mass_kg"] - 10.0, rel=1e-12)
    assert rep["final_state"]["v_pci_mps"] == rep["initial_state"]["v_pci_mps"]  # a leak gives no thrust


def test_a_leak_and_a_com_step_in_a_coast_are_not_an_energy_rise():
    """The free-flight energy guard (stepping.StateWatch) starts anew at a fault's step and while
    a leak takes mass away: the lunar coast with both runs to its end."""
    sc = _scenario("pontani2023", MULTIRATE, sim={"duration_s": 20.0})
    rep = _run(sc, ActuatorCommand(), Fault("propellant_leak", start_s=5.0, duration_s=5.0, magnitude=0.5),
               Fault("com_offset", start_s=12.0, vector=(0.0, 0.0, 0.05))).report
    assert rep["outcome"] == "timeout", rep["reason"]
    assert rep["propellant_used_kg"] == pytest.approx(2.5, rel=1e-12)


def test_com_offset_makes_the_thrust_turn_the_vehicle():
    """The CoM moved 5 cm along body y, thrust along body x through the old CoM: the torque
    -(offset x F a) about body z spins the vehicle up about that principal axis, w_z = tau_z-impulse
    / J_z (J_z about the new CoM at the end: it falls with the mass, by the fraction burnt, the
    bound). Multi-rate stepping locks the gear in flight, so no strut swings take up momentum."""
    sc = _scenario("pontani2023", MULTIRATE, environment=FREE, sim={"duration_s": 0.2})
    cmd = ActuatorCommand(main_throttle=1.0)
    res = _run(sc, cmd, Fault("com_offset", vector=(0.0, 0.05, 0.0)))
    nominal = _run(sc, cmd).report
    ph, eng = res.physics, sc.vehicle.main_engine
    mujoco.mj_forward(ph.model, ph.data)
    jz = ph.composite_inertia_body_kgm2()[2]
    impulse = eng.thrust_N * (0.2 - eng.time_constant_s * (1.0 - np.exp(-0.2 / eng.time_constant_s)))
    axis = np.array(ph.vehicle_info().engines[0].direction_body)
    expected = -np.cross([0.0, 0.05, 0.0], impulse * axis)[2] / jz
    got = res.report["final_state"]["omega_body_radps"]
    print(f"CoM offset: w_z {got[2]:.6e} rad/s, expected {expected:.6e}, error "
          f"{abs(got[2] - expected) / abs(expected):.1e}; without it {nominal['final_state']['omega_body_radps']}")
    burnt = res.report["propellant_used_kg"] / res.report["initial_state"]["mass_kg"]
    assert abs(got[2] - expected) < burnt * abs(expected)
    assert np.abs(nominal["final_state"]["omega_body_radps"]).max() < 1e-6 * abs(expected)


# ---- sensors -----------------------------------------------------------------------------------

class _Recorder:
    """Records every packet and flies an open-loop pattern that depends on time alone."""

    def __init__(self):
        self.packets = []

    def reset(self, vehicle, control_period_s, seed):
        self.n_jets = len(vehicle.jets)

    def step(self, t_s, sensors):
        self.packets.append(sensors)
        k = int(round(t_s / 0.05))
        return ActuatorCommand(main_throttle=0.6 if k % 3 else 0.0,
                               jet_on_time_s=tuple(0.02 if (j + k) % 5 == 0 else 0.0
                                                   for j in range(self.n_jets)))


SENSOR_FAULTS = [Fault("sensor_frozen", "all", start_s=1.0, duration_s=0.5),
                 Fault("sensor_dropout", "rate", start_s=1.0, duration_s=0.5),
                 Fault("sensor_bias", "position", start_s=1.0, duration_s=0.5, vector=(3.0, -2.0, 1.0)),
                 Fault("sensor_bias", "attitude", start_s=1.0, duration_s=0.5, vector=(0.01, 0.0, 0.0)),
                 Fault("sensor_noise_scale", "all", start_s=1.0, duration_s=0.5, magnitude=3.0)]


def _sensor_runs(fault):
    sc = _scenario("hover50", MULTIRATE, sim={"duration_s": 2.0}).with_overrides(
        sensors=scenario_mod.Sensors(model="gaussian", position_sigma_m=1.0, velocity_sigma_mps=0.1,
                                     attitude_sigma_rad=0.001, rate_sigma_radps=0.001))
    runs = []
    for faults in ((), (fault,)):
        rec = _Recorder()
        runs.append((_run(sc, rec, *faults, seed=5).report, rec.packets))
    return runs


@pytest.mark.parametrize("fault", SENSOR_FAULTS, ids=lambda f: f"{f.kind}-{f.target}")
def test_sensor_faults_change_what_is_seen_never_the_physics(fault):
    (clean, seen), (faulty, seen_f) = _sensor_runs(fault)
    strip = lambda r: {k: v for k, v in deterministic(r).items() if k != "faults"}  # noqa: E731
    assert strip(faulty) == strip(clean)
    inside = [i for i, p in enumerate(seen) if 1.0 <= p.t_s < 1.5]
    outside = [i for i in range(len(seen)) if i not in inside]
    assert len(inside) >= 5 and len(outside) >= 5, (len(inside), len(outside))  # both windows hold ticks
    for i in outside:
        for key in ("r_pci_m", "v_pci_mps", "q_pci_wxyz", "omega_body_radps"):
            np.testing.assert_array_equal(getattr(seen_f[i], key), getattr(seen[i], key))
    for i in inside:
        a, b = seen[i], seen_f[i]
        if fault.kind == "sensor_frozen":
            assert b.t_s == seen[inside[0] - 1].t_s and np.array_equal(b.r_pci_m, seen[inside[0] - 1].r_pci_m)
        elif fault.kind == "sensor_dropout":
            assert np.isnan(b.omega_body_radps).all() and np.array_equal(b.r_pci_m, a.r_pci_m)
        elif fault.target == "position":
            np.testing.assert_allclose(b.r_pci_m - a.r_pci_m, fault.vector, rtol=0, atol=1e-8)
        elif fault.target == "attitude":
            from scipy.spatial.transform import Rotation
            d = (Rotation.from_quat(a.q_pci_wxyz, scalar_first=True).inv()
                 * Rotation.from_quat(b.q_pci_wxyz, scalar_first=True)).as_rotvec()
            np.testing.assert_allclose(d, fault.vector, atol=1e-12)
    assert faulty["faults"][0]["onset_s"] == 1.0 and faulty["faults"][0]["drawn"]


def test_noise_scale_multiplies_the_error_from_the_truth():
    (clean, seen), (_, seen_f) = _sensor_runs(SENSOR_FAULTS[-1])
    sc = _scenario("hover50", MULTIRATE, sim={"duration_s": 2.0})
    truth = _Recorder()  # ideal sensors, the same physics (open loop): the true state per tick
    _run(sc, truth, seed=5)
    checked = 0
    for a, b, t in zip(seen, seen_f, truth.packets):
        if 1.0 <= a.t_s < 1.5:
            checked += 1
            np.testing.assert_allclose(b.r_pci_m - t.r_pci_m, 3.0 * (a.r_pci_m - t.r_pci_m), rtol=1e-6)
            np.testing.assert_allclose(b.v_pci_mps - t.v_pci_mps, 3.0 * (a.v_pci_mps - t.v_pci_mps),
                                       rtol=1e-6)
    assert checked >= 5, checked  # the window holds ticks


# ---- triggers, draws, report, determinism ---------------------------------------------------------

class _Events(Listener):
    def __init__(self):
        self.events = []

    def on_event(self, t_s, name, text):
        self.events.append((t_s, name, text))


@pytest.mark.slow
def test_altitude_and_phase_triggers_and_the_fault_event():
    sc = scenario_mod.load("hover50").with_overrides(sim=dataclasses.replace(
        scenario_mod.load("hover50").sim, duration_s=20.0))
    ev = _Events()
    res = Simulation(sc.with_overrides(faults=(
        Fault("sensor_bias", "velocity", start_altitude_m=40.0, delay_s=0.5, vector=(0.0, 0.0, 0.1)),
        Fault("thrust_scale", "main_engine", start_phase=7, magnitude=0.5))), listeners=[ev]).run()
    block = res.report["faults"]
    assert block[0]["trigger"] == "altitude" and block[0]["onset_s"] is not None
    assert block[1]["onset_s"] is None  # hover_descent reports no phase 7
    late = Simulation(sc.with_overrides(faults=(Fault("engine_out", "main_engine", start_s=30.0),)),
                      seed=0).run().report
    assert late["sim_time_s"] < 30.0 and late["faults"][0]["onset_s"] is None  # landed before
    (t, name, text), = [e for e in ev.events if e[1] == "fault"]
    assert t == block[0]["onset_s"] and "sensor_bias" in text
    validate(json.loads(json.dumps(res.report)))


def test_probability_and_pick_one_are_drawn_from_the_run_seed():
    sc = _jets("pontani2023", duration_s=0.2).with_overrides(faults=(
        Fault("jet_stuck_open", "jets", pick_one=True, probability=0.5),))
    draws = [Simulation(sc, seed=s).run().report["faults"][0] for s in range(16)]
    assert {d["drawn"] for d in draws} == {True, False}
    assert len({d["targets"][0] for d in draws}) > 3
    assert all(d["onset_s"] is None for d in draws if not d["drawn"])
    again = Simulation(sc, seed=3).run().report["faults"][0]
    assert again == draws[3]


FAULTY = """
[[faults]]
kind = "jet_stuck_open"   # assumption
target = "jets"
pick_one = true
start_s = 1.03            # assumption
duration_s = 1.0          # assumption

[[faults]]
kind = "sensor_frozen"
start_altitude_m = 45.0   # assumption
duration_s = 1.0          # assumption

[[faults]]
kind = "propellant_leak"
magnitude = 0.2           # assumption
start_s = 2.0             # assumption
"""


@pytest.mark.slow
def test_same_seed_gives_the_same_report_with_faults_across_processes(tmp_path):
    path = tmp_path / "faulty.toml"
    path.write_text(scenario_mod.scenario_path("hover50").read_text().replace(
        'duration_s = 120.0', 'duration_s = 6.0') + FAULTY)
    reports = []
    for k in range(2):
        out = tmp_path / f"r{k}.json"
        subprocess.run([sys.executable, "-m", "mjlander.cli", "run", str(path), "--seed", "4",
                        "--json", str(out), "--quiet"], check=True, capture_output=True)
        reports.append(deterministic(json.loads(out.read_text())))
    assert reports[0] == reports[1]
    assert [f["drawn"] for f in reports[0]["faults"]] == [True] * 3
    assert reports[0]["faults"][1]["onset_s"] is not None


@pytest.mark.slow
@pytest.mark.parametrize("entry, key", [
    ('kind = "jet_stuck_open"\ntarget = "jets"\ncolor = 1', "faults[0].color"),
    ('target = "jets"', "faults[0].kind"),
    ('kind = "jet_melted"\ntarget = "jets"', "faults[0].kind"),
    ('kind = "thrust_scale"\ntarget = "main_engine"', "faults[0].magnitude"),
    ('kind = "thrust_scale"\ntarget = "main_engine"\nmagnitude = 1.5', "faults[0].magnitude"),
    ('kind = "engine_out"\ntarget = "main_engine"\nmagnitude = 1.0', "faults[0].magnitude"),
    ('kind = "com_offset"\nvector = [0.0, 0.0]', "faults[0].vector"),
    ('kind = "com_offset"', "faults[0].vector"),
    ('kind = "jet_stuck_open"\ntarget = "jets"\nstart_s = 1.0\nstart_phase = 2', "faults[0].start_phase"),
    ('kind = "jet_stuck_open"\ntarget = "jets"\nprobability = 2.0', "faults[0].probability"),
    ('kind = "jet_stuck_open"\ntarget = "jets"\nduration_s = -1.0', "faults[0].duration_s"),
    ('kind = "sensor_bias"\ntarget = "all"\nvector = [1.0, 0.0, 0.0]', "faults[0].target"),
    ('kind = "jet_stuck_open"', "faults[0].target"),
    ('kind = "jet_stuck_open"\ntarget = "jet_99"', "faults[0].target"),
    ('kind = "gimbal_stuck"', "faults[0].target"),  # peregrine as pontani2023 flies it: no hinges
    ('kind = "engine_out"\ntarget = "engine_1"', "faults[0].target"),
])
def test_bad_fault_entries_exit_2_naming_the_key(tmp_path, entry, key):
    path = tmp_path / "bad.toml"
    out = tmp_path / "r.json"
    path.write_text(scenario_mod.scenario_path("hover50").read_text() + "\n[[faults]]\n" + entry + "\n")
    proc = subprocess.run([sys.executable, "-m", "mjlander.cli", "run", str(path), "--json", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert f": {key}" in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert not out.exists()


def test_a_fault_onset_can_be_dispersed_like_any_value():
    sc = scenario_mod.load("hover50").with_overrides(faults=(Fault("engine_out", "main_engine", start_s=5.0),))
    run = scenario_mod.apply_values(sc, {"faults[0].start_s": 7.5})
    assert run.faults[0].start_s == 7.5
    with pytest.raises(ScenarioError, match=r"faults\[0\].start_s"):
        scenario_mod.apply_values(sc, {"faults[0].start_s": -1.0})


@pytest.mark.slow
def test_the_recording_has_an_event_and_a_marker_per_fault(tmp_path):
    from mjlander.viz.recording import RerunRecorder
    from test_recording import read_rrd, temporal

    sc = scenario_mod.load("hover50").with_overrides(faults=(
        Fault("jet_stuck_open", "jet_03", start_s=2.03, duration_s=0.5),
        Fault("sensor_dropout", "rate", start_altitude_m=30.0, duration_s=1.0)))
    path = tmp_path / "faults.rrd"
    with RerunRecorder(path) as rec:
        report = Simulation(sc, listeners=[rec]).run().report
    rrd = read_rrd(path)
    t, text = temporal(rrd, "/events", "TextLog:text")
    faults = [(ti, x[0]) for ti, x in zip(t, text) if x[0].startswith("[fault]")]
    onsets = [f["onset_s"] for f in report["faults"]]
    assert [ti for ti, _ in faults] == pytest.approx(onsets, abs=1e-9)
    assert "jet_stuck_open on jet_03" in faults[0][1] and "sensor_dropout on rate" in faults[1][1]
    marks = sorted(e for e in rrd if e.startswith("/world/faults/"))
    assert len(marks) == 2
    for entity, onset in zip(marks, onsets):
        tm, pos = temporal(rrd, entity, "Points3D:positions")
        assert tm.tolist() == pytest.approx([onset], abs=1e-9) and len(pos[0]) == 1


@pytest.mark.slow
def test_a_campaign_disperses_faults_and_records_each_runs_draw(tmp_path):
    from mjlander import campaign

    path = tmp_path / "faulty.toml"
    path.write_text(scenario_mod.scenario_path("hover50").read_text() + """
[[faults]]
kind = "jet_stuck_closed"
target = "jets"
pick_one = true
probability = 0.5          # assumption
start_s = 0.5              # assumption

[dispersions."faults[0].start_s"]
kind = "uniform"
low = 0.0                  # assumption
high = 1.0                 # assumption
""")
    campaign.run_campaign(path, n=6, seed=2, out=tmp_path / "mc", workers=1, progress=False,
                          duration_s=2.0)
    rows = campaign.read_rows(tmp_path / "mc")
    assert len(rows) == 6
    for r in rows:
        report = json.loads((tmp_path / "mc" / "runs" / f"run_{r['run']:05d}.json").read_text())
        block = report["faults"][0]
        assert 0.5 <= r["faults[0].start_s"] <= 1.5
        assert r["faults[0].drawn"] == block["drawn"] and r["faults[0].target"] == block["targets"][0]
        assert r["faults[0].onset_s"] == (r["faults[0].start_s"] if block["drawn"] else None)
        replay = Simulation(scenario_mod.apply_values(scenario_mod.load(path).with_duration(2.0),
                                                      {"faults[0].start_s": r["faults[0].start_s"]}),
                            seed=r["seed"]).run().report
        assert replay["faults"] == report["faults"]
    assert {r["faults[0].drawn"] for r in rows} == {True, False}
    from mjlander.analysis import report

    md = report.write_report(tmp_path / "mc").read_text()
    assert "`faults[0]` by target:" in md and "| no fault |" in md
    if importlib.util.find_spec("matplotlib") is not None:  # the plots extra
        assert (tmp_path / "mc" / "plots" / "faults0_landed.png").is_file()
    else:
        assert "matplotlib is not installed" in md


# ---- the outcome tables ------------------------------------------------------------------------

@pytest.mark.parametrize("k, n", [(0, 10), (5, 10), (10, 10), (3, 100), (97, 100), (1, 1)])
def test_wilson_interval_matches_scipy(k, n):
    from scipy.stats import binomtest

    from mjlander.analysis.fault_report import wilson

    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    lo, hi = wilson(k, n)
    assert lo <= k / n <= hi  # exactly: a rate of 0 or 1 sits on its bound


def test_outcomes_table_counts_each_campaign_with_scipy_wilson_bounds():
    from scipy.stats import binomtest

    from mjlander.analysis.fault_report import OUTCOMES, outcomes_table

    campaigns = {"a": [{"outcome": "landed"}] * 97 + [{"outcome": "crashed"}] * 3,
                 "b": [{"outcome": "error"}] * 2}
    lines = outcomes_table(campaigns).splitlines()
    assert len(lines) == 4 and lines[0].split("|")[3:-1] == [
        f" {o.replace('_', ' ')} " for o in OUTCOMES]
    cells = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in lines[2:]}
    ci = binomtest(3, 100).proportion_ci(method="wilson")
    assert cells["a"][0] == "100" and cells["a"][1 + OUTCOMES.index("crashed")] == (
        f"3 [{100 * ci.low:.0f}-{100 * ci.high:.0f} %]")
    none = binomtest(0, 2).proportion_ci(method="wilson")
    assert cells["b"][1 + OUTCOMES.index("error")].startswith("2 [")
    assert cells["b"][1] == f"0 [0-{100 * none.high:.0f} %]"


def test_plots_of_a_campaign_that_never_landed(tmp_path):
    matplotlib = pytest.importorskip("matplotlib", reason="the plots need the 'plots' extra (matplotlib)")

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjlander.analysis.fault_report import plots
    from mjlander.analysis.report import _save

    rows = [{"run": i, "outcome": "crashed", "faults[0].kind": "thrust_scale", "faults[0].drawn": True,
             "faults[0].target": "main_engine", "faults[0].onset_s": 0.0} for i in range(7)]
    made = plots(tmp_path, rows, plt, _save)
    assert [p.name for p in made] == ["faults0_landed.png"] and made[0].stat().st_size > 0


def test_outcome_tables_group_by_kind_target_and_onset():
    from mjlander.analysis.fault_report import groups, markdown

    rows = [{"run": i, "outcome": "landed" if i % 3 else "crashed", "faults[0].kind": "engine_out",
             "faults[0].drawn": i < 8, "faults[0].target": f"engine_{1 + i % 2}",
             "faults[0].onset_s": float(i) if i < 8 else None} for i in range(10)]
    by_target = groups(rows, 0, "target")
    assert {k: len(v) for k, v in by_target.items()} == {"engine_1": 4, "engine_2": 4, "no fault": 2}
    by_onset = groups(rows, 0, "onset")
    assert sum(len(v) for v in by_onset.values()) == 10 and len(by_onset) == 6  # 5 bins + no fault
    md = "\n".join(markdown(rows))
    assert "## Outcome by fault" in md
    # engine_1: runs 0, 2, 4, 6; crashed: 0, 6 -> 2 of 4, Wilson [15, 85] %
    assert "| engine_1 | 4 | 2 (50 % [15, 85]) | 0 (0 % [0, 49]) | 0 (0 % [0, 49]) | 2 (50 % [15, 85]) | 0 (0 % [0, 49]) |" in md
    assert "timeout" not in md  # a column only where a run timed out
    assert markdown([{"run": 0, "outcome": "landed"}]) == []

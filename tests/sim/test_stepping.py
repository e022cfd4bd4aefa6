"""Multi-rate stepping (mjlander.sim.stepping): the coarse steps against independent references (analytic
lag impulses, Tsiolkovsky, DOP853, fourth-order convergence), the jet noise statistics at the coarse
step, the locked gear and its release, the stability guard against the linear theory, and the
run-time guards."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from mjlander_controllers.api import ActuatorCommand
from mjlander.plant import actuators
from mjlander.sim import run_report, stepping
from mjlander import scenario as scenario_mod
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.scenario import ScenarioError
from mjlander.sim.simulation import Simulation, SimulationDiverged

import test_plant_physics as plant

MULTIRATE = {"stepping": "multirate"}
FIXED = {"stepping": "fixed"}


def _scenario(name: str = "pontani2023", sim=None, **tables) -> scenario_mod.Scenario:
    """A stock scenario flown by the 'none' controller, with some fields replaced (its own step
    and integrator unless ``sim`` names others)."""
    sim = dict(sim or {})
    own = scenario_mod.load(name).sim
    setting = (sim.pop("integrator", own.integrator), sim.pop("timestep_s", own.timestep_s),
               sim.pop("stepping", own.stepping))
    return plant._scenario(name, setting, sim=sim, **tables)


def _free_space(sim=None, **tables):
    """pontani2023's vehicle far from any ground, no gravity, no rotation: a free body."""
    return _scenario("pontani2023", sim=sim,
                     environment={"gravity_model": "none", "rotation": False}, **tables)


class Script:
    """A controller that plays a list of commands, one per tick, then all engines off."""

    def __init__(self, commands):
        self.commands = list(commands)

    def reset(self, vehicle, control_period_s, seed):
        self.k = 0

    def step(self, t_s, sensors):
        self.k += 1
        return self.commands[self.k - 1] if self.k <= len(self.commands) else ActuatorCommand()


def _jet_pair_x(physics) -> list[int]:
    """The two jets (indices in jet order) of the +x roll couple: 01 and 02."""
    return [physics.index.jet_names.index("jet_01"), physics.index.jet_names.index("jet_02")]


# ---- closed-form lags and exact edges ---------------------------------------------------------

@pytest.mark.parametrize("on_s", [0.0234, 0.0417, 0.05])
def test_jet_pulse_roll_impulse_is_exact_at_the_coarse_step(on_s):
    """A roll couple fired for on_s (cut mid-step at 50-ms RK4 steps) and left to decay: the
    angular momentum gained equals 2 b times the integral of the blowdown thrust F0 exp(-t/t_car)
    through the analytic first-order valve response to the on_s pulse (scipy quad). The lag enters a
    step through its exact mean, the blowdown through RK4's stages: their product's mean differs from
    the mean of their product by less than the blowdown's relative change over a step, h / t_car."""
    from scipy.integrate import quad

    sc = _free_space(vehicle={"jets": {"noise": False}, "landing_gear": "rigid"},
                     sim={**MULTIRATE, "duration_s": 0.5})
    ph_probe = Simulation(sc).physics
    on = [0.0] * len(ph_probe.index.jet_names)
    for j in _jet_pair_x(ph_probe):
        on[j] = on_s
    result = Simulation(sc, controller=Script([ActuatorCommand(jet_on_time_s=tuple(on))])).run()
    rep, ph = result.report, result.physics
    jets = sc.vehicle.jets
    roll_inertia = ph.composite_inertia_body_kgm2()[0]
    h = roll_inertia * rep["final_state"]["omega_body_radps"][0]
    tau, tc, f0 = jets.valve_time_constant_s, jets.blowdown_time_s, jets.thrust0_N

    def thrust(t):
        lag = (1.0 - math.exp(-t / tau) if t < on_s
               else (1.0 - math.exp(-on_s / tau)) * math.exp(-(t - on_s) / tau))
        return f0 * math.exp(-t / tc) * lag

    impulse = sum(quad(thrust, a, b, epsabs=0.0, epsrel=1e-13)[0] for a, b in ((0.0, on_s), (on_s, 0.5)))
    expected = 2.0 * 1.0 * impulse  # b = 1 m (Table 2)
    print(f"on {on_s} s: roll impulse {h:.12f} vs {expected:.12f} N m s ({h / expected - 1:.2e})")
    assert rep["stepping"]["coarse"] >= 10 and rep["stepping"]["fine"] == 0
    assert abs(h / expected - 1.0) < 0.05 / tc


# ---- coast and convergence --------------------------------------------------------------------

def test_377s_coast_at_the_default_setting_within_1mm_of_dop853():
    sc = _scenario("pontani2023", sim={**MULTIRATE, "duration_s": 377.0})
    result = Simulation(sc).run()
    rep = result.report
    assert rep["outcome"] == "timeout"  # no guard fired
    ref = plant._inertial_reference(rep, result.physics.gravity, result.physics.rotation_radps)
    err = np.linalg.norm(np.array(rep["final_state"]["r_pci_m"]) - ref[:3])
    print(f"coast multirate RK4 50 ms: position error {err:.3e} m, steps {rep['stepping']}")
    assert rep["stepping"] == {"coarse": 7540, "fine": 0, "released_t_s": None}
    assert err < 1e-3


def _tumble_drift(steps_per_period: int) -> float:
    sc = _scenario("pontani2023", sim={**MULTIRATE, "duration_s": 100.0, "control_period_s": 0.2,
                                       "coarse_steps_per_period": steps_per_period},
                   initial_state={"omega_body_degps": (20.0, 40.0, -30.0)},
                   vehicle={"jets": {"noise": False}, "landing_gear": "rigid"})
    result = Simulation(sc).run()
    inertia = result.physics.composite_inertia_body_kgm2()

    def energy(state):
        w = np.array(state["omega_body_radps"])
        return 0.5 * w @ (inertia * w)

    e0, e1 = energy(result.report["initial_state"]), energy(result.report["final_state"])
    return abs(e1 - e0) / e0


def test_coarse_steps_converge_at_fourth_order():
    """Torque-free tumble at (20, 40, -30) deg/s for 100 s: RK4 at 0.1 s and 0.05 s."""
    coarse, fine = _tumble_drift(2), _tumble_drift(4)
    print(f"tumble energy drift: 0.1 s {coarse:.2e}, 0.05 s {fine:.2e}, ratio {coarse / fine:.1f}")
    assert coarse > 1e-9  # measurable
    assert coarse / fine > 12.0  # 16 for fourth order


# ---- jet noise at the coarse step -------------------------------------------------------------

@pytest.mark.slow
def test_step_profiles_of_the_noise_have_the_exact_moments_of_its_samples():
    """The callbacks' integrals over a step of the Eq. (60) interpolant r and of r (t - a) equal
    those computed here on a fine grid (trapezoid rule: exact for r, within 1e-10 for r (t - a)
    on 2e5 points: its error falls as the square of the spacing), for steps that start and end between samples and past the
    window's ends; the linear profile a + b s built from them has the same two moments."""
    from mjlander.plant.callbacks import kernels as cb

    rng = np.random.default_rng(3)
    samples = np.ascontiguousarray(rng.uniform(-1.0, 1.0, size=(3, 400)))
    dt, t0 = 0.001, 0.0123
    knots = t0 + dt * np.arange(400)
    for a, b in [(0.0123, 0.0623), (0.05037, 0.08711), (0.2, 0.2004), (0.005, 0.02), (0.39, 0.45)]:
        for ch in range(3):
            m0, m1 = cb._moments(samples.ctypes.data, 3, 400, dt, t0, ch, a, b)
            grid = np.unique(np.r_[np.linspace(a, b, 200001), knots[(knots > a) & (knots < b)]])
            vals = np.interp(grid, knots, samples[ch])  # held at the ends like the plant
            assert m0 == pytest.approx(np.trapezoid(vals, grid), rel=1e-12, abs=1e-15), (a, b, ch)
            assert m1 == pytest.approx(np.trapezoid(vals * (grid - a), grid), rel=1e-9, abs=1e-16)
            h = b - a
            pa, pb = cb._profile(m0 / h, m1 / h**2, h, True)
            assert pa * h + pb * h**2 / 2 == pytest.approx(m0, rel=1e-12, abs=1e-15)
            assert pa * h**2 / 2 + pb * h**3 / 3 == pytest.approx(m1, rel=1e-9, abs=1e-16)


def _noise_window_impulses(stepping: str, windows: int) -> np.ndarray:
    """jet_05 held open with Eq. (60) noise: the noise impulse [N s] of each 50-ms window that the
    plant applies: 50-ms RK4 steps, each through the step's noise profile a + b s (multi-rate), or
    1-ms Euler steps, each with the noise sampled at its start (fixed, the open thrust less the
    blowdown)."""
    from mjlander.plant import callbacks as cb

    sc = _free_space(sim={"stepping": stepping, "duration_s": 1.0}, vehicle={"landing_gear": "rigid"})
    ph = Physics(PlantConfig.of(sc))
    jets = sc.vehicle.jets
    rng = np.random.default_rng(11)
    samples = np.ascontiguousarray(rng.uniform(-1.0, 1.0, size=(3, windows * 50 + 10)))
    jet = ph.index.jet_names.index("jet_05")
    channel = ph.jet_noise_channels()[jet]
    scale = jets.thrust0_N * jets.noise_fraction
    out = np.zeros(windows)
    ph.set_jet_noise(samples)
    with ph.callbacks():
        ph.set_state([2e6, 0, 0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0])
        ph.data.ctrl[ph.index.act_jets[jet]] = 1.0
        cf = ph.context.floats
        if stepping == "multirate":
            ph.set_integration("RK4", 0.05)
            for w in range(windows):
                ph.step(1)
                a, b = cf[cb.F.NOISE_A + channel], cf[cb.F.NOISE_B + channel]
                out[w] = scale * (a * 0.05 + b * 0.05**2 / 2.0)
        else:
            for w in range(windows):
                for _ in range(50):
                    t = float(ph.data.time)
                    mujoco.mj_step(ph.model, ph.data)
                    blowdown = jets.thrust0_N * math.exp(-t / jets.blowdown_time_s)
                    out[w] += (ph.jet_open_thrusts_N()[jet] - blowdown) * 0.001
    return out


@pytest.mark.slow
def test_noise_impulse_statistics_at_the_coarse_step_match_the_fine_step():
    """The noise impulse over 50-ms windows: zero mean and the variance of the interpolated samples,
    Var = (F0 f dt)^2 (n - 1/2) / 3 with n = 50 samples per window, at the coarse step (the step's
    profile carries the exact integral of the samples), and n / 3 at the 1-ms Euler step (point
    samples), each within the sampling error of 1500 windows."""
    jets = scenario_mod.load("pontani2023").vehicle.jets
    scale = jets.thrust0_N * jets.noise_fraction * jets.noise_sample_s
    n = round(0.05 / jets.noise_sample_s)
    windows = 1500
    for mode, expected in (("multirate", scale**2 * (n - 0.5) / 3), ("fixed", scale**2 * n / 3)):
        imp = _noise_window_impulses(mode, windows)
        var = float(np.var(imp))
        print(f"{mode}: 50-ms noise impulse variance {var:.4e} vs {expected:.4e} "
              f"({var / expected:.3f}), mean {np.mean(imp):.2e} N s")
        assert abs(var / expected - 1.0) < 4.0 * math.sqrt(2.0 / windows)  # 4 sigma of a variance
        assert abs(np.mean(imp)) < 4.0 * math.sqrt(expected / windows)


def test_blocked_noise_depends_on_the_seed_alone_not_on_the_window_moves():
    """The sample at each time is the same whichever ticks moved the window."""
    def sample_at(noise, t):
        k = round((t - noise.t0_s) / noise.sample_s)
        return noise.samples[:, k].copy()

    a = actuators.BlockedJetNoise(np.random.default_rng(5), 0.001, block_s=0.25)
    b = actuators.BlockedJetNoise(np.random.default_rng(5), 0.001, block_s=0.25)
    seen_a, seen_b = {}, {}
    t = 0.0
    for tick in [0.05] * 20 + [0.2] * 10 + [1.3, 0.05, 3.0]:  # b moves by other steps
        a.cover(t, tick)
        for u in np.arange(t, t + tick, 0.001)[::7]:
            seen_a[round(u, 6)] = sample_at(a, u)
        t += tick
    for t0, tick in [(0.0, 2.0), (2.0, 0.7), (2.7, 4.0)]:
        b.cover(t0, tick)
        for u in np.arange(t0, t0 + tick, 0.001):
            if round(u, 6) in seen_a:
                seen_b[round(u, 6)] = sample_at(b, u)
    assert len(seen_b) > 500
    for u, v in seen_b.items():
        np.testing.assert_array_equal(v, seen_a[u])


# ---- locked gear and its release --------------------------------------------------------------

class _Strokes:
    """Strut strokes and times at every tick (a Listener)."""

    def __init__(self):
        self.t, self.strokes, self.sim = [], [], None

    def on_start(self, sim):
        self.sim = sim

    def on_tick(self, t_s, sensors, command):
        self.t.append(t_s)
        self.strokes.append(self.sim.physics.strut_strokes_m())

    def on_step(self, t_s):
        pass

    def on_event(self, t_s, name, text):
        pass

    def on_finish(self, report):
        pass


@pytest.mark.slow
def test_gear_is_locked_in_flight_and_released_in_time_to_settle():
    """hover50: rigid struts in the coarse flight (< 1e-9 m of stroke); released once the vehicle
    could reach the ground within three ticks and five time constants of the slowest strut mode;
    at first contact the struts hold the quasi-static extension of the feet under the thrust
    acceleration a, m_foot a / k (a = g here: a hover), within 5 %."""
    sc = scenario_mod.load("hover50")
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, **MULTIRATE))
    rec = _Strokes()
    sim = Simulation(sc, listeners=[rec])
    rep = sim.run().report
    t, strokes = np.array(rec.t), np.array(rec.strokes)
    released = rep["stepping"]["released_t_s"]
    td = rep["touchdown"]["t_s"]
    settle = stepping.gear_settle_time_s(sim.physics)
    print(f"released at {released:.2f} s, touchdown {td:.2f} s, settle time {settle:.3f} s")
    assert np.max(np.abs(strokes[t < released])) < 1e-9
    assert td - released > settle
    m = sim.physics.model
    k = float(m.jnt_stiffness[sim.physics.index.struts[0].id])
    foot = float(m.body_mass[m.body("foot_1").id])
    g = sim.physics.gravity.mu / np.linalg.norm(rep["touchdown"]["r_pci_m"]) ** 2
    before = strokes[t < td][-1]
    print(f"strokes before contact {before}, quasi-static {-foot * g / k:.3e} m")
    np.testing.assert_allclose(before, -foot * g / k, rtol=0.05)


class _Flags(_Strokes):
    """MuJoCo's disable flags at every tick and at every step taken one at a time (a Listener)."""

    def on_tick(self, t_s, sensors, command):
        super().on_tick(t_s, sensors, command)
        self.flags = getattr(self, "flags", []) + [(t_s, int(self.sim.physics.model.opt.disableflags))]

    def on_step(self, t_s):
        self.step_flags = getattr(self, "step_flags", []) + [(t_s, int(self.sim.physics.model.opt.disableflags))]


@pytest.mark.slow
@pytest.mark.parametrize("name, constraint_off", [("hover50", True), ("cortes2021_landing", False)])
def test_the_quiet_pipeline_of_the_coarse_flight_changes_no_number(name, constraint_off, monkeypatch):
    """The coarse flight switches MuJoCo's sensors off, and its constraint stage where no constraint
    can act (not on cortes2021's limited gimbal hinges), and the release restores the flags exactly:
    a whole run (coarse flight, release, fine steps, touchdown, settling) gives the same report and
    the same final state, bit for bit, as with every stage on."""
    sc = scenario_mod.load(name)
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, **MULTIRATE))
    D = mujoco.mjtDisableBit
    rec = _Flags()
    quiet = Simulation(sc, listeners=[rec]).run()
    released = quiet.report["stepping"]["released_t_s"]
    compiled = int(Physics(PlantConfig.of(sc)).model.opt.disableflags)
    coarse = {f for t, f in rec.flags if t < released}
    assert all(f & D.mjDSBL_SENSOR for f in coarse)
    assert all(bool(f & D.mjDSBL_CONSTRAINT) == constraint_off for f in coarse)
    assert int(quiet.physics.model.opt.disableflags) == compiled  # settled on the ground: all on
    monkeypatch.setattr(stepping.Quieting, "pipeline", lambda self, on: None)
    loud = Simulation(sc).run()
    assert run_report.deterministic(quiet.report) == run_report.deterministic(loud.report)
    for field in ("qpos", "qvel", "act"):
        assert np.array_equal(getattr(quiet.physics.data, field), getattr(loud.physics.data, field))


def test_a_coast_with_the_actuation_stage_off_changes_no_number(monkeypatch):
    """A pontani2023 coast broken by a roll pulse at t = 2 s and a main-engine burn from 4 to 5 s:
    MuJoCo's actuation stage is off over the ticks where nothing can act (before the pulse, and
    once the lags have decayed to zero), on while anything does, and the run's report and final
    state are the same, bit for bit, as with the stage always on."""
    sc = _scenario("pontani2023", sim={**MULTIRATE, "duration_s": 40.0})
    ph_probe = Simulation(sc).physics
    on = [0.0] * len(ph_probe.index.jet_names)
    for j in _jet_pair_x(ph_probe):
        on[j] = 0.03
    commands = ([ActuatorCommand()] * 40 + [ActuatorCommand(jet_on_time_s=tuple(on))]
                + [ActuatorCommand()] * 39 + [ActuatorCommand(main_throttle=1.0)] * 20)
    rec = _Flags()
    quiet = Simulation(sc, controller=Script(commands), listeners=[rec]).run()
    off = [t for t, f in rec.step_flags if f & mujoco.mjtDisableBit.mjDSBL_ACTUATION]
    print(f"actuation off in {len(off)} of {len(rec.step_flags)} steps, from {off[0]:.2f} s")
    assert off[0] == pytest.approx(0.05) and not [t for t in off if 2.0 + 1e-6 < t <= 5.05]
    assert len(off) > len(rec.step_flags) / 2
    monkeypatch.setattr(stepping.Quieting, "actuation", lambda self, idle: None)
    loud = Simulation(sc, controller=Script(commands)).run()
    assert run_report.deterministic(quiet.report) == run_report.deterministic(loud.report)
    for field in ("qpos", "qvel", "act"):
        assert np.array_equal(getattr(quiet.physics.data, field), getattr(loud.physics.data, field))


# ---- stability guard ------------------------------------------------------------------------------

RK4_REAL_AXIS = 2.785293563405282  # |R(z)| = 1 on the negative real axis, z = lambda h (RK4)


def _strut(name="pontani2023"):
    ph = Physics(PlantConfig.of(scenario_mod.load(name)))
    return next(e for e in stepping.compliant_elements(ph, "multirate") if e.locked_in_flight)


def test_strut_stability_limits_match_the_linear_theory():
    """RK4: 2.7853 / |lambda_max| of m x'' + c x' + k x = 0 (overdamped: real roots); MuJoCo's
    Euler with implicit damping: stable while h^2 k - 2 h c - 4 m <= 0 (Jury's test on its
    two-by-two step map), h* = (c + sqrt(c^2 + 4 k m)) / k."""
    for name in ("pontani2023", "canuto2013", "cortes2021"):
        el = _strut(name)
        m, c, k = el.mass, el.damping, el.stiffness
        lam = (c + math.sqrt(c * c - 4.0 * m * k)) / (2.0 * m)
        rk4 = stepping.stability_limit("RK4", el)
        euler = stepping.stability_limit("Euler", el)
        print(f"{name}: m {m:.4f} kg, |lambda| {lam:.1f} 1/s, RK4 {rk4 * 1e3:.4f} ms, Euler {euler * 1e3:.2f} ms")
        assert rk4 == pytest.approx(RK4_REAL_AXIS / lam, rel=1e-9)
        assert euler == pytest.approx((c + math.sqrt(c * c + 4.0 * k * m)) / k, rel=1e-9)


def test_a_step_beyond_the_stability_limit_is_refused_at_load():
    sc = _scenario("pontani2023", sim={**FIXED, "integrator": "RK4", "timestep_s": 0.005})
    with pytest.raises(ScenarioError, match=r"sim.timestep_s: a 0.005-s RK4 step exceeds the "
                                            r"stability limit 0.002\d* s of joint strut_1"):
        Simulation(sc)
    # the coarse step is checked against what stays compliant in flight: the gimbal servos
    sc = _scenario("cortes2021", sim={**MULTIRATE, "control_period_s": 0.05})
    with pytest.raises(ScenarioError, match="coarse_steps_per_period.*joint gimbal"):
        Simulation(sc)
    Simulation(_scenario("cortes2021", sim={**MULTIRATE, "control_period_s": 0.05,
                                            "coarse_steps_per_period": 5}))


# ---- run-time guards ---------------------------------------------------------------------------

def test_an_unstable_strut_ends_the_run_in_error(monkeypatch):
    """With the load-time guard bypassed, RK4 at 5 ms (beyond the struts' 2.8-ms limit): the strokes
    grow until one leaves its range, and the run ends in error instead of a wrong answer."""
    monkeypatch.setattr(stepping, "check_stability", lambda physics, sc: None)
    sc = _scenario("pontani2023", sim={**FIXED, "integrator": "RK4", "timestep_s": 0.005,
                                       "duration_s": 60.0})
    rep = Simulation(sc).run().report
    print(rep["outcome"], rep["reason"])
    assert rep["outcome"] == "error"
    assert "stroke" in rep["reason"] and "beyond its range" in rep["reason"]
    assert rep["sim_time_s"] < 10.0


def _spinning_canuto(omega_radps: float, duration_s: float = 3.0) -> scenario_mod.Scenario:
    """canuto4000 in free space (no gravity, no air), its gear compliant from the start (the fixed
    reference), tumbling about body y: the feet are flung outward onto their extension stops."""
    return _scenario("canuto2013", sim={**FIXED, "duration_s": duration_s},
                     environment={"gravity_model": "none", "rotation": False,
                                  "atmosphere": {"model": "none"}},
                     initial_state={"omega_body_degps": [0.0, math.degrees(omega_radps), 0.0]})


def test_a_strut_held_on_its_stop_by_the_loads_is_no_error():
    """A tumble at 30 rad/s (what the PPO policy of the README's Gymnasium section did) holds each
    foot on its extension stop with ~3.6 kN: MuJoCo's soft limit yields 7.3 mm, seven times what
    a fixed 1-mm tolerance allowed, and the run is not an error. The yield is the soft stop's
    steady deflection, (1 - dmax) (timeconst dampratio)^2 times the force it holds over the strut's
    effective mass (MuJoCo's constraint law with solref (0.02, 1), solimp dmax 0.95), the force from
    the foot's circular motion written out: m_f w^2 |x_f| less the spring's k (0.05 + yield)."""
    result = Simulation(_spinning_canuto(30.0)).run()
    rep, ph = result.report, result.physics
    assert rep["outcome"] == "timeout", rep["reason"]
    m, d = ph.model, ph.data
    strut = ph.index.struts[0]
    past = float(strut.range[0]) - float(ph.strut_strokes_m()[0])
    assert 5e-3 < past < 1e-2  # several mm past the stop, in the steady state of the tumble
    w = np.linalg.norm(rep["final_state"]["omega_body_radps"])
    foot = m.body("foot_1").id
    com = d.subtree_com[ph.index.root]
    axis = d.xmat[ph.index.root].reshape(3, 3)[:, 0]  # the strut axis, body x (all four alike)
    x_foot = float(axis @ (d.xipos[foot] - com))  # < 0: below the CoM along the axis
    force = m.body_mass[foot] * w * w * abs(x_foot) - m.jnt_stiffness[strut.id] * (0.05 + past)
    solref, solimp = m.jnt_solref[strut.id], m.jnt_solimp[strut.id]
    expected = ((1.0 - solimp[1]) * (solref[0] * solref[1]) ** 2 * force
                * m.dof_invweight0[ph.index.strut_dofs[0]])
    print(f"past the stop {past * 1e3:.4f} mm, steady deflection {expected * 1e3:.4f} mm, w {w:.3f}")
    assert past == pytest.approx(expected, rel=2e-3)


def test_a_strut_past_its_stop_without_a_load_is_an_error():
    """The same plant at rest with a strut 3 cm past its extension stop: no load holds it there and
    it is not moving into the stop, so the soft stop allows its width (1 mm) only: an error. The
    same strut 0.5 mm past is within the width."""
    sc = _free_space()
    ph = Physics(PlantConfig.of(sc))
    ph.set_state([1e8, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    watch = stepping.StateWatch(ph, sc.sim.timestep_s, SimulationDiverged)
    lo = float(ph.index.struts[1].range[0])
    q = int(ph.index.struts[1].qposadr[0])
    for beyond, raises in ((5e-4, False), (3e-2, True)):
        ph.data.qpos[q] = lo - beyond
        with ph.callbacks():
            mujoco.mj_forward(ph.model, ph.data)
            if raises:
                with pytest.raises(SimulationDiverged, match="strut_2 stroke .* mm past its stop"):
                    watch.check()
            else:
                watch.check()


def test_energy_rising_in_free_flight_ends_the_run(monkeypatch):
    """StateWatch: a coast is quiet; the same coast with 1 mm/s added to the velocity (about 1e-6 of
    the energy scale) between two checks is an error."""
    sc = _scenario("pontani2023", sim={**MULTIRATE, "duration_s": 20.0})
    result = Simulation(sc).run()
    assert result.report["outcome"] == "timeout"
    ph = result.physics
    watch = stepping.StateWatch(ph, sc.sim.timestep_s, SimulationDiverged)
    with ph.callbacks():
        mujoco.mj_forward(ph.model, ph.data)
        watch.check()
        v = ph.data.qvel[ph.index.root_dof:ph.index.root_dof + 3]
        ph.data.qvel[ph.index.root_dof:ph.index.root_dof + 3] = v * (1.0 + 1e-3 / np.linalg.norm(v))
        ph.data.time += stepping.ENERGY_CHECK_S
        mujoco.mj_forward(ph.model, ph.data)
        with pytest.raises(SimulationDiverged, match="energy rose"):
            watch.check()


@pytest.mark.parametrize("tick_s", [0.05, 1.0])
@pytest.mark.parametrize("stepping_", ["fixed", "multirate"])
def test_a_free_fall_under_euler_is_no_error(stepping_, tick_s):
    """hover50's 50-m fall with the engines off: semi-implicit Euler's energy is off by h M g v (its
    velocity half a step late: ~24 J at 11 m/s, appearing at once where multi-rate hands RK4 over to
    Euler), inside the guard's bound; the run crashes, as it should."""
    sc = scenario_mod.load("hover50")
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, stepping=stepping_))
    rep = Simulation(sc, controller=Script([ActuatorCommand(tick_period_s=tick_s)] * 1000)).run().report
    assert rep["outcome"] == "crashed", rep["reason"]


# ---- tick periods ------------------------------------------------------------------------------

def test_pontani2023_ticks_at_its_duty_cycles_and_the_fixed_reference_every_period():
    sc = scenario_mod.load("pontani2023")
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=20.0))
    multi = Simulation(sc.with_overrides(sim=dataclasses.replace(sc.sim, **MULTIRATE))).run().report
    fixed = Simulation(sc.with_overrides(sim=dataclasses.replace(sc.sim, **FIXED))).run().report
    assert multi["gnc"]["calls"] == 100  # phase 1: a 0.2-s duty cycle
    assert fixed["gnc"]["calls"] == 400


def test_a_tick_period_that_is_not_a_whole_number_of_control_periods_is_an_error():
    sc = _free_space(sim={**MULTIRATE, "duration_s": 1.0})
    rep = Simulation(sc, controller=Script([ActuatorCommand(tick_period_s=0.07)])).run().report
    assert rep["outcome"] == "error" and "tick_period_s 0.07" in rep["reason"]


@pytest.mark.slow
def test_the_basilisk_benchmark_says_so_without_basilisk():
    """benchmarks/bench_peer_basilisk.py (the [peers] extra) skips with a message, exit 0."""
    import subprocess
    import sys

    from mjlander.paths import project_root

    bench = project_root() / "benchmarks" / "bench_peer_basilisk.py"
    code = ("import runpy, sys; sys.modules['Basilisk'] = None; "
            f"runpy.run_path({str(bench)!r}, run_name='__main__')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "Basilisk is not installed (pip install 'mjlander[peers]'); skipped" in done.stdout


# ---- many, coincident and near-tick edges ---------------------------------------------------------

def _scale_one(starts, duration_s=0.01):
    from mjlander.scenario.faults import Fault
    return tuple(Fault("jet_thrust_scale", "jets", start_s=s, duration_s=duration_s, magnitude=1.0)
                 for s in starts)


EDGE_CLASSES = {  # jet_thrust_scale at 1.0 (the plant unchanged), hover50 ticks every 0.05 s
    "many-1e-4-apart": [float(f"{i * 1e-4:.6g}") for i in range(450)],  # ends meet later onsets
    "coincident": [0.0113] * 30 + [0.0013 + 0.01] * 30,
    "at-a-tick": [0.05, 0.1, 0.15],
    "1e-12-after-a-tick": [0.05 + 1e-12, 0.1 + 1e-12, 0.15 - 1e-12],
    "sums-that-round": [0.1 * k + 0.01 * j for k in range(3) for j in range(10)],
}


@pytest.mark.slow
@pytest.mark.parametrize("case", EDGE_CLASSES)
def test_fault_edges_that_change_nothing_change_nothing(case):
    """Edges that meet (a fault's end at another's onset, computed from different sums), coincide,
    or fall on a tick or within round-off of one: the flight at thrust scale 1.0 is the flight
    without them. Before edges closer than `actuators.EDGE_RESOLUTION` of a tick were one edge,
    round-off cut steps of one ulp of the time (1.7e-18 s at 0.011 s), MuJoCo's arithmetic failed
    on them (bad accelerations) and 200 such faults ended in 'state not finite'."""
    base = _scenario("hover50", sim={"duration_s": 0.3})
    steps = []
    real_step = Physics.step

    def counting(self, n=1):
        steps.append(self.model.opt.timestep)
        real_step(self, n)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Physics, "step", counting)
        faulted = Simulation(base.with_overrides(faults=_scale_one(EDGE_CLASSES[case])), seed=0).run()
    plain = Simulation(base, seed=0).run()
    print(f"{case}: {len(steps)} step calls, shortest {min(steps):.3g} s; outcome "
          f"{faulted.report['outcome']}")
    assert faulted.report["outcome"] == plain.report["outcome"], faulted.report.get("reason")
    assert min(steps) > actuators.EDGE_RESOLUTION * base.sim.control_period_s
    for key in ("r_pci_m", "v_pci_mps"):
        got, want = (np.array(r.report["final_state"][key]) for r in (faulted, plain))
        # the steps cut differently: Euler's local error at these steps, far below a micrometre
        assert np.linalg.norm(got - want) < 1e-6, (key, got - want)


def test_edge_times_merge_a_faults_round_off_and_keep_a_commands_times():
    from mjlander.sim.faults import FaultEdge
    E, noop = actuators.Edge, (lambda p: None)
    f = [FaultEdge(0.02 + 1e-14, noop), FaultEdge(0.05 - 1e-14, noop), FaultEdge(1e-15, noop),
         FaultEdge(0.03, noop), FaultEdge(0.03 + 1e-13, noop)]
    edges = [E(0.02, 0, 1.0), E(0.05 - 1e-14, 1, 0.0)] + f
    groups = actuators.edge_times(edges, 0.05)
    assert [(t, [edges.index(e) for e in now]) for t, now in groups] == [
        (0.0, [4]), (0.02, [0, 2]), (0.03, [5, 6]), (0.05 - 1e-14, [1, 3]), (0.05, [])]
    assert actuators.edge_times([], 0.05) == [(0.05, [])]

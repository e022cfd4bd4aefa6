"""Work-precision beside Basilisk, the same work in both simulators in one process.

    pip install 'mjlander[peers]'            # Basilisk (bsk); without it this script says so and exits
    python benchmarks/bench_peer_basilisk.py [--repeat 3] [--plot docs/work_precision.png]

Coast: the 377-s pontani2023 coast from periselene (LP165P zonals J2..J30, the same normalised
coefficients handed to Basilisk's spherical-harmonics model), both simulators scored against
scipy DOP853 at rtol 1e-13 of r'' = g(r) from the same inertial state; a zonal field is symmetric
about the spin axis, so the Moon's rotation (on in mjlander, whose world turns with it; off in
Basilisk) does not change the motion. CPU: the process's user + system time of construction and
run, median of ``--repeat`` interleaved runs.

Per step: the CPU of one 50-ms RK4 step of the coast's plant (gear locked, no ground contact),
with every pipeline stage on and with the stages that cannot act in coarse flight off
(`mjlander.sim.stepping.Quieting.pipeline` and, nothing acting in a coast, `actuation`: the
default), with the
struts removed, and MuJoCo's mj_step without
the compiled callbacks: the floor of a step, beside each simulator's CPU per step all in.

Powered: 200 s at full thrust from rest in free space, 4730 N at c = 3000 m/s from 1283 kg; each
simulator's velocity gain against Tsiolkovsky with its own propellant use (mjlander's engine builds
up over its 10-ms lag; Basilisk's thruster switches on at once) and its propellant against the
analytic mass flow.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import statistics
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

try:
    from Basilisk.architecture import messaging
    from Basilisk.simulation import fuelTank, gravityEffector, spacecraft, thrusterDynamicEffector
    from Basilisk.utilities import SimulationBaseClass, macros, simIncludeThruster
except ImportError:
    print("bench_peer_basilisk: Basilisk is not installed (pip install 'mjlander[peers]'); skipped")
    sys.exit(0)

from mjlander_controllers.api import ActuatorCommand
from mjlander import scenario
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.sim.stepping import Quieting, lock_gear
from mjlander.sim.simulation import Simulation

COAST_S = 377.0  # Pontani 2023 Table 3: mean time of flight
BURN_S = 200.0
G0 = 9.80665  # [m/s^2] standard gravity (Basilisk's Isp)


# ---- the coast ---------------------------------------------------------------------------------

def coast_scenario(**sim) -> scenario.Scenario:
    sc = scenario.load("pontani2023")
    sc = sc.with_overrides(controller=scenario.ControllerSpec("none"))
    return sc.with_overrides(sim=dataclasses.replace(sc.sim, **{"duration_s": COAST_S, **sim}))


def reference_coast(sc: scenario.Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Initial (r, v) in pci and the DOP853 (rtol 1e-13) position at COAST_S."""
    ph = Physics(PlantConfig.of(sc))
    init = sc.initial_state.build(ph.planet, ph.gravity.mu, ph.rotation_radps)
    spin = ph.rotation_radps

    def rhs(t, y):
        c, s = math.cos(spin * t), math.sin(spin * t)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return np.r_[y[3:], rot @ ph.gravity.acceleration(rot.T @ y[:3])]

    y0 = np.r_[init.r_pci_m, init.v_pci_mps]
    sol = solve_ivp(rhs, (0.0, COAST_S), y0, method="DOP853", rtol=1e-13, atol=1e-9)
    return np.asarray(init.r_pci_m), np.asarray(init.v_pci_mps), sol.y[:3, -1]


def mjlander_coast(sc: scenario.Scenario) -> tuple[float, np.ndarray]:
    c0 = time.process_time()
    rep = Simulation(sc).run().report
    cpu = time.process_time() - c0
    assert rep["outcome"] == "timeout" and abs(rep["sim_time_s"] - sc.sim.duration_s) < 1e-6, rep["reason"]
    return cpu, np.array(rep["final_state"]["r_pci_m"])


def _moon(gravity) -> gravityEffector.GravBodyData:
    """The Moon at the origin, not turning, with mjlander's field (zonal J2..J30 of LP165P)."""
    body = gravityEffector.GravBodyData()
    body.planetName, body.mu, body.radEquator, body.isCentralBody = "moon", gravity.mu, gravity.r_ref, True
    harmonics = gravityEffector.SphericalHarmonicsGravityModel()
    n = gravity.degree
    harmonics.cBar = [[float(gravity.c_nm[d, m]) for m in range(d + 1)] for d in range(n + 1)]
    harmonics.sBar = [[float(gravity.s_nm[d, m]) for m in range(d + 1)] for d in range(n + 1)]
    harmonics.muBody, harmonics.radEquator, harmonics.maxDeg = gravity.mu, gravity.r_ref, n
    body.gravityModel = harmonics
    return body


def _spacecraft(sim, step_s: float, mass_kg: float, r0, v0) -> spacecraft.Spacecraft:
    proc = sim.CreateNewProcess("dynamics")
    proc.addTask(sim.CreateNewTask("step", macros.sec2nano(step_s)))
    sc = spacecraft.Spacecraft()
    sc.hub.mHub = mass_kg
    sc.hub.IHubPntBc_B = np.diag([1600.0, 819.0, 819.0]).tolist()  # the Peregrine's (README)
    sc.hub.r_CN_NInit = np.reshape(r0, (3, 1)).tolist()
    sc.hub.v_CN_NInit = np.reshape(v0, (3, 1)).tolist()
    sim.AddModelToTask("step", sc)
    return sc


def basilisk_coast(step_s: float, gravity, r0, v0) -> tuple[float, np.ndarray]:
    """Basilisk's spacecraft with its default integrator, RK4, at step_s."""
    c0 = time.process_time()
    sim = SimulationBaseClass.SimBaseClass()
    sc = _spacecraft(sim, step_s, 1283.0, r0, v0)
    moon = _moon(gravity)
    sc.gravField.gravBodies = spacecraft.GravBodyVector([moon])
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(COAST_S))
    sim.ExecuteSimulation()
    cpu = time.process_time() - c0
    r = np.array(sc.dynManager.getStateObject(sc.hub.nameOfHubPosition).getState()).ravel()
    return cpu, r


def coast(repeat: int) -> dict:
    """The coast table; returns {(setting, step): (position error [m], median CPU [s])}."""
    base = coast_scenario()
    r0, v0, r_ref = reference_coast(base)
    gravity = Physics(PlantConfig.of(base)).gravity
    settings = [
        ("mjlander before multi-rate (fixed Euler)", 1e-3, dict(stepping="fixed")),
        ("mjlander fixed RK4", 2e-3, dict(stepping="fixed", integrator="RK4", timestep_s=0.002)),
        ("mjlander fixed RK4", 5e-3, dict(stepping="fixed", integrator="RK4", timestep_s=0.005)),
        ("mjlander default (multi-rate RK4)", 0.05, {}),
        ("mjlander multi-rate RK4", 0.01, dict(coarse_steps_per_period=5)),
        ("mjlander multi-rate RK4", 0.1, dict(control_period_s=0.1)),
    ]
    runs: dict[tuple[str, float], list] = {}
    refused = {}
    mjlander_coast(coast_scenario(duration_s=1.0))  # compile and cache before timing
    for _ in range(repeat):
        for name, h, sim in settings:
            try:
                result = mjlander_coast(coast_scenario(**sim))
            except scenario.ScenarioError as exc:
                refused[(name, h)] = str(exc).split(": ", 2)[-1]
                continue
            runs.setdefault((name, h), []).append(result)
        for h in (0.01, 0.05, 0.1):
            runs.setdefault(("Basilisk RK4", h), []).append(basilisk_coast(h, gravity, r0, v0))
    print(f"\nCoast {COAST_S:g} s from periselene, LP165P J2..J30, vs DOP853 rtol 1e-13 "
          f"({repeat} runs each, interleaved)")
    print(f"| setting | step | position error | CPU (median) |\n|---|---:|---:|---:|")
    cpu_of, out = {}, {}
    for (name, h), values in runs.items():
        cpus = [c for c, _ in values]
        err = float(np.linalg.norm(values[-1][1] - r_ref))
        cpu_of[(name, h)] = statistics.median(cpus)
        out[(name, h)] = (err, cpu_of[(name, h)])
        print(f"| {name} | {h * 1e3:g} ms | {err:.2g} m | {cpu_of[(name, h)]:.3f} s |")
    for (name, h), why in refused.items():
        print(f"| {name} | {h * 1e3:g} ms | refused at load: {why} | — |")
    ours, theirs = cpu_of[("mjlander default (multi-rate RK4)", 0.05)], cpu_of[("Basilisk RK4", 0.05)]
    print(f"\nBasilisk RK4 50 ms / mjlander default: {theirs / ours:.2f}x (CPU); Basilisk 10 ms / "
          f"mjlander default {cpu_of[('Basilisk RK4', 0.01)] / ours:.2f}x")
    field = np.linalg.norm(gravity.acceleration(r0) - _basilisk_field(gravity, r0))
    print(f"the two fields at the initial point differ by {field:.2g} m/s^2 "
          f"(|g| {np.linalg.norm(gravity.acceleration(r0)):.4f})")
    return out


def _coarse_plant(sc: scenario.Scenario, quiet: bool, callbacks: bool):
    """The plant as a coast flies it far from the ground: gear locked, RK4 at 50 ms, no ground
    contact, the pipeline quieted (sensors, constraints and, nothing acting, actuation off) or
    not; the compiled callbacks installed or not."""
    ph = Physics(PlantConfig.of(sc))
    init = sc.initial_state.build(ph.planet, ph.gravity.mu, ph.rotation_radps)
    ph.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
    lock_gear(ph, True)
    ph.set_integration("RK4", 0.05)
    ph.set_ground_contact(False)
    quieting = Quieting(ph)
    quieting.pipeline(quiet)
    quieting.actuation(quiet and quieting.actuation_idle())
    return ph, ph.callbacks() if callbacks else contextlib.nullcontext()


def per_step(repeat: int, nstep: int = 2000) -> dict[str, float]:
    """CPU per 50-ms RK4 step of the coast's plant [us], median of 5 x repeat interleaved runs of
    nstep steps: with and without the quieted pipeline, with the struts removed as well (rigid
    gear), and MuJoCo's mj_step without the callbacks (gravity, thrust, frame terms)."""
    base = coast_scenario()
    rigid = base.with_overrides(vehicle=dataclasses.replace(base.vehicle, landing_gear="rigid"))
    cases = {"coarse step, every stage on": (base, False, True),
             "coarse step, quiet pipeline (the default)": (base, True, True),
             "coarse step, quiet, struts removed (rigid gear)": (rigid, True, True),
             "mj_step alone, quiet, no callbacks": (base, True, False)}
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(5 * repeat):
        for name, (sc, quiet, callbacks) in cases.items():
            ph, installed = _coarse_plant(sc, quiet, callbacks)
            with installed:
                c0 = time.process_time()
                ph.step(nstep)
                times[name].append((time.process_time() - c0) / nstep * 1e6)
    out = {k: statistics.median(v) for k, v in times.items()}
    print(f"\nCPU per 50-ms RK4 step of the coast's plant ({5 * repeat} interleaved runs of {nstep})")
    print("| plant | CPU per step |\n|---|---:|")
    for name, us in out.items():
        print(f"| {name} | {us:.2f} us |")
    return out


def plot(rows: dict, path: str) -> None:
    """Work-precision: position error against CPU, one marker per setting (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    styles = {"Basilisk": ("s", "tab:orange"), "fixed": ("^", "tab:gray"),
              "default": ("o", "tab:blue"), "multi-rate": ("o", "tab:blue")}  # first match
    for k, ((name, h), (err, cpu)) in enumerate(sorted(rows.items(), key=lambda r: r[1][1])):
        marker, color = next(v for key, v in styles.items() if key in name)
        label = ("Basilisk" if "Basilisk" in name else "default" if "default" in name
                 else "fixed" if "fixed" in name else "multi-rate")
        ax.loglog(cpu, max(err, 1e-12), marker, color=color, ms=9 if label == "default" else 6)
        below = label == "Basilisk" or (label != "default" and k % 2)
        ax.annotate(f"{label} {h * 1e3:g} ms", (cpu, max(err, 1e-12)), textcoords="offset points",
                    xytext=(-10, -13) if below else (-10, 7), fontsize=7)
    ax.set_ylim(1e-10, 10.0)
    for level, label in ((1.0, "1 m"), (1e-3, "1 mm")):
        ax.axhline(level, color="0.8", lw=0.8, zorder=0)
        ax.text(ax.get_xlim()[0], level, f" {label}", va="bottom", fontsize=7, color="0.5")
    ax.set_xlabel("CPU per 377-s coast [s]")
    ax.set_ylabel("position error vs DOP853 [m]")
    ax.set_title("pontani2023 coast, LP165P J2..J30: mjlander (circles: multi-rate) and Basilisk",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"plot: {path}")


def _basilisk_field(gravity, r) -> np.ndarray:
    harmonics = _moon(gravity).gravityModel
    harmonics.initializeParameters()
    return np.array(harmonics.computeField(np.reshape(r, (3, 1)), gravity.degree, True)).ravel()


# ---- the burn ------------------------------------------------------------------------------------

class FullThrust:
    """Main engine at full throttle, a tick per simulated second."""

    def reset(self, vehicle, control_period_s, seed):
        self.tick = max(1, round(1.0 / control_period_s)) * control_period_s

    def step(self, t_s, sensors):
        return ActuatorCommand(main_throttle=1.0, tick_period_s=self.tick)


def _tsiolkovsky(c: float, m0: float, m1: float) -> float:
    return c * math.log(m0 / m1)


def mjlander_burn(stepping: str) -> dict:
    sc = scenario.load("pontani2023")
    sc = sc.with_overrides(
        environment=dataclasses.replace(sc.environment, gravity_model="none", rotation=False),
        sim=dataclasses.replace(sc.sim, duration_s=BURN_S, stepping=stepping))
    c0 = time.process_time()
    rep = Simulation(sc, controller=FullThrust()).run().report
    cpu = time.process_time() - c0
    eng = sc.vehicle.main_engine
    m0, m1 = rep["initial_state"]["mass_kg"], rep["final_state"]["mass_kg"]
    dv = float(np.linalg.norm(np.subtract(rep["final_state"]["v_pci_mps"], rep["initial_state"]["v_pci_mps"])))
    tau = eng.time_constant_s
    used = eng.thrust_N / eng.exhaust_velocity_mps * (BURN_S - tau * (1.0 - math.exp(-BURN_S / tau)))
    return {"cpu": cpu, "dv": dv, "dv_err": dv / _tsiolkovsky(eng.exhaust_velocity_mps, m0, m1) - 1.0,
            "mass_err": (m0 - m1) / used - 1.0}


def basilisk_burn(step_s: float) -> dict:
    thrust, c, m0, prop = 4730.0, 3000.0, 1283.0, 750.0  # the Peregrine (assets/peregrine)
    c0 = time.process_time()
    sim = SimulationBaseClass.SimBaseClass()
    sc = _spacecraft(sim, step_s, m0 - prop, [1.0e8, 0.0, 0.0], [0.0, 0.0, 0.0])
    factory = simIncludeThruster.thrusterFactory()
    factory.create("Blank_Thruster", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], MaxThrust=thrust,
                   steadyIsp=c / G0, MinOnTime=0.0)
    thrusters = thrusterDynamicEffector.ThrusterDynamicEffector()
    factory.addToSpacecraft("engine", thrusters, sc)
    tank = fuelTank.FuelTank()
    model = fuelTank.FuelTankModelConstantVolume()
    model.propMassInit, model.r_TcT_TInit, model.radiusTankInit = prop, [[0.0], [0.0], [0.0]], 0.5
    tank.setTankModel(model)
    tank.setR_TB_B([[0.0], [0.0], [0.0]])
    sc.addStateEffector(tank)
    tank.addThrusterSet(thrusters)
    cmd = messaging.THRArrayOnTimeCmdMsgPayload()
    cmd.OnTimeRequest = [BURN_S]
    msg = messaging.THRArrayOnTimeCmdMsg().write(cmd)
    thrusters.cmdsInMsg.subscribeTo(msg)
    for module in (tank, thrusters):
        sim.AddModelToTask("step", module)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(BURN_S))
    sim.ExecuteSimulation()
    cpu = time.process_time() - c0
    v = np.array(sc.dynManager.getStateObject(sc.hub.nameOfHubVelocity).getState()).ravel()
    used = prop - tank.fuelTankOutMsg.read().fuelMass
    dv = float(np.linalg.norm(v))
    return {"cpu": cpu, "dv": dv, "dv_err": dv / _tsiolkovsky(c, m0, m0 - used) - 1.0,
            "mass_err": used / (thrust / c * BURN_S) - 1.0}


def burn(repeat: int) -> None:
    rows: dict[str, list[dict]] = {}
    for _ in range(repeat):
        for stepping in ("fixed", "multirate"):
            rows.setdefault(f"mjlander {stepping}", []).append(mjlander_burn(stepping))
        for h in (0.01, 0.05):
            rows.setdefault(f"Basilisk RK4 {h * 1e3:g} ms", []).append(basilisk_burn(h))
    print(f"\nBurn {BURN_S:g} s at 4730 N, c = 3000 m/s, 1283 kg, free space ({repeat} runs each)")
    print("| setting | Δv [m/s] | Δv vs Tsiolkovsky | propellant vs analytic | CPU (median) |")
    print("|---|---:|---:|---:|---:|")
    for name, values in rows.items():
        last = values[-1]
        print(f"| {name} | {last['dv']:.6f} | {last['dv_err']:+.1e} | {last['mass_err']:+.1e} | "
              f"{statistics.median(v['cpu'] for v in values):.3f} s |")


def main() -> None:
    p = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--plot", metavar="PNG", help="also the work-precision plot (matplotlib)")
    args = p.parse_args()
    rows = coast(args.repeat)
    steps = per_step(args.repeat)
    for (name, h), (_, cpu) in rows.items():
        if h == 0.05 and ("Basilisk" in name or "default" in name):
            print(f"{name}, 50 ms: {cpu / (COAST_S / h) * 1e6:.1f} us per step all in")
    print(f"(mjlander's plant step alone: {steps['coarse step, quiet pipeline (the default)']:.1f} us; "
          f"1.5x faster than Basilisk's 50-ms coast would need "
          f"{rows[('Basilisk RK4', 0.05)][1] / 1.5 / (COAST_S / 0.05) * 1e6:.1f} us per step all in)")
    burn(args.repeat)
    if args.plot:
        plot(rows, args.plot)


if __name__ == "__main__":
    main()

"""Guidance-and-control runtime of the pontani2023 stack: per call and per whole run.

    python benchmarks/pontani2023_gnc_timing.py [--seeds 0 1 2] [--reps 3]

Each run is the pontani2023 scenario (seed k; seed 0 is `mjlander run pontani2023`). Per call: the
time the plugin spends in ``step()`` (the loop's ``Simulation.gnc_wall_s``: guidance, attitude law
and PWM), split into phase-1 ticks with a guidance solve (Eq. 33), the other phase-1 ticks, and phase-2
ticks. Whole run: the report's wall time, beside the same flight with the ``none`` controller's
plant cost subtracted out (the plant alone, same number of steps: a coast of the same duration).
Pontani et al. (2023) Table 5: 247.2 s mean per run in MATLAB on an Intel i7 at 1.30 GHz.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import statistics
import time

import numpy as np

from mjlander_controllers.pontani2023 import guidance_phase1 as g1
from mjlander import scenario
from mjlander.plant.planets import MOON
from mjlander.sim.simulation import Listener, Simulation


class Ticks(Listener):
    def __init__(self):
        self.rows = []

    def on_start(self, sim):
        self.sim = sim

    def on_tick(self, t_s, sensors, command):
        tel = command.telemetry
        self.rows.append((tel["phase"], tel["guidance_solve"], self.sim.gnc_wall_s,
                          command.main_throttle, t_s))


def _stats(xs: list[float]) -> str:
    if not xs:
        return "n = 0"
    a = np.array(xs) * 1e6
    return (f"n = {len(a):5d}, mean {a.mean():7.1f} us, median {np.median(a):7.1f} us, "
            f"p99 {np.percentile(a, 99):7.1f} us, max {a.max():7.1f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--reps", type=int, default=3, help="repeats of each run (best wall time kept)")
    args = ap.parse_args()
    sc = scenario.load("pontani2023")
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    solve, p1, p2, walls, coast_walls, gnc_totals, sims = [], [], [], [], [], [], []
    for seed in args.seeds:
        best = None
        for _ in range(args.reps):
            ticks = Ticks()
            rep = Simulation(sc, seed=seed, listeners=[ticks]).run().report
            if best is None or rep["wall_time_s"] < best[0]["wall_time_s"]:
                best = (rep, ticks)
        rep, ticks = best
        walls.append(rep["wall_time_s"])
        sims.append(rep["sim_time_s"])
        gnc_totals.append(sum(r[2] for r in ticks.rows))
        for phase, solved, dt, _, _ in ticks.rows:
            (solve if solved else p1 if phase == 1.0 else p2).append(dt)
        period = sc.sim.control_period_s
        burn = sum(r[3] for r in ticks.rows) * period  # main engine on-time [s] (to touchdown)
        main_kg = burn * sc.vehicle.main_engine.thrust_N / sc.vehicle.main_engine.exhaust_velocity_mps
        t2 = next(r[4] for r in ticks.rows if r[0] == 2.0)
        print(f"seed {seed}: phase 1 ends at {t2:.2f} s; main engine on {burn:.2f} s ({main_kg:.1f} kg); "
              f"side jets {rep['propellant_used_kg'] - main_kg:.1f} kg of {rep['propellant_used_kg']:.1f} kg")
        coast = sc.with_overrides(controller=scenario.ControllerSpec("none", {}),
                                  sim=dataclasses.replace(sc.sim, duration_s=rep["sim_time_s"]))
        coast_walls.append(min(Simulation(coast, seed=seed).run().report["wall_time_s"]
                               for _ in range(args.reps)))
        print(f"seed {seed}: {rep['outcome']}, simulated {rep['sim_time_s']:.1f} s in "
              f"{rep['wall_time_s']:.2f} s wall (best of {args.reps}); GNC {gnc_totals[-1]:.2f} s "
              f"in {len(ticks.rows)} calls; the same flight time coasting with 'none': "
              f"{coast_walls[-1]:.2f} s")
    print("per call (time inside Pontani2023.step):")
    print(f"  phase 1, with a guidance solve (Eq. 33)  {_stats(solve)}")
    print(f"  phase 1, attitude/PWM only              {_stats(p1)}")
    print(f"  phase 2 (steps 1-7, attitude, PWM)       {_stats(p2)}")
    # one solve from the nominal initial state, repeated (the paper: fsolve, 'of order 0.01 s')
    init = sc.initial_state.build(MOON, MOON.mu_m3ps2, MOON.rotation_radps)
    fs = g1.project(init.r_pci_m, init.v_pci_mps)
    a_T = g1.mean_thrust_acceleration(4730.0 / 1283.0, 3000.0, 1.0)
    g = MOON.mu_m3ps2 / (fs.x_m ** 2 + fs.z_m ** 2)
    guess = g1.initial_guess(fs.vy_mps, MOON.rotation_radps * MOON.radius_m, a_T, math.pi,
                             math.radians(120.0))
    n, t0 = 200, time.perf_counter()
    for _ in range(n):
        _, ok, nfev = g1.solve(fs.vector, a_T, g, MOON.radius_m + 50.0,
                               MOON.rotation_radps * MOON.radius_m, guess)
    print(f"one phase-1 solve from the nominal initial state: {(time.perf_counter() - t0) / n * 1e3:.2f} "
          f"ms ({nfev} evaluations of the closed form)")
    print(f"whole run: wall {statistics.mean(walls):.2f} s mean over {len(walls)} seed(s), of which "
          f"GNC {statistics.mean(gnc_totals):.2f} s; plant alone (coast) {statistics.mean(coast_walls):.2f} s; "
          f"paper (MATLAB, Table 5): 247.2 s")


if __name__ == "__main__":
    main()

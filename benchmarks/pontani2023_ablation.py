"""The pontani2023 campaign's first runs with controller parameters changed: which of the deviations
D2-D5 (controllers/pontani2023/controller.py) the landing needs.

    python benchmarks/pontani2023_ablation.py -n 10 --set pwm_impulse_carry=false
    python benchmarks/pontani2023_ablation.py -n 10 --scenario pontani2023_as_printed

Run k draws exactly what run k of ``mjlander mc SCENARIO --seed S`` draws (same dispersions, same jet
noise), so a row here is that campaign row with the parameters changed. Each row: outcome, touchdown
vertical and horizontal speed, tilt, time, mass, and the state at the start of phase 2.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp

import numpy as np

from mjlander import campaign, scenario
from mjlander.sim.simulation import Listener, Simulation


class PhaseTwoStart(Listener):
    """The state at the first phase-2 tick: altitude, vertical and horizontal speed relative to the
    ground, misalignment, rate magnitude."""

    def __init__(self, rotation_radps: float, radius_m: float):
        self.w, self.R, self.start = rotation_radps, radius_m, None

    def on_tick(self, t_s, s, command):
        if self.start is None and command.telemetry.get("phase") == 2.0:
            r = s.r_pci_m
            up = r / np.linalg.norm(r)
            v = s.v_pci_mps - np.cross([0.0, 0.0, self.w], r)
            vu = float(v @ up)
            self.start = (t_s, float(np.linalg.norm(r)) - self.R, vu, float(np.linalg.norm(v - vu * up)),
                          command.telemetry["misalignment_deg"],
                          float(np.degrees(np.linalg.norm(s.omega_body_radps))))


def one(job: tuple[str, int, int, dict]) -> tuple:
    name, seed, k, over = job
    sc = scenario.load(name)
    sc = sc.with_overrides(controller=scenario.ControllerSpec(
        sc.controller.name, {**sc.controller.params, **over}))
    rng, sim_seed = campaign.run_seeds(seed, k)
    run_sc = scenario.apply_values(sc, campaign.draw(sc, rng))
    sim = Simulation(run_sc, seed=sim_seed)
    planet = sim.physics.planet
    start = PhaseTwoStart(sim.physics.rotation_radps, planet.radius_m)
    sim.listeners = (start,)
    rep = sim.run().report
    td = rep["touchdown"] or {}
    v = td.get("com_velocity_surface_mps", {})
    return (k, rep["outcome"], v.get("vertical", np.nan), v.get("horizontal", np.nan),
            td.get("tilt_deg", np.nan), td.get("t_s", np.nan), td.get("mass_kg", np.nan), start.start,
            sim.controller.solver_failures)


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--scenario", default="pontani2023")
    ap.add_argument("-n", "--runs", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0, help="campaign seed")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=JSON",
                    help="a controller parameter, value in JSON (true, 5.0, \"all\")")
    args = ap.parse_args()
    over = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    jobs = [(args.scenario, args.seed, k, over) for k in range(args.runs)]
    with mp.Pool(args.workers) as pool:
        rows = pool.map(one, jobs)
    for k, outcome, vz, vh, tilt, tf, mf, st, fails in rows:
        p2 = (f"phase 2 from t = {st[0]:.1f} s: h {st[1]:.1f} m, v_up {st[2]:+.2f}, v_hor {st[3]:.2f} "
              f"m/s, misalignment {st[4]:.1f} deg, |omega| {st[5]:.1f} deg/s" if st else "no phase 2")
        print(f"{k:3d} {outcome:13s} v_up {vz:+.2f} v_hor {vh:.2f} m/s tilt {tilt:4.1f} deg "
              f"t {tf:.1f} s m {mf:.1f} kg solver failures {fails} | {p2}")
    landed = sum(r[1] == "landed" for r in rows)
    print(f"{args.scenario} {over or ''}: landed {landed}/{len(rows)}")


if __name__ == "__main__":
    main()

"""The canuto2013 nominal run, measured along the way: drag, Eq. (42)'s |B_z a_bx|, the commanded
angular acceleration (Eq. 41), tilt, Eq. (32)'s mu, the propellant; and the cut-off values beside
Canuto (2013) Tab. 1. Prints Markdown (the nominal section of reports/canuto2013_mc.md).

    python benchmarks/canuto2013_nominal.py [--scenario canuto2013] [--seed 0]
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from mjlander import scenario
from mjlander.papers.canuto2013 import lateral_thrust_vertical_acceleration
from mjlander.sim.simulation import Listener, Simulation


class Probe(Listener):
    """Per control tick, from the plant's truth: height, speed, drag [N], the vertical acceleration
    of the thrusters' lateral force |B_z a_bx| [m/s^2] (Eq. 42), and the controller's telemetry."""

    def __init__(self):
        self.rows: list[dict] = []

    def on_start(self, sim):
        self.ph = sim.physics

    def on_tick(self, t_s, sensors, command):
        ph = self.ph
        self.rows.append({"t": t_s, "h": ph.altitude_m(), "speed": ph.speed_mps(),
                          "drag": float(np.linalg.norm(ph.aero_force_pcpf_N())),
                          "bz_abx": lateral_thrust_vertical_acceleration(ph), **command.telemetry})


def fly(sc, seed: int) -> tuple[dict, list[dict]]:
    probe = Probe()
    report = Simulation(sc, seed=seed, listeners=[probe]).run().report
    return report, [r for r in probe.rows if "tilt_rad" in r]


def cutoff_line(label: str, rep: dict) -> str:
    c = rep["engine_cutoff"]
    v = c["com_velocity_surface_mps"]
    td = rep["touchdown"]["com_velocity_surface_mps"]
    return (f"| {label} | {c['t_s']:.1f} | {math.radians(c['tilt_deg']):.4f} | {v['horizontal']:.3f} | "
            f"{v['vertical']:.2f} | {c['pad_clearance_m']:.2f} | {rep['outcome']} | {td['vertical']:.2f} | "
            f"{rep['propellant_used_kg']:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--scenario", default="canuto2013")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sc = scenario.load(args.scenario)
    rep, rows = fly(sc, args.seed)
    no_drag = sc.with_overrides(vehicle=dataclasses.replace(
        sc.vehicle, aero=dataclasses.replace(sc.vehicle.aero, drag_coefficient=0.0)))
    rep0, _ = fly(no_drag, args.seed)
    col = lambda k: np.array([r[k] for r in rows])  # noqa: E731
    drag, m = col("drag"), rep["initial_state"]["mass_kg"]
    print(f"Nominal run `{args.scenario}`, seed {args.seed}.\n")
    print("| | cut-off t [s] | tilt q_f [rad] | v_f horizontal [m/s] | v_z [m/s] | pad clearance [m] "
          "| outcome | touchdown v_z [m/s] | propellant [kg] |")
    print("|---|---:|---:|---:|---:|---:|---|---:|---:|")
    print("| Tab. 1 target (max) | | 0.02 | 0.5 | | | | | |")
    print(cutoff_line("ours", rep))
    print(cutoff_line("ours, drag off", rep0))
    k = int(np.argmax(drag))
    print(f"\n| quantity along the run | value |\n|---|---:|")
    print(f"| drag at the start (h = {rows[0]['h']:.0f} m, {rows[0]['speed']:.0f} m/s) [N] | {drag[0]:.0f} |")
    print(f"| peak drag [N] (t = {rows[k]['t']:.1f} s) | {drag[k]:.0f} |")
    print(f"| peak drag / (m0 g) | {drag[k] / (m * 3.72):.4f} |")
    print(f"| max Eq. (42) abs(B_z a_bx) [m/s^2] (bound 0.02) | {col('bz_abx').max():.4f} |")
    print(f"| max abs(commanded angular acceleration) [rad/s^2] (Eq. 41 bound 1) | "
          f"{np.abs(np.c_[col('u_x0'), col('u_x1')]).max():.3f} |")
    print(f"| max tilt [rad] (Eq. 60 bound pi/4) | {col('tilt_rad').max():.3f} |")
    print(f"| mu = u_z/g of the guidance, max (Eq. 32 bound 1) | {col('mu').max():.3f} |")


if __name__ == "__main__":
    main()

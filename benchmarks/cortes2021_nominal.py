"""Cortes-Martinez 2021 nominal run with histories: the truth and the controller's telemetry at every
control tick (CSV), the errors at touchdown beside the paper's (Sec. 4), and optionally a PNG of the
mass-estimate and rate-estimate errors (Figs. 14-15; needs matplotlib).

    python benchmarks/cortes2021_nominal.py [SCENARIO] [--seed N] [--out DIR] [--png]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from mjlander_controllers import frames as fr
from mjlander_controllers.cortes2021.reference import Table2, at_roll
from mjlander import scenario as scenario_mod
from mjlander.fileio import strict_json
from mjlander.sim.simulation import Listener, Simulation

PAPER_NOMINAL = {"dx_m": 0.0, "dy_m": 2.58, "dz_m": 3.96, "dphi_deg": 0.35, "dgamma_deg": 0.075}


class History(Listener):
    """Truth and telemetry at each control tick."""

    def __init__(self):
        self.rows: list[dict] = []

    def on_start(self, sim) -> None:
        self.physics = sim.physics

    def on_tick(self, t_s, sensors, command) -> None:
        st = self.physics.state()
        p, pd = fr.cylindrical_from_pci(st.r_pci_m, st.v_pci_mps)
        euler = fr.euler123_cylindrical(p[2], _rot(st.q_pci_wxyz))
        row = {"t_s": t_s, "x_m": p[0], "r_m": p[1], "theta_rad": p[2], "x_dot": pd[0],
               "r_dot": pd[1], "theta_dot": pd[2], "alpha": euler[0], "phi": euler[1],
               "gamma": euler[2], "omega_1": st.omega_body_radps[0], "omega_2": st.omega_body_radps[1],
               "omega_3": st.omega_body_radps[2], "mass_kg": st.mass_kg}
        row.update(command.telemetry)
        self.rows.append(row)


def _rot(q):
    from scipy.spatial.transform import Rotation
    return Rotation.from_quat(q, scalar_first=True).as_matrix()


def target_errors(sc, t_s: float, r_pci, q_pci) -> dict:
    """The paper's errors at the target: the CoM's Cartesian (x, y, z) = (x, r cos th, r sin th) and
    (phi, gamma) minus the scenario's reference (Table 2, or C3's; with C8 at the lander's roll) at
    the same time, in the frame of the law's errors (C1: the fixed frame at theta_d); and the CoM's
    distance r from the target axis (the reference's end point, r = 0)."""
    p = sc.controller.params
    ref = Table2(p["mu_m3ps2"], p["moon_radius_m"], p["descent_time_s"], p["x_drop_m"],
                 p["r_drop_m"], p["theta_d_rad"], p.get("reference_end_height_m", 0.0)).at(t_s)
    cyl, _ = fr.cylindrical_from_pci(np.asarray(r_pci), np.zeros(3))
    # the angles in the frame of the law's errors: at theta_d with C1, else at the lander's theta
    frame_theta = ref.p[2] if p.get("error_frame") == "target_fixed" else cyl[2]
    euler = fr.euler123_cylindrical(frame_theta, _rot(q_pci))
    if p.get("reference_at_roll", False):  # C8: the reference attitude the law flies, at the roll
        ref = ref._replace(euler=(0.0, *at_roll(ref.euler[2], euler[0])))
    y, z = cyl[1] * math.cos(cyl[2]), cyl[1] * math.sin(cyl[2])
    yd, zd = ref.p[1] * math.cos(ref.p[2]), ref.p[1] * math.sin(ref.p[2])
    return {"dx_m": cyl[0] - ref.p[0], "dy_m": y - yd, "dz_m": z - zd,
            "dphi_deg": math.degrees(euler[1] - ref.euler[1]),
            "dgamma_deg": math.degrees(euler[2] - ref.euler[2]),
            "dalpha_deg": math.degrees(euler[0] - ref.euler[0]), "r_m": cyl[1],
            "height_above_surface_m": float(np.linalg.norm(r_pci)) - p["moon_radius_m"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("scenario", nargs="?", default="cortes2021")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/cortes2021_nominal"))
    ap.add_argument("--png", action="store_true")
    ap.add_argument("--ideal", action="store_true", help="ideal sensors (no Table 6 noise, no rate)")
    ap.add_argument("--control-period", type=float, help="override sim.control_period_s")
    args = ap.parse_args()
    sc = scenario_mod.load(args.scenario)
    if args.ideal:
        sc = sc.with_overrides(sensors=dataclasses.replace(sc.sensors, model="ideal"))
    if args.control_period:
        sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, control_period_s=args.control_period))
    hist = History()
    wall = time.perf_counter()
    result = Simulation(sc, seed=args.seed, listeners=[hist]).run()
    wall = time.perf_counter() - wall
    rep = result.report
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "history.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(hist.rows[0]))
        w.writeheader()
        w.writerows(hist.rows)
    (args.out / "report.json").write_text(strict_json(rep, indent=1))
    print(f"{sc.name} (sensors {sc.sensors.model}, control {sc.sim.control_period_s} s): "
          f"{rep['outcome']} ({rep['reason']}); sim {rep['sim_time_s']:.2f} s, wall {wall:.1f} s")
    td = rep["touchdown"]
    if td:
        err = target_errors(sc, td["t_s"], td["r_pci_m"], td["q_pci_wxyz"])
        print(f"touchdown t = {td['t_s']:.3f} s, CoM velocity {td['com_velocity_surface_mps']}, "
              f"tilt {td['tilt_deg']:.2f} deg, omega {np.round(td['omega_body_degps'], 4)} deg/s")
        for k, v in err.items():
            print(f"  {k:24s} ours {v:10.4f}   paper {PAPER_NOMINAL.get(k, float('nan')):8.3f}")
    write_estimates(hist.rows, args.out / "estimates_1s.csv")
    print_estimation_windows(hist.rows)
    if args.png:
        plot(hist.rows, args.out / "estimates.png")


def write_estimates(rows: list[dict], path: Path, every_s: float = 1.0) -> None:
    """Figs. 14-15 as numbers: m - m_hat and Omega - Omega_hat, one row per ``every_s``."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "mass_error_kg", "e_omega1_radps", "e_omega2_radps", "e_omega3_radps"])
        next_t = 0.0
        for r in rows:
            if r["t_s"] + 1e-9 >= next_t:
                w.writerow([f"{r['t_s']:.2f}", f"{r['mass_kg'] - r['mass_estimate_kg']:.6g}"]
                           + [f"{r[f'omega_{i}'] - r[f'omega_hat_{i}']:.6g}" for i in (1, 2, 3)])
                next_t += every_s


WINDOWS_S = ((0.0, 1.0), (1.0, 5.0), (5.0, 10.0), (10.0, 50.0), (50.0, 150.0), (150.0, 200.0))


def print_estimation_windows(rows: list[dict]) -> None:
    """Figs. 14-15 in windows of time: max and rms of |m - m_hat| [kg] and of each Omega - Omega_hat
    [rad/s], over every control tick in the window."""
    t = np.array([r["t_s"] for r in rows])
    err = np.array([[r["mass_kg"] - r["mass_estimate_kg"]]
                    + [r[f"omega_{i}"] - r[f"omega_hat_{i}"] for i in (1, 2, 3)] for r in rows])
    print("window (s) | max |m - m_hat| (kg), |e_Omega1..3| (rad/s) | rms of the same")
    for lo, hi in WINDOWS_S:
        e = np.abs(err[(t >= lo) & (t < hi)])
        if len(e):
            mx, rms = e.max(axis=0), np.sqrt((e ** 2).mean(axis=0))
            print(f"{lo:g}-{hi:g} | " + " / ".join(f"{v:.2g}" for v in mx) + " | "
                  + " / ".join(f"{v:.2g}" for v in rms))


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.array([r["t_s"] for r in rows])
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(t, [r["mass_kg"] - r["mass_estimate_kg"] for r in rows])
    ax[0].set_ylabel("m - m_hat [kg]")
    for i in (1, 2, 3):
        ax[1].plot(t, [r[f"omega_{i}"] - r[f"omega_hat_{i}"] for r in rows], label=f"e_Omega{i}")
    ax[1].set_ylabel("Omega - Omega_hat [rad/s]")
    ax[1].set_xlabel("t [s]")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()

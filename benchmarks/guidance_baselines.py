"""The guidance-baseline comparison (reports/guidance_baselines.md): statistics of campaigns of the
baseline scenarios (and the paper stacks) side by side, and plots of the seed-0 trajectories and
of the propellant used.

    mjlander mc baseline_peregrine_zem_zev -n 100 --seed 0 --workers 2 --out out/gb/peregrine_zem_zev
    ...                                      (one campaign per scenario, the same -n and --seed)
    python benchmarks/guidance_baselines.py out/gb/* --plots reports/guidance_baselines

Target error: the touchdown point's great-circle distance to the site in [controller.params]
(target_latitude_deg, target_longitude_deg) on the planet's reference radius; GNC time: each run's
mean wall time of the flight software's step per control tick; LCvx solve time: the controller's
mean and largest solver wall time per call (telemetry), over the runs.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from mjlander import scenario
from mjlander.scenario import sites
from mjlander.plant.planets import PLANETS
from mjlander.sim.simulation import Listener, Simulation
from mjlander_controllers.frames import enu_basis


def _runs(folder: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((folder / "runs").glob("run_*.json"))]


def _target_error_m(report: dict, sc) -> float | None:
    td, params = report.get("touchdown"), sc.controller.params
    if not td or "target_latitude_deg" not in params:
        return None
    site = sites.Site("", sc.environment.planet, params["target_latitude_deg"],
                      params["target_longitude_deg"])
    beneath = sites.unit_vector(td["latitude_deg"], td["longitude_deg"])
    return sites.surface_error(site, beneath, PLANETS[sc.environment.planet].radius_m)[0]


def _ms(xs) -> str:
    xs = [x for x in xs if x is not None]
    return f"{np.mean(xs):.3g} ± {np.std(xs, ddof=1):.2g} (max {np.max(xs):.3g})" if len(xs) > 1 else (
        f"{xs[0]:.3g}" if xs else "—")


def summary(folder: Path) -> dict:
    reports = _runs(folder)
    sc = scenario.load(reports[0]["scenario"])
    td = [r["touchdown"] for r in reports if r.get("touchdown")]
    tel = [r["gnc"]["telemetry_final"] for r in reports if r.get("gnc")]
    row = {"campaign": folder.name, "controller": reports[0]["controller"], "runs": len(reports),
           "landed": sum(r["outcome"] == "landed" for r in reports),
           "outcomes": {o: sum(r["outcome"] == o for r in reports) for o in {r["outcome"] for r in reports}},
           "v_vert": _ms([abs(t["com_velocity_surface_mps"]["vertical"]) for t in td]),
           "v_hor": _ms([t["com_velocity_surface_mps"]["horizontal"] for t in td]),
           "tilt": _ms([t["tilt_deg"] for t in td]),
           "target": _ms([_target_error_m(r, sc) for r in reports]),
           "propellant": _ms([r.get("propellant_used_kg") for r in reports]),
           "gnc_us": _ms([1e6 * r["gnc"]["wall_mean_s"] for r in reports if r.get("gnc")])}
    if tel and "solve_time_mean_s" in tel[0]:
        row["solve_ms"] = _ms([1e3 * t["solve_time_mean_s"] for t in tel])
        row["solve_max_ms"] = _ms([1e3 * t["solve_time_max_s"] for t in tel])
        row["solves"] = _ms([t["solves"] for t in tel])
        row["solve_failures"] = _ms([t["solve_failures"] for t in tel])
        row["relaxed_plans"] = _ms([t["relaxed_plans"] for t in tel])
        row["fallback_s"] = _ms([t["fallback_s"] for t in tel])
    return row


def table(rows: list[dict]) -> str:
    head = ("| campaign | controller | landed | touchdown vertical (m/s) | horizontal (m/s) | tilt (deg) "
            "| target error (m) | propellant (kg) | GNC per tick (µs) |")
    out = [head, "|" + "---|" * 9]
    for r in rows:
        out.append(f"| {r['campaign']} | {r['controller']} | {r['landed']}/{r['runs']} | {r['v_vert']} | "
                   f"{r['v_hor']} | {r['tilt']} | {r['target']} | {r['propellant']} | {r['gnc_us']} |")
    lc = [r for r in rows if "solve_ms" in r]
    if lc:
        out += ["", "| campaign | solver calls per run | infeasible re-solves per run | relaxed plans per run "
                "| ZEM/ZEV fallback per run (s) | solve time per call (ms) | longest call per run (ms) |",
                "|" + "---|" * 7]
        out += [f"| {r['campaign']} | {r['solves']} | {r['solve_failures']} | {r['relaxed_plans']} | "
                f"{r['fallback_s']} | {r['solve_ms']} | {r['solve_max_ms']} |" for r in lc]
    return "\n".join(out)


class _Track(Listener):
    """The true state (not the navigation's) in ENU at the site of the scenario's controller:
    (t, east, north, up, mass) per tick."""

    def __init__(self, sc):
        p = sc.controller.params
        self.site = PLANETS[sc.environment.planet].radius_m * sites.unit_vector(
            p["target_latitude_deg"], p["target_longitude_deg"])
        self.rows = []

    def on_start(self, sim):
        self.w, self.physics = sim.vehicle.planet.rotation_radps, sim.physics

    def on_tick(self, t_s, sensors, command):
        c, s = math.cos(self.w * t_s), math.sin(self.w * t_s)
        site = np.array([c * self.site[0] - s * self.site[1], s * self.site[0] + c * self.site[1], self.site[2]])
        state = self.physics.state()
        self.rows.append([t_s, *(enu_basis(site) @ (state.r_pci_m - site)), state.mass_kg])


def plots(names: list[str], folders: list[Path], out_stem: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for name in names:
        sc = scenario.load(name)
        track = _Track(sc)
        Simulation(sc, seed=0, listeners=[track]).run()
        a = np.array(track.rows)
        axes[0].plot(np.hypot(a[:, 1], a[:, 2]), a[:, 3], label=name)
        axes[1].plot(a[:, 0], a[:, 4][0] - a[:, 4], label=name)
    axes[0].set(xlabel="distance to the site (m)", ylabel="height above the site (m)", title="seed 0 trajectories")
    axes[1].set(xlabel="t (s)", ylabel="propellant used (kg)", title="seed 0 propellant")
    used = {f.name: [r["propellant_used_kg"] for r in _runs(f) if r.get("propellant_used_kg") is not None]
            for f in folders}
    bins = np.linspace(min(map(min, used.values())), max(map(max, used.values())), 40)  # shared bins
    for name, kg in used.items():
        axes[2].hist(kg, bins=bins, alpha=0.5, label=f"{name} ({len(kg)} runs)")
    axes[2].set(xlabel="propellant used (kg)", ylabel="runs", title="campaigns")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = out_stem.with_suffix(".png")
    fig.savefig(path, dpi=110)
    return [path]


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("folders", nargs="+", type=Path, help="campaign folders (mjlander mc --out)")
    ap.add_argument("--plots", type=Path, metavar="STEM",
                    help="write STEM_<vehicle>.png per vehicle (canuto2013's stack beside canuto4000's laws)")
    args = ap.parse_args()
    rows = [summary(f) for f in args.folders]
    print(table(rows))
    if args.plots:
        for vehicle, paper in (("peregrine", None), ("canuto4000", "canuto2013")):
            folders = [f for f in args.folders if vehicle in f.name or f.name == paper]
            names = [f"baseline_{vehicle}_{law}" for law in ("zem_zev", "polynomial", "lcvx")] + (
                [paper] if paper else [])
            if folders:
                print(plots(names, folders, args.plots.parent / f"{args.plots.name}_{vehicle}"))


if __name__ == "__main__":
    main()

"""Multi-rate stepping against the fixed reference (the stepping of every scenario before it), side
by side in one process: nominal runs, and optionally 100-run campaigns.

    python benchmarks/bench_multirate.py                          # pontani2023 and cortes2021_landing
    python benchmarks/bench_multirate.py --cases pontani2023 --repeat 5
    python benchmarks/bench_multirate.py --cases --campaign 100   # campaigns only (2 workers)
    python benchmarks/bench_multirate.py --cases --open-loop      # step-size error, jets on every axis
    python benchmarks/bench_multirate.py --cases cortes2021_landing --before 6c442e2  # and the old code
    python benchmarks/bench_multirate.py --cases pontani2023 --breakdown   # and where its CPU goes

Nominal runs alternate fixed / multi-rate ``--repeat`` times (machine noise hits both alike); the
table gives the median CPU time of each (this process's user + system time, construction to
report), their ratio, and the verdict and touchdown of each. ``--before REV``: the tree at REV (the
code before multi-rate stepping: 6c442e2), exported with ``git archive`` and run in a child process
in the same alternation, timed the same way inside the child. Campaigns: the same runs (seed 0) at
both steppings with ``--workers``, the wall time and the workers' CPU per run, the outcome counts,
and each published quantity's mean and standard deviation at both steppings with the difference of
the means in the paper's sigma (the scenario's [scenario] reference table). Open loop: the 377-s
powered flight of bench_plant.py (main engine on, the jets of every axis firing every 50 ms, widths
rounded to 1 ms so that the fixed stepping realises them exactly, noise off) at several settings,
against fixed RK4 at 0.5 ms: the final position, velocity and attitude differences.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mjlander import campaign, scenario
from mjlander.analysis import report
from mjlander.sim.simulation import Simulation

STEPPINGS = ("fixed", "multirate")


def _run(sc: scenario.Scenario, stepping: str) -> tuple[float, float, dict]:
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, stepping=stepping))
    c0, w0 = time.process_time(), time.perf_counter()
    rep = Simulation(sc).run().report
    return time.process_time() - c0, time.perf_counter() - w0, rep


def _touchdown(rep: dict) -> str:
    td = rep["touchdown"]
    if td is None:
        return f"{rep['outcome']}, no touchdown"
    v = td["com_velocity_surface_mps"]
    return (f"{rep['outcome']}, t {td['t_s']:.3f} s, vertical {v['vertical']:.3f} m/s, horizontal "
            f"{v['horizontal']:.3f} m/s, tilt {td['tilt_deg']:.2f} deg")


# run in a child process from the exported tree: one nominal run, timed as `_run` times it
_CHILD = """
import json, sys, time
import mjlander
from mjlander import scenario
from mjlander.sim import Simulation
sc = scenario.load(sys.argv[1])
c0, w0 = time.process_time(), time.perf_counter()
rep = Simulation(sc).run().report
print(json.dumps({"cpu": time.process_time() - c0, "wall": time.perf_counter() - w0,
                  "report": rep, "package": mjlander.__file__}))
"""


def _run_before(tree: Path, name: str) -> tuple[float, float, dict]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", _CHILD, name], env=env, cwd=tree, check=True,
                         capture_output=True, text=True).stdout
    got = json.loads(out.splitlines()[-1])
    if not got["package"].startswith(str(tree)):
        raise RuntimeError(f"the child imported {got['package']}, not the tree at {tree}")
    return got["cpu"], got["wall"], got["report"]


def nominal(name: str, repeat: int, before: str | None = None) -> None:
    sc = scenario.load(name)
    _run(sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=0.2)), "multirate")  # JIT
    kinds = ((f"before {before}",) if before else ()) + STEPPINGS
    cpu: dict[str, list[float]] = {s: [] for s in kinds}
    wall: dict[str, list[float]] = {s: [] for s in kinds}
    reports = {}
    with tempfile.TemporaryDirectory(prefix="mjl-before-") as tmp:
        if before:
            from robustness_report import export
            tree = export(before, Path(tmp))
        for _ in range(repeat):
            for kind in kinds:
                c, w, rep = _run(sc, kind) if kind in STEPPINGS else _run_before(tree, name)
                cpu[kind].append(c)
                wall[kind].append(w)
                reports[kind] = rep
    med = {s: statistics.median(cpu[s]) for s in kinds}
    print(f"\n{name}: {repeat} runs each, alternating (load average {os.getloadavg()[0]:.1f})")
    print(f"{'stepping':<16}{'CPU median [s]':>16}{'wall median [s]':>17}{'ticks':>7}  verdict, touchdown")
    for s in kinds:
        rep = reports[s]
        print(f"{s:<16}{med[s]:>16.3f}{statistics.median(wall[s]):>17.3f}{rep['gnc']['calls']:>7}  "
              f"{_touchdown(rep)}")
    for s in kinds[:-1]:
        print(f"CPU ratio {s} / multi-rate: {med[s] / med['multirate']:.2f}")
    print("all runs [s]: " + "; ".join(f"{s} {' '.join(f'{c:.2f}' for c in cpu[s])}" for s in kinds))
    print(f"multi-rate steps: {reports['multirate']['stepping']}")


class _Timers:
    """CPU time spent in some of a run's functions (process time), each wrapped while the block
    runs and put back after it."""

    def __init__(self):
        self.cpu: dict[str, float] = {}
        self.wrapped: list[tuple[object, str, object]] = []

    def wrap(self, owner, attr: str, name: str) -> None:
        inner = getattr(owner, attr)

        def timed(*args, **kwargs):
            c0 = time.process_time()
            try:
                return inner(*args, **kwargs)
            finally:
                self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - c0

        self.wrapped.append((owner, attr, owner.__dict__.get(attr)))
        setattr(owner, attr, timed)

    def __enter__(self) -> "_Timers":
        return self

    def __exit__(self, *exc) -> None:
        for owner, attr, before in reversed(self.wrapped):
            if before is None:
                delattr(owner, attr)  # an instance's bound method: the class's shows again
            else:
                setattr(owner, attr, before)


def breakdown(name: str, repeat: int) -> None:
    """Where a multi-rate run's CPU goes: the flight software's step, the sensor model, the
    physics steps in flight (coarse and fine, each tick's segments), settling on the pads, and the
    rest of the loop; medians of ``repeat`` runs, each part timed around its own calls."""
    from mjlander.sim import simulation as sim_mod, stepping

    sc = scenario.load(name)
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, stepping="multirate"))
    _run(sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=0.2)), "multirate")  # JIT
    parts: dict[str, list[float]] = {}
    for _ in range(repeat):
        run = Simulation(sc)
        with _Timers() as timers:
            timers.wrap(run.controller, "step", "flight software")
            timers.wrap(run.sensors, "read", "sensor model")
            timers.wrap(stepping.Stepper, "_segment", "physics in flight")  # the pad monitor too
            timers.wrap(sim_mod.Simulation, "_settle", "settling")
            c0 = time.process_time()
            rep = run.run().report
            total = time.process_time() - c0
        timers.cpu["loop (the rest)"] = total - sum(timers.cpu.values())
        timers.cpu["run"] = total
        for k, v in timers.cpu.items():
            parts.setdefault(k, []).append(v)
    steps = rep["stepping"]
    print(f"\n{name}: where a multi-rate run's CPU goes ({repeat} runs, medians; {rep['gnc']['calls']} "
          f"ticks, {steps['coarse']} coarse and {steps['fine']} fine steps in flight, "
          f"{round(sc.sim.settle_time_s / sc.sim.timestep_s)} settling)")
    for k, v in parts.items():
        print(f"  {k:<20}{statistics.median(v):>8.3f} s")


def _scenario_file(name: str, stepping: str, folder: Path) -> Path:
    """A copy of the scenario file with [sim] stepping set (same folder semantics: names only)."""
    text = scenario.scenario_path(name).read_text()
    path = folder / f"{name}_{stepping}.toml"
    path.write_text(text.replace("[sim]\n", f'[sim]\nstepping = "{stepping}"\n', 1))
    return path


def campaigns(name: str, n: int, workers: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows, results = {}, {}
        for stepping in STEPPINGS:
            path = _scenario_file(name, stepping, tmp)
            ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            summary = campaign.run_campaign(str(path), n, seed=0, out=tmp / stepping, workers=workers,
                                            progress=False)
            wall = time.perf_counter() - t0
            ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
            results[stepping] = (wall, cpu / n, summary["outcomes"])
            rows[stepping] = campaign.read_rows(tmp / stepping)
        print(f"\n{name}: {n}-run campaigns, seed 0, {workers} workers (load average "
              f"{os.getloadavg()[0]:.1f})")
        print(f"{'stepping':<10}{'wall [s]':>10}{'CPU per run [s]':>17}  outcomes")
        column = "touchdown.com_velocity_surface_mps.vertical"
        for s in STEPPINGS:
            wall, cpu, outcomes = results[s]
            v = [r[column] for r in rows[s] if isinstance(r.get(column), float)]
            print(f"{s:<10}{wall:>10.1f}{cpu:>17.3f}  {outcomes}, vertical speed at touchdown "
                  f"{min(v, default=float('nan')):.3f} to {max(v, default=float('nan')):.3f} m/s")
        print(f"wall ratio fixed / multi-rate: {results['fixed'][0] / results['multirate'][0]:.2f}; "
              f"CPU per run ratio {results['fixed'][1] / results['multirate'][1]:.2f}")
        sc = scenario.load(name)
        if sc.reference:
            _beside_reference(sc, rows)


def _beside_reference(sc: scenario.Scenario, rows: dict) -> None:
    """Each published quantity at both steppings, the shift of the mean in the paper's sigma."""
    ref = report.load_reference(report.reference_file(sc.reference, sc.source))
    print(f"\n{'quantity':<34}{'fixed mean ± σ':>20}{'multi-rate mean ± σ':>22}{'paper σ':>9}"
          f"{'Δ mean (paper σ)':>18}")
    for table in ref["tables"]:
        for r in table["rows"]:
            columns = r["column"] if isinstance(r["column"], list) else [r["column"]]
            stds = r["std"] if isinstance(r["std"], list) else [r["std"]]
            for k, (column, std) in enumerate(zip(columns, stds)):
                a, b = (report._stat(rows[s], column, r.get("scale", 1.0)) for s in STEPPINGS)
                if a is None or b is None:
                    continue
                label = r["label"] + (f" {table['columns'][k]}" if len(columns) > 1 else "")
                print(f"{label:<34}{a['mean']:>11.4g} ± {a['std']:<7.3g}{b['mean']:>13.4g} ± "
                      f"{b['std']:<7.3g}{std:>9.3g}{(b['mean'] - a['mean']) / std:>+18.3f}")


def open_loop() -> None:
    import numpy as np
    from scipy.spatial.transform import Rotation

    from bench_plant import JetExerciser, flight_scenario

    class WholeMs(JetExerciser):
        def step(self, t_s, sensors):
            cmd = super().step(t_s, sensors)
            return dataclasses.replace(cmd, jet_on_time_s=tuple(round(x * 1e3) / 1e3
                                                                for x in cmd.jet_on_time_s))

    def fly(**sim) -> tuple[dict, float]:
        sc = flight_scenario("Euler", 0.05)
        jets = dataclasses.replace(sc.vehicle.jets, noise=False)
        sc = sc.with_overrides(vehicle=dataclasses.replace(sc.vehicle, jets=jets),
                               sim=dataclasses.replace(sc.sim, **sim))
        c0 = time.process_time()
        rep = Simulation(sc, controller=WholeMs()).run().report
        return rep["final_state"], time.process_time() - c0

    ref, _ = fly(stepping="fixed", integrator="RK4", timestep_s=0.0005)
    print("\nOpen loop: 377 s, main engine on, jets on every axis every 50 ms; vs fixed RK4 0.5 ms")
    print("| setting | position | velocity | attitude | CPU [s] |\n|---|---:|---:|---:|---:|")
    for name, sim in (("fixed Euler 1 ms", dict(stepping="fixed")),
                      ("fixed RK4 1 ms", dict(stepping="fixed", integrator="RK4")),
                      ("multi-rate, coarse 50 ms", dict(stepping="multirate")),
                      ("multi-rate, coarse 10 ms", dict(stepping="multirate", coarse_steps_per_period=5)),
                      ("multi-rate, coarse 2 ms", dict(stepping="multirate", coarse_steps_per_period=25))):
        st, cpu = fly(**sim)
        dr = np.linalg.norm(np.subtract(st["r_pci_m"], ref["r_pci_m"]))
        dv = np.linalg.norm(np.subtract(st["v_pci_mps"], ref["v_pci_mps"]))
        da = (Rotation.from_quat(st["q_pci_wxyz"], scalar_first=True).inv()
              * Rotation.from_quat(ref["q_pci_wxyz"], scalar_first=True)).magnitude()
        print(f"| {name} | {dr:.3g} m | {dv:.3g} m/s | {da:.2g} rad | {cpu:.2f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    p.add_argument("--cases", nargs="*", default=["pontani2023", "cortes2021_landing"])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--campaign", type=int, default=0, metavar="N", help="also N-run campaigns")
    p.add_argument("--campaign-scenario", default="pontani2023")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--open-loop", action="store_true", help="also the open-loop step-size error")
    p.add_argument("--before", metavar="REV", help="also the nominal runs of the tree at REV")
    p.add_argument("--breakdown", action="store_true", help="also where each case's CPU goes")
    args = p.parse_args()
    for name in args.cases:
        nominal(name, args.repeat, args.before)
        if args.breakdown:
            breakdown(name, args.repeat)
    if args.open_loop:
        open_loop()
    if args.campaign:
        campaigns(args.campaign_scenario, args.campaign, args.workers)


if __name__ == "__main__":
    main()

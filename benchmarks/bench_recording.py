"""Overhead of a Rerun recording (`mjlander.viz.recording`) on the run time.

    python benchmarks/bench_recording.py [--reps 3] [--rate 20] [--pontani-duration 377]

For each case the same run is timed without and with a `RerunRecorder` writing an .rrd file,
alternately, best of ``--reps`` (after one warm-up of each, so that numba's compilation, the
gravity field's parsing and the first import of trimesh are not counted). The recorded time
runs from the recorder's construction to the closed file (footer written). The one-time import
of rerun and trimesh is measured apart, in a fresh interpreter that has imported the simulator.
Wall time is what a user waits; CPU time (all threads of the process, Rerun's encoder included)
is the work, and is steadier than wall time on a shared machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mjlander import scenario
from mjlander.viz.recording import RerunRecorder
from mjlander.sim.simulation import Simulation


def _scenario(name: str, duration_s: float | None) -> scenario.Scenario:
    sc = scenario.load(name)
    if duration_s is not None:
        sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=duration_s))
    return sc


def _plain(sc, controller: str | None) -> tuple[float, float]:
    c0, t0 = time.process_time(), time.perf_counter()
    Simulation(sc, controller_name=controller).run()
    return time.perf_counter() - t0, time.process_time() - c0


def _recorded(sc, controller: str | None, path: Path, rate_hz: float) -> tuple[float, float, int]:
    c0, t0 = time.process_time(), time.perf_counter()
    rec = RerunRecorder(path, rate_hz=rate_hz)
    Simulation(sc, controller_name=controller, listeners=[rec]).run()
    rec.close()
    return time.perf_counter() - t0, time.process_time() - c0, rec.samples


def import_cost() -> float:
    code = ("import time, mjlander.sim; t = time.perf_counter(); import mjlander.viz.recording, trimesh; "
            "print(time.perf_counter() - t)")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                check=True).stdout.split()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--rate", type=float, action="append",
                    help="logging rate(s) [Hz] (default 20; repeat for several)")
    ap.add_argument("--pontani-duration", type=float, default=None,
                    help="simulated seconds of the pontani2023 coast (default: the full 377 s)")
    ap.add_argument("--powered", action="store_true",
                    help="also pontani2023 with the scenario's own controller (a powered descent)")
    args = ap.parse_args()
    rates = args.rate or [20.0]
    cases = [("hover50", None, None), ("pontani2023", args.pontani_duration, "none")]
    if args.powered:
        cases.append(("pontani2023", args.pontani_duration, None))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, duration, controller in cases:
            sc = _scenario(name, duration)
            for rate in rates:
                path = Path(tmp) / f"{name}_{rate:g}.rrd"
                _plain(sc, controller), _recorded(sc, controller, path, rate)  # warm-up
                plain, recorded = [], []
                for _ in range(args.reps):
                    plain.append(_plain(sc, controller))
                    wall, cpu, samples = _recorded(sc, controller, path, rate)
                    recorded.append((wall, cpu))
                size_mb = path.stat().st_size / 1e6
                label = f"{name}{' coast' if controller == 'none' else ''} ({sc.sim.duration_s:g} s max)"
                pw, pc = min(w for w, _ in plain), min(c for _, c in plain)
                rw, rc = min(w for w, _ in recorded), min(c for _, c in recorded)
                med = (statistics.median(w for w, _ in recorded) / statistics.median(w for w, _ in plain)
                       - 1.0) * 100.0
                rows.append((label, rate, samples, pw, rw, 100.0 * (rw / pw - 1.0), med, pc, rc,
                             100.0 * (rc / pc - 1.0), size_mb))
    print("| case | rate [Hz] | pose samples | wall plain [s] | wall recorded [s] | overhead best "
          "(median) | CPU plain [s] | CPU recorded [s] | CPU overhead | file [MB] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for case, rate, n, pw, rw, ow, om, pc, rc, oc, mb in rows:
        print(f"| {case} | {rate:g} | {n} | {pw:.3f} | {rw:.3f} | {ow:+.1f} % ({om:+.1f} %) | "
              f"{pc:.3f} | {rc:.3f} | {oc:+.1f} % | {mb:.1f} |")
    print(f"\none-time import of mjlander.viz.recording (rerun-sdk) and trimesh: {import_cost():.2f} s")


if __name__ == "__main__":
    main()

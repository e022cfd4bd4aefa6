"""Campaign throughput: N runs with 1 worker and with 2, runs per minute, the 1 -> 2 scaling
efficiency, and each worker's memory over the campaign.

    python benchmarks/bench_campaign.py                      # pontani2023, 100 runs, 1 and 2 workers
    python benchmarks/bench_campaign.py -n 20 --scenario hover50 --workers 2 1

Both campaigns use the same seed, so they run the same runs; their outcomes are compared (they
must match: a run depends on the scenario, the seed and its index only). Wall time counts from the
call to the summary, worker start-up (imports, JIT compilation) included; "steady" is the rate
from the first finished run to the last. Memory: each worker's resident set after each run (the
runs.csv ``rss_mib`` column): first, last and peak per worker. CPU: the workers' user + system
time (RUSAGE_CHILDREN, counted once the pool has exited) per run: on a machine shared with other
work, the ratio of CPU per run at 1 and 2 workers is the scaling an idle machine would show.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

from mjlander import campaign, scenario


def _bench(scenario_name: str, n: int, workers: int, seed: int, out: Path) -> dict:
    shutil.rmtree(out, ignore_errors=True)
    first: list[float] = []

    class Stream:  # the progress line's writes mark the first finished run
        def write(self, s: str) -> None:
            if "[" in s and "none yet" not in s and not first:
                first.append(time.perf_counter())

        def flush(self) -> None:
            pass

        def isatty(self) -> bool:
            return True

    load0 = os.getloadavg()[0]
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    summary = campaign.run_campaign(scenario_name, n, seed=seed, out=out, workers=workers,
                                    stream=Stream())
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the workers, reaped at pool shutdown
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    rows = campaign.read_rows(out)
    per_worker: dict[int, list[float]] = {}
    for r in sorted(rows, key=lambda r: r["run"]):
        per_worker.setdefault(r["worker"], []).append(r["rss_mib"])
    steady = (n - 1) / (t0 + wall - first[0]) * 60.0 if first and n > 1 else float("nan")
    return {"workers": workers, "wall_s": wall, "runs_per_min": n / wall * 60.0,
            "steady_runs_per_min": steady, "first_result_s": (first[0] - t0) if first else None,
            "outcomes": summary["outcomes"],
            "run_wall_mean_s": sum(r["wall_time_s"] for r in rows) / len(rows),
            "worker_cpu_s": cpu, "cpu_per_run_s": cpu / n,
            "rss": {pid: (v[0], v[-1], max(v), len(v)) for pid, v in per_worker.items()},
            "maxrss_children_mib": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0,
            "outcome_by_run": {r["run"]: r["outcome"] for r in rows},
            "load": (load0, os.getloadavg()[0])}


def main() -> int:
    p = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    p.add_argument("--scenario", default=None,
                   help="default: pontani2023 if its controller is installed, else hover50")
    p.add_argument("-n", type=int, default=100)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    name = args.scenario
    if name is None:
        from mjlander.plugins import make_controller

        try:
            make_controller("pontani2023", {}, Path("."))
            name = "pontani2023"
        except Exception:
            name = "hover50"
    sc = scenario.load(name)
    print(f"scenario {name} ({len(sc.dispersions)} dispersions), {args.n} runs per campaign, "
          f"seed {args.seed}, {os.cpu_count()} CPUs, python {sys.version.split()[0]}")
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        for w in args.workers:
            r = _bench(name, args.n, w, args.seed, Path(tmp) / f"w{w}")
            results.append(r)
            print(f"  {w} worker(s): {r['wall_s']:.1f} s wall, {r['runs_per_min']:.1f} runs/min "
                  f"({r['steady_runs_per_min']:.1f} steady; first result after "
                  f"{r['first_result_s']:.1f} s), mean run {r['run_wall_mean_s']:.2f} s wall, "
                  f"workers' CPU {r['cpu_per_run_s']:.2f} s per run (start-up included), "
                  f"outcomes {r['outcomes']}, load avg {r['load'][0]:.1f} -> {r['load'][1]:.1f}")
            for pid, (a, b, peak, k) in r["rss"].items():
                print(f"      worker {pid}: {k} runs, RSS {a:.0f} MiB after its first run, "
                      f"{b:.0f} MiB after its last (peak {peak:.0f}, growth {b - a:+.1f})")
            print(f"      largest worker's ru_maxrss (RUSAGE_CHILDREN): "
                  f"{r['maxrss_children_mib']:.0f} MiB")
    by_w = {r["workers"]: r for r in results}
    print()
    print("| workers | runs | wall [s] | runs/min | steady runs/min | mean run wall [s] | "
          "worker CPU per run [s] | worker RSS first -> last [MiB] |")
    print("|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in results:
        rss = "; ".join(f"{a:.0f} -> {b:.0f}" for a, b, _, _ in r["rss"].values())
        print(f"| {r['workers']} | {args.n} | {r['wall_s']:.1f} | {r['runs_per_min']:.1f} | "
              f"{r['steady_runs_per_min']:.1f} | {r['run_wall_mean_s']:.2f} | "
              f"{r['cpu_per_run_s']:.2f} | {rss} |")
    if 1 in by_w and 2 in by_w:
        eff = by_w[2]["runs_per_min"] / by_w[1]["runs_per_min"] / 2.0
        eff_s = by_w[2]["steady_runs_per_min"] / by_w[1]["steady_runs_per_min"] / 2.0
        eff_cpu = by_w[1]["cpu_per_run_s"] / by_w[2]["cpu_per_run_s"]
        same = by_w[1]["outcome_by_run"] == by_w[2]["outcome_by_run"]
        print(f"\n1 -> 2 workers scaling efficiency: {100 * eff:.0f} % by wall time (steady "
              f"{100 * eff_s:.0f} %); by CPU time per run {100 * eff_cpu:.0f} % (what an otherwise "
              f"idle machine would give, less memory-bandwidth effects); per-run outcomes "
              f"identical: {same}")
        if not same:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

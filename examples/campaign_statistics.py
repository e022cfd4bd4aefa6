"""A Monte Carlo campaign over dispersions of your own, its statistics as a table and a plot.

    python examples/campaign_statistics.py [-n N] [--workers W] [--out DIR] [--quick]

Writes hover50 with a ``[dispersions]`` table added (the initial altitude and vertical velocity
drawn per run) into the campaign folder, runs the campaign with `mjlander.campaign.run_campaign`
(worker processes, each run's seed from the campaign's), then reads runs.csv back: the outcomes,
and the touchdown speeds as mean, standard deviation, minimum and maximum; a histogram of the
vertical speed with matplotlib (the `plots` extra) if it is installed. Default 20 runs on 2
workers; ``--quick``: 2 runs on 1. Asserts every run is recorded and touched down.
"""

from __future__ import annotations

import argparse
import csv
import shutil
import statistics
from pathlib import Path

from mjlander import campaign, scenario

DISPERSIONS = """
# the example's own dispersions (assumption: a hover height known to 2 m, a sink rate to 0.2 m/s)
[dispersions.initial_state.altitude_m]
kind = "normal"
sigma = 2.0
[dispersions.initial_state]
"velocity_enu_mps[2]" = { kind = "normal", sigma = 0.2 }
"""

COLUMNS = {"vertical [m/s]": "touchdown.com_velocity_surface_mps.vertical",
           "horizontal [m/s]": "touchdown.com_velocity_surface_mps.horizontal",
           "tilt [deg]": "touchdown.tilt_deg", "touchdown t [s]": "touchdown.t_s"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, help="runs (default 20; --quick: 2)")
    ap.add_argument("--workers", type=int, help="worker processes (default 2; --quick: 1)")
    ap.add_argument("--out", type=Path, default=Path("out/mc/hover50_dispersed"))
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    n = args.n or (2 if args.quick else 20)
    workers = args.workers or (1 if args.quick else 2)
    if args.out.exists():
        shutil.rmtree(args.out)  # the example's own folder: a fresh campaign each time
    args.out.mkdir(parents=True)
    toml = args.out.parent / f"{args.out.name}.toml"
    toml.write_text(scenario.shipped_text("hover50") + DISPERSIONS, encoding="utf-8")

    summary = campaign.run_campaign(toml, n, seed=0, out=args.out, workers=workers, progress=False)
    with open(args.out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == n == summary["runs"]
    print(f"{summary['scenario']}: {n} runs, outcomes {summary['outcomes']}")
    print(f"| {'quantity':<18} | {'mean':>8} | {'std':>8} | {'min':>8} | {'max':>8} |")
    print(f"|{'-' * 20}|{'-' * 10}|{'-' * 10}|{'-' * 10}|{'-' * 10}|")
    for label, column in COLUMNS.items():
        values = [float(r[column]) for r in rows if r.get(column)]
        assert len(values) == n, f"{column}: {len(values)} of {n} runs touched down"
        sd = statistics.stdev(values) if n > 1 else 0.0
        print(f"| {label:<18} | {statistics.fmean(values):8.3f} | {sd:8.3f} | {min(values):8.3f} "
              f"| {max(values):8.3f} |")
    try:
        import matplotlib
    except ImportError:
        print("no plot: pip install 'mjlander[plots]'")
        return 0
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist([float(r[COLUMNS["vertical [m/s]"]]) for r in rows], bins=max(3, n // 3))
    ax.set_xlabel("vertical speed at touchdown [m/s]")
    ax.set_ylabel("runs")
    fig.savefig(args.out / "vertical_speed.png", dpi=100)
    plt.close(fig)
    print(f"plot: {args.out / 'vertical_speed.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

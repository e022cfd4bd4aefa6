"""The cortes2021_landing variant with each of its changes C1-C8 set back to the paper, one at a
time.

    python benchmarks/cortes2021_ablation.py                       # ideal sensors, Table 3 start
    python benchmarks/cortes2021_ablation.py --campaign 50         # 50-run campaigns, Table 6/7
    python benchmarks/cortes2021_ablation.py --campaign 50 --shipped out/mc/cortes2021_landing_s0
    python benchmarks/cortes2021_ablation.py --campaign 50 --changes C7,C8   # these only, in order

Without ``--campaign``: one run each with ideal sensors (no Table 6 noise, still no angular rate)
from Table 3. With ``--campaign N``: an N-run campaign (seed 0, one worker) of the scenario as
shipped and of each variant with one change set back (a copy of the scenario file with that
parameter's printed value), Table 6 noise and Table 7 dispersions; a Markdown table of outcomes and
of the errors at the target (`cortes2021_mc_table.run_errors`) against the paper's bounds.
``--shipped DIR``: the row of the scenario as shipped from the first N runs of that campaign folder
(`mjlander mc cortes2021_landing --seed 0`: the same runs) instead of running them again.
"""

from __future__ import annotations

import argparse
import re
import tempfile
from pathlib import Path

import numpy as np

from cortes2021_mc_table import PAPER_BOUNDS, run_errors
from mjlander import campaign
from mjlander import scenario as scenario_mod
from mjlander.scenario import Sensors
from mjlander.sim.simulation import Simulation

# each change's parameters as printed (Table 5, Sec. 4, Table 2), TOML values
AS_PRINTED = {"C1": {"error_frame": '"cylindrical"'}, "C2": {"eta": "0.1"},
              "C3": {"reference_end_height_m": "0.0"}, "C4": {"delta_o": "0.01"},
              "C5": {"q_lqr": "[1e2, 1e9, 4e12, 1e3, 7e6, 7e6, 1e2]"},
              "C6": {"settle_time_s": "3.0"}, "C7": {"surface_form": '"eq39"'},
              "C8": {"reference_at_roll": "false"}}
NAME = "cortes2021_landing"


def single_runs(changes: list[str]) -> None:
    with tempfile.TemporaryDirectory(prefix="mjl-ablation-") as tmp:
        for change in changes:
            params = AS_PRINTED[change]
            sc = scenario_mod.load(variant_file(params, Path(tmp), change))
            sc = sc.with_overrides(sensors=Sensors(model="ideal", angular_rate=False))
            rep = Simulation(sc).run().report
            v = (rep["touchdown"] or {}).get("com_velocity_surface_mps", {})
            speeds = ", ".join(f"{k} {x:+.2f}" for k, x in v.items())
            print(f"without {change} ({params}): {rep['outcome']} ({rep['reason']}), "
                  f"t {rep['sim_time_s']:.2f} s, touchdown velocity [m/s] {speeds or '-'}")


def variant_file(params: dict, folder: Path, tag: str) -> Path:
    """A copy of the scenario file with each ``key = value`` line replaced."""
    text = scenario_mod.scenario_path(NAME).read_text()
    for key, value in params.items():
        text, n = re.subn(rf"^{re.escape(key)} = [^#\n]*", f"{key} = {value} ", text, flags=re.M)
        if n != 1:
            raise SystemExit(f"{NAME}: no single '{key} = ...' line to set back")
    path = folder / f"{NAME}_{tag}.toml"
    path.write_text(text)
    return path


def campaigns(n: int, shipped: Path | None, changes: list[str]) -> None:
    rows = []
    with tempfile.TemporaryDirectory(prefix="mjl-ablation-") as tmp:
        tmp = Path(tmp)
        for change, params in {"none": {}, **{c: AS_PRINTED[c] for c in changes}}.items():
            out = tmp / f"out_{change}"
            if change == "none" and shipped is not None:
                out = shipped
            else:
                path = variant_file(params, tmp, change)
                campaign.run_campaign(str(path), n, seed=0, out=out, workers=1, progress=False)
            _, errs, outcomes = run_errors(out, n)
            rows.append((change, outcomes, errs))
            print(f"done: without {change}: {outcomes}", flush=True)
            print(_row(change, outcomes, errs, n), flush=True)
    print(f"\n| set back | outcomes ({n} runs) | landed | max \\|Δx\\| (m) | max \\|Δy\\| (m) | "
          "max \\|Δz\\| (m) | runs within all three bounds | touchdown horizontal speed, max (m/s) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for row in rows:
        print(_row(*row, n))


def _row(change: str, outcomes: dict, errs: list[dict], n: int) -> str:
    got = {k: np.abs([e[k] for e in errs]) for k in ("dx_m", "dy_m", "dz_m", "horizontal_mps")}
    within = sum(all(abs(e[k]) <= PAPER_BOUNDS[k] for k in ("dx_m", "dy_m", "dz_m")) for e in errs)
    text = ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
    label = "nothing (as shipped)" if change == "none" else f"{change}: {AS_PRINTED[change]}"
    maxima = " | ".join(f"{got[k].max():.3g}" if len(errs) else "—" for k in ("dx_m", "dy_m", "dz_m"))
    speed = f"{got['horizontal_mps'].max():.2f}" if len(errs) else "—"
    return (f"| {label} | {text} | {outcomes.get('landed', 0)}/{n} | {maxima} | {within}/{n} | "
            f"{speed} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--campaign", type=int, metavar="N", help="N-run campaigns instead")
    ap.add_argument("--shipped", type=Path, metavar="DIR", help="campaign folder of the shipped scenario")
    ap.add_argument("--changes", default=",".join(AS_PRINTED), metavar="C7,C8,...",
                    help="which changes to set back, in this order (default: all)")
    args = ap.parse_args()
    changes = args.changes.split(",")
    unknown = sorted(set(changes) - set(AS_PRINTED))
    if unknown:
        ap.error(f"--changes: unknown {', '.join(unknown)} (known: {', '.join(AS_PRINTED)})")
    if args.campaign:
        campaigns(args.campaign, args.shipped, changes)
    else:
        single_runs(changes)


if __name__ == "__main__":
    main()

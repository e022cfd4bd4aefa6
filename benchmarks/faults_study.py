"""The fault study of reports/faults.md: pontani2023 and canuto2013 flown with one fault each,
100-run campaigns with the papers' dispersions, beside the nominal campaigns.

    python benchmarks/faults_study.py write out/faults          # the study's scenario files
    python benchmarks/faults_study.py commands out/faults       # the campaigns' commands
    python benchmarks/faults_study.py table out/faults          # the outcome table (Markdown)
    python benchmarks/faults_study.py by-drawn out/faults       # by the drawn onset or delay

Each study scenario is a shipped scenario's file with one ``[[faults]]`` entry (and its
dispersions) appended: ``write`` makes ``DIR/NAME.toml`` (the nominal campaigns fly the shipped
scenarios); the campaigns run one at a time
(``nice -n 10 mjlander mc DIR/NAME.toml -n 100 --seed 0 --workers 1 --out DIR/NAME``, then
``mjlander report DIR/NAME``: its "Outcome by fault" tables).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mjlander import campaign
from mjlander.analysis import fault_report
from mjlander.scenario import scenario_path

NAV_FROZEN = """
[[faults]]
kind = "sensor_frozen"
start_phase = 2                  # the guidance's phase 2 (nominal 365-375 s)
delay_s = 3.0                    # assumption: into phase 2, dispersed below
duration_s = {d}.0                 # assumption: the navigation packet frozen {d} s
[dispersions."faults[0].delay_s"]
kind = "uniform"
low = -3.0                       # assumption: onset uniform on [0, 6] s into phase 2
high = 3.0                       # assumption: see above
"""

# name -> (shipped scenario, what is appended: the fault and its dispersions)
STUDY = {
    "pontani2023_nominal": ("pontani2023", ""),
    "pontani2023_jet_stuck_closed": ("pontani2023", """
[[faults]]
kind = "jet_stuck_closed"
target = "jets"
pick_one = true                  # each single side jet: one drawn per run
start_s = 180.0                  # assumption: the middle of phase 1 (nominal 0-365 s), dispersed below
[dispersions."faults[0].start_s"]
kind = "uniform"
low = -180.0                     # assumption: onset uniform on [0, 360] s, within phase 1
high = 180.0                     # assumption: see above
"""),
    "pontani2023_thrust_95": ("pontani2023", """
[[faults]]
kind = "thrust_scale"
target = "main_engine"
magnitude = 0.95                 # assumption: main thrust -5 % for the whole descent
"""),
    "pontani2023_thrust_90": ("pontani2023", """
[[faults]]
kind = "thrust_scale"
target = "main_engine"
magnitude = 0.9                  # assumption: main thrust -10 % for the whole descent
"""),
    **{f"pontani2023_nav_frozen_{d}s": ("pontani2023", NAV_FROZEN.format(d=d)) for d in (1, 3)},
    "canuto2013_nominal": ("canuto2013", ""),
    "canuto2013_engine_out": ("canuto2013", """
[[faults]]
kind = "engine_out"
target = "engines"
pick_one = true                  # one of the four thrusters, drawn per run
start_s = 44.8                   # assumption: the middle of the powered descent (nominal cut-off 89.6 s), dispersed below
[dispersions."faults[0].start_s"]
kind = "uniform"
low = -44.8                      # assumption: onset uniform on [0, 89.6] s
high = 44.8                      # assumption: see above
"""),
}


def scenario_text(name: str) -> str:
    """A study scenario: the shipped file, renamed, with the fault appended."""
    base, extra = STUDY[name]
    text = scenario_path(base).read_text()
    renamed = text.replace(f'name = "{base}"', f'name = "{name}"', 1)
    return renamed + extra


def source(folder: Path, name: str) -> str:
    """What a campaign flies: the shipped scenario for a nominal entry, else the written file."""
    base, extra = STUDY[name]
    return f"{folder}/{name}.toml" if extra else base


def write(folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (_, extra) in STUDY.items():
        if not extra:
            continue
        path = folder / f"{name}.toml"
        path.write_text(scenario_text(name))
        paths.append(path)
    return paths


def table(folder: Path) -> str:
    """Outcomes per campaign, each rate with its Wilson 95 % interval."""
    return fault_report.outcomes_table({name: campaign.read_rows(folder / name) for name in STUDY
                                         if (folder / name / "runs.csv").exists()})


def by_drawn(folder: Path, name: str, bins: int = 3) -> str:
    """Outcomes of one campaign by the fault value it dispersed (onset or delay), in equal bins."""
    rows = campaign.read_rows(folder / name)
    column = next(c for c in rows[0] if c.startswith("faults[0].") and c.endswith(("start_s", "delay_s")))
    values = [float(r[column]) for r in rows]
    lo, hi = min(values), max(values)
    lines = [f"| `{column}` | runs | landed | hard landing | tipped over | crashed | error |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    which = [min(int((v - lo) / (hi - lo) * bins), bins - 1) for v in values]
    for b in range(bins):
        a, z = lo + b * (hi - lo) / bins, lo + (b + 1) * (hi - lo) / bins
        group = [r for r, w in zip(rows, which) if w == b]
        cells = []
        for o in ("landed", "hard_landing", "tipped_over", "crashed", "error"):
            k = sum(r["outcome"] == o for r in group)
            low, high = fault_report.wilson(k, len(group))
            cells.append(f"{k} [{100 * low:.0f}-{100 * high:.0f} %]")
        lines.append(f"| {a:.1f}-{z:.1f} s | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("what", choices=("write", "commands", "table", "by-drawn"))
    ap.add_argument("folder", type=Path)
    args = ap.parse_args()
    if args.what == "write":
        for p in write(args.folder):
            print(p)
    elif args.what == "commands":
        for name in STUDY:
            print(f"nice -n 10 mjlander mc {source(args.folder, name)} -n 100 --seed 0 --workers 1 "
                  f"--out {args.folder}/{name} && mjlander report {args.folder}/{name}")
    elif args.what == "table":
        print(table(args.folder))
    else:
        for name, (_, extra) in STUDY.items():
            if extra and "[dispersions." in extra and (args.folder / name / "runs.csv").exists():
                print(f"{name}:\n\n{by_drawn(args.folder, name)}\n")


if __name__ == "__main__":
    main()

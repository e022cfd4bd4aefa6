"""The terrain study of reports/terrain.md: pontani2023 and canuto2013 with their papers'
dispersions, on the smooth sphere and on the planet's terrain (mjlander/plant/planet_terrain.py) at two
roughness levels and on a 10-degree mean slope; and the Peregrine's ZEM/ZEV and LCvx baselines from
1 km over rough_high and the slope, blind and with hazard detection and avoidance (``_hda``:
the flash lidar and ``[controller.params.hazard]``, `mjlander_controllers.hazard`); and canuto2013's
own stack with the chain over rough_high (``canuto2013_rough_high_sites_hda``, and with the gate
at 30 m, ``_gate30``), beside its blind ``canuto2013_rough_high_sites``.

    python benchmarks/terrain_study.py write out/terrain       # the study's scenario files
    python benchmarks/terrain_study.py commands out/terrain    # the campaigns' commands
    python benchmarks/terrain_study.py table out/terrain       # outcomes, pad loads, tilt, rocks
    python benchmarks/terrain_study.py hda out/terrain         # the hazard campaigns, divert, sites

Each study scenario is a shipped scenario's file with a ``[terrain]`` table of kind ``planet``
appended (the smooth campaigns fly the shipped files); the campaigns run one at a time
(``nice -n 10 mjlander mc DIR/NAME.toml -n 100 --seed 0 --workers 1 --out DIR/NAME``).
The Peregrine baselines aim at a ``[target]`` drawn within +/- 0.002 deg (+/- 61 m on the Moon)
in place of their fixed site, so that the runs sample the terrain.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np

from mjlander import campaign, scenario
from mjlander.analysis import fault_report
from mjlander.plant.planet_terrain import PlanetTerrain
from mjlander.plant.planets import PLANETS
from mjlander.scenario.sites import unit_vector

TERRAIN = """
[terrain]
kind = "planet"
seed = 1                         # assumption: the planet's terrain draw
crater_density_scale = {craters} # assumption: x the Trask (1966) lunar steady state N(>D) = 10^-1.1 D^-2 per m^2 (on Mars too)
crater_diameter_min_m = 2.0      # assumption: 8 heightfield cells across
crater_diameter_max_m = 40.0     # assumption: larger craters are the site selection's business
crater_depth_ratio = 0.1         # assumption: depth/diameter of degraded small craters
rock_abundance = {rocks}         # assumption: Golombek & Rapp (1997) k, the area fraction covered by rocks
rock_diameter_min_m = 0.2        # assumption: smaller rocks stand below 0.1 m
rock_diameter_max_m = 2.0        # assumption
slope_deg = {slope}              # assumption: the mean slope of the study
slope_wavelength_m = 100.0       # assumption: 50-m ramps up and down
size_m = 24.0                    # assumption: the loaded patch's side
resolution = 97                  # assumption: 0.25-m cells
load_altitude_m = 300.0          # assumption: the patch is loaded below 300 m
friction = 0.6                   # assumption: footpad on regolith
"""

LEVELS = {  # name -> (crater_density_scale, rock_abundance, slope_deg); None: the smooth sphere
    "smooth": None,
    "rough_low": (0.25, 0.02, 0.0),
    "rough_high": (1.0, 0.10, 0.0),
    "slope10": (0.0, 0.0, 10.0),
}
SITES = """
[dispersions.target.latitude_deg]
kind = "uniform"
low = -0.002                     # assumption: site O anywhere within +/- 119 m north-south, so the runs sample the terrain
high = 0.002                     # assumption: see above
[dispersions.target.longitude_deg]
kind = "uniform"
low = -0.002                     # assumption: +/- 112 m east-west at latitude 18.38 deg
high = 0.002                     # assumption: see above
"""
SITES_MOON = """
[target]
latitude_deg = 0.0               # assumption: the baselines' site, drawn below
longitude_deg = 0.0              # assumption: see above
""" + SITES.replace("+/- 119 m north-south", "+/- 61 m north-south on the Moon").replace(
    "+/- 112 m east-west at latitude 18.38 deg", "+/- 61 m east-west at the equator")
HDA = """
[sensors.lidar]
enabled = true
period_s = 0.5                   # assumption: 2 images a second
position_body_m = {mount}
boresight_body = [-1.0, 0.0, 0.0]    # assumption: looking down the thrust axis
rows = 64                        # assumption
cols = 64                        # assumption
fov_rad = 0.35                   # assumption: 20 deg square field (21 m across at 60 m)
max_range_m = 1000.0             # assumption
noise_m = 0.02                   # assumption: 2 cm 1-sigma range noise per pixel

[controller.params.hazard]
gate_height_m = 60.0             # assumption: scan at 60 m (0.33-m pixels at nadir)
images_per_scan = 3              # assumption
rescan_height_m = 30.0           # assumption: a second look at 30 m (0.16-m pixels)
propellant_kg = {propellant}
propellant_reserve_kg = 50.0     # assumption
max_slope_deg = 12.0             # assumption: the gear's design slope (the static tip-over angle is {tip_over} deg, VehicleInfo.tip_over_rad)
"""
PEREGRINE_HDA = HDA.format(
    mount="[-0.55, 0.0, 0.0]  # assumption: under the hull, on the thrust axis", tip_over="48.2",
    propellant="750.0            # assets/peregrine/vehicle.toml: usable propellant (an assumption there)")
CANUTO_HDA = HDA.format(
    mount="[-0.6, 0.0, 0.0]   # assumption: on the thrust axis, at the hull's bottom face (assets/canuto4000/README.md: 1.2 m high about the CoM)",
    tip_over="49.5",
    propellant="1200.0           # assets/canuto4000/vehicle.toml: usable propellant (an assumption there)")
CANUTO_HDA_GATE30 = CANUTO_HDA.replace(
    "gate_height_m = 60.0             # assumption: scan at 60 m (0.33-m pixels at nadir)",
    "gate_height_m = 30.0             # assumption: scan at 30 m (0.16-m pixels at nadir)").replace(
    "rescan_height_m = 30.0           # assumption: a second look at 30 m (0.16-m pixels)",
    "rescan_height_m = 0.0            # assumption: no second look")
BASES = ("pontani2023", "canuto2013")
LAWS = ("zem_zev", "lcvx")  # the Peregrine baselines flown with and without hazard avoidance
PEREGRINE = {f"peregrine_{law}_{level}{hda}": (f"baseline_peregrine_{law}", level, hda)
             for law in LAWS for level in ("rough_high", "slope10") for hda in ("", "_hda")}
# name -> (shipped scenario, terrain level, what else is appended); canuto2013 lands within 5 m of
# its site O, so its "_sites" campaigns also disperse the site to sample the terrain; and on
# rough_high it flies the hazard chain too (_hda: its own stack retargeted, Canuto2013)
STUDY = {**{f"{base}_{level}": (base, level, "") for base in BASES for level in LEVELS},
         **{f"canuto2013_{level}_sites": ("canuto2013", level, SITES)
            for level in LEVELS if LEVELS[level] is not None},
         "canuto2013_rough_high_sites_hda": ("canuto2013", "rough_high", SITES + CANUTO_HDA),
         "canuto2013_rough_high_sites_hda_gate30": ("canuto2013", "rough_high",
                                                    SITES + CANUTO_HDA_GATE30)}
HDA_STUDY = {**PEREGRINE, **{n: STUDY[n] for n in STUDY if n.startswith("canuto2013_rough_high_sites")}}


def peregrine_text(name: str) -> str:
    """A Peregrine study scenario: the shipped baseline, renamed, its controller's site replaced by
    the drawn [target], the [terrain] table appended, and the lidar and hazard tables for _hda."""
    base, level, hda = PEREGRINE[name]
    craters, rocks, slope = LEVELS[level]
    text = scenario.scenario_path(base).read_text()
    text = re.sub(r"target_(latitude|longitude)_deg = .*\n", "", text)
    text = text.replace(f'name = "{base}"', f'name = "{name}"', 1).replace(
        "[controller]", SITES_MOON.split("\n[dispersions")[0].strip() + "\n\n[controller]", 1)
    return (text + TERRAIN.format(craters=craters, rocks=rocks, slope=slope)
            + SITES_MOON[SITES_MOON.index("\n[dispersions"):] + (PEREGRINE_HDA if hda else ""))


def scenario_text(name: str) -> str:
    """A study scenario: the shipped file, renamed, with its [terrain] table appended."""
    if name in PEREGRINE:
        return peregrine_text(name)
    base, level, extra = STUDY[name]
    craters, rocks, slope = LEVELS[level]
    text = scenario.scenario_path(base).read_text()
    return (text.replace(f'name = "{base}"', f'name = "{name}"', 1)
            + TERRAIN.format(craters=craters, rocks=rocks, slope=slope) + extra)


def source(folder: Path, name: str) -> str:
    base, level, _ = STUDY.get(name) or PEREGRINE[name]
    return base if LEVELS[level] is None else f"{folder}/{name}.toml"


def write(folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (_, level, _) in {**STUDY, **PEREGRINE}.items():
        if LEVELS[level] is not None:
            path = folder / f"{name}.toml"
            path.write_text(scenario_text(name))
            paths.append(path)
    return paths


def reports(folder: Path, name: str) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((folder / name / "runs").glob("run_*.json"))]


def ground_heights(folder: Path, name: str, runs: list[dict]) -> np.ndarray:
    """The terrain's height [m] under each touchdown's CoM (0 on the smooth sphere)."""
    if LEVELS[STUDY[name][1]] is None:
        return np.zeros(len(runs))
    sc = scenario.load(source(folder, name))
    terrain = PlanetTerrain(sc.terrain, PLANETS[sc.environment.planet].radius_m)
    return np.array([terrain.height_m(unit_vector(r["touchdown"]["latitude_deg"],
                                                  r["touchdown"]["longitude_deg"])[None])[0]
                     for r in runs])


def outcome_table(folder: Path, names=STUDY) -> str:
    """Outcomes per campaign, each rate with its Wilson 95 % interval."""
    return fault_report.outcomes_table({name: campaign.read_rows(folder / name) for name in names
                                         if (folder / name / "runs.csv").exists()})


def _median_max(x) -> str:
    x = np.asarray(x, float)
    return f"{np.median(x):.1f} / {x.max():.1f}" if len(x) else "-"


def hda_table(folder: Path) -> str:
    """Per campaign of `HDA_STUDY`: propellant, distance from the drawn target at touchdown, and with
    hazard avoidance the divert, the touchdown's distance from the chosen site, and how many of
    the chosen sites are truly safe (`hazard_truth.site_safe`: the terrain's
    own surface scored with the flight software's limits)."""
    lines = ["| campaign | runs | landed | propellant, median / max [kg] | from the target, median / "
             "max [m] | divert, median / max [m] | from the chosen site, median / max [m] | "
             "sites chosen | truly safe |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name in HDA_STUDY:
        if not (folder / name / "runs").is_dir():
            continue
        runs = reports(folder, name)
        landed = sum(r["outcome"] == "landed" for r in runs)
        prop = [r["propellant_used_kg"] for r in runs]
        miss = [r["touchdown"]["target_error_m"]["surface"] for r in runs if r["touchdown"]]
        cells = ["-"] * 4
        if "_hda" in name:
            cells = _site_cells(folder, name, runs)
        lines.append(f"| {name} | {len(runs)} | {landed} | {_median_max(prop)} | {_median_max(miss)} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def _site_cells(folder: Path, name: str, runs: list[dict]) -> list[str]:
    import hazard_truth as ht
    from mjlander.plant.config import PlantConfig
    from mjlander.plant.physics import Physics
    from mjlander_controllers import hazard as hz

    sc = scenario.load(source(folder, name))
    ph = Physics(PlantConfig.of(sc))
    settings = hz.HazardSettings.from_params(dict(sc.controller.params["hazard"]))
    limits = hz.Limits.of(ph.vehicle_info(), settings)
    divert, off, safe, chosen = [], [], 0, 0
    for r in runs:
        tel = r["gnc"]["telemetry_final"]
        divert.append(tel.get("hda_divert_m", 0.0))
        if "hda_site_east_m" not in tel:
            continue
        chosen += 1
        xy = np.array([tel["hda_site_east_m"], tel["hda_site_north_m"]])
        target = r["target"]  # the drawn site
        frame = ht.SiteFrame(unit_vector(target["latitude_deg"], target["longitude_deg"]),
                             ph.planet.radius_m)
        safe += ht.site_safe(ph.patch.terrain, frame, xy, limits, settings)[0]
        if r["touchdown"]:
            e = r["touchdown"]["target_error_m"]
            off.append(float(np.hypot(e["east"] - xy[0], e["north"] - xy[1])))
    return [_median_max(divert), _median_max(off), f"{chosen}", f"{safe}"]


def touchdown_table(folder: Path) -> str:
    """Per campaign (runs with a touchdown): pad loads, vertical speed, tilt after settling, the
    ground under the touchdown, rock contacts: median and maximum (minimum for the ground)."""
    lines = ["| campaign | touchdowns | peak pad load, median / max [kN] | vertical speed, median / "
             "max [m/s] | tilt after settling, median / max [deg] | ground under the CoM, "
             "min / median / max [m] | runs with a pad on a rock | runs with the hull on a rock |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name in STUDY:
        if not (folder / name / "runs").is_dir():
            continue
        runs = [r for r in reports(folder, name) if r["touchdown"] is not None]
        if not runs:
            continue
        load = np.array([max(p["peak_normal_force_N"] for p in r["touchdown"]["pads"]) for r in runs]) / 1e3
        vz = np.array([-r["touchdown"]["com_velocity_surface_mps"]["vertical"] for r in runs])
        tilt = np.array([r["touchdown"]["terms"]["final_tilt_deg"] for r in runs])
        h = ground_heights(folder, name, runs)
        rock = [r["touchdown"]["rock_contact"] for r in runs]
        pads = sum(bool(c and c["pads"]) for c in rock)
        hull = sum(bool(c and c["hull"]) for c in rock)
        rocks_cell = (f"{pads}", f"{hull}") if any(c is not None for c in rock) else ("-", "-")
        lines.append(
            f"| {name} | {len(runs)} | {np.median(load):.1f} / {load.max():.1f} | "
            f"{np.median(vz):.2f} / {vz.max():.2f} | {np.median(tilt):.1f} / {tilt.max():.1f} | "
            f"{h.min():+.2f} / {np.median(h):+.2f} / {h.max():+.2f} | {rocks_cell[0]} | {rocks_cell[1]} |")
    return "\n".join(lines)


def by_ground(folder: Path, name: str) -> str:
    """One campaign's outcomes by the ground height under the touchdown, in three bins."""
    runs = [r for r in reports(folder, name) if r["touchdown"] is not None]
    h = ground_heights(folder, name, runs)
    edges = [-math.inf, -0.25, 0.25, math.inf]
    lines = ["| ground under the CoM | runs | landed | hard landing | tipped over | crashed |",
             "|---|---:|---:|---:|---:|---:|"]
    for a, b in zip(edges[:-1], edges[1:]):
        group = [r for r, x in zip(runs, h) if a <= x < b]
        label = (f"below {b:+.2f} m" if a == -math.inf else f"above {a:+.2f} m" if b == math.inf
                 else f"{a:+.2f} to {b:+.2f} m")
        cells = [str(sum(r["outcome"] == o for r in group))
                 for o in ("landed", "hard_landing", "tipped_over", "crashed")]
        lines.append(f"| {label} | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def by_rock(folder: Path, name: str) -> str:
    """One campaign's outcomes for the runs with and without a pad on a rock."""
    runs = [r for r in reports(folder, name) if r["touchdown"] is not None]
    lines = ["| pads on rocks | runs | landed | hard landing | tipped over | crashed | "
             "peak pad load, median [kN] | tilt after settling, median [deg] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for label, on in (("none", False), ("one or more", True)):
        group = [r for r in runs if bool(r["touchdown"]["rock_contact"]["pads"]) == on]
        if not group:
            continue
        cells = [str(sum(r["outcome"] == o for r in group))
                 for o in ("landed", "hard_landing", "tipped_over", "crashed")]
        load = np.median([max(p["peak_normal_force_N"] for p in r["touchdown"]["pads"]) for r in group])
        tilt = np.median([r["touchdown"]["terms"]["final_tilt_deg"] for r in group])
        lines.append(f"| {label} | {len(group)} | " + " | ".join(cells)
                     + f" | {load / 1e3:.1f} | {tilt:.1f} |")
    return "\n".join(lines)


def wall_table(folder: Path, names=STUDY) -> str:
    """Wall time per run of each campaign (one worker, one after the other on a shared machine)."""
    lines = ["| campaign | wall per run, mean / max [s] |", "|---|---:|"]
    for name in names:
        if (folder / name / "runs.csv").exists():
            wall = np.array([float(r["wall_time_s"]) for r in campaign.read_rows(folder / name)])
            lines.append(f"| {name} | {wall.mean():.2f} / {wall.max():.2f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("what", choices=("write", "commands", "table", "hda"))
    ap.add_argument("folder", type=Path)
    ap.add_argument("-n", type=int, default=100, help="runs per campaign (commands)")
    args = ap.parse_args()
    if args.what == "write":
        for p in write(args.folder):
            print(p)
    elif args.what == "commands":
        for name in {**STUDY, **PEREGRINE}:
            print(f"nice -n 10 mjlander mc {source(args.folder, name)} -n {args.n} --seed 0 "
                  f"--workers 1 --out {args.folder}/{name}")
    elif args.what == "hda":
        print(outcome_table(args.folder, HDA_STUDY) + "\n\n" + hda_table(args.folder) + "\n\n"
              + wall_table(args.folder, HDA_STUDY))
    else:
        print(outcome_table(args.folder) + "\n\n" + touchdown_table(args.folder) + "\n\n"
              + wall_table(args.folder))
        for name, (_, level, _) in STUDY.items():
            if LEVELS[level] is not None and (args.folder / name / "runs").is_dir():
                print(f"\n{name}, by the ground under the touchdown:\n\n{by_ground(args.folder, name)}")
                if LEVELS[level][1] > 0.0:
                    print(f"\n{name}, by rock contact:\n\n{by_rock(args.folder, name)}")


if __name__ == "__main__":
    main()

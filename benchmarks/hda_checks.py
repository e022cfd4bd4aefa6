"""The hazard-detection chain against the planet terrain's ground truth (reports/terrain.md,
"Hazard detection"): lidar scans by the plant over points drawn on the terrain, each mapped and
scored by the flight software (`mjlander_controllers.hazard`) with a scenario's lidar and hazard
settings, and compared with the terrain's own surface (`hazard_truth.py`).

What is compared:

* rock detection: per rock on the scored map, the largest residual of a cell within its radius
  over that cell's footprint plane; recall of the rocks taller (D/2) than the hull clearance and
  false alarms of the cells clear of rocks, over thresholds (ROC) and over the scan height, for
  one scan and for the flight's scan and re-scan together;
* slope on the ramps of a sloped terrain: the map's slope less the ramps' own, over the cells whose
  footprint lies on one ramp;
* chosen sites: the site `hazard.choose` picks (target: the scan's centre, any distance reachable)
  after the scan and, from a scan height above ``rescan_height_m``, a re-scan from there, scored
  on the true surface with the same limits.

    python benchmarks/hda_checks.py SCENARIO.toml --heights 30 60 100 150 --scans 40
"""

from __future__ import annotations

import argparse

import numpy as np

from mjlander import scenario
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.scenario.sites import unit_vector
from mjlander_controllers import hazard as hz

import hazard_truth as ht

PAD_HEIGHT_M = 0.95  # the Peregrine's CoM over its pads' plane (assets/peregrine/README.md)


def scan(ph, spec, settings, frame, xy, height_m, rng, emap=None) -> hz.ElevationMap:
    """One scan: ``images_per_scan`` images from the pads ``height_m`` over the point, into a new
    map or ``emap``."""
    emap = emap or hz.ElevationMap(xy, settings.map_half_m, settings.cell_m)
    for _ in range(settings.images_per_scan):
        reading, r, q = ht.lidar_image(ph, spec, frame, xy, height_m + PAD_HEIGHT_M, rng)
        emap.add(frame.to_site(hz.lidar_points(reading, r, q)))
    return emap


def ramp_cells(hmap: hz.HazardMap, wave_m: float, footprint_m: float, cell_m: float) -> np.ndarray:
    """Cells whose footprint lies on one ramp (ridges and valleys every half wavelength from a
    quarter wavelength north of the equator; the site frame's y is north of the equator)."""
    half = 0.5 * wave_m
    d = np.abs(np.mod(hmap.y_m - 0.5 * half, half) - 0.5 * half)  # from the ramp's middle
    return np.isfinite(hmap.slope_rad) & (0.5 * half - d > footprint_m + cell_m)


def study(path: str, heights: list[float], scans: int, seed: int = 1) -> dict:
    sc = scenario.load(path)
    ph = Physics(PlantConfig.of(sc))
    vi = ph.vehicle_info()
    settings = hz.HazardSettings.from_params(dict(sc.controller.params["hazard"]))
    limits = hz.Limits.of(vi, settings)
    frame = ht.SiteFrame(unit_vector(0.0, 0.0), vi.planet.radius_m)
    spec = sc.sensors.instruments()["lidar"]
    terrain = ph.patch.terrain
    out = {"limits": limits, "settings": settings, "clearance_m": vi.hull_clearance_m, "heights": {}}
    for h in heights:
        rng = np.random.default_rng(seed)
        stats = {"heights": [], "stats": [], "clear": [], "slope_err_deg": [], "sites": [],
                 "flight_heights": [], "flight_stats": [], "flight_clear": []}
        for _ in range(scans):
            xy = rng.uniform(-50.0, 50.0, 2)
            emap = scan(ph, spec, settings, frame, xy, h, rng)
            hmap = hz.hazard_map(emap, limits, settings.min_coverage)
            rocks = ht.rocks_site(terrain, frame, xy, settings.map_half_m)
            a, b, c = ht.rock_statistics(hmap, rocks, settings.cell_m)
            stats["heights"].append(a), stats["stats"].append(b), stats["clear"].append(c)
            if sc.terrain.slope_deg > 0.0:
                one = ramp_cells(hmap, sc.terrain.slope_wavelength_m, limits.footprint_radius_m,
                                 settings.cell_m)
                stats["slope_err_deg"].append(np.degrees(hmap.slope_rad[one]) - sc.terrain.slope_deg)
            if 0.0 < settings.rescan_height_m < h:  # the flight's second look, from above the point
                hmap = hz.hazard_map(scan(ph, spec, settings, frame, xy, settings.rescan_height_m,
                                          rng, emap), limits, settings.min_coverage)
                a, b, c = ht.rock_statistics(hmap, rocks, settings.cell_m)
                stats["flight_heights"].append(a), stats["flight_stats"].append(b)
                stats["flight_clear"].append(c)
            s_m = hz.margin_score(hmap, settings.cell_m, settings.landing_margin_m)
            choice = hz.choose(hmap, s_m, xy, xy, lambda d: np.ones_like(d, bool),
                               settings.distance_scale_m)
            if choice is not None:
                stats["sites"].append(ht.site_safe(terrain, frame, choice.xy_m, limits, settings))
        out["heights"][h] = {k: (v if k == "sites" else np.concatenate(v) if v else np.zeros(0))
                             for k, v in stats.items()}
    return out


def tables(res: dict, scans: int) -> str:
    L, clearance = res["limits"], res["clearance_m"]
    thr = L.protrusion_m
    lines = [f"| pads' height at the scans [m] | pixel at nadir, first scan [m] | rocks taller than {clearance:.2f} m "
             f"| recall at {thr:.2f} m | false alarms at {thr:.2f} m | slope error, mean / max [deg] "
             "| sites chosen | truly safe |", "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    fov, rescan = res["fov_rad"], res["settings"].rescan_height_m
    for h, s in res["heights"].items():
        rows = [(f"{h:g}", "")] + ([(f"{h:g}, then {rescan:g}", "flight_")] if len(s["flight_heights"]) else [])
        for label, key in rows:
            (_, recall, fa), = ht.roc(s[key + "heights"], s[key + "stats"], s[key + "clear"], clearance,
                                      np.array([thr]))
            tall = int(np.sum(s[key + "heights"] > clearance))
            err = s["slope_err_deg"]
            slope = f"{err.mean():+.3f} / {np.abs(err).max():.3f}" if len(err) and not key else "-"
            sites = "- | -"  # the sites are chosen after the last scan
            if key or not len(s["flight_heights"]):
                sites = f"{len(s['sites'])} of {scans} | {sum(ok for ok, _ in s['sites'])}"
            lines.append(f"| {label} | {h * fov / 64:.2f} | {tall} | {recall:.3f} | {fa:.4f} | {slope} | {sites} |")
    return "\n".join(lines)


def roc_table(res: dict, height: float) -> str:
    s = res["heights"][height]
    rows = ht.roc(s["heights"], s["stats"], s["clear"], res["clearance_m"],
                  np.array([0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45]))
    lines = ["| threshold [m] | recall | false-alarm rate |", "|---:|---:|---:|"]
    lines += [f"| {t:.2f} | {r:.3f} | {f:.4f} |" for t, r, f in rows]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("scenario")
    ap.add_argument("--heights", type=float, nargs="+", default=[30.0, 60.0, 100.0, 150.0])
    ap.add_argument("--scans", type=int, default=40)
    ap.add_argument("--roc-height", type=float, default=60.0)
    args = ap.parse_args()
    res = study(args.scenario, args.heights, args.scans)
    res["fov_rad"] = scenario.load(args.scenario).sensors.instruments()["lidar"].fov_rad
    print(tables(res, args.scans))
    if args.roc_height in res["heights"]:
        print(f"\nROC at {args.roc_height:g} m:\n\n" + roc_table(res, args.roc_height))


if __name__ == "__main__":
    main()

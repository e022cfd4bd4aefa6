"""The hazard-detection chain against the planet terrain's ground truth (reports/terrain.md,
"Hazard detection"): lidar scans by the plant over points drawn on the terrain, each mapped and
scored by the flight software (`mjlander_controllers.hazard`) with a scenario's lidar and hazard
settings, and compared with the terrain's own surface (`hazard_truth.py`).

What is compared:

* rock detection: per rock on the scored map (the cell holding its centre scored), the largest
  residual over its own footprint plane of the scored cells the rock's disc overlaps; recall of the rocks taller (D/2) than the hull clearance and
  false alarms of the cells clear of rocks, over thresholds (ROC) and over the scan height, for
  one scan and for the flight's scan and re-scan together; beside them the most a cap of the
  clearance's radius can read low between the pixels at nadir (`under_read`); at the ROC's
  height the tall rocks missed, with their true tops over the map's footprint plane and, with
  ``--truth-planes``, over the plane fitted to the true surface, and the recall of the rocks
  whose true top stands more than the clearance over that plane (under the hull);
* slope on the ramps of a sloped terrain: the map's slope less the ramps' own, over the cells whose
  footprint lies on one ramp;
* chosen sites: the site `hazard.choose` picks (target: the scan's centre, any distance reachable)
  after the scan and, from a scan height above ``rescan_height_m``, a re-scan from there, scored
  on the true surface with the same limits.

    python benchmarks/hda_checks.py SCENARIO.toml --heights 30 60 100 150 --scans 40 [--truth-planes]
"""

from __future__ import annotations

import argparse
import math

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


def study(path: str, heights: list[float], scans: int, seed: int = 1, truth_planes: bool = False) -> dict:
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
        keys = ("heights", "stats", "tops", "true_tops", "clear")
        stats = {"slope_err_deg": [], "sites": [], **{p + k: [] for p in ("", "flight_") for k in keys}}
        for _ in range(scans):
            xy = rng.uniform(-50.0, 50.0, 2)
            emap = scan(ph, spec, settings, frame, xy, h, rng)
            hmap = hz.hazard_map(emap, limits, settings.min_coverage)
            rocks = ht.rocks_site(terrain, frame, xy, settings.map_half_m)
            truth = None
            if truth_planes:  # the footprint planes of the true surface on the map's grid
                truth = hz.hazard_map(ht.truth_map(terrain, frame, emap), limits, settings.min_coverage)
            for key, v in zip(keys, ht.rock_statistics(hmap, rocks, settings.cell_m, truth)):
                stats[key].append(v)
            if sc.terrain.slope_deg > 0.0:
                one = ramp_cells(hmap, sc.terrain.slope_wavelength_m, limits.footprint_radius_m,
                                 settings.cell_m)
                stats["slope_err_deg"].append(np.degrees(hmap.slope_rad[one]) - sc.terrain.slope_deg)
            if 0.0 < settings.rescan_height_m < h:  # the flight's second look, from above the point
                hmap = hz.hazard_map(scan(ph, spec, settings, frame, xy, settings.rescan_height_m,
                                          rng, emap), limits, settings.min_coverage)
                for key, v in zip(keys, ht.rock_statistics(hmap, rocks, settings.cell_m, truth)):
                    stats["flight_" + key].append(v)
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
    lines = [f"| pads' height at the scans [m] | pixel at nadir, first scan [m] | largest under-read of a "
             f"{clearance:.2f}-m cap between pixels [m] | rocks taller than {clearance:.2f} m "
             f"| recall at {thr:.2f} m | false alarms at {thr:.2f} m | slope error, mean / max [deg] "
             "| sites chosen | truly safe |", "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    fov = res["fov_rad"]
    for h, s in res["heights"].items():
        for label, key in _maps(res, h):
            (_, recall, fa), = ht.roc(s[key + "heights"], s[key + "stats"], s[key + "clear"], clearance,
                                      np.array([thr]))
            tall = int(np.sum(s[key + "heights"] > clearance))
            err = s["slope_err_deg"]
            slope = f"{err.mean():+.3f} / {np.abs(err).max():.3f}" if len(err) and not key else "-"
            sites = "- | -"  # the sites are chosen after the last scan
            if key or not len(s["flight_heights"]):
                sites = f"{len(s['sites'])} of {scans} | {sum(ok for ok, _ in s['sites'])}"
            pixel = h * fov / 64
            lines.append(f"| {label} | {pixel:.2f} | {under_read(clearance, pixel):.3f} | {tall} | {recall:.3f} "
                         f"| {fa:.4f} | {slope} | {sites} |")
    return "\n".join(lines)


def under_read(radius_m: float, pixel_m: float) -> float:
    """The most a cap of radius R can read low on a square grid of samples p apart: its top is at
    most p / sqrt(2) from a sample, where the cap stands R - sqrt(R^2 - p^2 / 2) lower (R when
    that distance passes the cap's edge)."""
    return radius_m - math.sqrt(max(radius_m ** 2 - 0.5 * pixel_m ** 2, 0.0))


def roc_table(res: dict, height: float) -> str:
    s = res["heights"][height]
    rows = ht.roc(s["heights"], s["stats"], s["clear"], res["clearance_m"],
                  np.array([0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45]))
    lines = ["| threshold [m] | recall | false-alarm rate |", "|---:|---:|---:|"]
    lines += [f"| {t:.2f} | {r:.3f} | {f:.4f} |" for t, r, f in rows]
    return "\n".join(lines)


def misses_table(res: dict, height: float) -> str:
    """The rocks taller than the clearance (D/2, or the true top over the true footprint plane)
    whose statistic is at or below the protrusion limit, from the scan at ``height`` and with
    the re-scan."""
    s, clearance, thr = res["heights"][height], res["clearance_m"], res["limits"].protrusion_m
    lines = ["| map | rock height D/2 [m] | true top above the map's footprint plane [m] "
             "| true top above the true footprint plane [m] | statistic [m] |", "|---|---:|---:|---:|---:|"]
    for label, key in _maps(res, height):
        h, stat, top, true = (s[key + k] for k in ("heights", "stats", "tops", "true_tops"))
        for i in np.flatnonzero(((h > clearance) | (true > clearance)) & (stat <= thr)):
            lines.append(f"| {label} | {h[i]:.3f} | {top[i]:.3f} | {true[i]:.3f} | {stat[i]:.3f} |")
    return "\n".join(lines)


def hull_table(res: dict, height: float) -> str:
    """Recall at the protrusion limit of the rocks taller than the clearance (D/2) beside that of
    the rocks whose true top stands more than the clearance over the true footprint plane (the
    plane of the ground the pads stand on, under the hull)."""
    s, clearance, thr = res["heights"][height], res["clearance_m"], res["limits"].protrusion_m
    lines = [f"| map | rocks with D/2 > {clearance:.2f} m | recall at {thr:.2f} m | rocks with the true top "
             f"> {clearance:.2f} m over the true plane | recall at {thr:.2f} m |", "|---|---:|---:|---:|---:|"]
    for label, key in _maps(res, height):
        stat = s[key + "stats"]
        by_d, by_top = s[key + "heights"] > clearance, s[key + "true_tops"] > clearance
        lines.append(f"| {label} | {by_d.sum()} | {np.mean(stat[by_d] > thr):.3f} | {by_top.sum()} "
                     f"| {np.mean(stat[by_top] > thr):.3f} |")
    return "\n".join(lines)


def _maps(res: dict, height: float) -> list[tuple[str, str]]:
    """(label, key prefix) of the scan's map and, where there was one, the map with the re-scan."""
    one = [(f"{height:g}", "")]
    if len(res["heights"][height]["flight_heights"]):
        one.append((f"{height:g}, then {res['settings'].rescan_height_m:g}", "flight_"))
    return one


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("scenario")
    ap.add_argument("--heights", type=float, nargs="+", default=[30.0, 60.0, 100.0, 150.0])
    ap.add_argument("--scans", type=int, default=40)
    ap.add_argument("--roc-height", type=float, default=60.0)
    ap.add_argument("--truth-planes", action="store_true",
                    help="also fit the footprint planes to the true surface (about 5 s a scan)")
    args = ap.parse_args()
    res = study(args.scenario, args.heights, args.scans, truth_planes=args.truth_planes)
    res["fov_rad"] = scenario.load(args.scenario).sensors.instruments()["lidar"].fov_rad
    print(tables(res, args.scans))
    if args.roc_height in res["heights"]:
        print(f"\nROC at {args.roc_height:g} m:\n\n" + roc_table(res, args.roc_height))
        print(f"\nMissed at {args.roc_height:g} m:\n\n" + misses_table(res, args.roc_height))
        if args.truth_planes:
            print(f"\nRocks under the hull at {args.roc_height:g} m:\n\n" + hull_table(res, args.roc_height))


if __name__ == "__main__":
    main()

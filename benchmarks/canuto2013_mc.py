"""The canuto2013 campaign beside Canuto (2013) Tab. 1 and Figs. 9-10: maxima of the tilt and the
horizontal velocity at thruster cut-off (Eq. 69), their histograms (PNG with matplotlib), and the
touchdowns from the pads. Prints Markdown (the campaign section of reports/canuto2013_mc.md).

    python benchmarks/canuto2013_mc.py out/mc/canuto2013_s0 [--png reports/canuto2013_mc.png]
"""

from __future__ import annotations

import argparse
import collections
import math

import numpy as np

from mjlander import campaign

TILT, VEL = "engine_cutoff.tilt_deg", "engine_cutoff.com_velocity_surface_mps.horizontal"


def column(rows: list[dict], name: str) -> np.ndarray:
    return np.array([float(r[name]) for r in rows if isinstance(r.get(name), (int, float))])


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("out")
    ap.add_argument("--png", default=None)
    args = ap.parse_args()
    rows = campaign.read_rows(args.out)
    tilt = np.radians(column(rows, TILT))  # q_f = sin(tilt) ~ tilt (Eq. 69)
    vel = column(rows, VEL)
    outcomes = collections.Counter(r["outcome"] for r in rows)
    print(f"{len(rows)} runs; outcomes (from the pads): "
          + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())) + "\n")
    print("| quantity at cut-off (Eq. 69) | Tab. 1 target (max) | Tab. 1 a priori (max) | "
          "Tab. 1 a posteriori (max) | ours max | ours mean | ours 95th pct | n |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    print(f"| tilt q_f [rad] | 0.02 | 0.02 | 0.015 | {tilt.max():.4f} | {tilt.mean():.4f} | "
          f"{np.percentile(tilt, 95):.4f} | {len(tilt)} |")
    print(f"| horizontal velocity v_f [m/s] | 0.5 | 0.17 | 0.13 | {vel.max():.3f} | {vel.mean():.3f} | "
          f"{np.percentile(vel, 95):.3f} | {len(vel)} |")
    more = [("cut-off time [s]", "engine_cutoff.t_s", 1.0),
            ("vertical velocity at cut-off [m/s]", "engine_cutoff.com_velocity_surface_mps.vertical", 1.0),
            ("pad clearance at cut-off [m]", "engine_cutoff.pad_clearance_m", 1.0),
            ("touchdown vertical speed [m/s]", "touchdown.terms.vertical_speed_mps", 1.0),
            ("touchdown horizontal speed [m/s]", "touchdown.terms.horizontal_speed_mps", 1.0),
            ("tilt at touchdown [deg]", "touchdown.tilt_deg", 1.0),
            ("max strut stroke [m]", "touchdown.terms.max_stroke_m", 1.0),
            ("propellant used [kg]", "propellant_used_kg", 1.0)]
    print("\n| quantity | min | mean | max |\n|---|---:|---:|---:|")
    for label, name, scale in more:
        x = column(rows, name) * scale
        print(f"| {label} | {x.min():.3f} | {x.mean():.3f} | {x.max():.3f} |")
    lat = column(rows, "touchdown.latitude_deg")
    lon = column(rows, "touchdown.longitude_deg")
    if len(lat):
        r0, lat0, lon0 = 3396000.0, math.radians(18.38), math.radians(77.58)
        miss = r0 * np.hypot(np.radians(lat) - lat0, (np.radians(lon) - lon0) * math.cos(lat0))
        print(f"| touchdown distance from the target [m] | {miss.min():.2f} | {miss.mean():.2f} | "
              f"{miss.max():.2f} |")
    if args.png:
        _histograms(tilt, vel, args.png)
        print(f"\nHistograms (Figs. 9-10): `{args.png}`.")


def _histograms(tilt: np.ndarray, vel: np.ndarray, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    ax[0].hist(tilt, bins=20)
    ax[0].set(xlabel="body axial tilt at cut-off q_f [rad]", ylabel="runs", title="cf. Fig. 9")
    ax[1].hist(vel, bins=20)
    ax[1].set(xlabel="horizontal velocity at cut-off v_f [m/s]", title="cf. Fig. 10")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    main()

"""The Cortes-Martinez 2021 Monte Carlo table: the paper's errors at the target for each run of a
campaign (`mjlander mc cortes2021 ...`), their bounds beside the paper's (Sec. 4), as Markdown.

    python benchmarks/cortes2021_mc_table.py out/mc/cortes2021_s0 [more campaign dirs]

Errors are taken at touchdown (first pad contact), from the run's touchdown report (truth): Δx, Δy,
Δz and r from ``touchdown.target_error_m`` against the scenario's ``[target]`` (the pole, its aim
point raised by the CoM's height over the pads: ``up`` is the paper's Δx, the planet-fixed x and y
its Δy and Δz, ``surface`` the distance from the target axis); the angles against the scenario's
reference at that time (`cortes2021_nominal.target_errors`).
"""

from __future__ import annotations

import collections
import json
import math
import sys
from pathlib import Path

import numpy as np

from cortes2021_nominal import target_errors
from mjlander import campaign

# Cortes-Martinez 2021 Sec. 4: "for all cases ... within" these
PAPER_BOUNDS = {"dx_m": 2.54, "dy_m": 9.53, "dz_m": 9.53, "dphi_deg": 0.04, "dgamma_deg": 0.015,
                "omega2_degps": 0.002, "omega3_degps": 0.005}
LABELS = {"dx_m": "Δx (m)", "dy_m": "Δy (m)", "dz_m": "Δz (m)", "dphi_deg": "Δφ (deg)",
          "dgamma_deg": "Δγ (deg)", "omega2_degps": "ω2 (deg/s)", "omega3_degps": "ω3 (deg/s)",
          "dalpha_deg": "Δα (deg, not controlled)", "r_m": "r: CoM from the target axis (m)",
          "vertical_mps": "touchdown vertical speed (m/s)",
          "horizontal_mps": "touchdown horizontal speed (m/s)", "tilt_deg": "tilt at touchdown (deg)"}


def run_errors(out: Path, first: int | None = None) -> tuple[dict, list[dict], dict]:
    """The errors of each run that touched down (of runs 0 .. first - 1 only, if given)."""
    config = campaign.load_config(out)
    sc = campaign.campaign_scenario(config)
    rows = [r for r in campaign.read_rows(out) if first is None or int(r["run"]) < first]
    outcomes = collections.Counter(r["outcome"] for r in rows)
    errs = []
    for r in rows:
        rep = json.loads(campaign.run_json_path(out, int(r["run"])).read_text())
        td = rep["touchdown"]
        if td is None:
            continue
        e = target_errors(sc, td["t_s"], td["r_pci_m"], td["q_pci_wxyz"])
        te = td["target_error_m"]
        e["dx_m"], e["dy_m"], e["dz_m"], e["r_m"] = te["up"], te["pcpf"][0], te["pcpf"][1], te["surface"]
        e["omega2_degps"], e["omega3_degps"] = td["omega_body_degps"][1], td["omega_body_degps"][2]
        e["vertical_mps"] = td["com_velocity_surface_mps"]["vertical"]
        e["horizontal_mps"] = td["com_velocity_surface_mps"]["horizontal"]
        e["tilt_deg"] = td["tilt_deg"]
        errs.append(e)
    return config, errs, dict(outcomes)


def table(out: Path) -> str:
    config, errs, outcomes = run_errors(out)
    lines = [f"### `{config['scenario_name']}`"
             f" ({out})", "",
             f"{sum(outcomes.values())} runs: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
             + f"; {len(errs)} touched down.", ""]
    if not errs:
        return "\n".join(lines + ["No run touched down: no errors at the target.", ""])
    lines += ["| quantity | paper bound | ours max abs | ours mean | ours std | ours within the paper's bound |",
              "|---|---|---|---|---|---|"]
    for key, label in LABELS.items():
        xs = np.array([e[key] for e in errs])
        bound = PAPER_BOUNDS.get(key)
        within = f"{int(np.sum(np.abs(xs) <= bound))}/{len(xs)}" if bound is not None else "—"
        lines.append(f"| {label} | {bound if bound is not None else '—'} | {np.abs(xs).max():.4g} | "
                     f"{xs.mean():.4g} | {xs.std(ddof=1) if len(xs) > 1 else math.nan:.3g} | {within} |")
    return "\n".join(lines + [""])


def main() -> None:
    for arg in sys.argv[1:]:
        print(table(Path(arg)))


if __name__ == "__main__":
    main()

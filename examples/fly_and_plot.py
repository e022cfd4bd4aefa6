"""Fly a scenario from Python and plot its trajectory: altitude and vertical speed against time.

    python examples/fly_and_plot.py [SCENARIO] [--out FILE.png] [--quick]

Steps a `mjlander.sim.Simulation` tick by tick (`reset`, then `step` with the controller's
command), reading the altitude and the vertical speed from each sensor packet, and plots them
(matplotlib: the `plots` extra). Default: pontani2023, 378 s of flight; ``--quick``: hover50
(42 s). Asserts that the lander touched down and that the plot was written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mjlander import scenario
from mjlander.plant.planets import PLANETS
from mjlander.sim.simulation import Simulation


def fly(name: str, seed: int = 0) -> tuple[dict, np.ndarray]:
    """(the run report, rows of t [s], altitude [m], vertical speed [m/s]), one row per tick."""
    rows = []
    with Simulation(scenario.load(name), seed=seed) as sim:  # closed however the loop ends
        planet = PLANETS[sim.scenario.environment.planet]
        rotation = planet.rotation_radps if sim.scenario.environment.rotation else 0.0
        spin = np.array([0.0, 0.0, rotation])
        packet = sim.reset()
        sim.controller.reset(sim.vehicle, sim.scenario.sim.control_period_s, sim.controller_seed)
        while packet is not None:
            r = np.asarray(packet.r_pci_m)
            up = r / np.linalg.norm(r)
            v_ground = np.asarray(packet.v_pci_mps) - np.cross(spin, r)  # relative to the ground
            rows.append((packet.t_s, np.linalg.norm(r) - planet.radius_m, v_ground @ up))
            packet = sim.step(sim.controller.step(sim.t_s, packet))
    return sim.report, np.array(rows)


def plot(rows: np.ndarray, title: str, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    ax1.plot(rows[:, 0], rows[:, 1] / 1e3)
    ax1.set_ylabel("altitude [km]")
    ax1.set_title(title)
    ax2.plot(rows[:, 0], rows[:, 2])
    ax2.set_ylabel("vertical speed [m/s]")
    ax2.set_xlabel("t [s]")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", help="a shipped scenario or a .toml (default pontani2023)")
    ap.add_argument("--out", type=Path, default=Path("out/trajectory.png"))
    ap.add_argument("--quick", action="store_true", help="fly hover50 (a few seconds)")
    args = ap.parse_args(argv)
    name = args.scenario or ("hover50" if args.quick else "pontani2023")
    report, rows = fly(name)
    print(f"{name}: {report['outcome']} ({report['reason']}) after {report['sim_time_s']:.1f} s, "
          f"{len(rows)} ticks")
    assert report["touchdown"] is not None, "no touchdown"
    plot(rows, f"{name}: {report['outcome']}", args.out)
    assert args.out.stat().st_size > 0
    print(f"plot: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

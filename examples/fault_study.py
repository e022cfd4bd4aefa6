"""A fault study: hover50 flown with its main engine weakened from onset, thrust factor by
factor, a few seeds each; the outcomes and touchdown speeds as a table.

    python examples/fault_study.py [--seeds N] [--quick]

A fault is data: the scenario's ``faults`` take `mjlander.scenario.faults.parse` of the entries a
``[[faults]]`` table would hold (here ``thrust_scale`` on ``main_engine``, from t = 0); the plant
applies it, the flight software (hover50's ``hover_descent``) only sees its effect. Runs in this
process with `mjlander.sim.Simulation`. Default: factors 1.0 to 0.3, 3 seeds; ``--quick``: 1.0
and 0.3, one seed. Asserts the nominal engine lands and the weakest does not.
"""

from __future__ import annotations

import argparse

from mjlander.sim import preflight
from mjlander import scenario
from mjlander.scenario import faults
from mjlander.sim.simulation import Simulation


def fly(factor: float, seed: int) -> dict:
    nominal = scenario.load("hover50")
    entries = [] if factor == 1.0 else [{"kind": "thrust_scale", "target": "main_engine",
                                         "magnitude": factor}]
    sc = nominal.with_overrides(faults=faults.parse(entries))
    preflight.check_faults(sc)  # the target is on this vehicle (as `mjlander run` checks)
    return Simulation(sc, seed=seed).run().report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, help="seeds per factor (default 3; --quick: 1)")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    factors = (1.0, 0.3) if args.quick else (1.0, 0.9, 0.7, 0.5, 0.4, 0.3)
    seeds = range(args.seeds or (1 if args.quick else 3))
    print("| thrust factor | seed | outcome | vertical at touchdown [m/s] |")
    print("|---:|---:|---|---:|")
    outcomes = {}
    for factor in factors:
        for seed in seeds:
            report = fly(factor, seed)
            td = report["touchdown"]
            v = f"{td['com_velocity_surface_mps']['vertical']:+.2f}" if td else "-"
            print(f"| {factor:.1f} | {seed} | {report['outcome']} | {v} |")
            outcomes.setdefault(factor, []).append(report["outcome"])
    assert set(outcomes[1.0]) == {"landed"}, outcomes[1.0]
    assert "landed" not in outcomes[0.3], outcomes[0.3]  # 0.3 x 4730 N < the 2080-N lunar weight
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

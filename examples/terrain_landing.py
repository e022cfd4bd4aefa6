"""A landing on terrain: pontani2023 onto the Moon's planet-wide craters and rocks
(pontani2023_terrain), or, with ``--quick``, the drop test onto a seeded rough patch
(droptest_rough); the pads' contact times and forces, and any rock they met.

    python examples/terrain_landing.py [SCENARIO] [--quick]

The ground is the scenario's ``[terrain]`` (`docs/scenario-keys.md`): ``heightfield`` at a
surface start, ``planet`` under any descent, loaded under the vehicle near the ground. On uneven
ground the four pads touch at different times. Asserts a touchdown with every pad's first
contact recorded.
"""

from __future__ import annotations

import argparse

from mjlander import scenario
from mjlander.sim.simulation import Simulation


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", help="default pontani2023_terrain (--quick: droptest_rough)")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    name = args.scenario or ("droptest_rough" if args.quick else "pontani2023_terrain")
    sc = scenario.load(name)
    print(f"{name}: terrain {sc.terrain.kind}, seed {sc.terrain.seed}, friction {sc.terrain.friction}")
    report = Simulation(sc, seed=0).run().report
    td = report["touchdown"]
    assert td is not None, report["reason"]
    print(f"outcome: {report['outcome']} ({report['reason']})")
    for pad in td["pads"]:
        print(f"  {pad['name']}: first contact t = {pad['first_contact_t_s']:.3f} s, "
              f"vertical {pad['velocity_surface_mps']['vertical']:+.2f} m/s, "
              f"peak {pad['peak_normal_force_N']:.0f} N, stroke {pad['max_stroke_m']:.3f} m")
    rocks = td.get("rock_contact")
    print("rocks: " + ("none on this ground" if rocks is None else
                       f"pads {rocks['pads'] or 'none'}, hull {'yes' if rocks['hull'] else 'no'}"))
    assert all(p["first_contact_t_s"] is not None for p in td["pads"])
    spread = max(p["first_contact_t_s"] for p in td["pads"]) - min(p["first_contact_t_s"] for p in td["pads"])
    print(f"the pads touched within {spread * 1e3:.0f} ms of each other")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The cortes2021_landing variant with each of its changes C1-C3 set back to the paper, one at a
time: ideal sensors (no Table 6 noise, still no angular rate), Table 3 start.

    python benchmarks/cortes2021_ablation.py
"""

from __future__ import annotations

from mjlander import scenario as scenario_mod
from mjlander.scenario import ControllerSpec, Sensors
from mjlander.sim import Simulation

AS_PRINTED = {"C1": {"error_frame": "cylindrical"}, "C2": {"eta": 0.1},
              "C3": {"reference_end_height_m": 0.0}}


def main() -> None:
    base = scenario_mod.load("cortes2021_landing")
    base = base.with_overrides(sensors=Sensors(model="ideal", angular_rate=False))
    for change, params in AS_PRINTED.items():
        sc = base.with_overrides(controller=ControllerSpec(
            base.controller.name, {**base.controller.params, **params}))
        rep = Simulation(sc).run().report
        v = (rep["touchdown"] or {}).get("com_velocity_surface_mps", {})
        speeds = ", ".join(f"{k} {x:+.2f}" for k, x in v.items())
        print(f"without {change} ({params}): {rep['outcome']} ({rep['reason']}), "
              f"t {rep['sim_time_s']:.2f} s, touchdown velocity [m/s] {speeds or '-'}")


if __name__ == "__main__":
    main()

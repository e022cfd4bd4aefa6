"""Cost of one sample of each instrument, warm: ``timeit`` of its ``sample`` on one plant state
(hover50 after 3 s with every instrument of bench_sensors.py's ALL_ON on board), the tick's state
and pose taken beforehand, the IMU's previous sample set 0.05 s earlier before each call (so that
it computes its interval's specific force and increment). A flight pays about twice this per
sample (cold caches after the physics steps): bench_sensors.py measures the tick.

    python benchmarks/bench_instrument_samples.py [--repeat 9]
"""

from __future__ import annotations

import argparse
import dataclasses
import timeit

from bench_sensors import ALL_ON

from mjlander import scenario
from mjlander.plant.instruments import Now
from mjlander.sim.simulation import Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args()
    base = scenario.load("hover50")
    sc = base.with_overrides(sensors=ALL_ON, sim=dataclasses.replace(base.sim, duration_s=3.0))
    sim = Simulation(sc, seed=0)
    sim.run()
    physics = sim.physics
    now = Now(physics, physics.state())
    now.pose()
    t = float(physics.data.time)
    print(f"hover50 at t = {t:g} s, us per sample (best of {args.repeat}):")
    for inst in sim.sensors.instruments.instruments:
        if inst.field == "imu":
            previous = (t - 0.05,) + tuple(inst.previous[1:])

            def call(inst=inst, previous=previous):
                inst.previous = previous
                inst.sample(physics, t, 0.05, now)
        else:
            def call(inst=inst):
                inst.sample(physics, t, 0.05, now)
        number = 300 if inst.field == "lidar" else 3000
        best = min(timeit.repeat(call, number=number, repeat=args.repeat)) / number
        print(f"  {inst.field:14s} {1e6 * best:8.2f}")


if __name__ == "__main__":
    main()

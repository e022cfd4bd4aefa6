"""Cost of the instruments: the mean wall time of a control tick of hover50 (Peregrine, 0.05-s
ticks, 1-ms Euler steps, the example controller) with every instrument on (IMU, star tracker,
altimeter, velocimeter, a 64 x 64 flash lidar, all sampling every tick) against the same run with
none, side by side in one process. Goal: under twice the cost.

    python benchmarks/bench_sensors.py [--seconds 20] [--repeat 3]

Prints both times per tick [ms] and their ratio; the best of the repeats counts.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from mjlander import scenario
from mjlander.scenario import Altimeter, Imu, Lidar, Sensors, StarTracker, Velocimeter
from mjlander.sim.simulation import Simulation

ALL_ON = Sensors(imu=Imu(enabled=True, accel_noise_mps2=1e-3, gyro_noise_radps=1e-5),
                 star_tracker=StarTracker(enabled=True, cross_boresight_noise_rad=2.5e-5),
                 altimeter=Altimeter(enabled=True, noise_m=0.1),
                 velocimeter=Velocimeter(enabled=True, velocity_noise_mps=0.01),
                 lidar=Lidar(enabled=True, rows=64, cols=64, noise_m=0.05))


def per_tick_ms(sensors: Sensors, seconds: float) -> float:
    base = scenario.load("hover50")
    sc = base.with_overrides(sensors=sensors, sim=dataclasses.replace(base.sim, duration_s=seconds))
    sim = Simulation(sc, seed=0)
    t0 = time.perf_counter()
    sim.run()
    ticks = round(seconds / sc.sim.control_period_s)
    return 1e3 * (time.perf_counter() - t0) / ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    per_tick_ms(Sensors(), 1.0)  # the compiled callbacks loaded once, outside the timing
    off = min(per_tick_ms(Sensors(), args.seconds) for _ in range(args.repeat))
    on = min(per_tick_ms(ALL_ON, args.seconds) for _ in range(args.repeat))
    print(f"hover50, {args.seconds:g} s simulated: none {off:.3f} ms/tick, all on (lidar 64x64 "
          f"every tick) {on:.3f} ms/tick, ratio {on / off:.2f} (goal < 2)")


if __name__ == "__main__":
    main()

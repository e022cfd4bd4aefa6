"""Cost of the instruments: the mean CPU time of a control tick of hover50 (Peregrine, 0.05-s
ticks, 1-ms Euler steps, the example controller: the cheapest tick the project flies) with
instruments on against the same run with none, side by side in one process. Goal: every
instrument on (a 64 x 64 flash lidar) under twice the cost of none.

    python benchmarks/bench_sensors.py [--seconds 10] [--repeat 3] [--lidar-period 1.0] [--scenario NAME]

``--scenario`` times another scenario's first ``--seconds`` in place of hover50's (e.g.
pontani2023 or canuto2013: a paper's stack and its own ticks), its [sensors] replaced by each row's.

Rows: none; pontani2023_suite's instruments at their own periods (IMU, star tracker, altimeter,
velocimeter, each every tick; no lidar); every instrument on, all sampling every tick (the lidar
included); and the same with the lidar imaging at ``--lidar-period`` only. CPU time of this
process (``time.process_time``), not wall time: on a shared machine the wall clock counts the
other processes' turns. The repeats are interleaved, and the best of each row counts.

Last, the image's floor, in the same process: one ``mujoco.mj_multiRay`` call of the 64 x 64
rays against hover50's ground and the image's 4096 normal and 4096 uniform draws, what a lidar
imaging every tick costs whatever the Python around it.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from mjlander import scenario
from mjlander.plant.terrain import GROUND_GROUP
from mjlander.scenario import Altimeter, Imu, Lidar, Sensors, StarTracker, Velocimeter
from mjlander.sim.simulation import Simulation

ALL_ON = Sensors(imu=Imu(enabled=True, accel_noise_mps2=1e-3, gyro_noise_radps=1e-5),
                 star_tracker=StarTracker(enabled=True, cross_boresight_noise_rad=2.5e-5),
                 altimeter=Altimeter(enabled=True, noise_m=0.1),
                 velocimeter=Velocimeter(enabled=True, velocity_noise_mps=0.01),
                 lidar=Lidar(enabled=True, rows=64, cols=64, noise_m=0.05))


def rows(lidar_period_s: float) -> dict[str, Sensors]:
    shipped = dataclasses.replace(scenario.load("pontani2023_suite").sensors, model="ideal")
    slow_lidar = dataclasses.replace(ALL_ON, lidar=dataclasses.replace(ALL_ON.lidar,
                                                                       period_s=lidar_period_s))
    return {"none": Sensors(),
            "pontani2023_suite's instruments, at their periods": shipped,
            "all on, every tick (lidar 64x64 every tick)": ALL_ON,
            f"all on, lidar 64x64 every {lidar_period_s:g} s": slow_lidar}


def per_tick_ms(sensors: Sensors, seconds: float, name: str = "hover50") -> float:
    base = scenario.load(name)
    sc = base.with_overrides(sensors=sensors, sim=dataclasses.replace(base.sim, duration_s=seconds))
    sim = Simulation(sc, seed=0)
    t0 = time.process_time()
    sim.run()
    elapsed = time.process_time() - t0
    return 1e3 * elapsed / sim.report["gnc"]["calls"]  # the ticks flown (a stack may tick slower)


def image_floor_ms(repeat: int, number: int = 200) -> tuple[float, float]:
    """(mj_multiRay of ALL_ON's 64 x 64 rays, their 4096 normal and 4096 uniform draws) [CPU ms],
    each the best of ``repeat`` means over ``number`` calls, from hover50's state after 1 s."""
    base = scenario.load("hover50")
    sc = base.with_overrides(sensors=ALL_ON, sim=dataclasses.replace(base.sim, duration_s=1.0))
    sim = Simulation(sc, seed=0)
    sim.run()
    ph = sim.physics
    lidar = next(i for i in sim.sensors.instruments.instruments if i.field == "lidar")
    rot = ph.data.xmat[ph.index.root].reshape(3, 3)
    directions = np.ascontiguousarray(lidar.directions.reshape(-1, 3) @ rot.T).ravel()
    origin = ph.data.xpos[ph.index.root] + rot @ lidar.position_body
    n = len(directions) // 3
    groups = np.zeros(6, np.uint8)
    groups[GROUND_GROUP] = 1
    geomid, dist, draws = np.empty(n, np.int32), np.empty(n), np.empty(n)
    rng = np.random.default_rng(0)

    def rays():
        mujoco.mj_multiRay(ph.model, ph.data, origin, directions, groups, 1, ph.index.root, geomid,
                           dist, None, n, ALL_ON.lidar.max_range_m)

    def noise():
        rng.standard_normal(out=draws)
        rng.random(out=draws)

    def best(f):
        times = []
        for _ in range(repeat):
            t0 = time.process_time()
            for _ in range(number):
                f()
            times.append((time.process_time() - t0) / number)
        return 1e3 * min(times)

    return best(rays), best(noise)


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--lidar-period", type=float, default=1.0,
                    help="the slow-lidar row's period [s] (a multiple of the control period)")
    ap.add_argument("--scenario", default="hover50", help="the scenario timed (default hover50)")
    args = ap.parse_args()
    cases = rows(args.lidar_period)
    for sensors in cases.values():  # compiled callbacks and first-call costs outside the timing
        per_tick_ms(sensors, 1.0, args.scenario)
    best = {name: float("inf") for name in cases}
    for _ in range(args.repeat):
        for name, sensors in cases.items():
            best[name] = min(best[name], per_tick_ms(sensors, args.seconds, args.scenario))
    print(f"{args.scenario}, {args.seconds:g} s simulated, CPU ms per tick (best of {args.repeat}):")
    for name, ms in best.items():
        print(f"  {name:52s} {ms:7.3f}  x{ms / best['none']:.2f}")
    rays_ms, draws_ms = image_floor_ms(args.repeat)
    print("the image's floor, per image (hover50's ground):")
    for name, ms in (("mj_multiRay, 4096 rays", rays_ms),
                     ("4096 normal + 4096 uniform draws", draws_ms), ("together", rays_ms + draws_ms)):
        print(f"  {name:52s} {ms:7.3f}  +{ms / best['none']:.2f} x none")


if __name__ == "__main__":
    main()

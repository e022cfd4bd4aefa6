"""Cost of the nadir camera (``[sensors.camera]``, `mjlander.plant.camera`), reported apart from the
other instruments (benchmarks/bench_sensors.py): the wall time of one frame (an RGB pass and a
depth pass of MuJoCo's offscreen renderer, read back, the range image made) at the table's default
size over droptest_slope's patch (a box: two triangles drawn) and droptest_rough's (a 201 x 201
heightfield: 80,000 triangles), 30 m above the site; and the mean CPU time of a control tick of
droptest_rough (0.05-s ticks) with the camera at its default period against the same run without.

    MUJOCO_GL=egl python benchmarks/bench_camera.py [--frames 50] [--seconds 5] [--repeat 3]

The frame is timed on the wall clock (the renderer's work may run in threads of the GL driver,
which the process's CPU time would count, or not, by driver); the first frame (the scene's build,
the texture's upload) apart.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import mujoco
import numpy as np

from mjlander import scenario
from mjlander.plant import camera
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.scenario import Camera, Sensors
from mjlander.sim.simulation import Simulation

CASE = "droptest_rough"


def frame_ms(case: str, frames: int) -> tuple[float, float, Camera]:
    """(first frame [ms], mean of the later ones [ms], the camera's table) over case's patch."""
    spec = Camera(enabled=True)
    sc = scenario.load(case).with_overrides(sensors=Sensors(camera=spec))
    ph = Physics(PlantConfig.of(sc))
    ph.set_state(*_above_the_site(ph, 30.0))
    cam = camera.Camera(spec, np.random.default_rng(0))
    t0 = time.perf_counter()
    cam.sample(ph, 0.0, 0.0)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(frames):
        cam.sample(ph, 0.0, 0.0)
    return 1e3 * first, 1e3 * (time.perf_counter() - t0) / frames, spec


def _above_the_site(ph: Physics, height_m: float):
    """At rest height_m over the site, body x (the camera's boresight is -x) up."""
    east, north, up = ph.site_enu_basis()
    r = (ph.planet.radius_m + height_m) * up
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.column_stack([up, east, north]).ravel())
    return r, np.cross([0.0, 0.0, ph.rotation_radps], r), q, np.zeros(3)


def per_tick_ms(sensors: Sensors, seconds: float) -> float:
    base = scenario.load(CASE)
    sc = base.with_overrides(sensors=sensors, sim=dataclasses.replace(base.sim, duration_s=seconds))
    sim = Simulation(sc, seed=0)
    t0 = time.process_time()
    sim.run()
    ticks = math.ceil(sim.physics.data.time / sc.sim.control_period_s)
    return 1e3 * (time.process_time() - t0) / ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for case in ("droptest_slope", CASE):
        first, later, spec = min((frame_ms(case, args.frames) for _ in range(args.repeat)),
                                 key=lambda r: r[1])
        print(f"{case}: frame {spec.width} x {spec.height} (RGB and range): first {first:.0f} ms, "
              f"then {later:.1f} ms per frame (wall, best of {args.repeat} x {args.frames})")
    cases = {"none": Sensors(), f"camera every {spec.period_s:g} s": Sensors(camera=spec)}
    for s in cases.values():
        per_tick_ms(s, 1.0)
    best = {k: min(per_tick_ms(s, args.seconds) for _ in range(args.repeat)) for k, s in cases.items()}
    for name, ms in best.items():
        print(f"  {CASE}, {name:22s} {ms:7.3f} CPU ms/tick  x{ms / best['none']:.2f}")


if __name__ == "__main__":
    main()

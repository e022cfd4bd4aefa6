"""The instruments' readings of seeded flights against a stored digest: a change meant only to make
them cheaper (benchmarks/bench_sensors.py) leaves every reading bit for bit as it was.

The digest (``data/instrument_readings.json``) was written by this module's ``write()`` from the
instruments before their cost was cut (reports/sensors.md, "Cost"); it is compared exactly where the
environment (`mjlander.environment`) is the one that wrote it, and the test is skipped, naming the
difference, where it is not (another BLAS, CPU or numpy may round the frame transforms otherwise).

    python tests/plant/test_instrument_readings.py   # rewrite the digest (only for a change of model)
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from mjlander import environment
from mjlander import scenario as scenario_mod
from mjlander.scenario import Altimeter, Imu, Lidar, Sensors, StarTracker, Velocimeter
from mjlander.sim.simulation import Listener, Simulation

DIGEST = Path(__file__).parent / "data" / "instrument_readings.json"
FIELDS = ("imu", "star_tracker", "altimeter", "velocimeter", "lidar")

# every error term on, periods and latencies of several ticks (0.05-s ticks)
SUITE = Sensors(
    imu=Imu(enabled=True, position_body_m=(0.1, -0.2, 0.3), accel_noise_mps2=1e-3,
            accel_bias_mps2=3e-4, accel_random_walk_mps2prts=1e-5, accel_scale_factor=1e-4,
            accel_max_mps2=30.0, gyro_noise_radps=1e-5, gyro_bias_radps=5e-6,
            gyro_random_walk_radpsprts=1e-7, gyro_scale_factor=1e-4, gyro_max_radps=2.0),
    star_tracker=StarTracker(enabled=True, period_s=0.1, latency_s=0.05, boresight_body=(0.0, 0.6, 0.8),
                             cross_boresight_noise_rad=2.5e-5, about_boresight_noise_rad=1.7e-4,
                             bias_rad=1e-5, random_walk_radprts=1e-6, max_rate_radps=1.0),
    altimeter=Altimeter(enabled=True, position_body_m=(-0.5, 0.1, 0.0), noise_m=0.1, bias_m=0.05,
                        random_walk_mprts=0.01, scale_factor=1e-4, dropout_probability=0.1),
    velocimeter=Velocimeter(enabled=True, period_s=0.05, position_body_m=(-0.5, 0.0, 0.2),
                            beam_count=3, velocity_noise_mps=0.01, velocity_bias_mps=0.002,
                            velocity_random_walk_mpsprts=1e-4, velocity_scale_factor=1e-4,
                            max_speed_mps=100.0, range_noise_m=0.2, dropout_probability=0.05),
    lidar=Lidar(enabled=True, period_s=0.2, latency_s=0.1, position_body_m=(-0.6, 0.0, 0.1),
                rows=16, cols=24, fov_rad=0.5, noise_m=0.05, dropout_probability=0.02))
CASES = (("hover50", 3.0), ("droptest_planet", 1.5))  # a sphere's ground; a planet's terrain


class _Readings(Listener):
    def __init__(self):
        self.hash = hashlib.sha256()

    def on_tick(self, t_s, sensors, command):
        for name in FIELDS:
            reading = getattr(sensors, name)
            self.hash.update(name.encode() + (b"-" if reading is None else b"+"))
            for value in () if reading is None else dataclasses.astuple(reading):
                self.hash.update(np.ascontiguousarray(value, float).tobytes())


def digests() -> dict[str, str]:
    """Scenario -> sha256 of every reading (field, presence and every number) of its seeded flight."""
    out = {}
    for name, seconds in CASES:
        base = scenario_mod.load(name)
        sc = base.with_overrides(sensors=SUITE, sim=dataclasses.replace(base.sim, duration_s=seconds))
        listener = _Readings()
        Simulation(sc, seed=7, listeners=[listener]).run()
        out[name] = listener.hash.hexdigest()
    return out


def write() -> None:
    DIGEST.write_text(json.dumps({"environment": environment.fingerprint(), "digests": digests()},
                                 indent=1) + "\n")


def test_readings_are_bit_for_bit_the_stored_ones():
    doc = json.loads(DIGEST.read_text())
    if changes := environment.differences(doc["environment"], environment.fingerprint()):
        pytest.skip(f"digest written in another environment: {', '.join(changes)}")
    assert digests() == doc["digests"]


if __name__ == "__main__":
    write()

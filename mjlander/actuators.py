"""From an `ActuatorCommand` to MuJoCo controls, and the seeded side-jet noise of Pontani Eq. (60).

The thrust laws themselves (blowdown, noise, valve lag, mass flow) run inside MuJoCo, see
`mjlander.callbacks`; here a command becomes control values now plus switching edges later in the
control period, so the loop can step MuJoCo in whole chunks between edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.api import ActuatorCommand


class CommandError(ValueError):
    """A controller returned a command the plant cannot take."""


@dataclass(frozen=True)
class Edge:
    step: int  # physics steps after the start of the control period
    actuator: int
    value: float


def apply_command(physics, cmd: ActuatorCommand, steps_per_period: int) -> list[Edge]:
    """Set ctrl for the start of the period; return the jets' closing edges, sorted by step."""
    d = physics.data
    n_jets = len(physics.act_jets)
    throttle = float(cmd.main_throttle)
    gimbal = np.asarray(cmd.gimbal_rad, dtype=float)
    on_times = np.asarray(cmd.jet_on_time_s, dtype=float) if len(cmd.jet_on_time_s) else np.zeros(n_jets)
    if not np.isfinite(throttle) or not 0.0 <= throttle <= 1.0:
        raise CommandError(f"main_throttle {throttle} outside [0, 1]")
    if gimbal.shape != (2,) or not np.all(np.isfinite(gimbal)):
        raise CommandError(f"gimbal_rad must be two finite angles, got {cmd.gimbal_rad!r}")
    if on_times.shape != (n_jets,) or not np.all(np.isfinite(on_times)) or np.any(on_times < 0):
        raise CommandError(f"jet_on_time_s must be {n_jets} non-negative times, got {cmd.jet_on_time_s!r}")
    d.ctrl[physics.act_main] = throttle
    if physics.act_gimbal:
        lim = physics.scenario.vehicle.main_engine.gimbal_limit_rad
        d.ctrl[physics.act_gimbal] = np.clip(gimbal, -lim, lim)
    elif np.any(gimbal != 0.0):
        raise CommandError(f"gimbal_rad {cmd.gimbal_rad!r} asked of a fixed main engine")
    dt = physics.model.opt.timestep
    steps_on = np.minimum(np.rint(on_times / dt).astype(int), steps_per_period)
    edges = []
    for act, k in zip(physics.act_jets, steps_on):
        d.ctrl[act] = 1.0 if k > 0 else 0.0
        if 0 < k < steps_per_period:
            edges.append(Edge(int(k), act, 0.0))
    edges.sort(key=lambda e: e.step)
    return edges


def cut_engines(physics) -> None:
    """Close every jet and shut the main engine (after touchdown)."""
    d = physics.data
    d.ctrl[physics.act_main] = 0.0
    d.ctrl[physics.act_jets] = 0.0


def jet_noise_samples(rng: np.random.Generator, duration_s: float, sample_s: float,
                      channels: int = 3) -> np.ndarray:
    """Eq. (60) samples r_n,j / (F0 noise_fraction): uniform on [-1, 1], one per sample_s from t=0."""
    n = int(np.ceil(duration_s / sample_s)) + 2
    return rng.uniform(-1.0, 1.0, size=(channels, n))

"""From an `ActuatorCommand` to MuJoCo controls, and the seeded side-jet noise of Pontani Eq. (60).

The thrust laws themselves (blowdown, noise, valve lag, mass flow) run inside MuJoCo, see
`mjlander.plant.callbacks`; here a command becomes control values now plus switching edges later in the
tick, so the loop can step MuJoCo in whole chunks between edges. Under multi-rate stepping the edges
keep their exact times (the steps are cut there); under the fixed reference stepping they are
rounded to the physics step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjlander_controllers.api import ActuatorCommand


# A fault's edge (`mjlander.sim.faults.FaultEdge`, from an absolute time less the tick's start) closer
# than this fraction of the tick to another edge is at that edge, and this close to the tick's start
# or end is at it: edges at one instant computed from different sums differ by round-off, and
# stepping the gap between them (a step of one ulp of the time, 1.7e-18 s at t = 0.011 s) made
# MuJoCo report bad accelerations (tests/sim/test_stepping.py, many edges). A command's own edges
# (on-times from the tick's start) keep their exact times.
EDGE_RESOLUTION = 1e-9


def snap(offset_s: float, period_s: float) -> float:
    """An offset into a tick with its round-off taken out: 0 or period_s within
    EDGE_RESOLUTION x period_s of either, else unchanged."""
    tol = EDGE_RESOLUTION * period_s
    if abs(offset_s) < tol:
        return 0.0
    if abs(offset_s - period_s) < tol:
        return period_s
    return offset_s


def edge_times(edges, period_s: float) -> list[tuple[float, list]]:
    """The tick's edges grouped by time: (time into the tick, edges then, in their order), the
    end of the tick last. A command's edges at their exact times; a fault's edge (no
    ``actuator``) snapped (`snap`) and joined to a time within EDGE_RESOLUTION x period_s."""
    tol = EDGE_RESOLUTION * period_s
    at: dict[float, list] = {}
    for e in edges:
        if hasattr(e, "actuator"):
            at.setdefault(e.offset_s, []).append(e)
    for e in edges:
        if not hasattr(e, "actuator"):
            x = min(snap(e.offset_s, period_s), period_s)
            near = [y for y in at if abs(y - x) < tol]
            at.setdefault(min(near, key=lambda y: abs(y - x)) if near else x, []).append(e)
    at.setdefault(period_s, [])
    return sorted(at.items())


class CommandError(ValueError):
    """A controller returned a command the plant cannot take."""


@dataclass(frozen=True)
class Edge:
    offset_s: float  # after the start of the tick [s]
    actuator: int
    value: float

    def apply(self, physics) -> None:
        physics.data.ctrl[self.actuator] = self.value


def apply_command(physics, cmd: ActuatorCommand, period_s: float,
                  step_s: float | None = None) -> list[Edge]:
    """Set ctrl for the start of a tick lasting ``period_s``; return the jets' closing edges, sorted
    by time. With ``step_s`` (the fixed reference stepping) each on-time is rounded to a whole
    number of steps, else it is kept exact.

    Runs once per control tick, so it sticks to Python floats (numpy costs more on 12 numbers)."""
    d, ix = physics.data, physics.index
    n_jets = len(ix.act_jets)
    throttle = float(cmd.main_throttle)
    if not 0.0 <= throttle <= 1.0:  # also rejects NaN
        raise CommandError(f"main_throttle {throttle} outside [0, 1]")
    gimbal = tuple(float(a) for a in cmd.gimbal_rad)
    if len(gimbal) != 2 or not all(math.isfinite(a) for a in gimbal):
        raise CommandError(f"gimbal_rad must be two finite angles, got {cmd.gimbal_rad!r}")
    on_times = [float(t) for t in cmd.jet_on_time_s] if len(cmd.jet_on_time_s) else [0.0] * n_jets
    if len(on_times) != n_jets or not (math.isfinite(sum(on_times)) and min(on_times, default=0.0) >= 0.0):
        raise CommandError(f"jet_on_time_s must be {n_jets} non-negative times, got {cmd.jet_on_time_s!r}")
    if cmd.engine_throttle:
        _set_engine_throttles(physics, cmd, throttle)
    else:
        for act in ix.act_engines[1:]:
            d.ctrl[act] = 0.0
        d.ctrl[ix.act_main] = throttle
    if ix.act_despin is not None:
        despin = float(cmd.despin)
        if not -1.0 <= despin <= 1.0:
            raise CommandError(f"despin {cmd.despin!r} outside [-1, 1]")
        d.ctrl[ix.act_despin] = despin
    elif cmd.despin != 0.0:
        raise CommandError(f"despin {cmd.despin!r} asked of a vehicle without a despin assembly")
    if ix.act_gimbal:  # within the servos' ctrlrange (gimbal_limit_rad, set at load): the
        # multi-rate lags read ctrl itself, not MuJoCo's clamped copy
        for act, angle in zip(ix.act_gimbal, gimbal):
            lo, hi = physics.model.actuator_ctrlrange[act].tolist()
            d.ctrl[act] = min(max(angle, lo), hi)
    elif gimbal != (0.0, 0.0):
        raise CommandError(f"gimbal_rad {cmd.gimbal_rad!r} asked of a fixed main engine")
    edges = []
    opened = []
    n = round(period_s / step_s) if step_s is not None else 0
    for act, t_on in zip(ix.act_jets, on_times):
        if step_s is not None:  # the reference: whole steps
            k = min(round(t_on / step_s), n)
            t_on, closes = k * step_s, 0 < k < n
        else:
            closes = 0.0 < t_on < period_s
        opened.append(1.0 if t_on > 0.0 else 0.0)
        if closes:
            edges.append(Edge(t_on, act, 0.0))
    if opened:
        d.ctrl[ix.act_jets] = opened  # one assignment: per-element numpy writes cost more
    edges.sort(key=lambda e: e.offset_s)
    return edges


def _set_engine_throttles(physics, cmd: ActuatorCommand, main_throttle: float) -> None:
    throttles = [float(x) for x in cmd.engine_throttle]
    ix = physics.index
    n = len(ix.act_engines)
    if len(throttles) != n or not all(0.0 <= x <= 1.0 for x in throttles):  # rejects NaN too
        raise CommandError(f"engine_throttle must be {n} values in [0, 1] ({', '.join(ix.engine_names)}), "
                           f"got {cmd.engine_throttle!r}")
    if main_throttle != 0.0:
        raise CommandError("give main_throttle or engine_throttle, not both")
    physics.data.ctrl[ix.act_engines] = throttles


def cut_engines(physics) -> None:
    """Close every jet and shut the throttled engines and the despin assembly (after touchdown)."""
    d, ix = physics.data, physics.index
    d.ctrl[ix.act_engines] = 0.0
    d.ctrl[ix.act_jets] = 0.0
    if ix.act_despin is not None:
        d.ctrl[ix.act_despin] = 0.0


def engine_noise_samples(rng: np.random.Generator, n_engines: int, sample_s: float,
                         duration_s: float) -> np.ndarray:
    """Unit Gaussian thrust noise of each throttled engine, one sample every ``sample_s`` from
    t = 0 past ``duration_s`` (white at the sample rate, linearly interpolated by the plant)."""
    return rng.standard_normal((n_engines, int(np.ceil(duration_s / sample_s)) + 2))


class JetNoise:
    """Eq. (60) samples r_n,j / (F0 noise_fraction), uniform on [-1, 1], one every ``sample_s``,
    one sequence per jet set. Drawn window by window (a control period and two samples), so a
    long flight needs no long buffer; the window slides forward at each control tick."""

    def __init__(self, rng: np.random.Generator, sample_s: float, window_s: float, channels: int = 3):
        self.rng, self.sample_s = rng, sample_s
        self.t0_s = 0.0  # time of samples[:, 0]
        self.samples = rng.uniform(-1.0, 1.0, size=(channels, int(np.ceil(window_s / sample_s)) + 2))

    def slide_to(self, t_s: float) -> None:
        """Move the window so that it starts at the last sample at or before t_s."""
        k = math.floor((t_s - self.t0_s) / self.sample_s + 1e-9)
        if k <= 0:
            return
        n = self.samples.shape[1]
        keep = max(n - k, 0)
        self.samples[:, :keep] = self.samples[:, n - keep:]
        self.samples[:, keep:] = self.rng.uniform(-1.0, 1.0, size=(self.samples.shape[0], n - keep))
        self.t0_s += k * self.sample_s


class BlockedJetNoise:
    """The samples of `JetNoise`, drawn block by block (``block_s`` of samples for every channel, in
    time order), so that the sample at each time depends on the seed alone and not on when the
    window moves: under multi-rate stepping the ticks differ in length."""

    def __init__(self, rng: np.random.Generator, sample_s: float, channels: int = 3,
                 block_s: float = 1.0):
        self.rng, self.sample_s, self.channels = rng, sample_s, channels
        self.block = max(1, round(block_s / sample_s))
        self.first = 0  # block index of samples[:, 0]
        self.t0_s = 0.0  # time of samples[:, 0]
        self.samples = self._draw(2)

    def _draw(self, n_blocks: int) -> np.ndarray:
        return np.concatenate([self.rng.uniform(-1.0, 1.0, size=(self.channels, self.block))
                               for _ in range(n_blocks)], axis=1)

    def cover(self, t_s: float, horizon_s: float) -> None:
        """Hold the samples from the block of t_s to past t_s + horizon_s (the array is moved in
        place while its length allows)."""
        span = self.block * self.sample_s
        start = max(math.floor(t_s / span + 1e-9), self.first)
        end = math.floor((t_s + horizon_s) / span + 1e-9) + 1
        have = self.samples.shape[1] // self.block
        if start == self.first and end < self.first + have:
            return
        last = self.first + have - 1
        end = max(end, start + have - 1)  # the same length if that is enough: moved in place
        kept = self.samples[:, (start - self.first) * self.block:] if start <= last else (
            np.zeros((self.channels, 0)))
        for _ in range(last + 1, start):  # blocks skipped over: drawn all the same, in order
            self._draw(1)
        window = np.concatenate([kept, self._draw(end - max(last, start - 1))], axis=1)
        if window.shape == self.samples.shape:
            self.samples[:] = window
        else:
            self.samples = np.ascontiguousarray(window)
        self.first, self.t0_s = start, start * span

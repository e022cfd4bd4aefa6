"""The loop: physics steps, control ticks, touchdown monitoring, and the JSON run report.

The primitive is one control tick: `Simulation.reset` gives the first sensor packet, each
`Simulation.step(command)` flies one tick and gives the next, until the run has its verdict
(`Simulation.done`, `Simulation.report`). `Simulation.run` is the driver over them with the
scenario's controller (the CLI, campaigns, the golden runs); `mjlander.envs` calls `step` itself.
Nothing is process-global between two steps (each plant's forces are bound to its own MjData,
`mjlander.plant.callbacks`), so simulations step in any order, interleaved, in one process.

Between control ticks MuJoCo is stepped in whole chunks (``mj_step(m, d, n)``) cut only at jet
switching edges, so no Python runs per physics step in flight. Near the ground (a pad could come
within `FINE_CLEARANCE_M` of it in three ticks at the current speed) the loop steps one at a time
and reads the pad sensors after every step; collision detection against the ground is switched on
within `GROUND_CONTACT_MARGIN_M` by the same test. How the steps are laid out (multi-rate or the
fixed reference) is `mjlander.sim.stepping`; a tick lasts the command's ``tick_period_s`` under
multi-rate stepping, one control period under the fixed reference.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

import mujoco
import numpy as np

from mjlander_controllers.api import ActuatorCommand, Controller, SensorPacket

from mjlander.plant import actuators, atmosphere, mujoco_log, sensors
from mjlander.sim import faults, run_report, stepping, touchdown
from mjlander.scenario import sites
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.sim.preflight import controller_for
from mjlander.scenario import Scenario, ScenarioError, keyed
from mjlander.sim.touchdown import TouchdownMonitor



@dataclass
class RunResult:
    report: dict
    physics: Physics


class Listener:
    """Hooks a recorder or monitor can take (override what you need). A listener is a sink: it
    reads the physics and the messages, never changes them, so a run with or without listeners
    ends in the same state."""

    def on_start(self, sim: "Simulation") -> None:
        """After the initial state is set (``sim.physics``, ``sim.vehicle`` are ready)."""

    def on_tick(self, t_s: float, sensors: SensorPacket, command: ActuatorCommand) -> None:
        """At each control tick, once the command is applied (``sim.tick_period_s``: how long
        the command holds; ``sim.gnc_wall_s``: the wall time the controller's step took)."""

    def on_step(self, t_s: float) -> None:
        """After each physics step taken one at a time: near the ground and while settling, and
        under multi-rate stepping after each coarse step in flight (the simulation then takes
        them one at a time, with the same result)."""

    def on_event(self, t_s: float, name: str, text: str) -> None:
        """``touchdown`` and ``verdict`` (the run's outcome)."""

    def on_finish(self, report: dict) -> None:
        """With the final report."""


class Simulation:
    """One run of a scenario with one controller and one seed, flown by `run` or tick by tick
    (`reset`, `step`).

    A little over 300 lines: its phases (the ticks in flight, settling, the verdict) share one
    run's state (the monitor, the stepper, the noise windows, the flight software's timing),
    which splitting the class would pass around instead."""

    def __init__(self, scenario: Scenario, seed: int = 0, controller: Controller | None = None,
                 controller_name: str | None = None, listeners: Sequence[Listener] = (),
                 wall_limit_s: float | None = None, allow_plugin_code: bool = False):
        """Builds everything the run needs, and so checks the last of the input before the first
        physics step: the controller is constructed, the model compiled, the gravity field read,
        the initial state computed and the `PREFLIGHT` checks passed; a failure is a ScenarioError
        or PluginError naming the key.

        ``controller_name`` (``--controller``) is the user's own choice: code it names is
        imported, relative to the working directory. Code named by the scenario file is imported
        only with ``allow_plugin_code`` (`mjlander.plugins`). ``wall_limit_s``: the run ends in
        ``error`` once a control tick finds it has taken longer (wall clock)."""
        self.scenario = scenario
        self.wall_limit_s = wall_limit_s
        self.listeners = tuple(listeners)
        self.seed = int(seed)
        self.controller_name = controller_name or scenario.controller.name
        self.controller = controller or controller_for(scenario, controller_name, allow_plugin_code)
        self.physics = Physics(PlantConfig.of(scenario))
        dt, cp = scenario.sim.timestep_s, scenario.sim.control_period_s
        self.steps_per_period = int(round(cp / dt))
        seq = np.random.SeedSequence(self.seed)
        self._noise_rng, self._controller_seed = np.random.default_rng(seq.spawn(1)[0]), int(
            seq.generate_state(1)[0])
        self.sensors = sensors.make(scenario.sensors, np.random.default_rng(seq.spawn(1)[0]))
        self._disturbance_rng = np.random.default_rng(seq.spawn(1)[0])  # gusts, engine noise
        self.faults = self._schedule_faults(np.random.default_rng(seq.spawn(1)[0]))
        self.cutoff: dict | None = None  # the vehicle when every engine was last commanded off
        self.stepper: stepping.Stepper | None = None  # lays out each tick's steps
        self.tick_period_s = scenario.sim.control_period_s  # how long the current command holds
        self._gnc_wall = [0, 0.0, 0.0]  # controller.step calls, total and longest wall time [s]
        self.gnc_wall_s = 0.0  # the last controller.step's wall time [s]
        self._telemetry: dict = {}  # the last command's numeric telemetry
        self._phase = "built"  # then "flying" (reset), "over" (a verdict or close)
        self.report: dict | None = None  # the run report, once the run has its verdict
        self._log = mujoco_log.Capture()  # MuJoCo's warnings during the run's own calls
        self._user_interrupt: Callable[[BaseException], bool] = _keyboard_interrupt
        self._packet: SensorPacket | None = None
        self._term_values = None
        self._initial_state: dict | None = None
        with keyed(scenario.source, "initial_state"):
            ph = self.physics
            self.initial = scenario.initial_state.build(ph.planet, ph.gravity.mu, ph.rotation_radps)
        for check in PREFLIGHT:
            check(self)

    def _schedule_faults(self, rng: np.random.Generator) -> faults.Schedule:
        """The scenario's faults on this plant (a target the vehicle lacks is bad input)."""
        def announce(t_s: float, name: str, text: str) -> None:
            for listener in self.listeners:
                listener.on_event(t_s, name, text)

        try:
            return faults.Schedule(self.scenario.faults, self.physics, rng, announce)
        except faults.FaultSpecError as exc:
            raise ScenarioError(f"{self.scenario.source}: {exc}") from None

    # ---- the primitive: reset, then step until done ---------------------------------------------
    def reset(self) -> SensorPacket | None:
        """Start the run: the initial state, the forces bound, the listeners started. Returns the
        sensor packet of the first control tick, or None when the run ended before it (`done`,
        its `report` says why). A Simulation flies once; the next run is another Simulation."""
        if self._phase != "built":
            raise RuntimeError("a Simulation flies once: build another for the next run")
        self._phase = "flying"
        sc, ph = self.scenario, self.physics
        self._wall0 = time.perf_counter()
        self.multirate = sc.sim.stepping == "multirate"
        self.noise = (actuators.BlockedJetNoise(self._noise_rng, sc.vehicle.jets.noise_sample_s)
                      if self.multirate else actuators.JetNoise(
                          self._noise_rng, sc.vehicle.jets.noise_sample_s, sc.sim.control_period_s))
        ph.set_jet_noise(self.noise.samples)
        self._draw_disturbances()
        self.monitor = TouchdownMonitor(ph.index.pad_names, sc.target, ph.planet.radius_m)
        self._open = contextlib.ExitStack()
        self._open.enter_context(ph.callbacks())
        return self._guarded(self._begin)

    def step(self, command: ActuatorCommand, *, gnc_wall_s: float = 0.0) -> SensorPacket | None:
        """One control tick: ``command`` (the flight software's answer to the last packet) held
        for its tick (one control period, or under multi-rate stepping its ``tick_period_s``), the
        plant stepped through it with the touchdown monitor. Returns the next tick's sensor packet,
        or None once the run has its verdict (`done`; `report`). ``gnc_wall_s``: the wall time
        the command took to compute (the report's ``gnc``, the listeners' ``sim.gnc_wall_s``)."""
        if self._phase != "flying":
            raise RuntimeError("step() before reset()" if self._phase == "built" else
                               "step() after the run ended: its report is .report")
        return self._guarded(self._tick, command, gnc_wall_s)

    @property
    def done(self) -> bool:
        """Has the run ended (a verdict, or `close`)?"""
        return self._phase == "over"

    @property
    def controller_seed(self) -> int:
        """The seed the run's flight software is reset with (drawn from the run's seed)."""
        return self._controller_seed

    @property
    def t_s(self) -> float:
        """Simulated time [s]."""
        return float(self.physics.data.time)

    def fail(self, exc: BaseException) -> None:
        """End the run in ``error`` for an exception its driver caught (the flight software's):
        a plugin's bug ends the run, not the program. The user's Ctrl-C is raised again."""
        if self._phase != "flying":
            raise RuntimeError("fail() of a run that is not flying")
        self._end(self._ending(exc))

    def close(self) -> None:
        """End the run now without a verdict (`done`, no report): the forces unbound."""
        if self._phase == "flying":
            self._open.close()
        self._phase = "over"

    def __enter__(self) -> "Simulation":
        """``with Simulation(...) as sim:`` a run stepped by hand is closed when the block ends,
        however it ends (its forces unbound, MuJoCo's callback put back once no run is open)."""
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def run(self) -> RunResult:
        """The whole run: `reset`, then the controller's command for each packet to `step`."""
        cp = self.scenario.sim.control_period_s
        with _sigint_watch() as user_interrupt:
            self._user_interrupt = lambda exc: user_interrupt()
            packet = self.reset()
            if packet is not None:
                try:
                    self.controller.reset(self.vehicle, cp, self._controller_seed)
                except BaseException as exc:
                    self.fail(exc)
            while not self.done:
                gnc0 = time.perf_counter()
                try:
                    cmd = self.controller.step(self.t_s, packet)
                except BaseException as exc:
                    self.fail(exc)
                    break
                packet = self.step(cmd, gnc_wall_s=time.perf_counter() - gnc0)
        return RunResult(self.report, self.physics)

    # ---- inside the primitive ---------------------------------------------------------------
    def _guarded(self, phase, *args) -> SensorPacket | None:
        """Run a phase with the run's MuJoCo warning handler in place: its packet, or None once
        it ended the run (an error it raised ends it in ``error``)."""
        saved = self._log.install()
        try:
            try:
                ending = phase(*args)
            except BaseException as exc:
                ending = self._ending(exc)
            if ending is None:
                return self._packet
            self._end(ending)
            return None
        finally:
            self._log.restore(saved)

    def _ending(self, exc: BaseException) -> tuple[str, str, dict | None]:
        """(outcome, reason, error) of a run that an exception ends; the user's Ctrl-C is raised
        again (the run closed)."""
        if isinstance(exc, (actuators.CommandError, SimulationDiverged, WallClockLimit)):
            return "error", str(exc), None
        if self._user_interrupt(exc):
            self.close()
            raise exc
        error = raised(exc)
        where = error["traceback"][-1] if error["traceback"] else None
        return "error", f"{type(exc).__name__}: {exc}" + (
            f" ({where['file']}:{where['line']} in {where['function']})" if where else ""), error

    def _begin(self) -> tuple[str, str, None] | None:
        """The initial state, the listeners started, the guards and the stepper built; then the
        first tick's packet (None), or how the run ended."""
        sc, ph, init = self.scenario, self.physics, self.initial
        ph.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
        ph.follow_terrain(3.0 * sc.sim.control_period_s)
        self._initial_state = ph.state().as_dict()
        self.vehicle = ph.vehicle_info()
        for listener in self.listeners:
            listener.on_start(self)
        self.watch = stepping.StateWatch(ph, sc.sim.timestep_s, SimulationDiverged)
        self.stepper = stepping.Stepper(ph, sc.sim, self._fine_step_done,
                                        self._coarse_step_done if self.listeners else None)
        self.stepper.start()
        self._periods, cp = 0, sc.sim.control_period_s
        self._n_periods = int(math.floor(sc.sim.duration_s / cp + 1e-9))
        return self._next_tick()

    def _next_tick(self) -> tuple[str, str, None] | None:
        """The next tick's packet (sensors after the faults acting on them), or the timeout."""
        if self._periods >= self._n_periods:
            return "timeout", f"no touchdown within {self.scenario.sim.duration_s} s", None
        t = self.t_s
        self.faults.begin_tick(t, self._telemetry)
        self._packet = self.faults.sense(t, self.sensors.read(self.physics), self.physics)
        return None

    def _tick(self, cmd: ActuatorCommand, gnc_wall_s: float) -> tuple | None:
        """One tick (see `step`): None, or how the run ended."""
        ph, sc = self.physics, self.scenario
        ph.check_forces()
        t = self.t_s
        self._accept(cmd, gnc_wall_s)
        cp = sc.sim.control_period_s
        if self.multirate:
            n = min(self._tick_periods(cmd), self._n_periods - self._periods)
            self.noise.cover(t, n * cp)
        else:  # the fixed reference: one control period, on-times in whole steps
            n = 1
            self.noise.slide_to(t)
        period = self.tick_period_s = n * cp
        ph.set_jet_noise(self.noise.samples, self.noise.t0_s)
        edges = self.faults.actuate(t, period, actuators.apply_command(
            ph, cmd, period, None if self.multirate else sc.sim.timestep_s))
        self._check_wall_clock(t)
        self._watch_cutoff(cmd)
        for listener in self.listeners:
            listener.on_tick(t, self._packet, cmd)
        ph.follow_terrain(3.0 * period)
        if self.stepper.advance(period, edges):
            return self._touchdown()
        self._check_finite()
        self.watch.check()
        self._periods += n
        return self._next_tick()

    def _touchdown(self) -> tuple[str, str, None]:
        self._event("touchdown", f"first pad contact at t = {self.t_s:.3f} s")
        self._settle()
        self._term_values = touchdown.terms(self.monitor, self.physics)
        return (*touchdown.verdict(self._term_values, self.scenario.touchdown), None)

    def _end(self, ending: tuple[str, str, dict | None]) -> None:
        """The verdict: the forces unbound, the report built and handed to the listeners."""
        outcome, reason, error = ending
        sc, ph = self.scenario, self.physics
        final_state = ph.state().as_dict()
        self.close()
        self._event("verdict", f"{outcome}: {reason}")
        stepper = self.stepper if self.multirate else None
        self.report = run_report.build(
            scenario=sc.name, controller=self.controller_name, seed=self.seed, outcome=outcome,
            reason=reason, sim_time_s=self.t_s, wall_time_s=time.perf_counter() - self._wall0,
            initial_state=self._initial_state, final_state=final_state,
            touchdown=touchdown.report(self.monitor, self._term_values, sc.touchdown,
                                       rocks=bool(ph.index.rock_geoms)),
            target=None if sc.target is None else sites.report(sc.target),
            engine_cutoff=self.cutoff, error=error,
            stepping=stepper.report() if stepper is not None else None,
            gnc=self._gnc_report(), propellant_used_kg=ph.propellant_used_kg(),
            mujoco_warnings=ph.warnings(), mujoco_warning_messages=self._log.messages,
            settings=self._settings(), faults=self.faults.report())
        for listener in self.listeners:
            listener.on_finish(self.report)

    def _event(self, name: str, text: str) -> None:
        for listener in self.listeners:
            listener.on_event(self.t_s, name, text)

    def _tick_periods(self, cmd: ActuatorCommand) -> int:
        """Control periods until the next tick: the command's tick_period_s (default one)."""
        if cmd.tick_period_s is None:
            return 1
        cp = self.scenario.sim.control_period_s
        n = cmd.tick_period_s / cp
        if not (math.isfinite(n) and round(n) >= 1 and abs(n - round(n)) <= 1e-9 * n):
            raise actuators.CommandError(f"tick_period_s {cmd.tick_period_s!r} is not a whole "
                                         f"number of control periods ({cp} s)")
        return int(round(n))

    def _accept(self, cmd: ActuatorCommand, gnc_wall_s: float) -> None:
        if not isinstance(cmd, ActuatorCommand):
            raise actuators.CommandError(f"controller returned {type(cmd).__name__}, "
                                         "not ActuatorCommand")
        if not isinstance(cmd.telemetry, Mapping):
            raise actuators.CommandError(f"telemetry must be a mapping of names to numbers, got "
                                         f"{type(cmd.telemetry).__name__}")
        self._time_gnc(gnc_wall_s, cmd.telemetry)

    def _coarse_step_done(self) -> None:
        t = float(self.physics.data.time)
        for listener in self.listeners:
            listener.on_step(t)

    def _fine_step_done(self) -> bool:
        """After a step taken one at a time: forward pass, checks, listeners, the pads. True at
        touchdown (the engines are then cut)."""
        ph = self.physics
        mujoco.mj_forward(ph.model, ph.data)  # sensors and velocities at the new state and time
        self._check_finite()
        for listener in self.listeners:
            listener.on_step(float(ph.data.time))
        if self.monitor.update(ph):
            actuators.cut_engines(ph)
            return True
        return False

    def _check_wall_clock(self, t_s: float) -> None:
        limit = self.wall_limit_s
        if limit is not None and time.perf_counter() - self._wall0 > limit:
            raise WallClockLimit(f"wall-clock limit: {limit:g} s spent by t = {t_s:.3f} s")

    def _time_gnc(self, wall_s: float, telemetry) -> None:
        self.gnc_wall_s = wall_s
        g = self._gnc_wall
        g[0] += 1
        g[1] += wall_s
        g[2] = max(g[2], wall_s)
        self._telemetry = telemetry

    def _settings(self) -> dict:
        sc, ph = self.scenario, self.physics
        coarse = {"coarse_integrator": sc.sim.coarse_integrator,
                  "coarse_timestep_s": sc.sim.control_period_s / sc.sim.coarse_steps_per_period}
        return {"timestep_s": sc.sim.timestep_s, "integrator": sc.sim.integrator,
                "control_period_s": sc.sim.control_period_s, "stepping": sc.sim.stepping,
                **(coarse if self.multirate else {}),
                "gravity": f"{ph.gravity.source} degree {ph.gravity.degree} order {ph.gravity.order}"}

    def _gnc_report(self) -> dict:
        """Flight software's wall time per control tick (its ``step`` alone) and its last telemetry
        (a controller's own counters, e.g. failed guidance solves)."""
        calls, total, longest = self._gnc_wall
        return {"calls": calls, "wall_total_s": total, "wall_mean_s": total / max(calls, 1),
                "wall_max_s": longest,
                "telemetry_final": {k: float(v) for k, v in self._telemetry.items()
                                    if isinstance(v, (int, float)) and not isinstance(v, bool)}}

    def _watch_cutoff(self, cmd: ActuatorCommand) -> None:
        """Keep the vehicle's state at the tick every engine was commanded off after thrusting
        (the last such tick: an engine that comes back on forgets it)."""
        if cmd.main_throttle > 0.0 or any(x > 0.0 for x in cmd.engine_throttle):
            self._thrusted, self.cutoff = True, None
        elif getattr(self, "_thrusted", False) and self.cutoff is None and not any(
                t > 0.0 for t in cmd.jet_on_time_s):
            ph = self.physics
            self.cutoff = {**touchdown.vehicle_snapshot(ph), "altitude_m": ph.altitude_m(),
                           "pad_clearance_m": ph.pad_clearance_m()}

    def _draw_disturbances(self) -> None:
        """Seeded wind gusts and engine thrust noise for the whole run, where the scenario has them
        (drawn from their own stream: the jet noise and the controller seed do not change)."""
        sc, ph = self.scenario, self.physics
        atm, eng = sc.environment.atmosphere, sc.vehicle.main_engine
        horizon = sc.sim.duration_s + sc.sim.control_period_s
        gust = np.zeros((3, 0))
        if atm.model != "none" and atm.gust_sigma_mps > 0.0:
            enu = atmosphere.gust_samples_enu(self._disturbance_rng, atm, horizon)
            gust = np.ascontiguousarray(ph.site_enu_basis().T @ enu)
        noise = np.zeros((len(ph.index.act_engines), 0))
        if eng.noise_fraction > 0.0:
            noise = actuators.engine_noise_samples(self._disturbance_rng, len(ph.index.act_engines),
                                                   eng.noise_sample_s, horizon)
        ph.set_disturbances(gust, noise)

    def _settle(self) -> None:
        """Engines off for settle_time_s, the pads still monitored."""
        ph = self.physics
        m, d = ph.model, ph.data
        ph.set_ground_contact(True)
        for _ in range(int(round(self.scenario.sim.settle_time_s / self.scenario.sim.timestep_s))):
            ph.step(1)
            mujoco.mj_forward(m, d)
            self._check_finite()
            for listener in self.listeners:
                listener.on_step(float(d.time))
            self.monitor.update(ph)

    def _check_finite(self) -> None:
        d = self.physics.data
        if not (math.isfinite(sum(d.qpos.tolist())) and math.isfinite(sum(d.qvel.tolist()))):
            raise SimulationDiverged(f"state not finite at t = {d.time:.3f} s")
        if d.warning[BADQACC].number:
            raise SimulationDiverged(f"MuJoCo reported bad accelerations at t = {d.time:.3f} s")


BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


def raised(exc: BaseException) -> dict:
    """The report's ``error`` entry for an exception that ended a run: its type, message and the
    frames from the flight software's entry point down to where it was raised (file, line)."""
    frames = traceback.extract_tb(exc.__traceback__)
    loop = {Path(__file__).resolve(), Path(stepping.__file__).resolve()}
    frames = [f for f in frames if Path(f.filename).resolve() not in loop]  # the loop's own frames
    return {"type": type(exc).__name__, "message": str(exc),
            "traceback": [{"file": f.filename, "line": f.lineno, "function": f.name,
                           "code": f.line or ""} for f in frames]}


class SimulationDiverged(RuntimeError):
    """The state left the finite numbers, or MuJoCo flagged bad accelerations."""


class WallClockLimit(RuntimeError):
    """The run took longer than its wall-clock limit."""


def _keyboard_interrupt(exc: BaseException) -> bool:
    """Stepped from outside (a notebook, an environment), a KeyboardInterrupt is the user's."""
    return isinstance(exc, KeyboardInterrupt)


@contextlib.contextmanager
def _sigint_watch() -> Iterator[Callable[[], bool]]:
    """Tells the user's Ctrl-C from a KeyboardInterrupt that flight software raises itself: while
    a run flies in the main thread, the SIGINT handler in place is wrapped to note the signal.
    Yields a function: did SIGINT arrive?"""
    seen = []
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield lambda: False  # no handler to wrap (ignored, as in campaign workers): never the user
        return

    def noted(signum, frame):
        seen.append(signum)
        previous(signum, frame)

    signal.signal(signal.SIGINT, noted)
    try:
        yield lambda: bool(seen)
    finally:
        signal.signal(signal.SIGINT, previous)


PREFLIGHT: list[Callable[[Simulation], None]] = []
"""Checks of the built plant before its first step, after the scenario file's own (`mjlander.
scenario.load`): each takes the `Simulation` and raises ScenarioError naming the key."""


def preflight(check: Callable[[Simulation], None]) -> Callable[[Simulation], None]:
    """Register a `PREFLIGHT` check (a decorator)."""
    PREFLIGHT.append(check)
    return check


@preflight
def _step_within_stability_limit(sim: Simulation) -> None:
    stepping.check_stability(sim.physics, sim.scenario)


@preflight
def _initial_state_finite(sim: Simulation) -> None:
    init = sim.initial
    for name in ("r_pci_m", "v_pci_mps", "q_pci_wxyz", "omega_body_radps"):
        if not np.isfinite(getattr(init, name)).all():
            raise ScenarioError(f"{sim.scenario.source}: initial_state: the initial {name} is not "
                                f"finite ({getattr(init, name).tolist()})")



GROUND_OVERLAP_M = 0.01  # [m] a lander geom this far inside the ground at t = 0 is refused


@preflight
def _starts_clear_of_the_ground(sim: Simulation) -> None:
    """No lander geom starts inside the ground (the planet, the slope or heightfield, the planet
    terrain's patch): an overlap would be thrown out by the contact solver at the first step
    (mega-newtons on the pads), not flown."""
    ph, init = sim.physics, sim.initial
    d = ph.data
    saved = d.qpos.copy(), d.qvel.copy(), ph._ground_contact
    try:
        ph.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
        ph.follow_terrain(3.0 * sim.scenario.sim.control_period_s)  # as the run places it
        ph.set_ground_contact(True)
        mujoco.mj_fwdPosition(ph.model, d)
        ground = ph.index.ground_set
        depth = max((-float(d.contact.dist[i]) for i in range(d.ncon)
                     if (int(d.contact.geom1[i]) in ground) != (int(d.contact.geom2[i]) in ground)),
                    default=0.0)
    finally:
        ph.set_ground_contact(saved[2])
        d.qpos[:], d.qvel[:] = saved[0], saved[1]
        mujoco.mj_forward(ph.model, d)
    if depth > GROUND_OVERLAP_M:
        raise ScenarioError(f"{sim.scenario.source}: initial_state: the lander starts {depth:.3f} m "
                            "inside the ground (raise altitude_m)")

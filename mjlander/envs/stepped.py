"""A `mjlander.sim.Simulation` flown one control tick at a time by its caller.

The run's own loop (`Simulation.run`: physics, stepping, touchdown verdict, report) runs in a thread
of its own with a controller, `_Door`, that hands each tick's sensor packet out and waits for the
command to come back; the caller sees the run as a sequence of ticks, then its report. Nothing of
the loop is written twice, so a run flown this way is a campaign run.

MuJoCo's force callbacks are global to a process and held by one run at a time
(`mjlander.callbacks.installed`): a run waiting for its command lends them out
(`mjlander.callbacks.lent`), so several runs take turns in one process (a
`gymnasium.vector.SyncVectorEnv`), each as if alone. MuJoCo's warning handler, global too, is
handed back the same way: a waiting run puts back the handler it found (`_Door.outer_warning`), so
each run's warnings go to its own report and the last run to end leaves the one before them all.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass

import mujoco
import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo



@dataclass(frozen=True)
class Truth:
    """The true state at a tick, planet-fixed (what the reward reads; the packet may be noisy)."""

    t_s: float
    r_pcpf_m: np.ndarray  # centre of mass [m]
    v_pcpf_mps: np.ndarray  # centre-of-mass velocity relative to the ground [m/s]
    propellant_used_kg: float

    @classmethod
    def of(cls, physics) -> "Truth":
        return cls(float(physics.data.time), physics.position_pcpf_m(), physics.velocity_pcpf_mps(),
                   physics.propellant_used_kg())


@dataclass(frozen=True)
class Tick:
    packet: SensorPacket
    truth: Truth


@dataclass(frozen=True)
class End:
    report: dict  # the run report (`mjlander.run_report`)
    packet: SensorPacket  # the sensors at the final state
    truth: Truth


class Aborted(BaseException):
    """The caller ended the run before its end (the run then ends in ``error``)."""


class _Door:
    """The controller the run flies: each tick's packet goes out, the caller's command comes in."""

    def __init__(self, out: queue.SimpleQueue, inbox: queue.SimpleQueue):
        self.out, self.inbox = out, inbox
        self.physics = None  # set once the simulation is built
        self.outer_warning = mujoco.get_mju_user_warning()  # in place while no run flies
        self.vehicle: VehicleInfo | None = None
        self.seed: int | None = None

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.vehicle, self.seed = vehicle, seed

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        tick = Tick(sensors, Truth.of(self.physics))
        ours = mujoco.get_mju_user_warning()  # the run's (`mjlander.mujoco_log.capture`)
        mujoco.set_mju_user_warning(self.outer_warning)
        self.out.put(tick)  # the run's forces stay bound to its own MjData while it waits
        cmd = self.inbox.get()
        mujoco.set_mju_user_warning(ours)
        if cmd is None:
            raise Aborted("ended by the caller")
        return cmd


class SteppedRun:
    """One run, tick by tick: `start` gives the first `Tick`, each `send(command)` the next `Tick`
    or, once the run is over, its `End`."""

    def __init__(self, build_simulation):
        """``build_simulation(controller)``: the `Simulation` of this run, flown by ``controller``."""
        self._out, self._in = queue.SimpleQueue(), queue.SimpleQueue()
        self.door = _Door(self._out, self._in)
        self.sim = build_simulation(self.door)
        self.door.physics = self.sim.physics
        self._thread: threading.Thread | None = None
        self.over = False

    def start(self) -> Tick | End:
        self._thread = threading.Thread(target=self._fly, name="mjlander-run", daemon=True)
        self._thread.start()
        return self._next()

    def send(self, command: ActuatorCommand) -> Tick | End:
        if self.over:
            raise RuntimeError("the run is over")
        self._in.put(command)
        return self._next()

    def abort(self) -> None:
        """End the run now (its thread finishes; nothing is returned)."""
        if self._thread is not None and not self.over:
            self._in.put(None)
            self._next()
        if self._thread is not None:
            self._thread.join()

    def _next(self) -> Tick | End:
        msg = self._out.get()
        if isinstance(msg, BaseException):
            self.over = True
            raise msg
        if isinstance(msg, End):
            self.over = True
        return msg

    def _fly(self) -> None:
        try:
            result = self.sim.run()
            ph = result.physics
            self._out.put(End(result.report, self.sim.sensors.read(ph), Truth.of(ph)))
        except BaseException as exc:  # the loop's own failure: raised in the caller's thread
            self._out.put(exc)

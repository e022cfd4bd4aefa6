"""Fault injection in a run: the schedule of a scenario's ``[[faults]]`` entries (their kinds and
keys, read and checked on load: `mjlander.scenario.faults`): triggers at the control ticks,
sensor faults on the packets, plant faults as changes to the plant at their edges.

Faults compose. Any number may act on one target at once, and each onset or end sets the
target's value again from every fault acting then, never back to the nominal value while another
still acts:

- thrust: the factors multiply (``jet_thrust_scale``, ``thrust_scale``; ``engine_out`` is a factor
  0, so an engine out stays out whatever else starts or ends);
- ``valve_lag``: the slowest valve, the largest time constant acting;
- ``thrust_misalignment``: the turns one after another, in onset order;
- ``gimbal_stuck``: locked while any acts; ``propellant_leak``: the flows add; ``com_offset``: the
  offsets add;
- held commands (``jet_stuck_closed``, ``jet_stuck_open``, ``throttle_stuck``): a stuck valve
  overrides the command; among holds on one actuator the latest onset rules (the later entry on a
  tie) and, when it ends, the hold that ruled before it if it still acts, else the command.
  ``throttle_stuck`` holds the value the throttle had at its onset, another hold's included;
- a held command and a factor on one actuator act on different things (the valve, the thrust) and
  both hold: stuck open at thrust scale 0.5 gives half the blowdown thrust;
- sensor faults act on each packet in a fixed order whatever the entries' order: the freeze
  (overlapping freezes are one, repeating the packet before the first), the noise scales (they
  multiply), the biases (they add), the dropouts (NaN wins).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from mjlander.plant.actuators import snap
from mjlander.rotations import Rotation
from mjlander.scenario.faults import CHANNELS, DEFAULT_TARGET, JET_KINDS, SENSOR_KINDS, VECTOR, Fault


class FaultSpecError(ValueError):
    """A ``[[faults]]`` entry whose target this vehicle lacks (the message starts with its key)."""


def members(f: Fault, physics) -> list[str]:
    """The actuators (or channels) a fault's target names on this vehicle; FaultSpecError (key
    ``target``) for a name the vehicle lacks."""
    if f.kind in SENSOR_KINDS:
        return list(CHANNELS) if f.target == "all" else [f.target]
    if f.kind in DEFAULT_TARGET:
        if f.kind == "gimbal_stuck" and not physics.index.act_gimbal:
            raise FaultSpecError("target: 'gimbal': this vehicle's main engine has no gimbal")
        if f.kind == "com_offset" and physics.config.vehicle.landing_gear == "rigid":
            raise FaultSpecError("target: 'vehicle': com_offset needs the compliant landing gear "
                                 "(rigid, the lander compiles to one body whose mass matrix "
                                 "MuJoCo lays out for its CoM at the body origin)")
        return [f.target]
    names, group = ((physics.index.jet_names, "jets") if f.kind in JET_KINDS
                    else (physics.index.engine_names, "engines"))
    if not names:
        raise FaultSpecError(f"target: '{f.target}': this vehicle has no "
                             f"{'side jets' if group == 'jets' else 'engines'}")
    if f.target == group:
        return list(names)
    if f.target not in names:
        raise FaultSpecError(f"target: '{f.target}' not one of {group}, {', '.join(names)}")
    return [f.target]


# ---- the schedule of one run ---------------------------------------------------------------------

@dataclass(frozen=True)
class FaultEdge:
    """A fault's onset or end inside a tick: a switching edge like a jet's closing
    (`mjlander.plant.actuators.Edge`), whose action changes the plant."""

    offset_s: float  # after the start of the tick [s]
    action: Callable[[Any], None]

    def apply(self, physics) -> None:
        self.action(physics)


class _Active:
    """One fault in one run: what was drawn, when it acts, what it changed."""

    def __init__(self, index: int, fault: Fault, targets: list[str], rng: np.random.Generator):
        self.index, self.fault = index, fault
        self.drawn = bool(rng.random() < fault.probability)  # both drawn whatever the entry says
        pick = int(rng.integers(len(targets)))
        self.targets = [targets[pick]] if fault.pick_one else targets
        self.onset_s = (fault.start_s + fault.delay_s) if fault.trigger == "time" else None
        self.stage = 0  # a plant fault: 0 pending, 1 its change scheduled, 2 its end scheduled
        self.announced = False
        self.on = False  # a plant fault: its change in place
        self.held: dict[int, float] = {}  # throttle_stuck: the held ctrl per actuator

    @property
    def end_s(self) -> float | None:
        return None if self.onset_s is None else self.onset_s + self.fault.duration_s

    def acts_at(self, t: float) -> bool:
        return self.drawn and self.onset_s is not None and self.onset_s <= t < self.end_s

    def report(self) -> dict:
        """Its entry in the run report: onset and end only if the flight reached the onset."""
        f = self.fault
        end = self.end_s if self.announced else None
        return {"index": self.index, "kind": f.kind, "target": f.target, "targets": self.targets,
                "trigger": f.trigger, "drawn": self.drawn,
                "onset_s": self.onset_s if self.announced else None,
                "end_s": end if end is not None and math.isfinite(end) else None,
                "magnitude": None if math.isnan(f.magnitude) else f.magnitude,
                "vector": list(f.vector) if f.kind in VECTOR else None}


class Schedule:
    """The faults of one run: triggers at ticks, sensor faults on the packets, plant faults as
    changes to the plant at their edges."""

    def __init__(self, faults: tuple[Fault, ...], physics, rng: np.random.Generator,
                 announce: Callable[[float, str, str], None]):
        self.physics = physics
        self.items = []
        for i, f in enumerate(faults):
            try:
                targets = members(f, physics)
            except FaultSpecError as exc:
                raise FaultSpecError(f"faults[{i}].{exc}") from None
            self.items.append(_Active(i, f, targets, rng))
        self.announce = announce  # (t_s, name, text): an event for the listeners
        self._last_raw = None  # the previous tick's packet before the faults
        self._frozen = None  # the packet a freeze repeats
        self._gimbal_locked = False
        self._tick_t, self._held_acts = 0.0, set()

    def begin_tick(self, t: float, telemetry) -> None:
        """Onsets of the altitude and phase triggers met at this tick (``telemetry``: the
        previous command's)."""
        ph = self.physics
        for it in self.items:
            f = it.fault
            if it.onset_s is None and (
                    (f.trigger == "altitude" and ph.altitude_m() < f.start_altitude_m)
                    or (f.trigger == "phase" and telemetry.get("phase") == f.start_phase)):
                it.onset_s = t + f.delay_s

    def _announce(self, t: float, period_s: float) -> None:
        """An event for each fault whose onset falls in this tick, at its onset."""
        for it in self.items:
            if it.drawn and not it.announced and it.onset_s is not None and it.onset_s < t + period_s:
                it.announced = True
                self.announce(max(it.onset_s, t), "fault", f"faults[{it.index}] {it.fault.kind} "
                              f"on {', '.join(it.targets)}")

    # ---- sensors ----
    def sense(self, t: float, packet, physics):
        """The packet flight software gets at tick t, after the sensor faults acting at t."""
        if not self.items:
            return packet
        out = packet
        acting = [it for it in self.items if it.fault.kind in SENSOR_KINDS and it.acts_at(t)]
        if not any(it.fault.kind == "sensor_frozen" for it in acting):
            self._frozen = None  # overlapping freezes are one: the packet before the first
        elif self._frozen is None:
            self._frozen = self._last_raw if self._last_raw is not None else packet
        for it in sorted(acting, key=lambda it: (SENSOR_ORDER.index(it.fault.kind), it.index)):
            out = self._corrupt(it, out, physics)
        self._last_raw = packet
        return out

    def _corrupt(self, it: _Active, packet, physics):
        f = it.fault
        if f.kind == "sensor_frozen":
            return dataclasses.replace(self._frozen, pad_contact=packet.pad_contact)
        changes = {}
        truth = physics.state() if f.kind == "sensor_noise_scale" else None
        for channel in it.targets:
            key = CHANNELS[channel]
            value = getattr(packet, key)
            if f.kind == "sensor_dropout":
                changes[key] = np.full(len(value), np.nan)
            elif f.kind == "sensor_bias":
                changes[key] = (_rotate(value, np.array(f.vector)) if channel == "attitude"
                                else value + np.array(f.vector))
            elif channel == "attitude":
                error = (Rotation.from_quat(getattr(truth, key), scalar_first=True).inv()
                         * Rotation.from_quat(value, scalar_first=True)).as_rotvec()
                changes[key] = _rotate(getattr(truth, key), f.magnitude * error)
            else:
                changes[key] = getattr(truth, key) + f.magnitude * (value - getattr(truth, key))
        return dataclasses.replace(packet, **changes)

    # ---- the plant ----
    def actuate(self, t: float, period_s: float, edges: list) -> list:
        """After the tick's command is applied: the plant faults' changes now, their edges inside
        the tick, and the command's own edges on held actuators dropped. Returns the tick's edges,
        sorted by time (the command's before a fault's at the same time)."""
        if not self.items:
            return edges
        self._announce(t, period_s)
        self._tick_t, self._held_acts = t, set()
        commanded = self.physics.data.ctrl.copy()
        out = list(edges)
        for it in self.items:
            if not it.drawn or it.onset_s is None or it.fault.kind in SENSOR_KINDS:
                continue
            a, b = snap(it.onset_s - t, period_s), snap(it.end_s - t, period_s)
            if it.fault.kind in HOLDS:
                out = self._hold(it, a, b, period_s, commanded, edges, out)
                continue
            if it.stage == 0 and a < period_s:
                it.stage = 1
                self._at(max(a, 0.0), lambda p, it=it: self._apply(it, True), out)
            if it.stage == 1 and b < period_s:
                it.stage = 2
                self._at(max(b, 0.0), lambda p, it=it: self._apply(it, False), out)
        return sorted(out, key=lambda e: (e.offset_s, isinstance(e, FaultEdge)))

    def _at(self, offset: float, action, out: list) -> None:
        """Run an action now (offset 0) or at its edge in the tick."""
        if offset <= 0.0:
            action(self.physics)
        else:
            out.append(FaultEdge(offset, action))

    def _hold(self, it: _Active, a: float, b: float, period_s: float, commanded, edges, out):
        """The held ctrl of every actuator this hold targets, over the tick, composed with the
        other holds on it (`compose_holds`); the command's edges where a hold rules dropped."""
        if a >= period_s or b <= 0.0:
            return out
        for act in (self._actuator(n) for n in it.targets):
            if act in self._held_acts:
                continue  # laid out already this tick, with every hold on it
            self._held_acts.add(act)
            out = self._lay_out_holds(act, period_s, commanded, edges, out)
        return out

    def _lay_out_holds(self, act: int, period_s: float, commanded, edges, out):
        t = self._tick_t
        holds = sorted((h for h in self.items if h.drawn and h.onset_s is not None
                        and h.fault.kind in HOLDS and self._actuator_name(act) in h.targets
                        and snap(h.onset_s - t, period_s) < period_s
                        and snap(h.end_s - t, period_s) > 0.0),
                       key=lambda h: (h.onset_s, h.index))
        spans = []  # (start, end, value) in the tick, in rising priority
        for h in holds:
            a = max(snap(h.onset_s - t, period_s), 0.0)
            b = min(snap(h.end_s - t, period_s), period_s)
            value = HOLDS[h.fault.kind]
            if value is None:  # throttle_stuck: what the valve was at its onset, holds included
                value = h.held.setdefault(act, compose_holds(
                    a, spans, lambda x: _ctrl_at(act, x, commanded, edges)))
            spans.append((a, b, value))
        points = sorted({0.0, *(x for a, b, _ in spans for x in (a, b) if x < period_s)})
        ruled = [(x, compose_holds(x, spans, None)) for x in points]
        out = [e for e in out if isinstance(e, FaultEdge) or e.actuator != act
               or compose_holds(e.offset_s, spans, None) is None]
        for x, value in ruled:
            if value is None:  # no hold from here: the command's value at x
                if x == 0.0:
                    continue
                value = _ctrl_at(act, x, commanded, edges)
            self._at(x, lambda p, act=act, v=value: _set_ctrl(p, act, v), out)
        return out

    def _actuator(self, name: str) -> int:
        return self.physics.model.actuator(name).id

    def _actuator_name(self, act: int) -> str:
        return self.physics.model.actuator(act).name

    def _apply(self, it: _Active, on: bool) -> None:
        """A plant fault's onset (on) or end: its actuators' (or the vehicle's) value composed
        again from every plant fault acting on them then (`compose`)."""
        ph, f = self.physics, it.fault
        ph.fault_changes += 1
        it.on = on
        acting = [x for x in self.items if x.on]
        acts = [self._actuator(n) for n in it.targets if n not in ("vehicle", "gimbal")]
        if f.kind in ("jet_thrust_scale", "thrust_scale", "engine_out"):
            for act, name in zip(acts, it.targets):
                ph.set_thrust_scale([act], compose("thrust_scale", acting, name))
        elif f.kind == "valve_lag":
            for act, name in zip(acts, it.targets):
                ph.set_lag_time_constant([act], compose("valve_lag", acting, name))
        elif f.kind == "thrust_misalignment":
            for act, name in zip(acts, it.targets):
                ph.set_thrust_rotation([act], compose("thrust_misalignment", acting, name))
        elif f.kind == "gimbal_stuck":
            locked = compose("gimbal_stuck", acting, "gimbal")
            if locked != self._gimbal_locked:
                self._gimbal_locked = locked
                ph.lock_gimbal(locked)
        elif f.kind == "propellant_leak":
            ph.set_leak(compose("propellant_leak", acting, "vehicle"))
        elif f.kind == "com_offset":
            ph.set_com_offset(compose("com_offset", acting, "vehicle"))

    def report(self) -> list[dict]:
        return [it.report() for it in self.items]


HOLDS = {"jet_stuck_closed": 0.0, "jet_stuck_open": 1.0, "throttle_stuck": None}  # ctrl held
SCALE_KINDS = ("jet_thrust_scale", "thrust_scale", "engine_out")
SENSOR_ORDER = ("sensor_frozen", "sensor_noise_scale", "sensor_bias", "sensor_dropout")


def compose(channel: str, acting: list, target: str):
    """The value of one plant channel on one target (an actuator's name, ``gimbal`` or
    ``vehicle``) with these faults acting (`_Active`s, any kinds): the composition rule of the
    module's docstring. ``channel``: thrust_scale (a factor), valve_lag (a time constant [s] or
    None: the vehicle's), thrust_misalignment (a rotation vector, body axes [rad]), gimbal_stuck
    (locked or not), propellant_leak [kg/s], com_offset (body axes [m])."""
    kinds = SCALE_KINDS if channel == "thrust_scale" else (channel,)
    on = sorted((x for x in acting if x.fault.kind in kinds and target in x.targets),
                key=lambda x: (x.onset_s, x.index))
    if channel == "thrust_scale":  # scales multiply; an engine out is a factor 0
        return math.prod(0.0 if x.fault.kind == "engine_out" else x.fault.magnitude for x in on)
    if channel == "valve_lag":  # the slowest valve
        return max((x.fault.magnitude for x in on), default=None)
    if channel == "thrust_misalignment":  # the turns one after another, in onset order
        turn = Rotation.identity()
        for x in on:
            turn = Rotation.from_rotvec(x.fault.vector) * turn
        return turn.as_rotvec()
    if channel == "gimbal_stuck":
        return bool(on)
    if channel == "propellant_leak":  # the flows add
        return float(sum(x.fault.magnitude for x in on))
    if channel == "com_offset":  # the offsets add
        return np.sum([x.fault.vector for x in on], axis=0) if on else np.zeros(3)
    raise ValueError(f"no plant channel '{channel}'")


def compose_holds(x: float, spans: list, fallback: Callable[[float], float] | None):
    """The held ctrl at ``x`` into a tick: that of the hold with the latest onset (later entry on
    a tie) among ``spans`` ((start, end, value) in rising priority) acting at x; where none
    acts, ``fallback(x)`` (the command) or None."""
    for a, b, value in reversed(spans):
        if a <= x < b:
            return value
    return None if fallback is None else fallback(x)


def _ctrl_at(act: int, offset: float, commanded, edges) -> float:
    """The command's value of one actuator ``offset`` into the tick (its edges up to then)."""
    value = float(commanded[act])
    for e in edges:
        if e.actuator == act and e.offset_s <= offset:
            value = e.value
    return value


def _set_ctrl(physics, act: int, value: float) -> None:
    physics.data.ctrl[act] = value


def _rotate(q_wxyz, rotvec) -> np.ndarray:
    """q * exp(rotvec): a rotation in body axes after q (the sensor models' error convention)."""
    return (Rotation.from_quat(q_wxyz, scalar_first=True) * Rotation.from_rotvec(rotvec)).as_quat(
        scalar_first=True)

"""A scenario's ``[[faults]]`` entries: the kinds, their keys, read and checked on load (their
schedule in a run, and how faults acting at once compose: `mjlander.sim.faults`).

A fault acts in the plant (the actuator layer and the compiled callbacks, through `Physics`) or in
the sensor model, never in flight software: a controller learns of one only through what it
senses. Kinds (``target`` names what it hits; ``magnitude``, ``vector`` how much):

====================  =========================================  ====================================
kind                  target                                     effect
====================  =========================================  ====================================
jet_stuck_closed      a jet (``jet_03``) or ``jets``             valve held closed, commands ignored
jet_stuck_open        a jet or ``jets``                          valve held open (blowdown thrust)
jet_thrust_scale      a jet or ``jets``                          thrust x magnitude (0..1)
valve_lag             a jet or ``jets``                          valve time constant = magnitude [s]
thrust_scale          ``engines``, ``main_engine``, ``engine_N``  thrust x magnitude (0..1)
engine_out            an engine or ``engines``                   thrust 0 (no flow)
throttle_stuck        an engine or ``engines``                   throttle held at its value at onset
gimbal_stuck          ``gimbal``                                 hinges locked at their angles
thrust_misalignment   an engine or ``engines``                   thrust axis turned by ``vector``
                                                                 (rotation vector, body axes [rad])
propellant_leak       ``vehicle``                                extra flow = magnitude [kg/s]
com_offset            ``vehicle``                                CoM moved by ``vector`` (body, [m])
sensor_frozen         ``all``                                    the last packet before onset repeated
sensor_dropout        ``position`` | ``velocity`` | ``attitude``  the channel NaN
                      | ``rate`` | ``all``
sensor_bias           a channel                                  + ``vector`` (m, m/s, rotation
                                                                 vector [rad] in body axes, rad/s)
sensor_noise_scale    a channel or ``all``                       the error from the truth x magnitude
====================  =========================================  ====================================

Onset: at ``start_s``, or at the first control tick below ``start_altitude_m`` (the CoM above the
reference sphere) or whose previous command reported telemetry ``phase`` = ``start_phase``; then
after ``delay_s``. It lasts ``duration_s`` (default: the rest of the flight). A time onset and end
inside a tick are switching edges: multi-rate stepping cuts its steps there (the fixed reference
rounds them to its step). Sensor faults act on the packets of the ticks within [onset, end).

Each run draws from its own seed whether each fault happens (``probability``) and, with ``pick_one``,
one member of a group target; the run report's ``faults`` block says what was drawn and when each
became active. Onset, duration and magnitude are dispersed like any scenario value
(``[dispersions."faults[0].start_s"]``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from mjlander.scenario.binding import ScenarioError, _build, _check_keys, _f


@dataclass(frozen=True)
class Fault:
    """One ``[[faults]]`` entry (see the module for the kinds).

    Attributes:
        kind: what fails: one of `KINDS` (the module's table says what each does).
        target: what it hits: a jet (``jet_03``), ``jets``, an engine, ``engines``, ``gimbal``,
            ``vehicle`` or a sensor channel (default by kind).
        start_s: onset time (a time trigger).
        start_altitude_m: onset at the first tick with the CoM below this altitude (an altitude
            trigger).
        start_phase: onset at the first tick after the controller's telemetry reports this
            ``phase``.
        delay_s: onset this long after the trigger.
        duration_s: how long it acts (default: the rest of the flight).
        magnitude: how much, by kind: a factor 0-1 (thrust scales), a time constant [s] (valve_lag),
            a flow [kg/s] (propellant_leak), a factor (sensor_noise_scale).
        vector: by kind: a rotation vector [rad] (thrust_misalignment), a CoM offset [m]
            (com_offset), a bias in the channel's unit (sensor_bias).
        probability: chance that a run draws the fault, from its seed.
        pick_one: a group target: one member drawn per run.
    """

    kind: str
    target: str = ""
    start_s: float = _f(0.0, 1e6, default=0.0)
    start_altitude_m: float = math.nan  # trigger: below this altitude (unset: nan)
    start_phase: int = -1  # trigger: the controller's telemetry phase (unset: -1)
    delay_s: float = _f(0.0, 1e6, default=0.0)
    duration_s: float = _f(0.0, math.inf, default=math.inf)  # default: to the end of the flight
    magnitude: float = math.nan
    vector: tuple[float, float, float] = (0.0, 0.0, 0.0)
    probability: float = _f(0.0, 1.0, default=1.0)
    pick_one: bool = False  # a group target: one member drawn per run

    def __post_init__(self):
        if not self.target and self.kind in DEFAULT_TARGET:
            object.__setattr__(self, "target", DEFAULT_TARGET[self.kind])

    @property
    def trigger(self) -> str:
        if not math.isnan(self.start_altitude_m):
            return "altitude"
        return "phase" if self.start_phase >= 0 else "time"


JET_KINDS = ("jet_stuck_closed", "jet_stuck_open", "jet_thrust_scale", "valve_lag")
ENGINE_KINDS = ("thrust_scale", "engine_out", "throttle_stuck", "thrust_misalignment")
VEHICLE_KINDS = ("gimbal_stuck", "propellant_leak", "com_offset")
SENSOR_KINDS = ("sensor_frozen", "sensor_dropout", "sensor_bias", "sensor_noise_scale")
KINDS = JET_KINDS + ENGINE_KINDS + VEHICLE_KINDS + SENSOR_KINDS
CHANNELS = {"position": "r_pci_m", "velocity": "v_pci_mps", "attitude": "q_pci_wxyz",
            "rate": "omega_body_radps"}
MAGNITUDE = {"jet_thrust_scale": (0.0, 1.0), "thrust_scale": (0.0, 1.0), "valve_lag": (1e-3, 10.0),
             "propellant_leak": (0.0, 1e3), "sensor_noise_scale": (0.0, 1e3)}
VECTOR = {"thrust_misalignment": 0.5, "com_offset": 10.0, "sensor_bias": math.inf}  # max |vector|
DEFAULT_TARGET = {"gimbal_stuck": "gimbal", "propellant_leak": "vehicle", "com_offset": "vehicle",
                  "sensor_frozen": "all", "sensor_dropout": "all", "sensor_noise_scale": "all"}


def parse(entries: Any, where: str = "[[faults]]") -> tuple[Fault, ...]:
    """``[[faults]]`` (a list of tables) -> checked `Fault`s, each table read by the scenario's
    binder; ScenarioError names the file (``where``) and the key (``faults[1].magnitude: ...``)."""
    if not isinstance(entries, list):
        raise ScenarioError(f"{where}: faults: expected an array of tables ([[faults]])")
    keys = {f.name for f in dataclasses.fields(Fault)}
    out = []
    for i, table in enumerate(entries):
        name = f"faults[{i}]"
        if not isinstance(table, dict):
            raise ScenarioError(f"{where}: {name}: expected a table ([[faults]])")
        _check_keys(table, keys, name, where)
        if "kind" not in table:
            raise ScenarioError(f"{where}: {name}.kind: required key missing (one of "
                                f"{', '.join(KINDS)})")
        triggers = [k for k in ("start_s", "start_altitude_m", "start_phase") if k in table]
        if len(triggers) > 1:
            raise ScenarioError(f"{where}: {name}.{triggers[1]}: give one of start_s, "
                                f"start_altitude_m, start_phase (also given: {triggers[0]})")
        fault = _build(Fault, table, name, where)
        check(fault, name, where)
        out.append(fault)
    return tuple(out)


def check(f: Fault, name: str, where: str) -> None:
    """What a fault's kind asks of its keys (also run on dispersed values)."""
    if f.kind not in KINDS:
        raise ScenarioError(f"{where}: {name}.kind: '{f.kind}' not one of {', '.join(KINDS)}")
    for fld in dataclasses.fields(Fault):
        if "range" not in fld.metadata:
            continue
        lo, hi, _ = fld.metadata["range"]
        value = getattr(f, fld.name)
        if not lo <= value <= hi:
            raise ScenarioError(f"{where}: {name}.{fld.name}: {value} outside [{lo}, {hi}]")
    if f.start_phase < -1 or (f.start_altitude_m < 0.0):
        key = "start_phase" if f.start_phase < -1 else "start_altitude_m"
        raise ScenarioError(f"{where}: {name}.{key}: must be >= 0")
    if f.kind in MAGNITUDE:
        lo, hi = MAGNITUDE[f.kind]
        if math.isnan(f.magnitude):
            raise ScenarioError(f"{where}: {name}.magnitude: required for kind '{f.kind}' "
                                f"([{lo}, {hi}])")
        if not lo <= f.magnitude <= hi:
            raise ScenarioError(f"{where}: {name}.magnitude: {f.magnitude} outside [{lo}, {hi}] "
                                f"for '{f.kind}'")
    elif not math.isnan(f.magnitude):
        raise ScenarioError(f"{where}: {name}.magnitude: kind '{f.kind}' takes no magnitude")
    size = math.sqrt(sum(x * x for x in f.vector))
    if f.kind in VECTOR:
        if size == 0.0 or size > VECTOR[f.kind]:
            raise ScenarioError(f"{where}: {name}.vector: need 0 < |vector| <= {VECTOR[f.kind]} for "
                                f"'{f.kind}', got {list(f.vector)}")
    elif size:
        raise ScenarioError(f"{where}: {name}.vector: kind '{f.kind}' takes no vector")
    if f.kind in SENSOR_KINDS:
        allowed = ("all",) if f.kind == "sensor_frozen" else tuple(CHANNELS) + (
            () if f.kind == "sensor_bias" else ("all",))
        if f.target not in allowed:
            raise ScenarioError(f"{where}: {name}.target: '{f.target}' not one of "
                                f"{', '.join(allowed)}")
    elif f.kind in DEFAULT_TARGET and f.target != DEFAULT_TARGET[f.kind]:
        raise ScenarioError(f"{where}: {name}.target: '{f.target}': kind '{f.kind}' acts on "
                            f"'{DEFAULT_TARGET[f.kind]}'")
    elif not f.target:
        raise ScenarioError(f"{where}: {name}.target: required for kind '{f.kind}'")

"""The one door between the plant and flight software: typed messages and the controller protocol.

Frames: ``pci`` is planet-centred inertial (z along the spin axis, axes fixed at t = 0); ``body`` is the
vehicle frame (origin at the centre of mass, x along the thrust axis). Quaternions are scalar-first
(w, x, y, z) and rotate body components into pci components. SI units throughout.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class JetInfo:
    """One thruster (a side jet or a throttled engine): where it sits and which way it pushes the
    vehicle (body frame)."""

    name: str
    position_body_m: tuple[float, float, float]
    direction_body: tuple[float, float, float]  # unit vector of the force on the vehicle


@dataclass(frozen=True)
class PlanetInfo:
    name: str
    mu_m3ps2: float  # gravitational parameter [m^3/s^2]
    radius_m: float  # reference (surface) radius [m]
    rotation_radps: float  # spin rate about pci z [rad/s]


@dataclass(frozen=True)
class VehicleInfo:
    """What flight software may know about the vehicle and the world before the run starts."""

    name: str
    mass0_kg: float
    inertia0_body_kgm2: tuple[float, float, float]  # principal moments of the model [kg m^2]
    main_thrust_N: float  # at full throttle (of each throttled engine)
    main_exhaust_velocity_mps: float
    jet_thrust0_N: float  # initial side-jet thrust (blowdown decays it)
    jet_blowdown_time_s: float
    jet_exhaust_velocity_mps: float
    jets: tuple[JetInfo, ...]
    gimbal_limit_rad: float
    pads_body_m: tuple[tuple[float, float, float], ...]  # footpad contact points
    planet: PlanetInfo
    # throttled engines in `ActuatorCommand.engine_throttle` order: ``main_engine`` if the vehicle
    # has one, then ``engine_1``, ``engine_2``, ... (each main_thrust_N at full throttle)
    engines: tuple[JetInfo, ...] = ()
    despin_torque_Nm: float = 0.0  # despin assembly's torque about body x at full command (0: none)

    def jet_torque_axes(self) -> np.ndarray:
        """(n_jets, 3) torque per newton of each jet about the centre of mass [m]."""
        return np.array([np.cross(j.position_body_m, j.direction_body) for j in self.jets])


@dataclass(frozen=True)
class SensorPacket:
    """What the sensors report at one control tick: the true state unless the scenario's
    ``[sensors]`` model adds errors (`mjlander.sensors`)."""

    t_s: float
    r_pci_m: np.ndarray  # (3,)
    v_pci_mps: np.ndarray  # (3,)
    q_pci_wxyz: np.ndarray  # (4,)
    omega_body_radps: np.ndarray  # (3,) angular velocity w.r.t. pci, body; NaN without a rate gyro
    mass_kg: float
    pad_contact: tuple[bool, ...]  # footpad touch sensors


@dataclass(frozen=True)
class ActuatorCommand:
    """What flight software asks of the actuators until its next tick.

    ``jet_on_time_s[i]``: jet i opens at this tick and closes after this many seconds (0: stays
    shut; >= the tick's period: open until the next tick). Under the default multi-rate stepping
    the plant cuts its steps at each closing time, so an on-time is realised exactly; under the
    fixed reference stepping (``[sim] stepping = "fixed"``) it is rounded to the physics step.

    ``tick_period_s``: when to call ``step`` next, in seconds from this tick: a whole multiple of
    the scenario's control period (None: one control period). Flight software whose law runs slower
    than the control period in some phase (Pontani 2023's 0.2-s duty cycle in phase 1, against
    0.05 s in phase 2) declares it here, and the plant holds the command (throttles, gimbal, despin,
    and each jet's on-time measured from this tick) until then. The fixed reference stepping
    calls ``step`` every control period regardless, so a controller that declares longer ticks must
    also give the same commands when called every control period (command the rest of each pulse).
    """

    main_throttle: float = 0.0  # 0..1 of main_thrust_N
    # 0..1 per throttled engine, in VehicleInfo.engines order (empty: main_throttle drives
    # main_engine and any other engine is off; given, main_throttle must be 0)
    engine_throttle: tuple[float, ...] = ()
    despin: float = 0.0  # -1..1 of VehicleInfo.despin_torque_Nm, torque about body x
    gimbal_rad: tuple[float, float] = (0.0, 0.0)  # rotation about body y, then body z
    jet_on_time_s: tuple[float, ...] = ()  # per jet; empty means all shut
    tick_period_s: float | None = None  # next call after this long [s]; None: one control period
    # free-form numbers, recorded (units: Controller's telemetry_units), never used by the plant
    telemetry: Mapping[str, float] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """A controller plugin. It is constructed with its scenario parameters (a dict of TOML values).

    Optional: a ``telemetry_units`` attribute (class or instance), a mapping from
    ``ActuatorCommand.telemetry`` keys to unit strings (``{"lyapunov_V": "1", "solver_calls":
    "count"}``). A recording names each series with its unit and plots values of one kind and unit
    together; keys it leaves out take the unit their name ends in (``_s``, ``_m``, ``_mps``,
    ``_deg``, ``_rad``, ``_N``, ``_Nm``, ``_kg``, ... as in ``t_go_s``), or none.
    """

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None: ...

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand: ...


class NoneController:
    """Built-in ``none``: every engine off, always; it asks for a tick every simulated second
    (TICK_S, in whole control periods)."""

    TICK_S = 1.0

    def __init__(self, **params: Any) -> None:
        if params:
            raise ValueError(f"controller 'none' takes no parameters, got {sorted(params)}")

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.tick_s = max(1, round(self.TICK_S / control_period_s)) * control_period_s

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        return ActuatorCommand(tick_period_s=self.tick_s)

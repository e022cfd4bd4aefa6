"""Scenarios: TOML files -> frozen, validated dataclasses.

A scenario names a vehicle (``assets/<model>/vehicle.toml``, whose keys it may override under
``[vehicle]``), an environment, an initial state, a controller with its parameters, step sizes and
stop conditions. Every number in a scenario file cites its source or says ``# assumption``.

Bad input raises `ScenarioError` with one line naming the file and the key.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mjlander.scenario import sites
from mjlander.sim.faults import VECTOR as FAULT_VECTOR, Fault, FaultSpecError, check as check_fault, parse as parse_faults
from mjlander.fileio import mjcf_files, read_toml
from mjlander.paths import asset_path
from mjlander.registry import INITIAL_STATES, SENSOR_MODELS
from mjlander.scenario.sites import Site


class ScenarioError(ValueError):
    """A scenario file is missing, malformed, or has a bad key or value."""


def _f(lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False, default: Any = None):
    """A float field with an allowed range (checked on load)."""
    meta = {"range": (lo, hi, lo_open)}
    if default is None:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class MainEngine:
    """The main engine (``[vehicle.main_engine]``; the vehicle's ``vehicle.toml`` gives each, a
    scenario may override any).

    Attributes:
        thrust_N: full thrust of each throttled engine.
        exhaust_velocity_mps: effective exhaust velocity c: the mass flow is thrust / c.
        time_constant_s: first-order lag of thrust build-up and tail-off.
        gimbal_limit_rad: range of each of the two gimbal hinges, either side of the body x axis.
        gimbal: false removes the gimbal hinges at load: the engine is fixed along the body x axis.
        noise_fraction: thrust noise: thrust x (1 + noise_fraction n(t)), n a seeded unit Gaussian
            (0: none).
        noise_sample_s: sample period of the thrust noise n(t), linearly interpolated between
            samples.
    """

    thrust_N: float = _f(0.0, lo_open=True)
    exhaust_velocity_mps: float = _f(0.0, lo_open=True)
    time_constant_s: float = _f(0.0, 1.0, lo_open=True)
    gimbal_limit_rad: float = _f(0.0, 0.5)
    gimbal: bool = True  # False: the gimbal hinges are removed at load, the engine is fixed
    # thrust noise of every throttled engine: thrust x (1 + noise_fraction n(t)), n a seeded unit
    # Gaussian sampled every noise_sample_s, linearly interpolated (0: no noise)
    noise_fraction: float = _f(0.0, 0.5, default=0.0)
    noise_sample_s: float = _f(0.0, 1.0, lo_open=True, default=0.01)


@dataclass(frozen=True)
class Despin:
    """A torque actuator ``despin`` about the body x (thrust) axis, if the vehicle has one.

    Attributes:
        torque_Nm: torque at full command (0: no despin actuator).
        time_constant_s: first-order lag of the despin torque.
    """

    torque_Nm: float = _f(0.0, default=0.0)  # at full command
    time_constant_s: float = _f(0.0, 1.0, lo_open=True, default=0.05)


@dataclass(frozen=True)
class Aero:
    """Drag on the vehicle in an atmosphere: F = -1/2 rho C_D A |v_air| v_air at the centre of
    pressure (body frame, from the CoM), v_air the CoM velocity relative to the moving air.

    Attributes:
        drag_coefficient: C_D of the drag law (0: no drag).
        reference_area_m2: reference area A of the drag law.
        center_of_pressure_body_m: where the drag acts, from the CoM, in body axes.
    """

    drag_coefficient: float = _f(0.0, 10.0, default=0.0)
    reference_area_m2: float = _f(0.0, default=0.0)
    center_of_pressure_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Jets:
    """The side jets (``[vehicle.jets]``), each with the blowdown thrust F0 exp(-t / blowdown_time_s)
    behind a first-order valve.

    Attributes:
        thrust0_N: thrust F0 of one open jet at t = 0.
        blowdown_time_s: time constant of the blowdown: thrust F0 exp(-t / blowdown_time_s).
        valve_time_constant_s: first-order lag of a valve's opening and closing.
        exhaust_velocity_mps: effective exhaust velocity of a jet: its flow is its thrust / c.
        noise_fraction: torque noise of Pontani 2023 Eq. (60), as a fraction of the nominal torque.
        noise_sample_s: sample period of the Eq. (60) noise, linearly interpolated.
        noise: false switches the Eq. (60) noise off.
    """

    thrust0_N: float = _f(0.0)
    blowdown_time_s: float = _f(0.0, lo_open=True)
    valve_time_constant_s: float = _f(0.0, 1.0, lo_open=True)
    exhaust_velocity_mps: float = _f(0.0, lo_open=True)
    noise_fraction: float = _f(0.0, 1.0)
    noise_sample_s: float = _f(0.0, 1.0, lo_open=True)
    noise: bool = True


@dataclass(frozen=True)
class Vehicle:
    """``[vehicle]``: the vehicle folder it names (``assets/<model>/vehicle.toml``) and any of its keys
    overridden.

    Attributes:
        model: a shipped vehicle (``peregrine``, ``canuto4000``, ``cortes2021``) or a folder of the
            scenario's own (``./my_lander``).
        propellant_kg: usable propellant at t = 0; the run ends the engines' flow when it is spent.
        jdot_torque: apply the -J'w torque of the inertia's change with propellant use (Pontani 2023
            Eq. 11).
        landing_gear: ``compliant`` (sprung, damped struts) or ``rigid`` (struts removed at load).
        main_engine: table ``[vehicle.main_engine]``.
        jets: table ``[vehicle.jets]``.
        despin: table ``[vehicle.despin]``.
        aero: table ``[vehicle.aero]``.
    """

    model: str
    propellant_kg: float = _f(0.0)
    jdot_torque: bool = True
    landing_gear: str = "compliant"  # compliant: sprung, damped struts; rigid: struts removed
    main_engine: MainEngine = None  # type: ignore[assignment]
    jets: Jets = None  # type: ignore[assignment]
    despin: Despin = Despin()
    aero: Aero = Aero()


@dataclass(frozen=True)
class Atmosphere:
    """``none`` (the Moon), or ``exponential``: rho = density0 exp(-h / scale_height), h above the
    surface sphere; steady wind plus a first-order Gauss-Markov gust per ENU axis (`mjlander.plant.atmosphere`).

    Attributes:
        model: ``none`` or ``exponential``.
        density0_kgpm3: density at the surface sphere (exponential model).
        scale_height_m: scale height of the exponential density.
        wind_enu_mps: steady wind at the initial site, east-north-up.
        gust_sigma_mps: standard deviation of the Gauss-Markov gust, per ENU axis.
        gust_time_constant_s: correlation time of the gust.
        gust_sample_s: sample period of the gust process.
    """

    model: str = "none"
    density0_kgpm3: float = _f(0.0, default=0.0)
    scale_height_m: float = _f(1.0, default=1e4)
    wind_enu_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)  # steady, at the initial site
    gust_sigma_mps: float = _f(0.0, default=0.0)  # standard deviation per axis
    gust_time_constant_s: float = _f(0.0, lo_open=True, default=1.0)
    gust_sample_s: float = _f(0.0, 10.0, lo_open=True, default=0.05)


@dataclass(frozen=True)
class Environment:
    """``[environment]``: the planet, its gravity field and its atmosphere.

    Attributes:
        planet: ``moon`` or ``mars``.
        gravity_model: a shipped field (``LP165P``, ``JGMRO_120D``, ...), ``point_mass``, ``none``,
            or a .cof / SHADR .txt file beside the scenario.
        degree: spherical-harmonic degree the field is truncated to.
        order: order the field is truncated to (0: zonal terms only); at most ``degree``.
        rotation: the planet spins (its rotating-frame forces applied); false: an inertial ground.
        mu_m3ps2: ``point_mass`` only: the central field's gravitational parameter (0: the
            planet's).
        gravity_gradient_torque: apply the gravity-gradient torque 3 mu / r^3 r_hat x (J r_hat).
        atmosphere: table ``[environment.atmosphere]``.
    """

    planet: str
    gravity_model: str
    degree: int = 30
    order: int = 0
    rotation: bool = True
    # "point_mass" only: mu [m^3/s^2] of the central field; 0 takes the planet's (Cortes-Martinez
    # 2021 Table 1 prints 4.902e12, the LP165P header 4.902801056e12)
    mu_m3ps2: float = _f(0.0, default=0.0)
    gravity_gradient_torque: bool = False  # 3 mu/r^3 r_hat x (J r_hat) on the lander (FLAG_GG)
    atmosphere: Atmosphere = Atmosphere()


class InitialState(typing.Protocol):
    """An ``[initial_state]`` kind: a frozen dataclass of that kind's keys, named by ``kind`` in
    `mjlander.registry.INITIAL_STATES` (the built-ins in `mjlander.scenario.initial`)."""

    kind: typing.ClassVar[str]

    def problem(self) -> str | None: ...

    def build(self, planet: Any, mu: float, rotation_radps: float) -> Any: ...


@dataclass(frozen=True)
class ControllerSpec:
    """``[controller]``: the flight software and its parameters.

    Attributes:
        name: a built-in, an installed entry point, ``package.module:Class`` or ``file.py:Class``
            (code: only with ``--allow-plugin-code``).
        params: table ``[controller.params]``: keyword arguments of the controller's constructor.
    """

    name: str
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Sim:
    """Steps and stop conditions. ``stepping = "multirate"`` (`mjlander.sim.stepping`): far from the
    ground the landing gear is locked and the steps are control_period_s / coarse_steps_per_period
    long with ``coarse_integrator``, cut at every switching edge; near the ground, and while settling,
    ``integrator`` at ``timestep_s`` with the compliant gear. ``"fixed"``: every step is
    ``timestep_s`` with ``integrator``, edges rounded to it (the reference).

    Attributes:
        timestep_s: fine physics step: near the ground, while settling, and everywhere with
            ``fixed`` stepping.
        control_period_s: control tick; an integer multiple of ``timestep_s``.
        duration_s: stop (outcome ``timeout``) when no pad has touched by then.
        integrator: MuJoCo integrator of the fine steps: ``Euler``, ``RK4`` (multirate), also
            ``implicit``, ``implicitfast`` (fixed).
        settle_time_s: time on the pads, engines off, before the verdict is drawn.
        stepping: ``multirate`` (coarse steps in flight, gear locked) or ``fixed`` (the reference).
        coarse_integrator: integrator of the coarse in-flight steps: ``RK4`` or ``Euler``.
        coarse_steps_per_period: coarse steps per control period (at least 1).
    """

    timestep_s: float = _f(1e-6, 0.1)
    control_period_s: float = _f(1e-6, 10.0)
    duration_s: float = _f(0.0, 1e6, lo_open=True)
    integrator: str = "Euler"
    settle_time_s: float = _f(0.0, 60.0, default=3.0)
    stepping: str = "multirate"
    coarse_integrator: str = "RK4"
    coarse_steps_per_period: int = 1


@dataclass(frozen=True)
class Terrain:
    """The ground: at the site of a ``surface_relative`` initial state (``slope``, ``heightfield``:
    `mjlander.plant.terrain`), or over the whole planet under any descent (``planet``:
    `mjlander.plant.planet_terrain`, its patch loaded under the vehicle).

    Attributes:
        kind: ``flat`` (the planet sphere), ``slope``, ``heightfield`` (at a surface_relative start)
            or ``planet`` (planet-wide craters and rocks).
        size_m: side of the square ground patch.
        friction: ground friction coefficient.
        slope_deg: slope of the ground (``slope``; ``planet``: the ramps' slope).
        downhill_azimuth_deg: direction of the slope's fall line, from north toward east
            (``slope``).
        seed: seed of the terrain's craters and rocks.
        resolution: heightfield samples per side (3-2001).
        crater_count: craters on the patch (``heightfield``).
        crater_max_radius_m: largest crater radius (``heightfield``).
        crater_depth_ratio: crater depth / diameter.
        rock_count: rocks on the patch (``heightfield``).
        rock_max_height_m: tallest rock (``heightfield``).
        crater_density_scale: crater density, x the Trask (1966) steady state (``planet``).
        crater_diameter_min_m: smallest crater drawn (``planet``).
        crater_diameter_max_m: largest crater drawn (``planet``).
        rock_abundance: k of Golombek & Rapp (1997): the fraction of area covered by rocks
            (``planet``).
        rock_diameter_min_m: smallest rock drawn (``planet``).
        rock_diameter_max_m: largest rock drawn (``planet``).
        slope_wavelength_m: period of the mean-slope ramps along the meridians (``planet``).
        load_altitude_m: the patch is filled under the vehicle once a pad could come this close
            (``planet``).
    """

    kind: str = "flat"  # flat | slope | heightfield | planet
    size_m: float = _f(1.0, 1000.0, default=40.0)  # side of the square patch
    friction: float = _f(0.0, 10.0, default=0.6)
    slope_deg: float = _f(0.0, 80.0, default=0.0)
    downhill_azimuth_deg: float = _f(-360.0, 360.0, default=0.0)  # from north, toward east
    seed: int = 0
    resolution: int = 201  # heightfield samples per side
    crater_count: int = 6
    crater_max_radius_m: float = _f(0.0, 100.0, default=4.0)
    crater_depth_ratio: float = _f(0.0, 1.0, default=0.15)  # depth / diameter
    rock_count: int = 20
    rock_max_height_m: float = _f(0.0, 5.0, default=0.4)
    # planet: the size-frequency distributions and their ranges (see mjlander.plant.planet_terrain)
    crater_density_scale: float = _f(0.0, 10.0, default=1.0)  # x the Trask (1966) equilibrium
    crater_diameter_min_m: float = _f(0.5, 1000.0, default=2.0)
    crater_diameter_max_m: float = _f(0.5, 1000.0, default=40.0)
    rock_abundance: float = _f(0.0, 0.5, default=0.0)  # k of Golombek & Rapp (1997)
    rock_diameter_min_m: float = _f(0.05, 10.0, default=0.2)
    rock_diameter_max_m: float = _f(0.05, 10.0, default=2.0)
    slope_wavelength_m: float = _f(1.0, 1e5, default=100.0)  # period of the mean-slope ramps
    load_altitude_m: float = _f(100.0, 1e5, default=300.0)  # the patch is loaded below this


HEIGHTFIELD_ONLY = ("crater_count", "crater_max_radius_m", "rock_count", "rock_max_height_m")


@dataclass(frozen=True)
class Imu:
    """``[sensors.imu]``: the inertial measurement unit (`mjlander.plant.instruments.Imu`). Its error
    model per axis, after Basilisk's ``imuSensor`` (scale factor, bias, random walk, white noise,
    saturation): measured = (1 + scale factor) truth + bias + walk + noise, clipped to the
    saturation. Every 1-sigma below is drawn per run (scale factor, bias) or per sample (noise).

    Attributes:
        enabled: true: the unit is on board and reports in `SensorPacket.imu`.
        period_s: time between samples (0: every control tick); a whole multiple of
            ``sim.control_period_s``.
        latency_s: delay from a sample to its delivery; a whole multiple of
            ``sim.control_period_s``.
        position_body_m: mount point, body frame, from the centre of mass.
        accel_noise_mps2: white noise on each sample's mean specific force, per axis.
        accel_bias_mps2: constant bias per axis, drawn once per run.
        accel_random_walk_mps2prts: bias random walk per axis, growth per square root of time.
        accel_scale_factor: scale-factor error per axis, drawn once per run.
        accel_max_mps2: saturation per axis (0: none).
        gyro_noise_radps: white noise on each sample's rate, per axis.
        gyro_bias_radps: constant rate bias per axis, drawn once per run.
        gyro_random_walk_radpsprts: rate-bias random walk per axis, growth per square root of
            time.
        gyro_scale_factor: scale-factor error per axis, drawn once per run.
        gyro_max_radps: saturation per axis (0: none).
    """

    enabled: bool = False
    period_s: float = _f(0.0, default=0.0)
    latency_s: float = _f(0.0, default=0.0)
    position_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_noise_mps2: float = _f(0.0, default=0.0)
    accel_bias_mps2: float = _f(0.0, default=0.0)
    accel_random_walk_mps2prts: float = _f(0.0, default=0.0)
    accel_scale_factor: float = _f(0.0, 1.0, default=0.0)
    accel_max_mps2: float = _f(0.0, default=0.0)
    gyro_noise_radps: float = _f(0.0, default=0.0)
    gyro_bias_radps: float = _f(0.0, default=0.0)
    gyro_random_walk_radpsprts: float = _f(0.0, default=0.0)
    gyro_scale_factor: float = _f(0.0, 1.0, default=0.0)
    gyro_max_radps: float = _f(0.0, default=0.0)


@dataclass(frozen=True)
class StarTracker:
    """``[sensors.star_tracker]``: the star tracker (`mjlander.plant.instruments.StarTracker`), its
    error a small rotation in the tracker's frame (z along the boresight), after Basilisk's
    ``starTracker``: white noise across and about the boresight, a constant misalignment and a
    random walk.

    Attributes:
        enabled: true: the tracker is on board and reports in `SensorPacket.star_tracker`.
        period_s: time between fixes (0: every control tick); a whole multiple of
            ``sim.control_period_s``.
        latency_s: delay from a fix to its delivery; a whole multiple of
            ``sim.control_period_s``.
        boresight_body: the tracker's boresight, body frame (normalised on use).
        cross_boresight_noise_rad: white noise about each axis across the boresight, each fix.
        about_boresight_noise_rad: white noise about the boresight (roll), each fix.
        bias_rad: constant misalignment about each tracker axis, drawn once per run.
        random_walk_radprts: random walk of the error about each axis, growth per square root of
            time.
        max_rate_radps: no fix while the body turns faster than this (0: no limit).
    """

    enabled: bool = False
    period_s: float = _f(0.0, default=0.0)
    latency_s: float = _f(0.0, default=0.0)
    boresight_body: tuple[float, float, float] = (0.0, 0.0, 1.0)
    cross_boresight_noise_rad: float = _f(0.0, 1.0, default=0.0)
    about_boresight_noise_rad: float = _f(0.0, 1.0, default=0.0)
    bias_rad: float = _f(0.0, 1.0, default=0.0)
    random_walk_radprts: float = _f(0.0, default=0.0)
    max_rate_radps: float = _f(0.0, default=0.0)


@dataclass(frozen=True)
class Altimeter:
    """``[sensors.altimeter]``: the laser altimeter (`mjlander.plant.instruments.Altimeter`): the slant
    range along a body-fixed boresight to the first ground geometry it meets.

    Attributes:
        enabled: true: the altimeter is on board and reports in `SensorPacket.altimeter`.
        period_s: time between pulses (0: every control tick); a whole multiple of
            ``sim.control_period_s``.
        latency_s: delay from a pulse to its delivery; a whole multiple of
            ``sim.control_period_s``.
        position_body_m: mount point, body frame, from the centre of mass.
        boresight_body: the beam, body frame (normalised on use; -x is down for a vehicle on its
            pads).
        max_range_m: no return beyond this range (its saturation).
        noise_m: white range noise, each pulse.
        bias_m: constant range bias, drawn once per run.
        random_walk_mprts: random walk of the range bias, growth per square root of time.
        scale_factor: range scale-factor error, drawn once per run.
        dropout_probability: chance that a pulse gives no return.
    """

    enabled: bool = False
    period_s: float = _f(0.0, default=0.0)
    latency_s: float = _f(0.0, default=0.0)
    position_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    boresight_body: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    max_range_m: float = _f(0.0, lo_open=True, default=1.0e5)
    noise_m: float = _f(0.0, default=0.0)
    bias_m: float = _f(0.0, default=0.0)
    random_walk_mprts: float = _f(0.0, default=0.0)
    scale_factor: float = _f(0.0, 1.0, default=0.0)
    dropout_probability: float = _f(0.0, 1.0, default=0.0)


@dataclass(frozen=True)
class Velocimeter:
    """``[sensors.velocimeter]``: the Doppler velocimeter (`mjlander.plant.instruments.Velocimeter`):
    ``beam_count`` beams spaced evenly in azimuth on a cone of half-angle ``cant_rad`` about the
    boresight (the first in the plane of the boresight and body z), each measuring the ground-
    relative velocity of the mount point along itself, and its range.

    Attributes:
        enabled: true: the velocimeter is on board and reports in `SensorPacket.velocimeter`.
        period_s: time between samples (0: every control tick); a whole multiple of
            ``sim.control_period_s``.
        latency_s: delay from a sample to its delivery; a whole multiple of
            ``sim.control_period_s``.
        position_body_m: mount point, body frame, from the centre of mass.
        boresight_body: axis of the beams' cone, body frame (normalised on use).
        beam_count: number of beams (3 or 4).
        cant_rad: angle of each beam from the boresight.
        max_range_m: no return beyond this range.
        velocity_noise_mps: white noise on each beam's velocity, each sample.
        velocity_bias_mps: constant velocity bias per beam, drawn once per run.
        velocity_random_walk_mpsprts: random walk of each beam's velocity bias, growth per
            square root of time.
        velocity_scale_factor: each beam's velocity scale-factor error, drawn once per run.
        max_speed_mps: saturation of each beam's velocity (0: none).
        range_noise_m: white noise on each beam's range, each sample.
        dropout_probability: chance that a beam gives no return in a sample.
    """

    enabled: bool = False
    period_s: float = _f(0.0, default=0.0)
    latency_s: float = _f(0.0, default=0.0)
    position_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    boresight_body: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    beam_count: int = 4
    cant_rad: float = _f(0.0, 1.5, default=0.35)
    max_range_m: float = _f(0.0, lo_open=True, default=1.0e4)
    velocity_noise_mps: float = _f(0.0, default=0.0)
    velocity_bias_mps: float = _f(0.0, default=0.0)
    velocity_random_walk_mpsprts: float = _f(0.0, default=0.0)
    velocity_scale_factor: float = _f(0.0, 1.0, default=0.0)
    max_speed_mps: float = _f(0.0, default=0.0)
    range_noise_m: float = _f(0.0, default=0.0)
    dropout_probability: float = _f(0.0, 1.0, default=0.0)


@dataclass(frozen=True)
class Lidar:
    """``[sensors.lidar]``: the flash lidar (`mjlander.plant.instruments.Lidar`): a ``rows`` x ``cols``
    range image over a square field of view about the boresight, one ray per pixel centre.

    Attributes:
        enabled: true: the lidar is on board and reports in `SensorPacket.lidar`.
        period_s: time between images (0: every control tick); a whole multiple of
            ``sim.control_period_s``.
        latency_s: delay from an image to its delivery; a whole multiple of
            ``sim.control_period_s``.
        position_body_m: mount point, body frame, from the centre of mass.
        boresight_body: the image's central axis, body frame (normalised on use).
        rows: pixel rows (along the tracker-frame y axis).
        cols: pixel columns (along the tracker-frame x axis).
        fov_rad: full field of view across the rows and across the columns.
        max_range_m: no return beyond this range.
        noise_m: white range noise per pixel, each image.
        dropout_probability: chance that a pixel gives no return.
    """

    enabled: bool = False
    period_s: float = _f(0.0, default=0.0)
    latency_s: float = _f(0.0, default=0.0)
    position_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    boresight_body: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    rows: int = 64
    cols: int = 64
    fov_rad: float = _f(0.0, 2.5, lo_open=True, default=0.35)
    max_range_m: float = _f(0.0, lo_open=True, default=1.0e3)
    noise_m: float = _f(0.0, default=0.0)
    dropout_probability: float = _f(0.0, 1.0, default=0.0)


INSTRUMENTS = ("imu", "star_tracker", "altimeter", "velocimeter", "lidar")  # Sensors' tables


@dataclass(frozen=True)
class Sensors:
    """What flight software is told (see `mjlander.plant.sensors`): ``ideal`` is the true state;
    ``gaussian`` adds white noise each tick and a constant per-run attitude error; other names are
    models named in `mjlander.registry.SENSOR_MODELS`, configured by ``params``.

    Attributes:
        model: ``ideal``, ``gaussian``, or a registered model's name.
        angular_rate: false: no rate gyro, ``omega_body_radps`` is NaN.
        position_sigma_m: white position noise per pci axis, each tick (``gaussian``).
        velocity_sigma_mps: white velocity noise per pci axis, each tick (``gaussian``).
        attitude_sigma_rad: white attitude noise, a small rotation per body axis, each tick
            (``gaussian``).
        rate_sigma_radps: white rate noise per body axis, each tick (``gaussian``).
        attitude_error_rad: constant attitude error of the run about a random axis (``gaussian``).
        params: table ``[sensors.params]``: a registered model's own parameters.
        handover_position_sigma_m: ``suite``: 1-sigma per pci axis of the position handed over
            at the first tick (`SensorPacket.navigation_fix`).
        handover_velocity_sigma_mps: ``suite``: 1-sigma per pci axis of the handed-over velocity.
        imu: table ``[sensors.imu]``: the inertial measurement unit.
        star_tracker: table ``[sensors.star_tracker]``.
        altimeter: table ``[sensors.altimeter]``: the laser altimeter.
        velocimeter: table ``[sensors.velocimeter]``: the Doppler velocimeter.
        lidar: table ``[sensors.lidar]``: the flash lidar.
    """

    model: str = "ideal"
    angular_rate: bool = True  # False: no rate gyro, omega_body_radps is reported as NaN
    position_sigma_m: float = _f(0.0, default=0.0)  # gaussian: per pci axis, each tick
    velocity_sigma_mps: float = _f(0.0, default=0.0)  # gaussian: per pci axis, each tick
    attitude_sigma_rad: float = _f(0.0, 1.0, default=0.0)  # gaussian: small rotation per body axis
    rate_sigma_radps: float = _f(0.0, default=0.0)  # gaussian: per body axis, each tick
    attitude_error_rad: float = _f(0.0, 1.0, default=0.0)  # gaussian: constant, random axis
    params: dict = field(default_factory=dict)  # a registered model's own parameters
    handover_position_sigma_m: float = _f(0.0, default=0.0)  # suite: the first tick's fix
    handover_velocity_sigma_mps: float = _f(0.0, default=0.0)
    imu: Imu = Imu()
    star_tracker: StarTracker = StarTracker()
    altimeter: Altimeter = Altimeter()
    velocimeter: Velocimeter = Velocimeter()
    lidar: Lidar = Lidar()

    def instruments(self) -> dict[str, Any]:
        """The instruments on board, by table name (``imu``, ...), in `INSTRUMENTS` order."""
        return {name: spec for name in INSTRUMENTS if (spec := getattr(self, name)).enabled}


@dataclass(frozen=True)
class Touchdown:
    """``[touchdown]``: the thresholds the verdict is drawn against (first match wins: crashed,
    tipped_over, crashed on the hull, hard_landing, landed).

    Attributes:
        max_vertical_speed_mps: above it at first contact: ``hard_landing``.
        max_horizontal_speed_mps: above it at first contact: ``hard_landing``.
        max_tilt_deg: above it at first contact: ``hard_landing``.
        crash_vertical_speed_mps: above it at first contact: ``crashed``.
        tipped_tilt_deg: above it after settling: ``tipped_over``.
    """

    max_vertical_speed_mps: float = _f(0.0, default=1.0)
    max_horizontal_speed_mps: float = _f(0.0, default=1.0)
    max_tilt_deg: float = _f(0.0, 90.0, default=10.0)
    crash_vertical_speed_mps: float = _f(0.0, default=5.0)
    tipped_tilt_deg: float = _f(0.0, 180.0, default=45.0)


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario: its ``[scenario]`` keys and one field per table.

    Attributes:
        name: the scenario's name (default: the file's stem).
        description: one line, shown by ``mjlander scenario list`` and ``--help``.
        vehicle: table ``[vehicle]``.
        environment: table ``[environment]``.
        initial_state: table ``[initial_state]``, of the kind it names.
        controller: table ``[controller]``.
        sim: table ``[sim]``.
        touchdown: table ``[touchdown]``.
        terrain: table ``[terrain]``.
        sensors: table ``[sensors]``.
        source: the file the scenario came from (set on load, not a key).
        reference: a table of published results (``assets/references/NAME.toml`` or a .toml beside
            the scenario) that ``mjlander report`` sets a campaign beside.
        dispersions: table ``[dispersions]``: what a campaign draws.
        target: table ``[target]``: the landing site the touchdown is measured from.
        faults: array ``[[faults]]``: failures injected into the plant or the sensors.
    """

    name: str
    description: str
    vehicle: Vehicle
    environment: Environment
    initial_state: InitialState
    controller: ControllerSpec
    sim: Sim
    touchdown: Touchdown
    terrain: Terrain = Terrain()
    sensors: Sensors = Sensors()
    source: str = ""  # file the scenario came from
    reference: str = ""  # [scenario] reference: published results beside which `mjlander report` sets ours
    dispersions: tuple["Dispersion", ...] = ()  # [dispersions]: what a Monte Carlo campaign draws
    target: Site | None = None  # [target]: the landing site the report measures the touchdown from
    faults: tuple[Fault, ...] = ()  # [[faults]]: failures injected into the plant or the sensors

    def with_overrides(self, **changes: Any) -> "Scenario":
        return dataclasses.replace(self, **changes)

    def with_duration(self, duration_s: float | None) -> "Scenario":
        """Stopped after ``duration_s`` simulated seconds (None: as the file says); the one place
        a duration override (``--duration``, a campaign's) is applied."""
        if duration_s is None:
            return self
        return self.with_overrides(sim=dataclasses.replace(self.sim,
                                                           duration_s=check_duration(duration_s)))


def check_duration(duration_s: float, where: str = "--duration") -> float:
    """A duration override within the range ``sim.duration_s`` has in a scenario file."""
    lo, hi, _ = {f.name: f for f in dataclasses.fields(Sim)}["duration_s"].metadata["range"]
    if not lo < duration_s <= hi:  # also rejects nan and inf
        raise ScenarioError(f"{where}: must be in ({lo}, {hi}] s, got {duration_s}")
    return duration_s


INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
MULTIRATE_INTEGRATORS = ("Euler", "RK4")  # the callbacks count their stages (one, four per step)
STEPPINGS = ("multirate", "fixed")
TERRAINS = ("flat", "slope", "heightfield", "planet")
ATMOSPHERES = ("none", "exponential")


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario name (``hover50``) resolves to ``assets/scenarios/hover50.toml``; else a path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return asset_path("scenarios", f"{name_or_path}.toml")


def shipped() -> dict[str, str]:
    """The shipped scenarios (``assets/scenarios/*.toml``): name -> its ``[scenario] description``."""
    return {path.stem: _read_toml(path).get("scenario", {}).get("description", "")
            for path in sorted(asset_path("scenarios").glob("*.toml"))}


def shipped_text(name: str) -> str:
    """The TOML text of the shipped scenario ``name`` (``mjlander scenario show``)."""
    from mjlander.terminal import did_you_mean

    names = shipped()
    if name not in names:
        raise ScenarioError(f"scenario '{name}' not shipped: {did_you_mean(name, names)}the shipped "
                            f"scenarios are {', '.join(names)}")
    return asset_path("scenarios", f"{name}.toml").read_text(encoding="utf-8")


def load(name_or_path: str | Path) -> Scenario:
    path = scenario_path(name_or_path)
    if not path.is_file() and path.parent == asset_path("scenarios"):
        from mjlander.terminal import did_you_mean

        raise ScenarioError(f"scenario '{name_or_path}' not found: "
                            f"{did_you_mean(str(name_or_path), shipped())}the shipped scenarios are "
                            f"{', '.join(shipped())}; or give a path to a .toml file")
    data = _read_toml(path)
    where = str(path)
    _check_keys(data, {"scenario", "vehicle", "environment", "initial_state", "controller", "sim",
                       "touchdown", "terrain", "sensors", "dispersions", "faults", "target"},
                "", where)
    for section, table in data.items():
        if not isinstance(table, dict) and section != "faults":
            raise ScenarioError(f"{where}: {section}: expected a table ([{section}]), got {table!r}")
    head = data.get("scenario", {})
    _check_keys(head, {"name", "description", "reference"}, "scenario", where)
    vehicle_table = dict(data.get("vehicle", {}))
    model = vehicle_table.get("model")
    if not isinstance(model, str):
        raise ScenarioError(f"{where}: vehicle.model: required string (e.g. 'peregrine')")
    if _is_path(model):  # a vehicle folder of the scenario's own
        vehicle_table["model"] = model = str(local_path(where, "vehicle.model", model))
    vehicle_file = asset_path(model, "vehicle.toml")
    if not os.path.lexists(vehicle_file):
        raise ScenarioError(f"{where}: vehicle.model: no vehicle '{model}' ({vehicle_file} missing)")
    if not vehicle_file.resolve().is_relative_to(vehicle_file.parent.resolve()):
        raise ScenarioError(f"{where}: vehicle.model: {vehicle_file} is a symlink out of its "
                            "folder; not read")
    base = _read_toml(vehicle_file).get("vehicle", {})
    if not isinstance(base, dict):
        raise ScenarioError(f"{vehicle_file}: vehicle: expected a table ([vehicle])")
    merged = _deep_merge(base, vehicle_table)
    controller = data.get("controller", {})
    _check_keys(controller, {"name", "params"}, "controller", where)
    if not isinstance(controller.get("name"), str):
        raise ScenarioError(f"{where}: controller.name: required string")
    if not isinstance(controller.get("params", {}), dict):
        raise ScenarioError(f"{where}: controller.params: expected a table")
    sc = Scenario(
        name=_typed(head.get("name", path.stem), str, "scenario.name", where),
        reference=_typed(head.get("reference", ""), str, "scenario.reference", where),
        description=_typed(head.get("description", ""), str, "scenario.description", where),
        vehicle=_build(Vehicle, merged, "vehicle", where),
        environment=_build(Environment, data.get("environment", {}), "environment", where),
        initial_state=_initial_state(data.get("initial_state", {}), where),
        controller=ControllerSpec(controller["name"], dict(controller.get("params", {}))),
        sim=_build(Sim, data.get("sim", {}), "sim", where),
        touchdown=_build(Touchdown, data.get("touchdown", {}), "touchdown", where),
        terrain=_build(Terrain, data.get("terrain", {}), "terrain", where),
        sensors=_build(Sensors, data.get("sensors", {}), "sensors", where),
        source=where,
    )
    if sc.terrain.kind == "planet":
        for key in HEIGHTFIELD_ONLY:
            if key in data.get("terrain", {}):
                raise ScenarioError(f"{where}: terrain.{key}: not a key of kind 'planet' (it draws "
                                    "craters and rocks from crater_density_scale, rock_abundance "
                                    "and their diameter ranges)")
    try:
        sc = dataclasses.replace(sc, faults=parse_faults(data.get("faults", [])))
    except FaultSpecError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    if "target" in data:
        sc = dataclasses.replace(sc, target=_target(data["target"], sc.environment.planet, where))
    sc = dataclasses.replace(sc, dispersions=parse_dispersions(data.get("dispersions", {}), sc, where))
    sc = dataclasses.replace(sc, environment=_gravity_field(sc.environment, where))
    if (ref := reference_path(sc)) is not None:
        from mjlander.scenario.references import ReferenceTableError, load as load_reference

        try:
            load_reference(ref)
        except ReferenceTableError as exc:
            raise ScenarioError(f"{where}: scenario.reference: {exc}") from None
    validate(sc, where)
    return sc


def _is_path(value: str) -> bool:
    """An asset key's value that is a path (of the scenario's own), not a shipped asset's name."""
    return "/" in value or "\\" in value or value.startswith(".") or Path(value).suffix != ""


def local_path(where: str, key: str, value: str) -> Path:
    """A file or folder a scenario names by path: relative to the scenario's folder, and inside it
    once symlinks are followed (a scenario file may name the shipped assets and its own files,
    nothing else)."""
    base = Path(where).resolve().parent
    path = (base / value).resolve()
    if not path.is_relative_to(base):
        raise ScenarioError(f"{where}: {key}: '{value}' is outside the scenario's folder {base} "
                            "(a scenario names shipped assets or files under its own folder)")
    return path


def gravity_models() -> list[str]:
    """The gravity fields a scenario may name: the coefficient and constants files shipped in
    assets/gravity (by stem), ``none`` and ``point_mass``."""
    shipped = [p.stem for p in asset_path("gravity").iterdir() if p.suffix in (".cof", ".txt")]
    return sorted(shipped) + ["none", "point_mass"]


def _gravity_field(env: "Environment", where: str) -> "Environment":
    """``environment.gravity_model``: a shipped field's name, or a ``.cof`` / SHADR ``.txt`` file
    under the scenario's folder (kept as its resolved path)."""
    name = env.gravity_model
    if not _is_path(name):
        if name not in gravity_models():
            raise ScenarioError(f"{where}: environment.gravity_model: '{name}' not one of "
                                f"{gravity_models()} (or a .cof/.txt file beside the scenario)")
        return env
    path = local_path(where, "environment.gravity_model", name)
    if path.suffix not in (".cof", ".txt") or not path.is_file():
        raise ScenarioError(f"{where}: environment.gravity_model: no .cof or .txt file {path}")
    return dataclasses.replace(env, gravity_model=str(path))


@contextlib.contextmanager
def keyed(sc: "Scenario", key: str):
    """Errors raised while the plant is built from ``sc`` (a model that does not compile, a field
    file that cannot be read, an initial state that is not finite) as the one-line ScenarioError
    of ``key``; an error naming its ``parameter`` is that sibling key's (``environment.degree``
    for a gravity field's truncation)."""
    try:
        yield
    except ScenarioError:
        raise
    except (ValueError, KeyError, OSError) as exc:
        if getattr(exc, "parameter", None):
            key = f"{key.rpartition('.')[0]}.{exc.parameter}"
        text = " ".join(str(exc).split())
        raise ScenarioError(f"{sc.source}: {key}: {text}") from None


def validate(sc: Scenario, where: str) -> None:
    """Cross-field checks that a single key's type and range cannot express."""
    if sc.sim.integrator not in INTEGRATORS:
        raise ScenarioError(f"{where}: sim.integrator: '{sc.sim.integrator}' not one of {INTEGRATORS}")
    if sc.sim.stepping not in STEPPINGS:
        raise ScenarioError(f"{where}: sim.stepping: '{sc.sim.stepping}' not one of {STEPPINGS}")
    if sc.sim.stepping == "multirate":
        for key in ("integrator", "coarse_integrator"):
            if getattr(sc.sim, key) not in MULTIRATE_INTEGRATORS:
                raise ScenarioError(f"{where}: sim.{key}: '{getattr(sc.sim, key)}' not one of "
                                    f"{MULTIRATE_INTEGRATORS} (multi-rate stepping)")
    if sc.sim.coarse_steps_per_period < 1:
        raise ScenarioError(f"{where}: sim.coarse_steps_per_period: must be >= 1, got "
                            f"{sc.sim.coarse_steps_per_period}")
    ratio = sc.sim.control_period_s / sc.sim.timestep_s
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ScenarioError(
            f"{where}: sim.control_period_s: {sc.sim.control_period_s} is not an integer multiple "
            f"of sim.timestep_s {sc.sim.timestep_s}")
    problem = sc.initial_state.problem()
    if problem:
        raise ScenarioError(f"{where}: initial_state.{problem}")
    if sc.target is not None:
        check_target(sc.target, where)
    from mjlander.plant.planets import PLANETS  # local: planets is cheap, keeps this module's imports minimal

    if sc.environment.planet not in PLANETS:
        raise ScenarioError(f"{where}: environment.planet: '{sc.environment.planet}' not one of "
                            f"{sorted(PLANETS)}")
    env = sc.environment
    if env.mu_m3ps2 > 0.0 and env.gravity_model != "point_mass":
        raise ScenarioError(f"{where}: environment.mu_m3ps2: only for gravity_model = 'point_mass' "
                            f"(got '{env.gravity_model}', whose file sets mu)")
    if env.degree < 0 or env.order < 0 or env.order > env.degree:
        raise ScenarioError(f"{where}: environment.order: need 0 <= order <= degree, got "
                            f"degree {env.degree}, order {env.order}")
    if env.atmosphere.model not in ATMOSPHERES:
        raise ScenarioError(f"{where}: environment.atmosphere.model: '{env.atmosphere.model}' not "
                            f"one of {ATMOSPHERES}")
    if sc.vehicle.landing_gear not in ("compliant", "rigid"):
        raise ScenarioError(f"{where}: vehicle.landing_gear: '{sc.vehicle.landing_gear}' not one of "
                            "('compliant', 'rigid')")
    ter = sc.terrain
    if ter.kind not in TERRAINS:
        raise ScenarioError(f"{where}: terrain.kind: '{ter.kind}' not one of {TERRAINS}")
    if ter.kind in ("slope", "heightfield") and sc.initial_state.kind != "surface_relative":
        raise ScenarioError(f"{where}: terrain.kind: a '{ter.kind}' patch needs a surface_relative "
                            "initial state (the patch is laid at its site)")
    if not 3 <= ter.resolution <= 2001 or ter.crater_count < 0 or ter.rock_count < 0:
        raise ScenarioError(f"{where}: terrain.resolution: need 3..2001 samples and counts >= 0")
    if ter.kind == "planet":
        from mjlander.plant.planet_terrain import problem as terrain_problem  # local: numpy and scipy only

        if (problem := terrain_problem(ter)) is not None:
            raise ScenarioError(f"{where}: terrain.{problem}")
    if sc.sensors.model not in SENSOR_MODELS:
        raise ScenarioError(f"{where}: sensors.model: '{sc.sensors.model}' not one of "
                            f"{SENSOR_MODELS.names()}")
    for name, spec in sc.sensors.instruments().items():
        for key in ("period_s", "latency_s"):
            ratio = getattr(spec, key) / sc.sim.control_period_s
            if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
                raise ScenarioError(f"{where}: sensors.{name}.{key}: {getattr(spec, key)} is not a "
                                    f"whole multiple of sim.control_period_s "
                                    f"({sc.sim.control_period_s})")
        for key in ("boresight_body",):
            if hasattr(spec, key) and math.hypot(*getattr(spec, key)) == 0.0:
                raise ScenarioError(f"{where}: sensors.{name}.{key}: a zero vector")
    vel = sc.sensors.velocimeter
    if vel.enabled and vel.beam_count not in (3, 4):
        raise ScenarioError(f"{where}: sensors.velocimeter.beam_count: {vel.beam_count} not 3 or 4")
    lid = sc.sensors.lidar
    if lid.enabled and not (1 <= lid.rows <= 512 and 1 <= lid.cols <= 512):
        raise ScenarioError(f"{where}: sensors.lidar: rows and cols need 1..512, got "
                            f"{lid.rows} x {lid.cols}")
    for i, fault in enumerate(sc.faults):
        try:
            check_fault(fault, f"faults[{i}]")
        except FaultSpecError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
    scene = asset_path(sc.vehicle.model, f"scene_{env.planet}.xml")
    if not scene.is_file():
        raise ScenarioError(f"{where}: vehicle.model: no scene file {scene}")
    local = _is_path(sc.vehicle.model)
    try:
        mjcf_files(scene, ScenarioError, inside=Path(where).resolve().parent if local
                   else asset_path().resolve())
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: vehicle.model: {exc}") from None


def _initial_state(table: Any, where: str) -> InitialState:
    """``[initial_state]`` built as its ``kind``'s class: a key of another kind is an error."""
    if "kind" not in table:
        raise ScenarioError(f"{where}: initial_state.kind: required key missing (one of "
                            f"{', '.join(INITIAL_STATES.names())})")
    kind = _typed(table["kind"], str, "initial_state.kind", where)
    if kind not in INITIAL_STATES:
        raise ScenarioError(f"{where}: initial_state.kind: '{kind}' not one of "
                            f"{INITIAL_STATES.names()}")
    cls = INITIAL_STATES.load(kind)
    keys = sorted(f.name for f in dataclasses.fields(cls))
    for key in table:
        if key != "kind" and key not in keys:
            raise ScenarioError(f"{where}: initial_state.{key}: not a key of kind '{kind}' "
                                f"(allowed: kind, {', '.join(keys)})")
    return _build(cls, {k: v for k, v in table.items() if k != "kind"}, "initial_state", where)


def _target(table: dict, planet: str, where: str) -> Site:
    """``[target]``: ``site = "NAME"`` from `mjlander.scenario.sites.table`, or ``latitude_deg`` and
    ``longitude_deg``; the site must be on the scenario's planet. ``height_m`` (default 0) puts the
    aim point over the reference sphere (`mjlander.scenario.sites.target_error`)."""
    _check_keys(table, {"site", "latitude_deg", "longitude_deg", "height_m"}, "target", where)
    height = _typed(table.get("height_m", 0.0), float, "target.height_m", where)
    lo, hi = TARGET_RANGES["height_m"]
    if not lo <= height <= hi:
        raise ScenarioError(f"{where}: target.height_m: {height} outside [{lo}, {hi}]")
    if "site" in table:
        name = _typed(table["site"], str, "target.site", where)
        if set(table) - {"site", "height_m"}:
            raise ScenarioError(f"{where}: target.site: give a site or a latitude and longitude, "
                                "not both")
        site = sites.table().get(name)
        if site is None:
            raise ScenarioError(f"{where}: target.site: '{name}' not one of "
                                f"{', '.join(sorted(sites.table()))} (assets/planets/sites.toml)")
        if site.planet != planet:
            raise ScenarioError(f"{where}: target.site: '{name}' is on {site.planet}, the scenario "
                                f"flies over {planet}")
        return dataclasses.replace(site, height_m=height)
    for key in ("latitude_deg", "longitude_deg"):
        if key not in table:
            raise ScenarioError(f"{where}: target.{key}: required key missing (or give target.site)")
    lat = _typed(table["latitude_deg"], float, "target.latitude_deg", where)
    lon = _typed(table["longitude_deg"], float, "target.longitude_deg", where)
    site = Site("", planet, lat, lon, height_m=height)
    check_target(site, where)
    return site


TARGET_RANGES = {"latitude_deg": (-90.0, 90.0), "longitude_deg": (-360.0, 360.0),
                 "height_m": (-1.0e4, 1.0e5)}


def check_target(site: Site, where: str) -> None:
    """``[target]``'s numbers within `TARGET_RANGES` (written or dispersed)."""
    for key, (lo, hi) in TARGET_RANGES.items():
        value = getattr(site, key)
        if not lo <= value <= hi:  # NaN fails too
            raise ScenarioError(f"{where}: target.{key}: {value} outside [{lo}, {hi}]")


# ---- generic, type-driven table -> dataclass ---------------------------------------------------

def _read_toml(path: Path) -> dict:
    return read_toml(path, ScenarioError)


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _check_keys(table: dict, allowed: set[str], prefix: str, where: str) -> None:
    for key in table:
        if key not in allowed:
            name = f"{prefix}.{key}" if prefix else key
            raise ScenarioError(f"{where}: {name}: unknown key (allowed: {', '.join(sorted(allowed))})")


def _typed(value: Any, typ: Any, name: str, where: str) -> Any:
    origin = typing.get_origin(typ)
    if origin is tuple:
        args = typing.get_args(typ)
        if not isinstance(value, list) or len(value) != len(args):
            raise ScenarioError(f"{where}: {name}: expected a list of {len(args)} numbers, got {value!r}")
        return tuple(_typed(v, a, f"{name}[{i}]", where) for i, (v, a) in enumerate(zip(value, args)))
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where}: {name}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ScenarioError(f"{where}: {name}: must be finite, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where}: {name}: expected an integer, got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: {name}: expected true or false, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: {name}: expected a string, got {value!r}")
        return value
    if typ is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: {name}: expected a table")
        return dict(value)
    raise TypeError(f"unsupported field type {typ}")


def _build(cls: type, table: Any, prefix: str, where: str) -> Any:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: {prefix}: expected a table")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _check_keys(table, set(fields), prefix, where)
    kwargs = {}
    for name, f in fields.items():
        full = f"{prefix}.{name}"
        typ = hints[name]
        if dataclasses.is_dataclass(typ):
            kwargs[name] = _build(typ, table.get(name, {}), full, where)
            continue
        if name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ScenarioError(f"{where}: {full}: required key missing")
            continue
        value = _typed(table[name], typ, full, where)
        lo, hi, lo_open = f.metadata.get("range", (-math.inf, math.inf, False))
        if typ is float and (value < lo or value > hi or (lo_open and value == lo)):
            bracket = "(" if lo_open else "["
            raise ScenarioError(f"{where}: {full}: {value} outside {bracket}{lo}, {hi}]")
        kwargs[name] = value
    return cls(**kwargs)


# ---- [dispersions]: what a Monte Carlo campaign draws (sampled by mjlander.campaign) ----------

DISPERSION_KINDS = ("normal", "uniform", "sphere")
_DISPERSION_KEYS = {"normal": ({"sigma"}, {"mean", "low", "high"}),
                    "uniform": ({"low", "high"}, set()),
                    "sphere": ({"sigma"}, {"mean", "low", "high"})}


@dataclass(frozen=True)
class Dispersion:
    """One dispersed parameter of a campaign (a leaf table of ``[dispersions]``).

    ``path`` names, by its place in the scenario, a number (``initial_state.altitude_m``,
    ``vehicle.jets.thrust0_N``), one element of a list (``initial_state.euler_psi_theta_phi_deg[0]``),
    a whole list (``initial_state.omega_body_degps``: each element drawn alike and independently;
    ``sphere``: drawn as one 3-vector), or a number under ``controller.params``. Every kind draws an
    *offset* that is added to the scenario's own (nominal) value:

    * ``normal``: ``mean`` (default 0) + ``sigma`` N(0, 1), truncated to [``low``, ``high``] when
      either bound is given;
    * ``uniform``: uniform on [``low``, ``high``];
    * ``sphere``: a direction uniform on the unit sphere times a magnitude normal(``mean``,
      ``sigma``) truncated to [``low``, ``high``]; a negative magnitude points the other way
      (Pontani 2023 Sec. 6: velocity error of 50 m/s in a random direction).

    Attributes:
        path: the dispersed value's place in the scenario (the table's key path, not a key).
        kind: ``normal``, ``uniform`` or ``sphere``.
        sigma: standard deviation of the offset (``normal``; ``sphere``: of its magnitude).
        mean: mean of the offset (``normal``, ``sphere``).
        low: lower bound: truncation (``normal``, ``sphere``) or the range's start (``uniform``).
        high: upper bound: truncation (``normal``, ``sphere``) or the range's end (``uniform``).
        size: how many numbers the path holds (set on load, not a key).
    """

    path: str
    kind: str
    sigma: float = 0.0
    mean: float = 0.0
    low: float = -math.inf
    high: float = math.inf
    size: int = 1  # components drawn: 1 for a number, n for a whole list of n


def parse_dispersions(table: Any, sc: "Scenario", where: str) -> tuple[Dispersion, ...]:
    """``[dispersions]`` -> validated `Dispersion`s, in file order; errors name the key, e.g.
    ``dispersions.initial_state.altitude_m.sigma``. Leaf tables carry ``kind``; the keys above
    a leaf spell its path (quoted keys may hold dots and ``[i]``)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: dispersions: expected a table")
    out: list[Dispersion] = []
    _walk_dispersions(table, [], sc, where, out)
    claimed: dict[tuple[str, int | None], str] = {}
    for d in out:
        for part in _components(d):
            if part in claimed:
                raise ScenarioError(f"{where}: dispersions.{d.path}: overlaps dispersions."
                                    f"{claimed[part]} (each number is dispersed once)")
            claimed[part] = d.path
    return tuple(out)


def _walk_dispersions(table: dict, keys: list[str], sc: "Scenario", where: str,
                      out: list[Dispersion]) -> None:
    name = ".".join(["dispersions", *keys])
    hint = " | ".join(f"'{k}'" for k in DISPERSION_KINDS)
    if keys and ("kind" in table or any(not isinstance(v, dict) for v in table.values())):
        if "kind" not in table:
            raise ScenarioError(f"{where}: {name}.kind: required key missing ({hint})")
        out.append(_dispersion(table, ".".join(keys), name, sc, where))
        return
    if keys and not table:
        raise ScenarioError(f"{where}: {name}: empty table (a dispersion needs kind = {hint})")
    for key, value in table.items():
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: {name}.{key}: expected a table naming a scenario "
                                f"parameter, e.g. [dispersions.initial_state.altitude_m]")
        _walk_dispersions(value, [*keys, key], sc, where, out)


def _dispersion(t: dict, path: str, name: str, sc: "Scenario", where: str) -> Dispersion:
    kind = _typed(t["kind"], str, f"{name}.kind", where)
    if kind not in DISPERSION_KINDS:
        raise ScenarioError(f"{where}: {name}.kind: '{kind}' not one of {DISPERSION_KINDS}")
    required, optional = _DISPERSION_KEYS[kind]
    _check_keys(t, {"kind"} | required | optional, name, where)
    for key in sorted(required):
        if key not in t:
            raise ScenarioError(f"{where}: {name}.{key}: required key missing for kind = '{kind}'")
    v = {k: _typed(t[k], float, f"{name}.{k}", where) for k in t if k != "kind"}
    sigma, mean = v.get("sigma", 0.0), v.get("mean", 0.0)
    low, high = v.get("low", -math.inf), v.get("high", math.inf)
    if sigma < 0.0:
        raise ScenarioError(f"{where}: {name}.sigma: must be >= 0, got {sigma}")
    if kind == "uniform" and low > high:
        raise ScenarioError(f"{where}: {name}.high: {high} below low {low}")
    if kind != "uniform":
        if low >= high:
            raise ScenarioError(f"{where}: {name}.high: {high} not above low {low}")
        if sigma == 0.0:
            ok = low <= mean <= high
        else:
            cdf = lambda x: 0.5 * math.erfc(-(x - mean) / (sigma * math.sqrt(2.0)))  # noqa: E731
            ok = cdf(high) - cdf(low) > 1e-12
        if not ok:
            raise ScenarioError(f"{where}: {name}.low: truncation [{low}, {high}] holds no "
                                f"probability of normal(mean {mean}, sigma {sigma})")
    try:
        value, typ, fld = locate(sc, path)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {name}: {exc}") from None
    if _is_number(value, typ):
        size = 1
    elif isinstance(value, (tuple, list)) and value and all(
            _is_number(x, a) for x, a in zip(value, _element_types(typ, len(value)))):
        size = len(value)
    else:
        raise ScenarioError(f"{where}: {name}: '{path}' is {value!r}, not a real number or list of "
                            "numbers (see `mjlander mc SCENARIO --paths`)")
    if kind == "sphere" and size != 3:
        raise ScenarioError(f"{where}: {name}.kind: 'sphere' needs a 3-vector, '{path}' has "
                            f"{size} component(s)")
    if (problem := _no_effect(sc, path, value)) is not None:
        raise ScenarioError(f"{where}: {name}: {problem}")
    if fld is not None and "range" in fld.metadata:
        bounds = fld.metadata["range"]
    elif path.startswith("target.") and path[7:] in TARGET_RANGES:
        bounds = (*TARGET_RANGES[path[7:]], False)
    else:
        bounds = None
    if bounds is not None and kind != "sphere":  # a bounded space: nominal + low, + high in range
        lo, hi, lo_open = bounds
        for key, offset in (("low", low), ("high", high)):
            for x in (value if isinstance(value, (tuple, list)) else (value,)):
                y = x + offset
                if math.isfinite(offset) and (y < lo or y > hi or (lo_open and y == lo)):
                    raise ScenarioError(f"{where}: {name}.{key}: nominal {x} + {offset} = {y} "
                                        f"outside '{path}''s range "
                                        f"{'(' if lo_open else '['}{lo}, {hi}]")
    return Dispersion(path, kind, sigma, mean, low, high, size)


def _no_effect(sc: "Scenario", path: str, value: Any) -> str | None:
    """Why a dispersion of ``path`` (nominal ``value``) could not change the flight, or None: a
    value that is not set (NaN: a fault key its kind does not take, a trigger not chosen), a
    fault's onset time under an altitude or phase trigger, a vector of a kind without one."""
    values = value if isinstance(value, tuple) else (value,)
    if not all(math.isfinite(x) for x in values):
        return (f"'{path}' is {value!r} here, not set: nothing to disperse (see `mjlander mc "
                "SCENARIO --paths`)")
    head, _, key = path.partition("].")
    if head.startswith("faults[") and head[7:].isdigit():
        fault = sc.faults[int(head[7:])]
        if key == "start_s" and fault.trigger != "time":
            return (f"faults[{head[7:]}] starts on its {fault.trigger} trigger, so its start_s "
                    "does not take effect")
        if key.startswith("vector") and fault.kind not in FAULT_VECTOR:
            return f"kind '{fault.kind}' takes no vector"
    return None


def _components(d: Dispersion) -> list[tuple[str, int | None]]:
    base, idx = d.path, None
    if d.path.endswith("]"):
        base, _, num = d.path[:-1].rpartition("[")
        idx = int(num)
    if idx is not None or d.size == 1:
        return [(base, idx)]
    return [(base, i) for i in range(d.size)] + [(base, None)]


def _is_number(value: Any, typ: Any) -> bool:
    """A real-valued parameter: a float field, or a number in a free table (controller.params)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return typ is float or (typ is None and isinstance(value, (int, float)))


def _element_types(typ: Any, n: int) -> list[Any]:
    if typing.get_origin(typ) is tuple:
        args = typing.get_args(typ)
        return list(args[:-1]) * n if len(args) == 2 and args[1] is Ellipsis else list(args)
    return [None] * n


def _segments(path: str) -> list[tuple[str, int | None]]:
    segs = []
    for part in path.split("."):
        key, idx = part, None
        if part.endswith("]") and "[" in part:
            key, _, num = part[:-1].partition("[")
            if not num.isdigit():
                raise ValueError(f"bad index in '{part}'")
            idx = int(num)
        if not key.isidentifier():
            raise ValueError(f"bad path segment '{part}' in '{path}'")
        segs.append((key, idx))
    return segs


def locate(obj: Any, path: str) -> tuple[Any, Any, Any]:
    """The value at ``path`` in a scenario, its type hint (None inside free tables) and its
    dataclass field (None inside free tables or lists). ValueError for a path that is not there."""
    typ: Any = None
    fld: Any = None
    for key, idx in _segments(path):
        if dataclasses.is_dataclass(obj):
            fields = {f.name: f for f in dataclasses.fields(obj)}
            if key not in fields or key in ("dispersions", "source"):
                names = ", ".join(n for n in fields if n not in ("dispersions", "source"))
                raise ValueError(f"no '{key}' in {type(obj).__name__} (has: {names})")
            fld, typ = fields[key], _hints(type(obj))[key]
            obj = getattr(obj, key)
        elif isinstance(obj, dict):
            if key not in obj:
                raise ValueError(f"no '{key}' in the table (has: {', '.join(obj) or 'nothing'})")
            fld, typ, obj = None, None, obj[key]
        else:
            raise ValueError(f"'{key}': the path goes on past a {type(obj).__name__}")
        if idx is not None:
            if not isinstance(obj, (tuple, list)):
                raise ValueError(f"'{key}[{idx}]': '{key}' is not a list")
            if idx >= len(obj):
                raise ValueError(f"'{key}[{idx}]': index out of range (length {len(obj)})")
            typ, fld, obj = _element_types(typ, len(obj))[idx], None, obj[idx]
    return obj, typ, fld


_HINTS: dict[type, dict] = {}


def _hints(cls: type) -> dict:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def set_path(obj: Any, path: str, value: Any) -> Any:
    """A copy of ``obj`` with ``value`` at ``path`` (``dataclasses.replace`` all the way down)."""
    return _set(obj, _segments(path), value)


def _set(obj: Any, segs: list[tuple[str, int | None]], value: Any) -> Any:
    (key, idx), rest = segs[0], segs[1:]
    cur = obj[key] if isinstance(obj, dict) else getattr(obj, key)
    if idx is not None:
        items = list(cur)
        items[idx] = _set(items[idx], rest, value) if rest else value
        new = tuple(items) if isinstance(cur, tuple) else items
    else:
        new = _set(cur, rest, value) if rest else value
    if isinstance(obj, dict):
        return {**obj, key: new}
    return dataclasses.replace(obj, **{key: new})


def apply_values(sc: "Scenario", values: dict[str, Any]) -> "Scenario":
    """The scenario with each path set to its value (a number, or a tuple for a whole list), each
    value checked against its key's allowed range and the whole re-validated. ScenarioError names
    the path."""
    where = f"{sc.source} (dispersed)"
    for path, value in values.items():
        sc = set_path(sc, path, value)
        _, _, fld = locate(sc, path)
        lo, hi, lo_open = (fld.metadata.get("range", (-math.inf, math.inf, False))
                           if fld is not None else (-math.inf, math.inf, False))
        for x in (value if isinstance(value, tuple) else (value,)):
            if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
                bracket = "(" if lo_open else "["
                raise ScenarioError(f"{where}: {path}: drawn value {x} outside {bracket}{lo}, {hi}]")
    validate(sc, where)
    return sc


def dispersible_paths(obj: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """Every path a ``[dispersions]`` table may name, with its nominal value (set, finite, and
    one whose change takes effect: `_no_effect`)."""
    out: list[tuple[str, Any]] = []
    if dataclasses.is_dataclass(obj):
        hints = _hints(type(obj))
        items = [(f.name, getattr(obj, f.name), hints[f.name]) for f in dataclasses.fields(obj)
                 if f.name not in ("dispersions", "source")]
    elif isinstance(obj, dict):
        items = [(k, v, None) for k, v in obj.items()]
    else:
        return out
    for name, value, typ in items:
        path = f"{prefix}.{name}" if prefix else name
        if _is_number(value, typ):
            if math.isfinite(value):  # NaN: not set (a fault key its kind does not take)
                out.append((path, value))
        elif isinstance(value, (tuple, list)) and value and all(
                _is_number(x, a) for x, a in zip(value, _element_types(typ, len(value)))):
            if all(math.isfinite(x) for x in value):
                out.append((path, tuple(value)))
        elif dataclasses.is_dataclass(value) or isinstance(value, dict):
            out.extend(dispersible_paths(value, path))
        elif isinstance(value, tuple) and value and all(dataclasses.is_dataclass(v) for v in value):
            for i, item in enumerate(value):  # [[faults]] entries
                out.extend(dispersible_paths(item, f"{path}[{i}]"))
    if isinstance(obj, Scenario):  # what a dispersion could not change is not dispersible
        out = [(p, v) for p, v in out if _no_effect(obj, p, v) is None]
    return out


def reference_path(sc: "Scenario") -> Path | None:
    """The reference table ``[scenario] reference`` names: ``NAME`` is
    ``assets/references/NAME.toml``; a path is relative to the scenario's folder, and inside it."""
    if not sc.reference:
        return None
    if _is_path(sc.reference):
        return local_path(sc.source, "scenario.reference", sc.reference)
    return asset_path("references", f"{sc.reference}.toml")

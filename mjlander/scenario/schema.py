"""The scenario schema: one frozen dataclass per TOML table (its keys, their types, ranges and
defaults; the binder `mjlander.scenario.binding` reads a table into it), `Scenario` the whole,
and the names a table's string keys may take.

A scenario names a vehicle (``assets/<model>/vehicle.toml``, whose keys it may override under
``[vehicle]``), an environment, an initial state, a controller with its parameters, step sizes and
stop conditions. Every number in a scenario file cites its source or says ``# assumption``.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any

from mjlander.scenario.binding import ScenarioError, _f
from mjlander.scenario.faults import Fault
from mjlander.scenario.sensors import Sensors
from mjlander.scenario.sites import Site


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
class SimSettings:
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
        albedo: the ground's albedo (what the nadir camera sees, `mjlander.plant.camera`; the
            physics does not use it).
        albedo_checker_m: side of the squares of a checkerboard in the albedo (0: uniform),
            aligned with the patch's axes, a corner at its centre (``slope``, ``heightfield``;
            ``planet`` is uniform): a camera calibration target.
        albedo_contrast: the checkerboard's squares have albedo ``albedo (1 +- contrast)``.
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
    albedo: float = _f(0.0, 1.0, default=0.12)  # assumption: ~the Moon's mean normal albedo
    albedo_checker_m: float = _f(0.0, 1000.0, default=0.0)  # 0: no checkerboard
    albedo_contrast: float = _f(0.0, 1.0, default=0.5)


HEIGHTFIELD_ONLY = ("crater_count", "crater_max_radius_m", "rock_count", "rock_max_height_m")


@dataclass(frozen=True)
class TouchdownLimits:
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
    sim: SimSettings
    touchdown: TouchdownLimits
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
    lo, hi, _ = {f.name: f for f in dataclasses.fields(SimSettings)}["duration_s"].metadata["range"]
    if not lo < duration_s <= hi:  # also rejects nan and inf
        raise ScenarioError(f"{where}: must be in ({lo}, {hi}] s, got {duration_s}")
    return duration_s


INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
MULTIRATE_INTEGRATORS = ("Euler", "RK4")  # the callbacks count their stages (one, four per step)
STEPPINGS = ("multirate", "fixed")
TERRAINS = ("flat", "slope", "heightfield", "planet")
ATMOSPHERES = ("none", "exponential")

TARGET_RANGES = {"latitude_deg": (-90.0, 90.0), "longitude_deg": (-360.0, 360.0),
                 "height_m": (-1.0e4, 1.0e5)}

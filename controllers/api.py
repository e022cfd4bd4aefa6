"""The one door between the plant and flight software: typed messages and the controller protocol.

Frames: ``pci`` is planet-centred inertial (z along the spin axis, axes fixed at t = 0, when they
coincide with the planet-fixed axes); ``body`` is the vehicle frame (origin at the centre of mass,
x along the main engine's thrust: up, for a vehicle standing on its pads).
Quaternions are scalar-first (w, x, y, z) and rotate body components into pci components. SI units
throughout. Each field's unit and frame are in its docstring below (docs/api.md is generated from
these docstrings; tests/controllers/test_api_reference.py fails on a field that is not documented).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class JetInfo:
    """One thruster (a side jet or a throttled engine): where it sits and which way it pushes the
    vehicle (body frame).

    Attributes:
        name: the model's name for it (``jet_07``, ``main_engine``, ``engine_2``).
        position_body_m: (3,) where its force acts, body frame, from the centre of mass at t = 0 [m].
        direction_body: (3,) unit vector of the force it exerts on the vehicle, body frame.
    """

    name: str
    position_body_m: tuple[float, float, float]
    direction_body: tuple[float, float, float]


@dataclass(frozen=True)
class PlanetInfo:
    """The body the vehicle flies over.

    Attributes:
        name: ``moon`` or ``mars``.
        mu_m3ps2: gravitational parameter GM of the scenario's gravity field [m^3/s^2].
        radius_m: reference radius: the ground sphere, and the altitude datum [m].
        rotation_radps: spin rate about pci z [rad/s] (0 when the scenario turns rotation off);
            the ground moves at ``cross((0, 0, rotation_radps), r_pci_m)`` in pci.
        j2: the field's second zonal coefficient J_2 = -Cbar_20 sqrt(5) (unnormalised) [-], from
            the scenario's field file in ``assets/gravity`` (``mars_constants.txt``'s
            ``J2_mars``, ``LP165P.cof``'s and ``jgmro_120d.txt``'s C_20): the oblateness term
            that navigation adds to the point mass; 0 for a point-mass field or one of degree
            below 2.
        j2_radius_m: the reference radius of ``j2``'s coefficients (the field's, which need not
            be ``radius_m``) [m]; 0 when ``j2`` is 0.
        pole_pci: (3,) unit vector of the field's symmetry (spin) axis in pci, about which the
            zonal terms are symmetric (pci z: ``(0, 0, 1)``).
    """

    name: str
    mu_m3ps2: float
    radius_m: float
    rotation_radps: float
    j2: float = 0.0
    j2_radius_m: float = 0.0
    pole_pci: tuple[float, float, float] = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class TargetInfo:
    """The landing site the scenario names (its ``[target]``), for flight software that can aim;
    the run report measures the touchdown from it (``touchdown.target_error_m``).

    Attributes:
        name: the site's name in the shipped table (``apollo11``, ``change4``, ...), or ``""`` for
            a latitude and longitude given in the scenario.
        latitude_rad: planetocentric latitude [rad].
        longitude_rad: east longitude [rad].
        position_pcpf_m: (3,) the aim point, ``height_m`` over the site on the planet's reference
            sphere (``PlanetInfo.radius_m``), planet-fixed [m]; in pci at time t it is this turned
            by ``rotation_radps * t`` about z.
        height_m: the aim point's height over the reference sphere [m] (the scenario's
            ``target.height_m``, 0 unless given).
    """

    name: str
    latitude_rad: float
    longitude_rad: float
    position_pcpf_m: tuple[float, float, float]
    height_m: float = 0.0


@dataclass(frozen=True)
class VehicleInfo:
    """What flight software may know about the vehicle and the world before the run starts
    (handed to `Controller.reset`, read from the compiled model, not from a paper).

    Attributes:
        name: the vehicle model (``peregrine``, ``canuto4000``, ``cortes2021``).
        mass0_kg: total mass at t = 0 [kg]; the propellant burnt lowers it (a packet's ``mass_kg``).
        inertia0_body_kgm2: (3,) moments of inertia about the centre of mass along body x, y, z at
            t = 0 (the diagonal in body axes) [kg m^2].
        main_thrust_N: thrust at full throttle, of the main engine or of each throttled engine [N].
        main_exhaust_velocity_mps: effective exhaust velocity c of the throttled engines: mass flow =
            thrust / c [m/s].
        jet_thrust0_N: a side jet's thrust at t = 0 [N]; blowdown decays it as
            ``jet_thrust0_N * exp(-t / jet_blowdown_time_s)``.
        jet_blowdown_time_s: time constant of that decay [s].
        jet_exhaust_velocity_mps: effective exhaust velocity of the side jets [m/s].
        jets: the side jets, in `ActuatorCommand.jet_on_time_s` order (empty: the vehicle has none).
        gimbal_limit_rad: the largest gimbal angle about each axis [rad]; commands are clipped to
            it.
        pads_body_m: (n_pads, 3) footpad centres, body frame, from the centre of mass at t = 0 with
            the struts extended [m], in `SensorPacket.pad_contact` order (``pad_1``, ``pad_2``, ...).
        planet: the body flown over (`PlanetInfo`).
        engines: the throttled engines, in `ActuatorCommand.engine_throttle` order: ``main_engine``
            if the vehicle has one, then ``engine_1``, ``engine_2``, ... (each main_thrust_N at
            full throttle).
        despin_torque_Nm: the despin assembly's torque about body x at full command [N m] (0: the
            vehicle has none).
        target: the landing site (`TargetInfo`), or None when the scenario names none.
        instruments: the instruments on board, by name (``imu``, ``star_tracker``, ``altimeter``,
            ``velocimeter``, ``lidar``), each its scenario table ``[sensors.<name>]`` (key ->
            value: rate, latency, mounting, the error model's 1-sigma levels): the datasheet flight
            software is configured from. Empty: none.
        hull_clearance_m: height of the lowest point of the vehicle's other collision geometry
            over the plane of the pads' lowest points, along body x, struts extended [m]: the
            tallest obstacle the hull clears (0: not known).
        tip_over_rad: static tip-over angle: the slope at which the centre of mass stands over the
            line between two neighbouring pads, atan(d / h), d the shortest distance from the
            thrust axis to a side of the pads' polygon and h the centre of mass's height over the
            pads' lowest points, struts extended [rad] (0: not known).
    """

    name: str
    mass0_kg: float
    inertia0_body_kgm2: tuple[float, float, float]
    main_thrust_N: float
    main_exhaust_velocity_mps: float
    jet_thrust0_N: float
    jet_blowdown_time_s: float
    jet_exhaust_velocity_mps: float
    jets: tuple[JetInfo, ...]
    gimbal_limit_rad: float
    pads_body_m: tuple[tuple[float, float, float], ...]
    planet: PlanetInfo
    engines: tuple[JetInfo, ...] = ()
    despin_torque_Nm: float = 0.0
    target: TargetInfo | None = None
    instruments: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    hull_clearance_m: float = 0.0
    tip_over_rad: float = 0.0

    def jet_torque_axes(self) -> np.ndarray:
        """(n_jets, 3) torque per newton of each jet about the centre of mass, body frame [m]:
        row i is ``cross(jets[i].position_body_m, jets[i].direction_body)``; times the jet's
        thrust it is the torque that jet exerts [N m]."""
        return np.array([np.cross(j.position_body_m, j.direction_body) for j in self.jets])


@dataclass(frozen=True)
class ImuReading:
    """One inertial measurement unit sample (`mjlander.plant.instruments.Imu`), measured at ``t_s`` and
    delivered at the first control tick at or after ``t_s`` plus the unit's latency.

    Attributes:
        t_s: time the sample was taken [s] (the end of its interval).
        interval_s: length of the interval the specific force is the mean of [s] (since the
            previous sample, or the first tick).
        specific_force_body_mps2: (3,) mean specific force over the interval at the unit's mount
            point, body axes [m/s^2]: the non-gravitational acceleration (thrust, contact, drag);
            +g upward at rest on the pads, ~0 in free fall. NaN before the second sample.
        omega_body_radps: (3,) angular rate of the body with respect to pci at ``t_s``, body axes
            [rad/s].
        delta_angle_body_rad: (3,) the attitude change over the interval, the rotation vector of
            q(t_s - interval_s)^-1 q(t_s) in body axes [rad] (the accumulated increment a
            strapdown unit integrates); NaN before the second sample.
    """

    t_s: float
    interval_s: float
    specific_force_body_mps2: np.ndarray
    omega_body_radps: np.ndarray
    delta_angle_body_rad: np.ndarray | None = None


@dataclass(frozen=True)
class StarTrackerReading:
    """One star-tracker attitude fix (`mjlander.plant.instruments.StarTracker`); none is delivered for
    a sample taken while the body turns faster than the tracker's rate limit.

    Attributes:
        t_s: time the fix was taken [s].
        q_pci_wxyz: (4,) measured attitude, scalar-first unit quaternion rotating body components
            into pci (as `SensorPacket.q_pci_wxyz`).
    """

    t_s: float
    q_pci_wxyz: np.ndarray


@dataclass(frozen=True)
class AltimeterReading:
    """One laser-altimeter return (`mjlander.plant.instruments.Altimeter`).

    Attributes:
        t_s: time the pulse was fired [s].
        range_m: slant range from the mount point along the boresight to the first ground it meets
            [m]; NaN for no return (beyond the maximum range, or a dropout).
        position_body_m: (3,) mount point, body frame, from the centre of mass [m].
        boresight_body: (3,) unit vector of the beam, body frame.
    """

    t_s: float
    range_m: float
    position_body_m: np.ndarray
    boresight_body: np.ndarray


@dataclass(frozen=True)
class VelocimeterReading:
    """One Doppler-velocimeter sample (`mjlander.plant.instruments.Velocimeter`): per beam, the velocity
    of the mount point relative to the ground along the beam and the beam's range.

    Attributes:
        t_s: time the sample was taken [s].
        velocity_mps: (n_beams,) ``dot(v, b_i)``: v the mount point's velocity relative to the
            ground (planet-fixed), b_i beam i's unit vector [m/s]; positive closing on the ground
            along the beam. NaN for a beam without a return.
        range_m: (n_beams,) slant range along each beam [m]; NaN without a return.
        position_body_m: (3,) mount point, body frame, from the centre of mass [m].
        beams_body: (n_beams, 3) unit vectors of the beams, body frame.
    """

    t_s: float
    velocity_mps: np.ndarray
    range_m: np.ndarray
    position_body_m: np.ndarray
    beams_body: np.ndarray


@dataclass(frozen=True)
class LidarReading:
    """One flash-lidar range image (`mjlander.plant.instruments.Lidar`).

    Attributes:
        t_s: time the image was taken [s].
        range_m: (rows, cols) range along each pixel's ray [m]; NaN for no return.
        position_body_m: (3,) mount point, body frame, from the centre of mass [m].
        directions_body: (rows, cols, 3) unit vector of each pixel's ray, body frame.
    """

    t_s: float
    range_m: np.ndarray
    position_body_m: np.ndarray
    directions_body: np.ndarray


@dataclass(frozen=True)
class CameraReading:
    """One nadir-camera frame (`mjlander.plant.camera.Camera`): a pinhole camera, pixel (i, j)'s
    ray through ((j + 1/2 - cx) / f, (i + 1/2 - cy) / f, 1) in the camera frame.

    Attributes:
        t_s: time the frame was taken [s].
        rgb: (height, width, 3) uint8 image, row 0 along the camera frame's -y edge.
        range_m: (height, width) range from the projection centre to the ground along each
            pixel's ray [m]; NaN where the ray meets nothing within the far plane.
        position_body_m: (3,) the projection centre, body frame, from the centre of mass [m].
        axes_body: (3, 3) the camera frame's axes in body components, as columns (x along the
            columns, y along the rows, z the boresight).
        intrinsics_px: (3, 3) K = [[f, 0, cx], [0, f, cy], [0, 0, 1]] [px], with pixel (i, j)
            covering [j, j + 1] x [i, i + 1].
    """

    t_s: float
    rgb: np.ndarray
    range_m: np.ndarray
    position_body_m: np.ndarray
    axes_body: np.ndarray
    intrinsics_px: np.ndarray


@dataclass(frozen=True)
class NavigationFix:
    """The navigation state handed over at the start of a run by an outside source (ground
    tracking, the orbit determination before descent), with its stated uncertainty: what a
    navigation filter starts from when the packet's state fields are withheld (``[sensors] model =
    "suite"``).

    Attributes:
        t_s: time the fix holds at [s].
        r_pci_m: (3,) position of the centre of mass, pci [m].
        v_pci_mps: (3,) inertial velocity, pci [m/s].
        position_sigma_m: 1-sigma error per pci axis of ``r_pci_m`` [m].
        velocity_sigma_mps: 1-sigma error per pci axis of ``v_pci_mps`` [m/s].
    """

    t_s: float
    r_pci_m: np.ndarray
    v_pci_mps: np.ndarray
    position_sigma_m: float
    velocity_sigma_mps: float


@dataclass(frozen=True)
class SensorPacket:
    """What the sensors report at one control tick: the true state unless the scenario's
    ``[sensors]`` model adds errors (`mjlander.plant.sensors`), and the instruments' readings
    (`mjlander.plant.instruments`), each None when the instrument is not on board or has no new sample.
    Under ``[sensors] model = "suite"`` the state fields are withheld (NaN; mass and pad contacts
    stay) and flight software navigates from the readings
    (`mjlander_controllers.navigation.Navigated`).

    Attributes:
        t_s: simulated time of the tick [s] (the same as `Controller.step`'s ``t_s``).
        r_pci_m: (3,) position of the centre of mass, pci [m]; its norm less
            ``PlanetInfo.radius_m`` is the altitude.
        v_pci_mps: (3,) inertial velocity of the centre of mass, pci [m/s]; relative to the
            ground it is ``v_pci_mps - cross((0, 0, rotation_radps), r_pci_m)``.
        q_pci_wxyz: (4,) attitude, scalar-first unit quaternion rotating body components into pci
            (`mjlander_controllers.frames.rotation_matrix` gives R_pci<-body).
        omega_body_radps: (3,) angular velocity of the body with respect to pci, body axes
            [rad/s]; NaN where the scenario has no rate gyro (``[sensors] angular_rate = false``).
        mass_kg: the vehicle's mass now [kg].
        pad_contact: one flag per footpad, in ``VehicleInfo.pads_body_m`` order: its touch sensor
            reads a force.
        imu: the inertial unit's sample delivered at this tick (`ImuReading`), or None (no unit on
            board, or no new sample).
        star_tracker: the star tracker's fix delivered at this tick (`StarTrackerReading`), or
            None.
        altimeter: the laser altimeter's return delivered at this tick (`AltimeterReading`), or
            None.
        velocimeter: the Doppler velocimeter's sample delivered at this tick
            (`VelocimeterReading`), or None.
        lidar: the flash lidar's image delivered at this tick (`LidarReading`), or None.
        navigation_fix: the handed-over navigation state (`NavigationFix`), at the first tick of
            a run whose state fields are withheld; else None.
        camera: the nadir camera's frame delivered at this tick (`CameraReading`), or None.
    """

    t_s: float
    r_pci_m: np.ndarray
    v_pci_mps: np.ndarray
    q_pci_wxyz: np.ndarray
    omega_body_radps: np.ndarray
    mass_kg: float
    pad_contact: tuple[bool, ...]
    imu: ImuReading | None = None
    star_tracker: StarTrackerReading | None = None
    altimeter: AltimeterReading | None = None
    velocimeter: VelocimeterReading | None = None
    lidar: LidarReading | None = None
    navigation_fix: NavigationFix | None = None
    camera: CameraReading | None = None


@dataclass(frozen=True)
class ActuatorCommand:
    """What flight software asks of the actuators until its next tick. A value out of range ends
    the run in ``error`` with the field named (``main_throttle 2.0 outside [0, 1]``).

    Attributes:
        main_throttle: 0..1 of ``VehicleInfo.main_thrust_N`` for the main engine.
        engine_throttle: 0..1 per throttled engine, in ``VehicleInfo.engines`` order; empty:
            ``main_throttle`` drives ``main_engine`` and any other engine is off; given,
            ``main_throttle`` must be 0.
        despin: -1..1 of ``VehicleInfo.despin_torque_Nm``, a torque about body x.
        gimbal_rad: (2,) engine gimbal angles [rad]: a rotation about body y, then about body z;
            clipped to ``VehicleInfo.gimbal_limit_rad``; a fixed engine refuses any non-zero angle.
        jet_on_time_s: one time per side jet, in ``VehicleInfo.jets`` order [s]: jet i opens at this
            tick and closes after this long (0: stays shut; the tick's period or more: open until
            the next tick); empty: all shut. Under the default multi-rate stepping the plant cuts
            its steps at each closing time, so an on-time is realised exactly; under the fixed
            reference stepping (``[sim] stepping = "fixed"``) it is rounded to the physics step.
        tick_period_s: when to call ``step`` next, in seconds from this tick: a whole multiple of
            the scenario's control period (None: one control period). Flight software whose law
            runs slower than the control period in some phase (Pontani 2023's 0.2-s duty cycle in
            phase 1, against 0.05 s in phase 2) declares it here, and the plant holds the command
            (throttles, gimbal, despin, and each jet's on-time measured from this tick) until
            then. The fixed reference stepping calls ``step`` every control period regardless, so
            a controller that declares longer ticks must also give the same commands when called
            every control period (command the rest of each pulse).
        telemetry: free-form numbers (name -> value), kept in the report (the last tick's, under
            ``gnc.telemetry_final``) and the recording (units: the controller's
            ``telemetry_units``); the plant never reads them. A key that names a phase (``phase``)
            shows on the progress line and as a recording event.
    """

    main_throttle: float = 0.0
    engine_throttle: tuple[float, ...] = ()
    despin: float = 0.0
    gimbal_rad: tuple[float, float] = (0.0, 0.0)
    jet_on_time_s: tuple[float, ...] = ()
    tick_period_s: float | None = None
    telemetry: Mapping[str, float] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """A controller plugin. It is constructed with its scenario's ``[controller.params]`` as
    keyword arguments (TOML values: numbers, strings, lists, tables); a TypeError or ValueError
    from the constructor is reported as bad parameters, before the run.

    Optional: a ``telemetry_units`` attribute (class or instance), a mapping from
    ``ActuatorCommand.telemetry`` keys to unit strings (``{"lyapunov_V": "1", "solver_calls":
    "count"}``). A recording names each series with its unit and plots values of one kind and unit
    together; keys it leaves out take the unit their name ends in (``_s``, ``_m``, ``_mps``,
    ``_deg``, ``_rad``, ``_N``, ``_Nm``, ``_kg``, ... as in ``t_go_s``), or none.
    """

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        """Called once before the first tick: the vehicle, the control period [s] (an integer
        multiple of the physics step) and a seed for any randomness of its own (fixed by the
        run's seed)."""

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        """Called at t_s = 0 and then at whole multiples of the control period P until touchdown:
        every P by default, or when the last command's ``tick_period_s`` asks (multi-rate
        stepping); the command holds until the next call. An exception ends the run in ``error``,
        with its traceback (file, line) in the report."""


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

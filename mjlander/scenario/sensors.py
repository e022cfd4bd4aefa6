"""The ``[sensors]`` table: the sensor model flight software is told by (`Sensors`) and the
instruments on board, one sub-table each (``[sensors.imu]``, ... ``[sensors.lidar]``), read by
`mjlander.plant.sensors` and `mjlander.plant.instruments`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mjlander.scenario.binding import _f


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


@dataclass(frozen=True)
class Camera:
    """``[sensors.camera]``: the nadir camera (`mjlander.plant.camera.Camera`): an RGB frame and
    the range along each pixel's ray, rendered by MuJoCo's offscreen renderer (OpenGL: set
    ``MUJOCO_GL=egl`` or ``osmesa`` where there is no display) from the ground patch, its albedo
    the terrain's (``terrain.albedo``). A pinhole: pixel (i, j)'s ray is
    ((j + 1/2 - width/2) / f, (i + 1/2 - height/2) / f, 1) in the camera frame (x along the
    columns, y along the rows, z the boresight), f = (height / 2) / tan(fov_rad / 2). No noise.
    Needs a ground patch: a ``slope``, ``heightfield`` or ``planet`` terrain.

    Attributes:
        enabled: true: the camera is on board and reports in `SensorPacket.camera`.
        period_s: time between frames (0: every control tick); a whole multiple of
            ``sim.control_period_s``.
        latency_s: delay from a frame to its delivery; a whole multiple of
            ``sim.control_period_s``.
        position_body_m: mount point (the projection centre), body frame, from the centre of mass.
        boresight_body: the optical axis, body frame (normalised on use).
        width: pixel columns (1-1024).
        height: pixel rows (1-1024).
        fov_rad: full field of view across the rows (vertical); across the columns it follows
            from the pixels' aspect (square pixels).
        max_range_m: the far clipping plane: no range (NaN) and no ground beyond it.
        near_m: the near clipping plane.
    """

    enabled: bool = False
    period_s: float = _f(0.0, default=1.0)  # assumption: a frame a second (terrain matching)
    latency_s: float = _f(0.0, default=0.0)  # assumption
    position_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # assumption: at the CoM
    boresight_body: tuple[float, float, float] = (-1.0, 0.0, 0.0)  # nadir for a vehicle upright
    width: int = 320  # assumption: the 320 x 240 frame (77 ms in software rendering)
    height: int = 240
    fov_rad: float = _f(0.0, 3.0, lo_open=True, default=0.7)  # assumption: ~40 deg vertically
    max_range_m: float = _f(0.0, lo_open=True, default=2.0e3)  # assumption: beyond a patch's view
    near_m: float = _f(0.0, lo_open=True, default=0.05)  # assumption: closer than any pad


INSTRUMENTS = ("imu", "star_tracker", "altimeter", "velocimeter", "lidar", "camera")  # Sensors' tables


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
        camera: table ``[sensors.camera]``: the nadir camera.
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
    camera: Camera = Camera()

    def instruments(self) -> dict[str, Any]:
        """The instruments on board, by table name (``imu``, ...), in `INSTRUMENTS` order."""
        return {name: spec for name in INSTRUMENTS if (spec := getattr(self, name)).enabled}

"""Instruments: readings made from the plant's physics and geometry, each on its own schedule.

Each instrument (``[sensors.<name>]``, `mjlander.scenario.Imu` ... `mjlander.scenario.Lidar`)
samples at the first control tick at or after each multiple of its period (the plant's state is
read at ticks; a period of 0 samples every tick), holds the sample for its latency and hands it to
flight software in its `SensorPacket` field (``imu``, ``star_tracker``, ...) stamped with the time
it was taken; a tick without a new sample carries None. When several samples fall due at once
(ticks longer than the period) the newest is delivered.

What each measures, from the truth:

* IMU: the mean specific force over the interval since its last sample at its mount point,
  ``(v_I(t1) - v_I(t0)) / dt - (g(t0) + g(t1)) / 2`` in body axes (the attitude at mid-interval),
  v_I the mount point's inertial velocity and g the gravitational acceleration the plant injects
  (`mjlander.plant.callbacks`: the field at the lander, passive forces that no accelerometer senses); and
  the inertial body rate at the sample and the attitude increment over the interval (the
  rotation vector of q0^-1 q1, as a strapdown unit accumulates it). Like Basilisk's ``imuSensor``, which differences the
  accumulated non-conservative delta-v between calls, this is the exact mean of the specific force
  (thrust, contact, drag) over the interval, whatever the integrator's stages; the trapezoid on g is
  second order (~1e-9 m/s^2 over 0.05 s of descent). Gravity is taken at the root body's origin,
  where the plant takes it at the subtree's centre of mass: their difference times the field's
  gradient, ~1e-7 m/s^2 with the struts' travel, is below any unit's noise.
* star tracker: the attitude, its error a small rotation in the tracker's frame (z the boresight).
* laser altimeter: ``mujoco.mj_ray`` from the mount point along the boresight against the ground's
  geom group (`mjlander.plant.terrain.GROUND_GROUP`: the lander's own geoms are in other groups and its
  root body is excluded besides).
* Doppler velocimeter: each beam's ``dot(v_p, b)``, v_p the mount point's velocity relative to the
  planet-fixed ground, and the beam's range as the altimeter's.
* flash lidar: one ``mujoco.mj_multiRay`` call for the whole image.

Errors follow Basilisk's IMU and star-tracker parameterisation (AVSLab/basilisk,
src/simulation/sensors/imuSensor/imuSensor.h: scale factor, bias, bounded Gauss-Markov walk, white
noise, saturation; starTracker: a noise rotation in the case frame), simplified: a per-run scale
factor and bias drawn from their 1-sigma, an unbounded random walk (sigma sqrt(dt) per sample),
white noise each sample, saturation by clipping; no quantisation. Each instrument has its own
generator, spawned from the run's sensor generator in a fixed order, so switching one instrument
on or off leaves the others' readings alone, and a seed fixes them all.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mjlander_controllers.api import (AltimeterReading, ImuReading, LidarReading, StarTrackerReading,
                                      VelocimeterReading)
from mjlander_controllers.frames import cross, sensor_axes  # the convention flight software reads too

from mjlander.rotations import compose, normalized, quat_matrix, quat_rotvec, rotvec_quat
from mjlander.scenario import INSTRUMENTS, Sensors
from mjlander.plant.terrain import GROUND_GROUP

_EPS_S = 1e-9  # [s] tick-time comparisons


def velocimeter_beams(spec) -> np.ndarray:
    """(n, 3) unit beams in body axes: on the cone of half-angle cant_rad about the boresight,
    evenly in azimuth from the instrument frame's x axis."""
    axes = sensor_axes(spec.boresight_body)
    phi = 2.0 * np.pi * np.arange(spec.beam_count) / spec.beam_count
    local = np.column_stack([np.sin(spec.cant_rad) * np.cos(phi), np.sin(spec.cant_rad) * np.sin(phi),
                             np.full(spec.beam_count, np.cos(spec.cant_rad))])
    return local @ axes.T


def lidar_directions(spec) -> np.ndarray:
    """(rows, cols, 3) unit ray of each pixel centre in body axes: pixel (i, j) is the direction
    (tan a_j, tan b_i, 1) in the instrument frame, a_j = ((j + 1/2) / cols - 1/2) fov along x
    (columns), b_i likewise along y (rows)."""
    axes = sensor_axes(spec.boresight_body)
    ax = ((np.arange(spec.cols) + 0.5) / spec.cols - 0.5) * spec.fov_rad
    ay = ((np.arange(spec.rows) + 0.5) / spec.rows - 0.5) * spec.fov_rad
    tx, ty = np.meshgrid(np.tan(ax), np.tan(ay))  # (rows, cols)
    local = np.stack([tx, ty, np.ones_like(tx)], axis=-1)
    local /= np.linalg.norm(local, axis=-1, keepdims=True)
    return local @ axes.T


class _Errors:
    """Per-channel error model: (1 + scale) x + bias + walk + noise, clipped to the saturation;
    scale and bias drawn once, the walk advanced by sigma sqrt(dt) per sample. A few channels
    each (1 to 4): lists of floats in and out, the arithmetic in numpy's order without numpy's
    per-call cost."""

    def __init__(self, rng: np.random.Generator, n: int, noise, bias, walk, scale, saturation=0.0):
        self.rng, self.n = rng, n
        self.noise, self.walk_sigma, self.saturation = noise, walk, saturation
        self.gain = (1.0 + scale * rng.normal(size=n)).tolist()
        self.bias = (bias * rng.normal(size=n)).tolist()
        self.walk = [0.0] * n

    def apply(self, truth: list[float], dt_s: float, advance: bool = True,
              draws: list[float] | None = None) -> list[float]:
        """A reading of truth after dt_s (advance false: the same walk, fresh noise); ``draws``:
        this reading's 2n standard normals (the walk's steps, then the white noise), drawn by a
        caller that draws several readings' at once from the same generator, in their order."""
        # always drawn: the stream does not depend on use (standard_normal: normal's numbers
        # without its loc and scale arguments' handling)
        if draws is None:
            draws = self.rng.standard_normal(2 * self.n).tolist()
        step, white = draws[:self.n], draws[self.n:]
        if advance:
            s = self.walk_sigma * math.sqrt(max(dt_s, 0.0))
            self.walk = [w + s * d for w, d in zip(self.walk, step)]
        noise = self.noise
        out = [g * x + b + w + noise * d for g, x, b, w, d in
               zip(self.gain, truth, self.bias, self.walk, white)]
        if self.saturation > 0.0:  # numpy.clip's min(max(x, lo), hi): NaN stays NaN
            hi = self.saturation
            lo = -hi
            out = [min(max(x, lo), hi) for x in out]
        return out


class _Instrument:
    """Schedule and latency of one instrument; subclasses measure."""

    field = ""

    def __init__(self, spec, rng: np.random.Generator):
        self.spec, self.rng = spec, rng
        self.next_sample_s = -math.inf
        self.last_sample_s: float | None = None
        self.queue: list[tuple[float, object]] = []
        self.position_body = np.asarray(getattr(spec, "position_body_m", (0.0, 0.0, 0.0)), float)

    def tick(self, physics, t_s: float, now: Now | None = None):
        """The reading delivered at this tick (None: none due), sampling first if one is due
        (``now``: the tick's state and pose, shared with the other instruments)."""
        if t_s >= self.next_sample_s - _EPS_S:
            dt = 0.0 if self.last_sample_s is None else t_s - self.last_sample_s
            reading = self.sample(physics, t_s, dt, now or Now(physics))
            self.last_sample_s = t_s
            self.next_sample_s = t_s + self.spec.period_s
            if reading is not None:
                self.queue.append((t_s + self.spec.latency_s, reading))
        # the queue is in delivery order (samples in time order, one latency): the due lead it
        due = 0
        while due < len(self.queue) and self.queue[due][0] <= t_s + _EPS_S:
            due += 1
        if not due:
            return None
        reading = self.queue[due - 1][1]
        del self.queue[:due]
        return reading

    def sample(self, physics, t_s: float, dt_s: float, now: Now | None = None):
        raise NotImplementedError


class Now:
    """The plant at one control tick, its state (`Physics.state`) and pose (`_pose`) each taken
    once, at the first instrument that reads it: the instruments read the same data, unchanged
    within a tick, and none changes what it is handed."""

    __slots__ = ("physics", "_state", "_pose")

    def __init__(self, physics, state=None):
        self.physics, self._state, self._pose = physics, state, None

    def state(self):
        if self._state is None:
            self._state = self.physics.state()
        return self._state

    def pose(self):
        if self._pose is None:
            self._pose = _pose(self.physics)
        return self._pose


def _pose(physics):
    """(root position pcpf [m], R pcpf<-body, velocity rel. ground pcpf [m/s], rate rel. pcpf in
    body axes [rad/s]) from qpos and qvel."""
    d, qa, da = physics.data, physics.index.root_qpos, physics.index.root_dof
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, d.qpos[qa + 3:qa + 7])
    return (d.qpos[qa:qa + 3].copy(), rot.reshape(3, 3), d.qvel[da:da + 3].copy(),
            d.qvel[da + 3:da + 6].copy())


_GROUND_GROUPS = np.zeros(6, np.uint8)  # the rays' geom-group mask: the ground's group only
_GROUND_GROUPS[GROUND_GROUP] = 1


def ray_range_m(physics, origin_pcpf_m: np.ndarray, direction_pcpf: np.ndarray,
                max_range_m: float) -> float:
    """Range along one unit direction to the first ground geometry (NaN: none within the maximum
    range), mj_ray against the ground's geom group, the lander's root body excluded (the range
    mj_multiRay gives for the same ray)."""
    rho = mujoco.mj_ray(physics.model, physics.data, origin_pcpf_m, direction_pcpf, _GROUND_GROUPS,
                        1, physics.index.root, None)
    return rho if 0.0 <= rho <= max_range_m else math.nan


class _Rays:
    """A fan of n rays from one point against the ground's geom group, the lander's root body
    excluded: one mj_multiRay call, its geom-id buffer kept between calls."""

    def __init__(self, n: int):
        self.n, self.geomid = n, np.empty(n, np.int32)

    def distances_m(self, physics, origin_pcpf_m: np.ndarray, directions_pcpf: np.ndarray,
                    max_range_m: float) -> np.ndarray:
        """mj_multiRay's distance along each unit direction, C-contiguous (n, 3), to the first
        ground geometry, a new array: -1 for none, and possibly beyond max_range_m (the range is
        NaN in both cases, as in `ray_range_m`)."""
        dist = np.empty(self.n)
        mujoco.mj_multiRay(physics.model, physics.data, origin_pcpf_m, directions_pcpf.reshape(-1),
                           _GROUND_GROUPS, 1, physics.index.root, self.geomid, dist, None, self.n,
                           max_range_m)
        return dist


class Imu(_Instrument):
    field = "imu"

    def __init__(self, spec, rng):
        super().__init__(spec, rng)
        s = spec
        self.accel = _Errors(rng, 3, s.accel_noise_mps2, s.accel_bias_mps2,
                             s.accel_random_walk_mps2prts, s.accel_scale_factor, s.accel_max_mps2)
        self.gyro = _Errors(rng, 3, s.gyro_noise_radps, s.gyro_bias_radps,
                            s.gyro_random_walk_radpsprts, s.gyro_scale_factor, s.gyro_max_radps)
        self.previous = None  # (t, v_I of the mount point, g, attitude) at the last sample
        self._r_pcpf, self._g_pcpf = np.empty((1, 3)), np.empty((1, 3))  # the field's arguments

    def truth(self, physics, now: Now | None = None):
        """(t, inertial velocity of the mount point pci, injected gravity pci, attitude quaternion
        pci<-body (x y z w: `mjlander.rotations`), inertial rate body) now, as lists of floats."""
        st = (now or Now(physics)).state()
        w, x, y, z = st.q_pci_wxyz.tolist()
        att = normalized([x, y, z, w])  # Rotation.from_quat's
        # the matrix products stay numpy's: OpenBLAS rounds them with fused multiply-adds
        lever = cross(st.omega_body_radps, self.position_body) @ quat_matrix(att).T
        v_point = [a + b for a, b in zip(st.v_pci_mps.tolist(), lever.tolist())]
        to_pci = physics.pcpf_to_pci()
        self._r_pcpf[0] = to_pci.T @ st.r_pci_m
        g = to_pci @ physics.gravity.acceleration_into(self._r_pcpf, self._g_pcpf)[0]
        return st.t_s, v_point, g.tolist(), att, st.omega_body_radps.tolist()

    def sample(self, physics, t_s, dt_s, now=None):
        t, v, g, att, omega = self.truth(physics, now)
        prev, self.previous = self.previous, (t, v, g, att)
        if prev is None or t - prev[0] <= 0.0:
            draws = self.rng.standard_normal(12).tolist()  # the gyro's two readings'
            f_body, interval, dtheta = np.full(3, np.nan), 0.0, np.full(3, np.nan)
            # the same draws whether or not a previous sample exists
            self.gyro.apply(omega, 0.0, draws=draws[:6])
        else:
            # the accelerometer's, then the gyro's two readings': the numbers each would draw
            draws = self.rng.standard_normal(18).tolist()
            interval = t - prev[0]
            # (v - v0) / dt - (g + g0) / 2, elementwise in floats as numpy computes it
            f_pci = np.array([(a - a0) / interval - 0.5 * (b + b0)
                              for a, a0, b, b0 in zip(v, prev[1], g, prev[2])])
            x0, y0, z0, w0 = prev[3]
            # the attitude increment over the interval: q0^-1 q1, normalized (Rotation's *)
            turn = quat_rotvec(normalized(compose([-x0, -y0, -z0, w0], att)))
            # Slerp to mid-interval: q0 exp(turn / 2)
            xm, ym, zm, wm = normalized(compose(prev[3], rotvec_quat([0.5 * c for c in turn])))
            f_body = np.array(self.accel.apply(
                (f_pci @ quat_matrix([-xm, -ym, -zm, wm]).T).tolist(), interval, draws=draws[:6]))
            # the increment's errors are those of its mean rate, times the interval
            dtheta = np.array([e * interval for e in self.gyro.apply(
                [c / interval for c in turn], interval, draws=draws[6:12])])
        w = np.array(self.gyro.apply(omega, dt_s, advance=False, draws=draws[-6:]))
        return ImuReading(t_s, interval, f_body, w, dtheta)


class StarTracker(_Instrument):
    field = "star_tracker"

    def __init__(self, spec, rng):
        super().__init__(spec, rng)
        self.axes = sensor_axes(spec.boresight_body)
        self.bias = (spec.bias_rad * rng.normal(size=3)).tolist()
        self.walk = [0.0, 0.0, 0.0]
        self.sigma = [spec.cross_boresight_noise_rad, spec.cross_boresight_noise_rad,
                      spec.about_boresight_noise_rad]

    def sample(self, physics, t_s, dt_s, now=None):
        st = (now or Now(physics)).state()
        # normal's numbers, as _Errors draws them; the arithmetic elementwise in numpy's order
        step, white = self.rng.standard_normal((2, 3)).tolist()
        s = self.spec.random_walk_radprts * math.sqrt(dt_s)
        self.walk = [w + s * d for w, d in zip(self.walk, step)]
        w = st.omega_body_radps
        # |w| as numpy.linalg.norm computes it (the square root of the dot product)
        if self.spec.max_rate_radps > 0.0 and math.sqrt(w.dot(w)) > self.spec.max_rate_radps:
            return None  # the star images smear: no fix
        error = [b + w + sg * d for b, w, sg, d in zip(self.bias, self.walk, self.sigma, white)]
        error_body = (self.axes @ np.array(error)).tolist()
        qw, qx, qy, qz = st.q_pci_wxyz.tolist()
        # Rotation.from_quat(q) * Rotation.from_rotvec(error_body): each normalized as scipy does
        x, y, z, w = normalized(compose(normalized([qx, qy, qz, qw]), rotvec_quat(error_body)))
        return StarTrackerReading(t_s, np.array([w, x, y, z] if w >= 0.0 else [-w, -x, -y, -z]))


class Altimeter(_Instrument):
    field = "altimeter"

    def __init__(self, spec, rng):
        super().__init__(spec, rng)
        self.boresight = sensor_axes(spec.boresight_body)[:, 2]
        self.errors = _Errors(rng, 1, spec.noise_m, spec.bias_m, spec.random_walk_mprts,
                              spec.scale_factor)

    def sample(self, physics, t_s, dt_s, now=None):
        x, rot, _, _ = (now or Now(physics)).pose()
        rho = ray_range_m(physics, x + rot @ self.position_body, rot @ self.boresight,
                          self.spec.max_range_m)
        measured = self.errors.apply([rho], dt_s)[0]
        if self.rng.random() < self.spec.dropout_probability:
            measured = math.nan
        return AltimeterReading(t_s, measured, self.position_body.copy(), self.boresight.copy())


class Velocimeter(_Instrument):
    field = "velocimeter"

    def __init__(self, spec, rng):
        super().__init__(spec, rng)
        self.beams = velocimeter_beams(spec)
        n = len(self.beams)
        self.rays = _Rays(n)
        self.velocity = _Errors(rng, n, spec.velocity_noise_mps, spec.velocity_bias_mps,
                                spec.velocity_random_walk_mpsprts, spec.velocity_scale_factor,
                                spec.max_speed_mps)
        self.range = _Errors(rng, n, spec.range_noise_m, 0.0, 0.0, 0.0)

    def sample(self, physics, t_s, dt_s, now=None):
        x, rot, v, w_rel = (now or Now(physics)).pose()
        beams = self.beams @ rot.T
        far = self.spec.max_range_m
        rho = [r if 0.0 <= r <= far else math.nan for r in
               self.rays.distances_m(physics, x + rot @ self.position_body, beams, far).tolist()]
        v_point = v + rot @ cross(w_rel, self.position_body)
        n = self.rays.n
        draws = self.rng.standard_normal(4 * n).tolist()  # the velocities', then the ranges'
        los = self.velocity.apply((beams @ v_point).tolist(), dt_s, draws=draws[:2 * n])
        ranges = self.range.apply(rho, dt_s, draws=draws[2 * n:])
        p = self.spec.dropout_probability
        lost = [math.isnan(r) or u < p for r, u in zip(rho, self.rng.random(n).tolist())]
        return VelocimeterReading(t_s, np.array([math.nan if o else e for e, o in zip(los, lost)]),
                                  np.array([math.nan if o else e for e, o in zip(ranges, lost)]),
                                  self.position_body.copy(), self.beams.copy())


class Lidar(_Instrument):
    field = "lidar"

    def __init__(self, spec, rng):
        super().__init__(spec, rng)
        self.directions = lidar_directions(spec)
        self._flat = self.directions.reshape(-1, 3)
        self.rays = _Rays(len(self._flat))
        self._pcpf = np.empty_like(self._flat)  # the rays in pcpf, and the image's draws
        self._draws = np.empty(self.rays.n)

    def sample(self, physics, t_s, dt_s, now=None):
        x, rot, _, _ = (now or Now(physics)).pose()
        directions = np.matmul(self._flat, rot.T, out=self._pcpf)  # flat @ rot.T, no new array
        far = self.spec.max_range_m
        rho = self.rays.distances_m(physics, x + rot @ self.position_body, directions, far)
        rho[(rho < 0.0) | (rho > far)] = np.nan
        draws = self.rng.standard_normal(out=self._draws)
        draws *= self.spec.noise_m
        rho += draws  # rho + noise_m * N(0, 1), each product rounded before the sum
        rho[self.rng.random(out=self._draws) < self.spec.dropout_probability] = np.nan
        return LidarReading(t_s, rho.reshape(self.spec.rows, self.spec.cols),
                            self.position_body.copy(), self.directions.copy())  # flight software's own


KINDS = {"imu": Imu, "star_tracker": StarTracker, "altimeter": Altimeter,
         "velocimeter": Velocimeter, "lidar": Lidar}


class Suite:
    """The instruments a scenario puts on board, read together at each tick."""

    def __init__(self, spec: Sensors, rng: np.random.Generator, kinds=KINDS):
        """``kinds``: table name -> class; the camera's (`mjlander.plant.camera.Camera`) is added
        by the sensor model when one is on board, so that the renderer is imported only then."""
        rngs = dict(zip(INSTRUMENTS, rng.spawn(len(INSTRUMENTS))))
        self.instruments = [kinds[name](s, rngs[name]) for name, s in spec.instruments().items()]

    def __bool__(self) -> bool:
        return bool(self.instruments)

    def read(self, physics, state=None) -> dict:
        """Packet field -> the reading delivered at this tick, or None (``state``: the plant's
        `Physics.state` now, if the caller has it)."""
        t, now = float(physics.data.time), Now(physics, state)
        return {inst.field: inst.tick(physics, t, now) for inst in self.instruments}

"""A reference navigation filter and the controller that flies a stack on its estimate.

`ErrorStateEkf` is an error-state extended Kalman filter (the multiplicative form of Markley and
Crassidis, *Fundamentals of Spacecraft Attitude Determination and Control*, 2014, Sec. 6.2; the
error state of Sola, *Quaternion kinematics for the error-state Kalman filter*, 2017, Sec. 5):
nominal state r_pci, v_pci, q_pci<-body, gyro bias, accelerometer bias, then the instruments'
per-run errors (`error_parameters`: the accelerometer's scale factor per axis, the altimeter's
scale factor and bias, the velocimeter's scale factor and bias per beam, each one whose datasheet
level is not zero); error state (dr, dv, dtheta, db_g, db_a, dp), 15 numbers and one per error
parameter, dtheta a small rotation in body axes (q = q_hat x exp(dtheta)),
dr a change of radius plus an arc about the planet's centre (r = r_hat (+) dr, `position_plus`:
a horizontal error keeps the radius, where a Cartesian one would raise it by the chord's sag).
Horizontal position is by default a consider (Schmidt) state: no fix's gain moves it (these
instruments do not observe it above what the filter leaves unmodelled), and the Joseph form
keeps P right for that gain. A per-run constant taken as white measurement noise would be
averaged away by the fixes while it stays in every reading (P then too small: the filter
overconfident); as a state, its 1-sigma is its prior and the fixes estimate it (the altimeter's
scale factor from the range's change over the descent that the IMU measures).
It propagates on each IMU sample (mean specific force and attitude increment over the
sample's interval) through the point mass and J_2 about the pole (``PlanetInfo.mu_m3ps2``,
``j2``, ``j2_radius_m``, ``pole_pci``), and updates on the star tracker (attitude), the laser
altimeter (slant range to the reference sphere ``PlanetInfo.radius_m``) and the Doppler
velocimeter (each beam's ground-relative velocity). Its noise levels and the error parameters'
priors and random walks are read from ``VehicleInfo.instruments`` (the instruments' datasheet);
what it does not model it absorbs in process noise (``gravity_sigma_mps2``: the field's terms
above J_2). Measurement Jacobians of the range and the beams are central differences of the
measurement functions (two evaluations per error-state component they depend on); their error
parameters' columns are exact (the readings are linear in them).

Limits, said plainly: a reading is processed at the tick it arrives (latency is not compensated:
the shipped suites have none); the altimeter and the beams see the reference sphere, not terrain
(the shipped suites fly over that sphere: no terrain patch); the gyro's scale factor and the star
tracker's misalignment are not states (their 1-sigma levels are white noise: the star tracker
keeps attitude consistent in the shipped suites); the field's zonal terms above J_2 and its
sectorial and tesseral terms are white process noise; the IMU's lever arm is corrected with the
estimated rate only (no angular acceleration).

`Navigated` is the composition: a controller (built-in ``navigated``) that runs the filter on the
raw packet (``[sensors] model = "suite"``) and hands the stack it wraps (``stack``: a built-in
name or ``module:Class``; ``stack_params``: its parameters) a packet whose state fields are the
filter's estimate. Only flight software: it reads the door (`mjlander_controllers.api`) only.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from typing import Any, Mapping

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo
from mjlander_controllers.frames import quat_mul, quat_rotate, rotation_matrix, sensor_axes

STACKS = {  # built-in stacks by name (flight software's own table: no plant registry here)
    "pontani2023": "mjlander_controllers.pontani2023:Pontani2023",
    "canuto2013": "mjlander_controllers.canuto2013:Canuto2013",
    "cortes2021": "mjlander_controllers.cortes2021:Cortes2021",
    "hover_descent": "mjlander_controllers.hover_descent:HoverDescent",
}

R_, V_, TH, BG, BA = (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15))
N = 15  # the navigation error state; the instruments' per-run errors follow it (`error_parameters`)


def error_parameters(inst: Mapping[str, Mapping[str, Any]]) -> dict[str, tuple[int, float, float]]:
    """The instruments' per-run errors carried as states after the first N, by name: (count,
    1-sigma drawn per run, random walk per square root of time), from the datasheet
    (``VehicleInfo.instruments``), each one whose level or walk is not zero, in this order: the
    accelerometer's scale factor per axis, the altimeter's scale factor and bias, the
    velocimeter's scale factor and bias per beam."""
    imu, alt, vel = inst["imu"], inst.get("altimeter"), inst.get("velocimeter")
    out = {"accel_scale": (3, imu["accel_scale_factor"], 0.0)}
    if alt is not None:
        out["altimeter_scale"] = (1, alt["scale_factor"], 0.0)
        out["altimeter_bias"] = (1, alt["bias_m"], alt["random_walk_mprts"])
    if vel is not None:
        n = int(vel["beam_count"])
        out["velocimeter_scale"] = (n, vel["velocity_scale_factor"], 0.0)
        out["velocimeter_bias"] = (n, vel["velocity_bias_mps"], vel["velocity_random_walk_mpsprts"])
    return {k: v for k, v in out.items() if v[1] > 0.0 or v[2] > 0.0}


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _exp_quat(theta: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of the rotation vector theta."""
    angle = float(np.linalg.norm(theta))
    if angle < 1e-12:
        return np.array([1.0, *(0.5 * theta)]) / math.sqrt(1.0 + 0.25 * angle * angle)
    return np.array([math.cos(0.5 * angle), *(math.sin(0.5 * angle) / angle * theta)])


def _log_quat(q: np.ndarray) -> np.ndarray:
    """Rotation vector of a unit quaternion (the shorter way)."""
    q = q if q[0] >= 0.0 else -q
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-12:
        return 2.0 * q[1:]
    return 2.0 * math.atan2(s, q[0]) / s * q[1:]


def _quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def position_plus(r: np.ndarray, dr: np.ndarray) -> np.ndarray:
    """r (+) dr: the position error on the sphere through r. Its component along r's unit u
    changes the radius; the rest is an arc of that length about the centre, the rotation
    u x dr / |r|. To first order r + dr; unlike r + dr, a horizontal error of length e leaves
    the radius alone instead of raising it by e^2 / (2 |r|) (the chord's sag)."""
    rn = float(np.linalg.norm(r))
    u = r / rn
    phi = np.cross(u, dr) / rn
    return (rn + float(u @ dr)) * quat_rotate(_exp_quat(phi), u)


def position_minus(r_true: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The error dr with r (+) dr = r_true (the inverse of `position_plus`)."""
    rn = float(np.linalg.norm(r))
    u, u_true = r / rn, r_true / float(np.linalg.norm(r_true))
    axis = np.cross(u, u_true)
    s = float(np.linalg.norm(axis))
    phi = axis * (math.atan2(s, float(u @ u_true)) / s if s > 1e-15 else 1.0)
    return (float(np.linalg.norm(r_true)) - rn) * u + rn * np.cross(phi, u)


def sphere_range(p: np.ndarray, u: np.ndarray, radius_m: float) -> float:
    """Distance from p along the unit u to the sphere of radius_m about the origin (NaN: no hit)."""
    b = float(p @ u)
    c = float(p @ p) - radius_m * radius_m
    disc = b * b - c
    if disc < 0.0 or b > 0.0:
        return math.nan
    return -b - math.sqrt(disc)


class ErrorStateEkf:
    """The filter (see the module's docstring). The nominal state: r, v, q, b_g, b_a and ``p``
    (the instruments' error parameters, `error_parameters`, at ``slots``); ``P`` the error
    state's covariance (N + len(p) square)."""

    p = np.zeros(0)  # no error parameters (a filter made without __init__, as for a lone update)
    slots: dict[str, slice] = {}
    consider_parameters = False

    def __init__(self, vehicle: VehicleInfo, gravity_sigma_mps2: float = 2e-3,
                 attitude_sigma0_rad: float = 1e-3, consider_horizontal: bool = True,
                 consider_parameters: bool = False, altimeter_max_off_nadir_rad: float = math.pi):
        self.planet = vehicle.planet
        self.inst = {k: dict(v) for k, v in vehicle.instruments.items()}
        if "imu" not in self.inst:
            raise ValueError("navigation needs an IMU on board ([sensors.imu] enabled = true)")
        self.parameters = error_parameters(self.inst)
        self.slots, start = {}, N
        for name, (count, _, _) in self.parameters.items():
            self.slots[name], start = slice(start, start + count), start + count
        self.p = np.zeros(start - N)
        self.consider_parameters = bool(consider_parameters)
        self.pole = np.asarray(vehicle.planet.pole_pci, float)
        self.gravity_sigma = gravity_sigma_mps2
        self.consider_horizontal = bool(consider_horizontal)
        self.attitude_sigma0 = attitude_sigma0_rad
        self.spin = np.array([0.0, 0.0, vehicle.planet.rotation_radps])
        self.ready = False
        self.t_s = 0.0
        self.omega_hat = np.zeros(3)
        self.altimeter_max_off_nadir = float(altimeter_max_off_nadir_rad)
        self.last_nis: dict[str, float] = {}
        self.last_innovation: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # (y, S) per fix

    # ---- start --------------------------------------------------------------------------------
    def start(self, packet: SensorPacket) -> bool:
        """Initialise from the handed-over fix and a star-tracker fix (or a packet's own state,
        where the plant gives one). True once initialised."""
        fix, st = packet.navigation_fix, packet.star_tracker
        imu = self.inst["imu"]
        if fix is not None:
            r, v, sr, sv = fix.r_pci_m, fix.v_pci_mps, fix.position_sigma_m, fix.velocity_sigma_mps
        elif np.all(np.isfinite(packet.r_pci_m)):
            r, v, sr, sv = packet.r_pci_m, packet.v_pci_mps, 1.0, 0.01
        else:
            return False
        if st is not None:
            q, sq = st.q_pci_wxyz, self._star_sigma().max()
        elif np.all(np.isfinite(packet.q_pci_wxyz)):
            q, sq = packet.q_pci_wxyz, self.attitude_sigma0
        else:
            return False
        self.r, self.v, self.q = np.array(r, float), np.array(v, float), np.array(q, float)
        self.bg, self.ba = np.zeros(3), np.zeros(3)
        self.P = np.diag(np.concatenate([
            np.full(3, max(sr, 1e-3) ** 2), np.full(3, max(sv, 1e-4) ** 2),
            np.full(3, max(sq, 1e-6) ** 2), np.full(3, max(imu["gyro_bias_radps"], 1e-9) ** 2),
            np.full(3, max(imu["accel_bias_mps2"], 1e-9) ** 2),
            *(np.full(count, max(sigma, 1e-9) ** 2) for count, sigma, _ in self.parameters.values())]))
        self.t_s = packet.t_s
        if packet.imu is not None:
            self.omega_hat = packet.imu.omega_body_radps.copy()
        self.ready = True
        return True

    def _star_sigma(self) -> np.ndarray:
        s = self.inst.get("star_tracker", {})
        cross, about = s.get("cross_boresight_noise_rad", 0.0), s.get("about_boresight_noise_rad", 0.0)
        bias = s.get("bias_rad", 0.0)
        return np.sqrt(np.array([cross, cross, about]) ** 2 + bias**2 + 1e-14)

    # ---- propagation --------------------------------------------------------------------------
    def gravity(self, r: np.ndarray) -> np.ndarray:
        """Point mass plus J_2 about the pole: the gradient of U = mu/r [1 - J_2 (R/r)^2 P_2(s)],
        s = u . pole (`mjlander.plant.gravity`'s potential with Cbar_20 = -J_2 / sqrt(5) alone):
        -mu/r^2 ([1 + 3/2 J_2 (R/r)^2 (1 - 5 s^2)] u + 3 J_2 (R/r)^2 s pole)."""
        planet = self.planet
        r2 = float(r @ r)
        rn = math.sqrt(r2)
        u = r / rn
        if planet.j2 == 0.0:
            return -planet.mu_m3ps2 / r2 * u
        k = planet.j2 * planet.j2_radius_m**2 / r2
        s = float(u @ self.pole)
        return -planet.mu_m3ps2 / r2 * ((1.0 + 1.5 * k * (1.0 - 5.0 * s * s)) * u
                                         + 3.0 * k * s * self.pole)

    def _p(self, name: str) -> np.ndarray | float:
        """The estimate of an error parameter (0 where it is not a state)."""
        sl = self.slots.get(name)
        return 0.0 if sl is None else self.p[sl.start - N:sl.stop - N]

    def propagate(self, imu) -> None:
        """One IMU sample: its mean specific force over interval_s, its rate at t_s."""
        dt = imu.t_s - self.t_s
        spec = self.inst["imu"]
        omega_now = imu.omega_body_radps - self.bg
        if dt <= 0.0 or not np.all(np.isfinite(imu.specific_force_body_mps2)):
            self.omega_hat = omega_now
            return
        if imu.delta_angle_body_rad is not None and np.all(np.isfinite(imu.delta_angle_body_rad)):
            omega = imu.delta_angle_body_rad / dt - self.bg  # the mean rate: the increment's
        else:
            omega = 0.5 * (self.omega_hat + omega_now)  # the trapezoid of the two rates
        lever = np.asarray(spec["position_body_m"], float)
        f = ((imu.specific_force_body_mps2 - self.ba) / (1.0 + self._p("accel_scale"))
             - np.cross(omega, np.cross(omega, lever)))
        q_mid = quat_mul(self.q, _exp_quat(0.5 * dt * omega))
        rot_mid = rotation_matrix(q_mid)
        g0 = self.gravity(self.r)
        a = rot_mid @ f + g0
        r_new = self.r + self.v * dt + 0.5 * a * dt * dt
        a = rot_mid @ f + 0.5 * (g0 + self.gravity(r_new))
        self.r = self.r + self.v * dt + 0.5 * a * dt * dt
        self.v = self.v + a * dt
        self.q = quat_mul(self.q, _exp_quat(dt * omega))
        self.q /= np.linalg.norm(self.q)
        # error dynamics (Sola 2017 Eq. 269, inertial frame, gravity gradient added)
        rn = float(np.linalg.norm(self.r))
        u = self.r / rn
        n = len(self.P)
        F = np.zeros((n, n))
        F[R_, V_] = np.eye(3)
        # the point mass's gradient (J_2's, left out, is under 1e-2 of it: Mars)
        F[V_, R_] = self.planet.mu_m3ps2 / rn**3 * (3.0 * np.outer(u, u) - np.eye(3))
        F[V_, TH] = -rot_mid @ _skew(f)
        F[V_, BA] = -rot_mid
        F[TH, TH] = -_skew(omega)
        F[TH, BG] = -np.eye(3)
        if "accel_scale" in self.slots:  # f_measured = (1 + s) f + b_a: d f = -diag(f) ds
            F[V_, self.slots["accel_scale"]] = -rot_mid * f
        Phi = np.eye(n) + F * dt + 0.5 * (F @ F) * dt * dt
        Q = np.zeros((n, n))
        # white noise on each sample's mean: a velocity error sigma_a dt, an attitude error
        # sigma_g dt (the trapezoid halves it; taken whole, conservatively); a scale factor
        # that is not a state, as white noise of its 1-sigma times the sample
        accel_scale = 0.0 if "accel_scale" in self.slots else spec["accel_scale_factor"]
        Q[V_, V_] = np.eye(3) * ((spec["accel_noise_mps2"] * dt) ** 2
                                 + self.gravity_sigma**2 * dt * dt
                                 + (accel_scale * float(np.linalg.norm(f)) * dt) ** 2)
        Q[TH, TH] = np.eye(3) * ((spec["gyro_noise_radps"] * dt) ** 2
                                 + (spec["gyro_scale_factor"] * float(np.linalg.norm(omega)) * dt) ** 2)
        Q[BG, BG] = np.eye(3) * spec["gyro_random_walk_radpsprts"] ** 2 * dt
        Q[BA, BA] = np.eye(3) * spec["accel_random_walk_mps2prts"] ** 2 * dt
        for name, (count, _, walk) in self.parameters.items():  # the biases' random walks
            sl = self.slots[name]
            Q[sl, sl] = np.eye(count) * walk**2 * dt
        self.P = Phi @ self.P @ Phi.T + Q
        self.t_s = imu.t_s
        self.omega_hat = omega_now

    # ---- updates ------------------------------------------------------------------------------
    def _update(self, name: str, y: np.ndarray, H: np.ndarray, R: np.ndarray, gate: float = 25.0):
        S = H @ self.P @ H.T + R
        nis = float(y @ np.linalg.solve(S, y))
        self.last_nis[name] = nis
        self.last_innovation[name] = (y, S)
        if nis > gate * len(y) + 25.0:  # a wild return (a rock, a crater rim): left out
            return
        K = self.P @ H.T @ np.linalg.inv(S)
        if self.consider_horizontal:  # a Schmidt (consider) state: the gain leaves it alone
            u = self.r / float(np.linalg.norm(self.r))
            K[R_] = np.outer(u, u) @ K[R_]
        if self.consider_parameters:
            K[N:] = 0.0
        dx = K @ y
        I_KH = np.eye(len(self.P)) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T  # Joseph form: right for any gain
        self.r = position_plus(self.r, dx[R_])
        self.v = self.v + dx[V_]
        self.q = quat_mul(self.q, _exp_quat(dx[TH]))
        self.q /= np.linalg.norm(self.q)
        self.bg = self.bg + dx[BG]
        self.ba = self.ba + dx[BA]
        self.p = self.p + dx[N:]
        # the reset of the attitude error (Sola 2017 Eq. 287) is I to first order: left as is

    def update_star_tracker(self, reading) -> None:
        dq = quat_mul(_quat_conj(self.q), reading.q_pci_wxyz)
        y = _log_quat(dq)
        axes = sensor_axes(self.inst["star_tracker"]["boresight_body"])
        R = axes @ np.diag(self._star_sigma() ** 2) @ axes.T
        H = np.zeros((3, len(self.P)))
        H[:, TH] = np.eye(3)
        self._update("star_tracker", y, H, R)

    def _perturbed(self, dx: np.ndarray):
        return (position_plus(self.r, dx[0:3]), self.v + dx[3:6], quat_mul(self.q, _exp_quat(dx[6:9])))

    def _jacobian(self, h, n_out: int, steps) -> np.ndarray:
        """Central differences of h(r, v, q) over the first nine error-state components (the
        other columns zero)."""
        H = np.zeros((n_out, len(self.P)))
        for k, step in enumerate(steps):
            if step == 0.0:
                continue
            dx = np.zeros(9)
            dx[k] = step
            H[:, k] = (h(*self._perturbed(dx)) - h(*self._perturbed(-dx))) / (2.0 * step)
        return H

    def update_altimeter(self, reading) -> None:
        if not math.isfinite(reading.range_m):
            return
        spec = self.inst["altimeter"]
        mount, bore = np.asarray(reading.position_body_m), np.asarray(reading.boresight_body)
        radius = self.planet.radius_m

        gain, bias = 1.0 + self._p("altimeter_scale"), self._p("altimeter_bias")

        def rho(r, v, q):
            rot = rotation_matrix(q)
            return np.array([sphere_range(r + rot @ mount, rot @ bore, radius)])

        if self.altimeter_max_off_nadir < math.pi:  # at pi (the default) none is refused
            down = -float(rotation_matrix(self.q) @ bore @ self.r) / float(np.linalg.norm(self.r))
            if math.acos(max(-1.0, min(1.0, down))) > self.altimeter_max_off_nadir:
                return  # grazing: the range moves ~1 m per arcsecond there, beyond the linearisation
        rho_hat = rho(self.r, self.v, self.q)
        if not np.isfinite(rho_hat[0]):
            return
        # the reading (1 + s) rho + b + noise; a per-run error that is not a state, as white noise
        H = gain * self._jacobian(rho, 1, [0.1] * 3 + [0.0] * 3 + [1e-5] * 3)
        sigma2 = spec["noise_m"] ** 2
        for name, column, level in (("altimeter_scale", rho_hat, spec["scale_factor"] * reading.range_m),
                                    ("altimeter_bias", 1.0, spec["bias_m"])):
            if name in self.slots:
                H[:, self.slots[name]] = column
            else:
                sigma2 += level**2
        z_hat = gain * rho_hat + bias
        self._update("altimeter", np.array([reading.range_m]) - z_hat, H, np.array([[sigma2]]))

    def update_velocimeter(self, reading) -> None:
        ok = np.isfinite(reading.velocity_mps)
        if not ok.any():
            return
        spec = self.inst["velocimeter"]
        mount, beams = np.asarray(reading.position_body_m), np.asarray(reading.beams_body)[ok]
        spin, omega = self.spin, self.omega_hat

        def h(r, v, q):
            rot = rotation_matrix(q)
            point = r + rot @ mount
            v_ground = v + rot @ np.cross(omega, mount) - np.cross(spin, point)  # v_I - W x p
            return (beams @ rot.T) @ v_ground

        beam = np.flatnonzero(ok)
        gain = 1.0 + (self._p("velocimeter_scale") * np.ones(len(ok)))[beam]
        bias = (self._p("velocimeter_bias") * np.ones(len(ok)))[beam]
        # each beam's reading (1 + s_k) b_k . v_ground + b_k + noise
        H = gain[:, None] * self._jacobian(h, len(beam), [1.0] * 3 + [1e-2] * 3 + [1e-5] * 3)
        los = h(self.r, self.v, self.q)
        y = reading.velocity_mps[ok] - (gain * los + bias)
        sigma2 = np.full(len(beam), spec["velocity_noise_mps"] ** 2)
        rows, speed = np.arange(len(beam)), np.abs(reading.velocity_mps[ok])
        for name, column, level in (("velocimeter_scale", los, spec["velocity_scale_factor"] * speed),
                                    ("velocimeter_bias", 1.0, spec["velocity_bias_mps"])):
            if name in self.slots:
                H[rows, self.slots[name].start + beam] = column
            else:
                sigma2 = sigma2 + level**2
        self._update("velocimeter", y, H, np.diag(sigma2))

    # ---- a tick ---------------------------------------------------------------------------------
    def step(self, packet: SensorPacket) -> None:
        """Every reading of a packet: the IMU first (to its sample time), then the fixes."""
        if not self.ready:
            self.start(packet)
            return
        if packet.imu is not None:
            self.propagate(packet.imu)
        if packet.star_tracker is not None and "star_tracker" in self.inst:
            self.update_star_tracker(packet.star_tracker)
        if packet.altimeter is not None and "altimeter" in self.inst:
            self.update_altimeter(packet.altimeter)
        if packet.velocimeter is not None and "velocimeter" in self.inst:
            self.update_velocimeter(packet.velocimeter)

    def estimate(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(r, v, q, omega) at t_s, extrapolated from the filter's time at constant gravity and
        rate (the engines' share is not known between IMU samples)."""
        dt = t_s - self.t_s
        if dt <= 0.0:
            return self.r.copy(), self.v.copy(), self.q.copy(), self.omega_hat.copy()
        g = self.gravity(self.r)
        return (self.r + self.v * dt + 0.5 * g * dt * dt, self.v + g * dt,
                quat_mul(self.q, _exp_quat(dt * self.omega_hat)), self.omega_hat.copy())


def _load(stack: str):
    target = STACKS.get(stack, stack)
    module, _, attr = target.partition(":")
    if not attr:
        raise ValueError(f"navigated: stack '{stack}' is not one of {sorted(STACKS)} nor module:Class")
    return getattr(importlib.import_module(module), attr)


class Navigated:
    """Built-in ``navigated``: `ErrorStateEkf` around a stack. Parameters: ``stack`` (a name of
    `STACKS` or ``module:Class``), ``stack_params`` (its own parameters), ``gravity_sigma_mps2``
    (the filter's process noise for the unmodelled field), ``wait_for`` (fixes, e.g.
    ``["altimeter"]``, the filter fuses before the stack's first step: until then the command is
    a coast, engines and jets off) and ``wait_max_s`` (the stack starts after this long whatever
    came), ``consider_error_parameters`` (the instruments' per-run errors as consider states:
    kept in P, never corrected; default false: estimated), ``altimeter_max_off_nadir_deg`` (an
    altimeter return whose estimated boresight is further than this from the local vertical is
    left out; default 180: none is). The order: the filter first, then
    the stack on its estimate; a stack that plans from its first packet (a guidance polynomial
    from the initial state) so plans from the fused estimate, not from the handed-over fix and
    its errors. Telemetry: the stack's, plus
    ``nav_sigma_r_m`` and ``nav_sigma_v_mps`` (the filter's 1-sigma, root of the trace over 3)."""

    def __init__(self, stack: str = "hover_descent", stack_params: Mapping[str, Any] | None = None,
                 gravity_sigma_mps2: float = 2e-3, wait_for: tuple[str, ...] = (),
                 wait_max_s: float = 5.0, consider_horizontal_position: bool = True,
                 consider_error_parameters: bool = False, altimeter_max_off_nadir_deg: float = 180.0):
        self.stack = _load(stack)(**dict(stack_params or {}))
        self.gravity_sigma = float(gravity_sigma_mps2)
        self.wait_for, self.wait_max_s = tuple(wait_for), float(wait_max_s)
        self.consider_horizontal = bool(consider_horizontal_position)
        self.consider_parameters = bool(consider_error_parameters)
        self.altimeter_max_off_nadir = math.radians(float(altimeter_max_off_nadir_deg))
        self.telemetry_units = {**getattr(self.stack, "telemetry_units", {}),
                                "nav_sigma_r_m": "m", "nav_sigma_v_mps": "m/s"}

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        self.filter = ErrorStateEkf(vehicle, self.gravity_sigma,
                                    consider_horizontal=self.consider_horizontal,
                                    consider_parameters=self.consider_parameters,
                                    altimeter_max_off_nadir_rad=self.altimeter_max_off_nadir)
        self.stack.reset(vehicle, control_period_s, seed)
        self.fused: set[str] = set()
        self.t_first: float | None = None
        self.flying = not self.wait_for

    def navigated_packet(self, t_s: float, sensors: SensorPacket) -> SensorPacket:
        """The packet the stack sees: the filter's estimate in the state fields."""
        self.filter.step(sensors)
        if not self.filter.ready:
            raise RuntimeError("navigated: no navigation fix and attitude at the first tick")
        r, v, q, w = self.filter.estimate(t_s)
        return dataclasses.replace(sensors, r_pci_m=r, v_pci_mps=v, q_pci_wxyz=q, omega_body_radps=w)

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        packet = self.navigated_packet(t_s, sensors)
        self.t_first = t_s if self.t_first is None else self.t_first
        self.fused.update(self.filter.last_nis)
        self.flying = self.flying or (set(self.wait_for) <= self.fused
                                      or t_s - self.t_first >= self.wait_max_s - 1e-9)
        cmd = self.stack.step(t_s, packet) if self.flying else ActuatorCommand()
        P = self.filter.P
        return dataclasses.replace(cmd, telemetry={
            **cmd.telemetry, "nav_sigma_r_m": math.sqrt(np.trace(P[R_, R_]) / 3.0),
            "nav_sigma_v_mps": math.sqrt(np.trace(P[V_, V_]) / 3.0)})

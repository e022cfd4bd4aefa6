"""Initial states: the kinds of a scenario's ``[initial_state]`` table, each a frozen dataclass of its
own keys with the builder of its pci state at t = 0.

A kind is named in `mjlander.registry.INITIAL_STATES` (``kind = "surface_relative"`` in the table);
the scenario loader builds the table into that kind's class, so a key of another kind is an error
naming the kind. A class has ``kind`` (its name), ``problem()`` (a cross-key check: None, or
``"key: what is wrong"``) and ``build(planet, mu, rotation_radps) -> Initial``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mjlander_controllers import frames

from mjlander.plant.planets import Planet, surface_point
from mjlander.rotations import Rotation
from mjlander.scenario.binding import _f

Vector = tuple[float, float, float]
MAX_ALTITUDE_M = 1e8  # [m] past the Moon's Hill sphere (6e7 m): no descent starts farther out


@dataclass(frozen=True)
class Initial:
    r_pci_m: np.ndarray
    v_pci_mps: np.ndarray
    q_pci_wxyz: np.ndarray
    omega_body_radps: np.ndarray


@dataclass(frozen=True)
class OrbitPeriapsis:
    """At periapsis of an orbit of any orientation, with errors on that state (Pontani Sec. 6).

    The state is built in the orbit's perifocal frame P (x toward the periapsis, y along its
    velocity, z the orbit normal; Pontani Sec. 2.1 with P = pci): radius + radius_offset_m at
    declination_deg out of the orbit plane (from P x toward P z), velocity +
    velocity_offset_perifocal_mps, attitude from 3-2-1 angles P -> body (Eq. 59). It is then turned
    to pci by the classical angles, R = R3(raan) R1(inclination) R3(argument of periapsis), so the
    Sec. 6 errors keep their meaning relative to the orbit; all three 0 is the equatorial orbit with
    periapsis on pci x, moving toward +y. At t = 0 pci is the planet-fixed frame, so the periapsis
    lies over latitude asin(sin i sin w), longitude raan + atan2(cos i sin w, cos w).

    Attributes:
        periapsis_altitude_m: periapsis altitude above the reference sphere.
        apoapsis_altitude_m: apoapsis altitude; not below the periapsis.
        inclination_deg: orbit inclination (> 90: retrograde).
        raan_deg: right ascension of the ascending node, from pci x toward pci y.
        argument_of_periapsis_deg: from the ascending node.
        euler_psi_theta_phi_deg: 3-2-1 angles from the perifocal frame to the body (Pontani 2023 Eq.
            59).
        omega_body_degps: body rate with respect to pci, body axes.
        radius_offset_m: added to the periapsis radius.
        declination_deg: the position turned out of the orbit plane, from P x toward P z.
        velocity_offset_perifocal_mps: added to the periapsis velocity, perifocal axes.
    """

    kind: ClassVar[str] = "orbit_periapsis"
    periapsis_altitude_m: float = _f(0.0, MAX_ALTITUDE_M, default=0.0)
    apoapsis_altitude_m: float = _f(0.0, MAX_ALTITUDE_M, default=0.0)
    inclination_deg: float = _f(0.0, 180.0, default=0.0)  # > 90: retrograde
    raan_deg: float = _f(-360.0, 360.0, default=0.0)  # ascending node, from pci x toward pci y
    argument_of_periapsis_deg: float = _f(-360.0, 360.0, default=0.0)  # from the ascending node
    euler_psi_theta_phi_deg: Vector = (0.0, 0.0, 0.0)  # perifocal -> body
    omega_body_degps: Vector = (0.0, 0.0, 0.0)  # w.r.t. pci, body axes
    radius_offset_m: float = _f(-1e5, 1e5, default=0.0)  # added to the periapsis radius
    declination_deg: float = _f(-90.0, 90.0, default=0.0)  # position turned from P x toward P z
    velocity_offset_perifocal_mps: Vector = (0.0, 0.0, 0.0)  # added to v_periapsis

    def problem(self) -> str | None:
        if self.apoapsis_altitude_m < self.periapsis_altitude_m:
            return "apoapsis_altitude_m: below the periapsis"
        return None

    def pci_from_perifocal(self) -> Rotation:
        """R_pci<-P = R3(raan) R1(inclination) R3(argument of periapsis)."""
        return Rotation.from_euler("ZXZ", np.radians(
            [self.raan_deg, self.inclination_deg, self.argument_of_periapsis_deg]))

    def build(self, planet: Planet, mu: float, rotation_radps: float) -> Initial:
        r_p = planet.radius_m + self.periapsis_altitude_m
        r_a = planet.radius_m + self.apoapsis_altitude_m
        a = 0.5 * (r_p + r_a)
        v_p = np.sqrt(mu * (2.0 / r_p - 1.0 / a))  # vis-viva
        psi, theta, phi = np.radians(self.euler_psi_theta_phi_deg)
        decl = np.radians(self.declination_deg)
        r = (r_p + self.radius_offset_m) * np.array([np.cos(decl), 0.0, np.sin(decl)])
        v = np.array([0.0, v_p, 0.0]) + np.asarray(self.velocity_offset_perifocal_mps, float)
        q = attitude_from_euler_321(psi, theta, phi)
        if not (self.inclination_deg or self.raan_deg or self.argument_of_periapsis_deg):
            return Initial(r, v, q, np.radians(self.omega_body_degps))  # P = pci, bit for bit
        turn = self.pci_from_perifocal()
        q = (turn * Rotation.from_quat(q, scalar_first=True)).as_quat(scalar_first=True)
        return Initial(turn.apply(r), turn.apply(v), q, np.radians(self.omega_body_degps))


@dataclass(frozen=True)
class SurfaceRelative:
    """At a latitude, longitude and altitude with a velocity relative to the rotating ground, the
    thrust axis tilted from the local vertical; the body co-rotates with the ground plus
    ``omega_body_degps``. Its site is where a terrain patch is laid.

    Attributes:
        latitude_deg: planetocentric latitude of the start.
        longitude_deg: east longitude of the start.
        altitude_m: altitude of the body origin above the reference sphere.
        velocity_enu_mps: velocity relative to the rotating ground, east-north-up.
        tilt_deg: thrust axis from the local vertical.
        tilt_azimuth_deg: direction of the tilt, from north toward east.
        omega_body_degps: body rate relative to the ground, body axes.
    """

    kind: ClassVar[str] = "surface_relative"
    latitude_deg: float = _f(-90.0, 90.0, default=0.0)
    longitude_deg: float = _f(-180.0, 360.0, default=0.0)
    altitude_m: float = _f(-10.0, MAX_ALTITUDE_M, default=0.0)
    velocity_enu_mps: Vector = (0.0, 0.0, 0.0)
    tilt_deg: float = _f(0.0, 180.0, default=0.0)
    tilt_azimuth_deg: float = _f(-360.0, 360.0, default=0.0)  # direction of the tilt, from north
    omega_body_degps: Vector = (0.0, 0.0, 0.0)  # relative to the ground, body axes

    def problem(self) -> str | None:
        return None

    def build(self, planet: Planet, mu: float, rotation_radps: float) -> Initial:
        r = surface_point(planet, np.radians(self.latitude_deg), np.radians(self.longitude_deg),
                          self.altitude_m)
        spin = np.array([0.0, 0.0, rotation_radps])
        v = frames.enu_basis(r).T @ np.asarray(self.velocity_enu_mps) + np.cross(spin, r)
        q = attitude_local_vertical(r, np.radians(self.tilt_deg), np.radians(self.tilt_azimuth_deg))
        spin_body = Rotation.from_quat(q, scalar_first=True).inv().apply(spin)
        return Initial(r, v, q, np.radians(self.omega_body_degps) + spin_body)


@dataclass(frozen=True)
class Cylindrical:
    """Inertial cylindrical coordinates (x, r, theta) about the spin axis pci z, theta from pci x
    toward pci y, their rates, and the attitude as 1-2-3 angles from the local cylindrical frame
    (x_hat, r_hat, theta_hat) to the body (`mjlander_controllers.frames`; Cortes-Martinez 2021
    Sec. 2, Eq. 1, Table 3).

    Attributes:
        position_x_r_theta: inertial cylindrical position (x [m], r [m], theta [rad]) about pci z.
        velocity_x_r_theta: its rates (m/s, m/s, rad/s).
        euler_alpha_phi_gamma_rad: 1-2-3 angles from the local cylindrical frame to the body.
        omega_body_degps: body rate with respect to pci, body axes.
    """

    kind: ClassVar[str] = "cylindrical"
    position_x_r_theta: Vector = (0.0, 0.0, 0.0)  # [m, m, rad]
    velocity_x_r_theta: Vector = (0.0, 0.0, 0.0)  # [m/s, m/s, rad/s]
    euler_alpha_phi_gamma_rad: Vector = (0.0, 0.0, 0.0)
    omega_body_degps: Vector = (0.0, 0.0, 0.0)  # w.r.t. pci, body axes

    def problem(self) -> str | None:
        if self.position_x_r_theta[1] <= 0.0:
            return ("position_x_r_theta: r must be > 0 (r = 0 is the singularity of the "
                    "cylindrical coordinates)")
        return None

    def build(self, planet: Planet, mu: float, rotation_radps: float) -> Initial:
        r, v = frames.pci_from_cylindrical(self.position_x_r_theta, self.velocity_x_r_theta)
        rot = frames.body_to_pci_cylindrical(self.position_x_r_theta[2],
                                             self.euler_alpha_phi_gamma_rad)
        return Initial(r, v, Rotation.from_matrix(rot).as_quat(scalar_first=True),
                       np.radians(self.omega_body_degps))


def attitude_from_euler_321(psi: float, theta: float, phi: float) -> np.ndarray:
    """3-2-1 angles [rad] from pci to the body, B^T = R1(phi) R2(theta) R3(psi) N^T (Pontani
    Eq. 59) -> q_pci (wxyz), body -> pci."""
    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_quat(scalar_first=True)


def attitude_local_vertical(r_pci_m: np.ndarray, tilt_rad: float = 0.0,
                            azimuth_rad: float = 0.0) -> np.ndarray:
    """Body x along the local up tilted by tilt_rad toward the azimuth (from north, toward east);
    body y horizontal, normal to the tilt plane (east for azimuth 0, when body z points north)."""
    e, n, u = frames.enu_basis(np.asarray(r_pci_m, float))
    toward = np.cos(azimuth_rad) * n + np.sin(azimuth_rad) * e
    x = np.cos(tilt_rad) * u + np.sin(tilt_rad) * toward
    y = np.cos(azimuth_rad) * e - np.sin(azimuth_rad) * n  # horizontal, normal to the tilt plane
    z = np.cross(x, y)
    return Rotation.from_matrix(np.column_stack([x, y, z])).as_quat(scalar_first=True)

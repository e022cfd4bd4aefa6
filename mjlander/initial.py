"""Initial states from a scenario's ``[initial_state]`` table (pci frame, t = 0).

Each ``kind`` is a builder named in `mjlander.registry.INITIAL_STATES`, taking
``(spec, planet, mu, rotation_radps)`` and returning an `Initial`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from mjlander_controllers import frames

from .planets import Planet, surface_point
from .registry import INITIAL_STATES
from .scenario import InitialState


@dataclass(frozen=True)
class Initial:
    r_pci_m: np.ndarray
    v_pci_mps: np.ndarray
    q_pci_wxyz: np.ndarray
    omega_body_radps: np.ndarray


def build(spec: InitialState, planet: Planet, mu: float, rotation_radps: float) -> Initial:
    return INITIAL_STATES.load(spec.kind)(spec, planet, mu, rotation_radps)


def orbit_periapsis(spec: InitialState, planet: Planet, mu: float, rotation_radps: float) -> Initial:
    """Periapsis on pci x of an orbit in the equatorial plane, moving toward +y (Pontani Sec. 2.1),
    then the errors of Pontani Sec. 6: radius + radius_offset_m at declination declination_deg (right
    ascension 0), velocity + velocity_offset_pci_mps (the nominal periapsis velocity otherwise)."""
    r_p = planet.radius_m + spec.periapsis_altitude_m
    r_a = planet.radius_m + spec.apoapsis_altitude_m
    a = 0.5 * (r_p + r_a)
    v_p = np.sqrt(mu * (2.0 / r_p - 1.0 / a))  # vis-viva
    psi, theta, phi = np.radians(spec.euler_psi_theta_phi_deg)
    decl = np.radians(spec.declination_deg)
    r = (r_p + spec.radius_offset_m) * np.array([np.cos(decl), 0.0, np.sin(decl)])
    v = np.array([0.0, v_p, 0.0]) + np.asarray(spec.velocity_offset_pci_mps, float)
    return Initial(r, v, attitude_from_euler_321(psi, theta, phi), np.radians(spec.omega_body_degps))


def surface_relative(spec: InitialState, planet: Planet, mu: float, rotation_radps: float) -> Initial:
    """At lat/lon/alt (t = 0: pci = planet-fixed) with a velocity relative to the rotating ground;
    the body co-rotates with the ground plus ``omega_body_degps``."""
    r = surface_point(planet, np.radians(spec.latitude_deg), np.radians(spec.longitude_deg),
                      spec.altitude_m)
    spin = np.array([0.0, 0.0, rotation_radps])
    v = frames.enu_basis(r).T @ np.asarray(spec.velocity_enu_mps) + np.cross(spin, r)
    q = attitude_local_vertical(r, np.radians(spec.tilt_deg), np.radians(spec.tilt_azimuth_deg))
    spin_body = Rotation.from_quat(q, scalar_first=True).inv().apply(spin)
    return Initial(r, v, q, np.radians(spec.omega_body_degps) + spin_body)


def cylindrical(spec: InitialState, planet: Planet, mu: float, rotation_radps: float) -> Initial:
    """Inertial cylindrical state and 1-2-3 attitude from the cylindrical frame (Cortes-Martinez
    2021 Sec. 2, Eq. 1, Table 3); omega_body is the rate w.r.t. pci (the paper's frame is inertial)."""
    r, v = frames.pci_from_cylindrical(spec.position_x_r_theta, spec.velocity_x_r_theta)
    rot = frames.body_to_pci_cylindrical(spec.position_x_r_theta[2], spec.euler_alpha_phi_gamma_rad)
    return Initial(r, v, Rotation.from_matrix(rot).as_quat(scalar_first=True),
                   np.radians(spec.omega_body_degps))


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

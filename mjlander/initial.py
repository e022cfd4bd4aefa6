"""Initial states from a scenario's ``[initial_state]`` table (pci frame, t = 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from mjlander_controllers.cortes2021 import frames as cyl

from .physics import attitude_from_euler_eq59, attitude_local_vertical
from .planets import Planet, enu_basis, surface_point
from .scenario import InitialState


@dataclass(frozen=True)
class Initial:
    r_pci_m: np.ndarray
    v_pci_mps: np.ndarray
    q_pci_wxyz: np.ndarray
    omega_body_radps: np.ndarray


def build(spec: InitialState, planet: Planet, mu: float, rotation_radps: float) -> Initial:
    omega_body = np.radians(spec.omega_body_degps)
    if spec.kind == "orbit_periapsis":
        return _periapsis(spec, planet, mu, omega_body)
    if spec.kind == "cylindrical":
        return _cylindrical(spec, omega_body)
    return _surface_relative(spec, planet, rotation_radps, omega_body)


def _periapsis(spec: InitialState, planet: Planet, mu: float, omega_body: np.ndarray) -> Initial:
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
    return Initial(r, v, attitude_from_euler_eq59(psi, theta, phi), omega_body)


def _surface_relative(spec: InitialState, planet: Planet, rotation_radps: float,
                      omega_body: np.ndarray) -> Initial:
    """At lat/lon/alt (t = 0: pci = planet-fixed) with a velocity relative to the rotating ground;
    the body co-rotates with the ground plus ``omega_body_degps``."""
    r = surface_point(planet, np.radians(spec.latitude_deg), np.radians(spec.longitude_deg),
                      spec.altitude_m)
    spin = np.array([0.0, 0.0, rotation_radps])
    v = enu_basis(r).T @ np.asarray(spec.velocity_enu_mps) + np.cross(spin, r)
    q = attitude_local_vertical(r, np.radians(spec.tilt_deg), np.radians(spec.tilt_azimuth_deg))
    spin_body = Rotation.from_quat(q, scalar_first=True).inv().apply(spin)
    return Initial(r, v, q, omega_body + spin_body)


def _cylindrical(spec: InitialState, omega_body: np.ndarray) -> Initial:
    """Inertial cylindrical state and Eq. (1) attitude (Cortes-Martinez 2021 Sec. 2, Table 3);
    omega_body is the rate w.r.t. pci (the paper's frame is inertial)."""
    r, v = cyl.pci_from_cylindrical(spec.position_x_r_theta, spec.velocity_x_r_theta)
    rot = cyl.body_to_pci(spec.position_x_r_theta[2], spec.euler_alpha_phi_gamma_rad)
    return Initial(r, v, Rotation.from_matrix(rot).as_quat(scalar_first=True), omega_body)

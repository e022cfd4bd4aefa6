"""Frames and the {1,2,3} attitude of Canuto et al. (2013), Sec. 1.3.2-1.4.1 (Eqs. 14-24).

Paper frames: local R_l = (i_l, j_l, k_l) with k_l up; here i_l = east, j_l = north at the target
site O (Appendix, Eq. 72 with heading chi chosen so). Body R_b = (i_b, j_b, k_b), k_b the thrust
axis. mjlander's body frame has x along the thrust axis, so k_b = x, i_b = y, j_b = z
(`PAPER_AXES_IN_BODY`). Horizontal coordinates are rotated by P of Eq. (22): x = P [x_l, y_l].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjlander_controllers.frames import enu_basis, euler123_from_matrix, rotation_matrix

P = np.array([[0.0, -1.0], [1.0, 0.0]])  # Eq. (22)
# columns: the paper's i_b, j_b, k_b in mjlander body components
PAPER_AXES_IN_BODY = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def euler123(r_bl: np.ndarray) -> tuple[float, float, float]:
    """(phi, theta, psi) of R_b^l = X(phi) Y(theta) Z(psi), Eqs. (14)-(15): the 1-2-3 sequence,
    whose frame -> body matrix is R_b^l transposed."""
    return euler123_from_matrix(r_bl.T)


def tilt_vector(phi: float, theta: float) -> np.ndarray:
    """q = [c_theta s_phi, s_theta], Eq. (18): P times the horizontal part of k_b."""
    return np.array([math.cos(theta) * math.sin(phi), math.sin(theta)])


def z12(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])  # Eq. (15)


def s_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """S = Q12(phi, theta) Z12(psi), Eqs. (18)-(19): q' = S [w_bx, w_by]."""
    q12 = np.array([[math.cos(phi), -math.sin(theta) * math.sin(phi)], [0.0, math.cos(theta)]])
    return q12 @ z12(psi)


def b_z(phi: float, theta: float, psi: float) -> np.ndarray:
    """B_z = [s_phi, s_theta c_phi] Z12(psi), Eq. (24): vertical share of the lateral thrust."""
    return np.array([math.sin(phi), math.sin(theta) * math.cos(phi)]) @ z12(psi)


@dataclass(frozen=True)
class Navigation:
    """The vehicle in the paper's terms at one control tick (from the sensor packet)."""

    x: np.ndarray  # horizontal position, P-rotated (Eq. 21), from the target [m]
    v: np.ndarray  # horizontal velocity, P-rotated [m/s]
    z: float  # height of the CoM above the surface sphere [m]
    v_z: float  # vertical velocity [m/s]
    phi: float
    theta: float
    psi: float
    q: np.ndarray  # Eq. (18)
    w: np.ndarray  # q' = S w_b,xy [rad/s] (Eq. 17)
    w_bz: float  # spin rate about k_b w.r.t. the local frame [rad/s]
    mass_kg: float


class LocalFrame:
    """The local frame at the target O over a rotating planet (Appendix, Eqs. 70-74)."""

    def __init__(self, target_pcpf_m: np.ndarray, radius_m: float, rotation_radps: float):
        self.r_o = np.asarray(target_pcpf_m, float)
        self.basis_o = enu_basis(self.r_o)
        self.radius, self.spin = float(radius_m), float(rotation_radps)

    def _to_pcpf(self, t_s: float) -> np.ndarray:
        """pci -> planet-fixed at t_s (the planet's rotation, Eq. 72)."""
        a = self.spin * t_s
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])

    def to_site(self, t_s: float, points_pci: np.ndarray) -> np.ndarray:
        """(n, 3) east, north, up from O of pci points at t_s: the local frame before P (the
        hazard chain's site frame, `mjlander_controllers.hazard`)."""
        return (np.atleast_2d(points_pci) @ self._to_pcpf(t_s).T - self.r_o) @ self.basis_o.T

    def navigate(self, t_s: float, r_pci: np.ndarray, v_pci: np.ndarray, q_pci: np.ndarray,
                 omega_body: np.ndarray, mass_kg: float) -> Navigation:
        to_pcpf = self._to_pcpf(t_s)
        r_f = to_pcpf @ r_pci
        v_f = to_pcpf @ v_pci - np.cross([0.0, 0.0, self.spin], r_f)
        rel = self.basis_o @ (r_f - self.r_o)
        vel = self.basis_o @ v_f
        r_body = to_pcpf @ rotation_matrix(q_pci)  # body -> planet-fixed
        r_bl = enu_basis(r_f) @ r_body @ PAPER_AXES_IN_BODY  # paper body -> local, Eq. (14)
        phi, theta, psi = euler123(r_bl)
        w_rel = omega_body - r_body.T @ np.array([0.0, 0.0, self.spin])  # w.r.t. the local frame
        w_paper = PAPER_AXES_IN_BODY.T @ w_rel
        return Navigation(P @ rel[:2], P @ vel[:2], float(np.linalg.norm(r_f) - self.radius),
                          float(enu_basis(r_f)[2] @ v_f), phi, theta, psi, tilt_vector(phi, theta),
                          s_matrix(phi, theta, psi) @ w_paper[:2], float(w_paper[2]), float(mass_kg))

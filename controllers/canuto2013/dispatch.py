"""The four-thruster assembly and its dispatching law, Canuto et al. (2013) Sec. 1.5.1.

Eq. (35): [F_bx, F_by, F_bz, M_x, M_y] = B u_t, with s = sin(beta), c = cos(beta), sigma = r c - h s
(Eq. 36). Theorem 1.3, Eq. (38): u_t = 1/(4c) (F_bz [1 1 1 1] + gamma [M_y+, M_x-, M_y-, M_x+]).

As printed, gamma = 2c/sigma: then M_x = sigma (u_t4 - u_t2) = M_x/2 (half the commanded torque) and
c sum(u_t) = F_bz + (c/(2 sigma))(|M_x| + |M_y|). ``CONSISTENT`` takes gamma = 4c/sigma and lowers
the common part to F_bz - (c/sigma)(|M_x| + |M_y|), which reproduces F_bz, M_x and M_y exactly
whenever that part is >= 0 (else it is set to 0: the torques are kept, F_bz comes out larger).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import PAPER_AXES_IN_BODY

AS_PRINTED, CONSISTENT = "as_printed", "consistent"


@dataclass(frozen=True)
class Assembly:
    """Eq. (35)-(36) from the thrusters' positions and directions; ``order[k]`` is the vehicle
    engine index of the paper's thruster k + 1 (1: +M_y, 2: -M_x, 3: -M_y, 4: +M_x)."""

    matrix: np.ndarray  # (5, 4) Eq. (35) in the paper's order of thrusters
    s: float
    c: float
    sigma: float
    order: tuple[int, ...]

    @classmethod
    def from_engines(cls, positions_body: np.ndarray, directions_body: np.ndarray) -> "Assembly":
        """From the engines' body positions (from the CoM) and force directions (mjlander body)."""
        pos = np.asarray(positions_body, float) @ PAPER_AXES_IN_BODY  # -> paper body components
        dirs = np.asarray(directions_body, float) @ PAPER_AXES_IN_BODY
        if pos.shape != (4, 3):
            raise ValueError(f"the Canuto assembly has four thrusters, got {len(pos)}")
        torque = np.cross(pos, dirs)
        full = np.vstack([dirs.T, torque.T])  # F_x, F_y, F_z, M_x, M_y, M_z per thruster
        roles = [int(np.argmax(full[4])), int(np.argmin(full[3])), int(np.argmin(full[4])),
                 int(np.argmax(full[3]))]
        if len(set(roles)) != 4:
            raise ValueError("thrusters do not form the cross of Eq. (35)")
        b = full[[0, 1, 2, 3, 4]][:, roles]
        s, c, sigma = float(b[0, 0]), float(b[2, 0]), float(b[4, 0])
        expected = np.array([[s, 0, -s, 0], [0, s, 0, -s], [c, c, c, c], [0, -sigma, 0, sigma],
                             [sigma, 0, -sigma, 0]])
        if not np.allclose(b, expected, atol=1e-9 * max(1.0, sigma)) or min(s, c, sigma) <= 0.0:
            raise ValueError(f"thruster geometry is not the symmetric cone of Eq. (35):\n{b}")
        if np.max(np.abs(full[5])) > 1e-9:
            raise ValueError("the braking thrusters must give no torque about the thrust axis")
        return cls(b, s, c, sigma, tuple(roles))

    def gamma(self, law: str) -> float:
        return (2.0 if law == AS_PRINTED else 4.0) * self.c / self.sigma  # Eq. (38)

    def dispatch(self, f_bz: float, m_x: float, m_y: float, law: str = CONSISTENT) -> np.ndarray:
        """Thrusts u_t [N] of the paper's thrusters 1..4, Eq. (38) (>= 0 for F_bz >= 0)."""
        g = self.gamma(law)
        common = f_bz if law == AS_PRINTED else max(
            0.0, f_bz - self.c * (abs(m_x) + abs(m_y)) / self.sigma)
        mxp, mxm = max(m_x, 0.0), max(-m_x, 0.0)  # Eq. (37)
        myp, mym = max(m_y, 0.0), max(-m_y, 0.0)
        return (common + g * np.array([myp, mxm, mym, mxp])) / (4.0 * self.c)

    def to_engines(self, u_t: np.ndarray) -> np.ndarray:
        """Paper thruster order -> vehicle engine order."""
        out = np.empty(4)
        out[list(self.order)] = u_t
        return out

"""The desired trajectory of Cortes-Martinez 2021 Table 2: a straight-line descent in D seconds.

x_d = r_m + X (1 - sin(pi t / 2D)), r_d = R (1 - sin(pi t / 2D)), theta_d constant, alpha_d = phi_d = 0,
gamma_d the tilt that points the thrust along the required specific force, Omega_d = 0. Table 2 prints
the numerator and the denominator of gamma_d with r_d and x_d; their first terms can only be the
accelerations r_d'' and x_d'' (the dots were lost): the thrust must supply a_d - g. Past t = D the
reference holds its end point (Table 2 does not say; sin(pi t / 2D) would turn back up).

Table 2's x_d ends at r_m: the CoM at the surface radius, which a lander standing on legs cannot
reach; its pads touch when x_d is still the CoM's height above them, at Table 2's velocity there
(r_d' = -1.09 m/s for our 1.55 m). ``end_height_m`` (deviation C3) lifts the end point.

Table 2's (alpha_d, phi_d, gamma_d) = (0, 0, gamma_d) points the thrust axis along the required
specific force only at alpha = 0; alpha (the roll about the thrust axis) is not controlled (Sec.
3.3.1) and drifts by tens of degrees. ``at_roll`` (deviation C8) gives the (phi_d, gamma_d) that
point the thrust axis the same way at the lander's roll alpha.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


class Reference(NamedTuple):
    p: tuple[float, float, float]  # (x_d, r_d, theta_d) [m, m, rad]
    v: tuple[float, float, float]  # (x_d', r_d', theta_d') [m/s, m/s, rad/s]
    a: tuple[float, float, float]  # (x_d'', r_d'', theta_d'')
    euler: tuple[float, float, float]  # (alpha_d, phi_d, gamma_d) [rad]


def at_roll(gamma_d: float, alpha: float) -> tuple[float, float]:
    """(phi_d, gamma_d) of Eq. (1)'s angles that, at roll alpha, put the body x axis (the thrust
    axis) along Table 2's (cos gamma_d, sin gamma_d, 0) in the frame (x_hat, r_hat, theta_hat).

    Body x in the frame is the first row of Eq. (1)'s R: (c3 c2, c3 s2 s1 + s3 c1, -c3 s2 c1 +
    s3 s1) with (a1, a2, a3) = (alpha, phi, gamma); equal to (cos g, sin g, 0) it gives sin gamma =
    sin g cos alpha and cos gamma sin phi = sin g sin alpha (then its x component is cos g)."""
    sg = math.sin(gamma_d)
    gamma = math.asin(sg * math.cos(alpha))
    return math.asin(sg * math.sin(alpha) / math.cos(gamma)), gamma


@dataclass(frozen=True)
class Table2:
    mu_m3ps2: float
    moon_radius_m: float
    descent_time_s: float  # D
    x_drop_m: float  # 1000 m in Table 2
    r_drop_m: float  # 2500 m in Table 2
    theta_d_rad: float  # 0.6435 rad
    end_height_m: float = 0.0  # deviation C3: x_d ends this far above r_m (0 as printed)

    def at(self, t_s: float) -> Reference:
        w = math.pi / (2.0 * self.descent_time_s)
        phase = min(t_s, self.descent_time_s) * w
        s, c = math.sin(phase), math.cos(phase)
        held = t_s >= self.descent_time_s
        if held:
            s, c = 1.0, 0.0
        x = self.moon_radius_m + self.end_height_m + self.x_drop_m * (1.0 - s)
        r = self.r_drop_m * (1.0 - s)
        xdd = 0.0 if held else self.x_drop_m * w * w * s
        rdd = 0.0 if held else self.r_drop_m * w * w * s
        k = self.mu_m3ps2 / (x * x + r * r) ** 1.5
        gamma = math.atan((rdd + k * r) / (xdd + k * x))
        return Reference((x, r, self.theta_d_rad), (-self.x_drop_m * w * c, -self.r_drop_m * w * c, 0.0),
                         (xdd, rdd, 0.0), (0.0, 0.0, gamma))

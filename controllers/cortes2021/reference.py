"""The desired trajectory of Cortes-Martinez 2021 Table 2: a straight-line descent in D seconds.

x_d = r_m + X (1 - sin(pi t / 2D)), r_d = R (1 - sin(pi t / 2D)), theta_d constant, alpha_d = phi_d = 0,
gamma_d the tilt that points the thrust along the required specific force, Omega_d = 0. Table 2 prints
the numerator and the denominator of gamma_d with r_d and x_d; their first terms can only be the
accelerations r_d'' and x_d'' (the dots were lost): the thrust must supply a_d - g. Past t = D the
reference holds its end point (Table 2 does not say; sin(pi t / 2D) would turn back up).

Table 2's x_d ends at r_m: the CoM at the surface radius, which a lander standing on legs cannot
reach; its pads touch when x_d is still the CoM's height above them, at Table 2's velocity there
(r_d' = -1.09 m/s for our 1.55 m). ``end_height_m`` (deviation C3) lifts the end point.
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

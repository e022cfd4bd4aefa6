"""``[sensors] model = "cortes2021"``: the measurement errors of Cortes-Martinez 2021, Table 6.

Gaussian white noise each tick, a stationary error dX_s and a non-stationary scale error dX_ns:
X_m = X (1 + dX_ns) + dX_s, both zero-mean (Sec. 4), on the paper's states in its own coordinates
(the cylindrical frame and 1-2-3 angles of `mjlander_controllers.frames`): x - x_T, r - r_T, x', r'
(sigma_s of Table 6, sigma_ns 2 %) and each Euler angle of Eq. (1) (sigma_s 0.1 rad, 2 %). theta
and theta' take, under Table 6, "a standard deviation of 2.0 % of (r - r_T)/r and
(r - r_T)/(100 r)": read as additive errors of those standard deviations [rad, rad/s], beside
Table 6's stationary 1e-4 rad and 1e-6 rad/s. The Omega row of Table 6 is not used: no angular rate
reaches the controller (``angular_rate = false``). The noisy state is handed over in pci terms, the
attitude rebuilt from the noisy angles at the noisy theta, so that flight software reading it with
the same frames recovers the noisy values.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mjlander_controllers import frames

from ..sensors import IdealSensors

# Table 6: sigma_s; the keys of [sensors.params] that override them
DEFAULTS = {"x_target_m": 1738000.0, "r_target_m": 0.0, "sigma_x_m": 1.0, "sigma_x_dot_mps": 0.01,
            "sigma_r_m": 1.4142, "sigma_r_dot_mps": 0.014142, "sigma_theta_rad": 1e-4,
            "sigma_theta_dot_radps": 1e-6, "sigma_euler_rad": 0.1, "scale_sigma": 0.02}


class Cortes2021Sensors(IdealSensors):
    def __init__(self, spec, rng: np.random.Generator):
        super().__init__(spec, rng)
        unknown = set(spec.params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"sensors.params: unknown key(s) {sorted(unknown)} for model "
                             f"'cortes2021' (allowed: {', '.join(DEFAULTS)})")
        self.p = {**DEFAULTS, **{k: float(v) for k, v in spec.params.items()}}

    def read(self, physics):
        p, rng = self.p, self.rng
        st = physics.state()
        cyl, rates = frames.cylindrical_from_pci(st.r_pci_m, st.v_pci_mps)
        rot = Rotation.from_quat(st.q_pci_wxyz, scalar_first=True).as_matrix()
        euler = frames.euler123_cylindrical(cyl[2], rot)
        n = rng.normal(size=(2, 9))  # (stationary, scale) for x, r, x', r', theta, theta', Phi(3)
        sc = p["scale_sigma"]
        dx, dr = cyl[0] - p["x_target_m"], cyl[1] - p["r_target_m"]
        ratio = (cyl[1] - p["r_target_m"]) / cyl[1]
        x = p["x_target_m"] + dx * (1.0 + sc * n[1, 0]) + p["sigma_x_m"] * n[0, 0]
        r = p["r_target_m"] + dr * (1.0 + sc * n[1, 1]) + p["sigma_r_m"] * n[0, 1]
        xd = rates[0] * (1.0 + sc * n[1, 2]) + p["sigma_x_dot_mps"] * n[0, 2]
        rd = rates[1] * (1.0 + sc * n[1, 3]) + p["sigma_r_dot_mps"] * n[0, 3]
        th = cyl[2] + sc * ratio * n[1, 4] + p["sigma_theta_rad"] * n[0, 4]
        thd = rates[2] + sc * ratio / 100.0 * n[1, 5] + p["sigma_theta_dot_radps"] * n[0, 5]
        euler_m = euler * (1.0 + sc * n[1, 6:]) + p["sigma_euler_rad"] * n[0, 6:]
        r_pci, v_pci = frames.pci_from_cylindrical((x, abs(r), th), (xd, rd, thd))
        q = Rotation.from_matrix(frames.body_to_pci_cylindrical(th, euler_m)).as_quat(scalar_first=True)
        if q[0] < 0.0:
            q = -q
        return self.packet(physics, st.t_s, r_pci, v_pci, q, st.omega_body_radps, st.mass_kg)

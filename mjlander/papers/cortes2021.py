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

from mjlander_controllers import frames

from mjlander.plant.sensors import IdealSensors

# Table 6: sigma_s; the keys of [sensors.params] that override them
DEFAULTS = {"x_target_m": 1738000.0, "r_target_m": 0.0, "sigma_x_m": 1.0, "sigma_x_dot_mps": 0.01,
            "sigma_r_m": 1.4142, "sigma_r_dot_mps": 0.014142, "sigma_theta_rad": 1e-4,
            "sigma_theta_dot_radps": 1e-6, "sigma_euler_rad": 0.1, "scale_sigma": 0.02}


class Cortes2021Sensors(IdealSensors):
    BLOCK_TICKS = 1024  # ticks of noise drawn at once: the same stream as a (2, 9) draw per tick

    def __init__(self, spec, rng: np.random.Generator):
        super().__init__(spec, rng)
        unknown = set(spec.params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"sensors.params: unknown key(s) {sorted(unknown)} for model "
                             f"'cortes2021' (allowed: {', '.join(DEFAULTS)})")
        self.p = {**DEFAULTS, **{k: float(v) for k, v in spec.params.items()}}
        self._block: list = []

    def _noise(self) -> list:
        """This tick's (stationary, scale) draws for x, r, x', r', theta, theta', Phi(3): rows of a
        (2, 9) standard normal, taken from blocks of BLOCK_TICKS ticks (Generator.normal fills an
        array element by element from one stream, so the values are those of one draw per tick)."""
        if not self._block:
            self._block = self.rng.normal(size=(self.BLOCK_TICKS, 2, 9)).tolist()[::-1]
        return self._block.pop()

    def read(self, physics):
        p = self.p
        st = physics.state()
        (x0, r0, th0), (xd0, rd0, thd0) = frames.cylindrical_from_pci_floats(st.r_pci_m.tolist(),
                                                                             st.v_pci_mps.tolist())
        euler = frames.euler123_cylindrical_quat(th0, st.q_pci_wxyz)
        ns, nn = self._noise()  # stationary, scale
        sc = p["scale_sigma"]
        ratio = (r0 - p["r_target_m"]) / r0
        x = p["x_target_m"] + (x0 - p["x_target_m"]) * (1.0 + sc * nn[0]) + p["sigma_x_m"] * ns[0]
        r = p["r_target_m"] + (r0 - p["r_target_m"]) * (1.0 + sc * nn[1]) + p["sigma_r_m"] * ns[1]
        xd = xd0 * (1.0 + sc * nn[2]) + p["sigma_x_dot_mps"] * ns[2]
        rd = rd0 * (1.0 + sc * nn[3]) + p["sigma_r_dot_mps"] * ns[3]
        th = th0 + sc * ratio * nn[4] + p["sigma_theta_rad"] * ns[4]
        thd = thd0 + sc * ratio / 100.0 * nn[5] + p["sigma_theta_dot_radps"] * ns[5]
        euler_m = [a * (1.0 + sc * k) + p["sigma_euler_rad"] * j
                   for a, k, j in zip(euler, nn[6:], ns[6:])]
        r_pci, v_pci = frames.pci_from_cylindrical((x, abs(r), th), (xd, rd, thd))
        q = np.array(frames.quat_cylindrical_euler123(th, euler_m))
        return self.packet(physics, st.t_s, r_pci, v_pci, q, st.omega_body_radps, st.mass_kg)

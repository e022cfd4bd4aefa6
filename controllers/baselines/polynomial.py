"""Apollo-style polynomial guidance (Klumpp 1974) to the terminal aim point."""

from __future__ import annotations

import numpy as np

from .laws import polynomial_accel, polynomial_time_to_go
from .terminal import TerminalDescent


class Polynomial(TerminalDescent):
    """Quadratic acceleration profile to the aim state with zero target acceleration (the engines
    balance gravity at the gate) and t_go from the vertical target jerk ``target_jerk_mps3``."""

    def __init__(self, *, target_jerk_mps3: float = 0.0, **params):
        super().__init__(**params)
        self.j_t = float(target_jerk_mps3)

    def law(self, t_s, r, v, g, mass_kg):
        t_go = polynomial_time_to_go(r[2], v[2], self.aim_r[2], self.aim_v[2], 0.0, self.j_t)
        if t_go <= self.t_terminal:
            return None, t_go
        return polynomial_accel(r, v, self.aim_r, self.aim_v, np.zeros(3), g, t_go), t_go

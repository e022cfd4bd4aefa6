"""ZEM/ZEV feedback guidance (Guo, Hawkins & Wie 2013) to the terminal aim point."""

from __future__ import annotations

from .laws import zem_zev_accel, zem_zev_time_to_go
from .terminal import TerminalDescent


class ZemZev(TerminalDescent):
    """Energy-optimal ZEM/ZEV law, time to go re-solved at every tick (`laws.zem_zev_time_to_go`)."""

    def law(self, t_s, r, v, g, mass_kg):
        t_go = zem_zev_time_to_go(r, v, self.aim_r, g)
        if t_go <= self.t_terminal:
            return None, t_go
        return zem_zev_accel(r, v, self.aim_r, self.aim_v, g, t_go), t_go

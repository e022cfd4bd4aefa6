"""The live progress line of one run on a terminal: simulated time against the run's duration, the
altitude, the speed and the flight software's phase, redrawn in place on stderr by tqdm.

Quiet when stderr is not a terminal (a pipe, a file, a campaign worker) or with ``--quiet``; the
line is cleared when the run ends, so the summary on stdout reads as without it. It is a
`Listener` (a sink: the run ends in the same state with or without it) and redraws at most every
`REFRESH_S` of wall time; between redraws a control tick costs it one clock read
(``benchmarks/bench_progress.py``).
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm

from mjlander.sim.simulation import Listener

REFRESH_S = 0.2  # [s] wall time between redraws


def wanted(stream=None, quiet: bool = False) -> bool:
    """A progress line is drawn only on a terminal, and not with --quiet."""
    stream = sys.stderr if stream is None else stream
    return not quiet and hasattr(stream, "isatty") and stream.isatty()


class RunProgress(Listener):
    """tqdm line: ``pontani2023 |####   | 120/450 s sim [00:01<00:02], alt 9512 m, 1650.2 m/s, phase 1``."""

    def __init__(self, name: str, duration_s: float, stream=None):
        self.name, self.duration_s = name, duration_s
        self.stream = sys.stderr if stream is None else stream
        self.bar: tqdm | None = None
        self._next = 0.0

    def on_start(self, sim) -> None:
        self.physics = sim.physics
        self.bar = tqdm(total=self.duration_s, desc=self.name, unit="s sim", file=self.stream,
                        leave=False, dynamic_ncols=True, mininterval=REFRESH_S,
                        bar_format="{desc} |{bar}| {n:.0f}/{total:.0f} s sim [{elapsed}<{remaining}]"
                                   "{postfix}")

    def on_tick(self, t_s: float, sensors, command) -> None:
        now = time.perf_counter()
        if now < self._next or self.bar is None:
            return
        self._next = now + REFRESH_S
        ph = self.physics
        phases = [f"{k} {v:g}" for k, v in command.telemetry.items()
                  if "phase" in k.lower() and isinstance(v, (int, float))]
        self.bar.n = t_s
        status = [f"alt {ph.altitude_m():.0f} m", f"{ph.speed_mps():.1f} m/s"]
        self.bar.set_postfix_str(", ".join(status + phases), refresh=True)

    def on_event(self, t_s: float, name: str, text: str) -> None:
        if name == "touchdown" and self.bar is not None:
            self.bar.n = t_s
            self.bar.set_postfix_str("touchdown, settling", refresh=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

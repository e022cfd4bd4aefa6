"""A campaign's status line: runs done, outcomes so far, rate and ETA."""

from __future__ import annotations

import sys
import time

from mjlander.terminal import escape


class Progress:
    """One status line on stderr: runs done, outcomes so far, rate and ETA (redrawn in place on a
    terminal; elsewhere a line per tenth of the campaign)."""

    def __init__(self, name: str, total: int, outcomes: dict[str, int], stream=None,
                 enabled: bool = True):
        self.name, self.total, self.outcomes = name, total, dict(outcomes)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start_done = sum(self.outcomes.values())
        self.t0 = time.perf_counter()
        self._last_decile = -1

    def update(self, outcome: str | None = None) -> None:
        if outcome is not None:
            self.outcomes[outcome] = self.outcomes.get(outcome, 0) + 1
        if not self.enabled:
            return
        done = sum(self.outcomes.values())
        decile = done * 10 // max(self.total, 1)
        if not self.tty and decile == self._last_decile and done < self.total:
            return
        self._last_decile = decile
        new, dt = done - self.start_done, time.perf_counter() - self.t0
        rate = new / dt if dt > 0 and new else 0.0
        eta = _clock((self.total - done) / rate) if rate else "--:--"
        counts = ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        line = escape(f"mc {self.name}: {done}/{self.total} runs [{counts or 'none yet'}] "
                      f"{rate * 60:.1f} runs/min, ETA {eta}")
        self.stream.write(("\r" + line + "\x1b[K") if self.tty else line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"

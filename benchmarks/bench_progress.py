"""Overhead of the live progress line (`mjlander.viz.progress`) on a run: pontani2023, nominal, seed 0.

    python benchmarks/bench_progress.py [--reps 5] [--scenario pontani2023]

The same run is timed without and with a `RunProgress` drawing to a pseudo-terminal (a thread
drains the terminal's other end, as a terminal emulator would), alternately, after one warm-up of
each (numba's compilation, the gravity field's parsing and tqdm's import are not counted). Wall
time is what a user waits; CPU time (all threads of the process) is the work, and is steadier on
a shared machine. The overhead is the ratio of the medians, and of the best runs; and, steadier
still, the wall time spent inside the listener's own hooks in one more run (`Timed`), against the
plain runs' median.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import pty
import statistics
import struct
import termios
import threading
import time

from mjlander import scenario
from mjlander.viz.progress import RunProgress
from mjlander.sim.simulation import Simulation


class Terminal:
    """A 120-column pseudo-terminal: ``stream`` is its writing end (isatty() is true); a thread
    reads the other."""

    def __init__(self):
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
        self.stream = os.fdopen(slave, "w")
        self.bytes = 0
        threading.Thread(target=self._drain, args=(master,), daemon=True).start()

    def _drain(self, fd: int) -> None:
        while True:
            try:
                data = os.read(fd, 65536)
            except OSError:
                return
            if not data:
                return
            self.bytes += len(data)


class Timed(RunProgress):
    """RunProgress that adds up the wall time of its own hooks (start, ticks, steps, events)."""

    spent_s, calls = 0.0, 0

    def _timed(self, hook, *args):
        t0 = time.perf_counter()
        hook(self, *args)
        self.spent_s += time.perf_counter() - t0
        self.calls += 1

    def on_start(self, sim):
        self._timed(RunProgress.on_start, sim)

    def on_tick(self, t_s, sensors, command):
        self._timed(RunProgress.on_tick, t_s, sensors, command)

    def on_step(self, t_s):
        self._timed(RunProgress.on_step, t_s)

    def on_event(self, t_s, name, text):
        self._timed(RunProgress.on_event, t_s, name, text)


def timed(sc: scenario.Scenario, terminal: Terminal | None,
          cls: type = RunProgress) -> tuple[float, float, str]:
    listeners = [cls(sc.name, sc.sim.duration_s, stream=terminal.stream)] if terminal else []
    w0, c0 = time.perf_counter(), time.process_time()
    report = Simulation(sc, listeners=listeners).run().report
    for listener in listeners:
        listener.close()
    return time.perf_counter() - w0, time.process_time() - c0, report["outcome"]


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--reps", type=int, default=5, help="timed runs of each case (default 5)")
    ap.add_argument("--scenario", default="pontani2023", help="scenario name (default pontani2023)")
    args = ap.parse_args()
    sc = scenario.load(args.scenario)
    terminal = Terminal()
    timed(sc, None), timed(sc, terminal)  # warm-up
    plain, shown = [], []
    for _ in range(args.reps):
        plain.append(timed(sc, None))
        shown.append(timed(sc, terminal))
    outcomes = {o for *_, o in plain + shown}
    print(f"{sc.name}, seed 0, {args.reps} runs of each, alternately; outcomes {sorted(outcomes)}")
    print(f"{'case':<22} {'wall median':>12} {'wall best':>10} {'CPU median':>11} {'CPU best':>9}")
    for name, runs in (("plain", plain), ("progress line", shown)):
        w, c = [r[0] for r in runs], [r[1] for r in runs]
        print(f"{name:<22} {statistics.median(w):>11.3f}s {min(w):>9.3f}s "
              f"{statistics.median(c):>10.3f}s {min(c):>8.3f}s")
    for label, i in (("wall", 0), ("CPU", 1)):
        med = statistics.median(r[i] for r in shown) / statistics.median(r[i] for r in plain) - 1
        best = min(r[i] for r in shown) / min(r[i] for r in plain) - 1
        print(f"overhead, {label}: {100 * med:+.2f} % (medians), {100 * best:+.2f} % (best)")
    print(f"terminal output: {terminal.bytes / (args.reps + 1):.0f} bytes per run")
    probe = Timed(sc.name, sc.sim.duration_s, stream=terminal.stream)
    Simulation(sc, listeners=[probe]).run()
    probe.close()
    share = probe.spent_s / statistics.median(r[0] for r in plain)
    print(f"inside the progress hooks: {probe.spent_s * 1e3:.1f} ms in {probe.calls} calls "
          f"({1e6 * probe.spent_s / probe.calls:.2f} us each), {100 * share:.2f} % of a plain run")


if __name__ == "__main__":
    main()

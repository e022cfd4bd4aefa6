"""The live progress line of `mjlander run`: drawn on stderr when it is a terminal (tested on a
pseudo-terminal), absent with --quiet or when stderr is a pipe, and a sink: the run ends in the
same state with or without it."""

from __future__ import annotations

import pytest

import fcntl
import io
import os
import pty
import select
import struct
import subprocess
import sys
import termios

from mjlander import scenario
from mjlander.viz.progress import RunProgress, wanted
from mjlander.sim.run_report import deterministic
from mjlander.sim.simulation import Simulation

RUN = [sys.executable, "-m", "mjlander.cli", "run", "hover50"]


def _on_a_terminal(argv: list[str], timeout_s: float = 120.0) -> tuple[int, str, bytes]:
    """Run argv with stderr on a 100-column pseudo-terminal: (exit code, stdout, terminal bytes)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    seen = b""
    try:
        while select.select([master], [], [], timeout_s)[0]:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed the terminal (EIO)
                break
            if not chunk:
                break
            seen += chunk
    finally:
        os.close(master)
    out = proc.stdout.read().decode()
    return proc.wait(timeout=timeout_s), out, seen


@pytest.mark.timing
@pytest.mark.slow
def test_a_terminal_shows_the_progress_line_and_it_is_cleared():
    rc, out, seen = _on_a_terminal(RUN)
    assert rc == 0 and "outcome: landed" in out
    text = seen.decode()
    assert text.count("\r") >= 3, text  # redrawn in place
    assert "hover50 |" in text and "s sim" in text and "alt " in text and " m/s" in text
    assert text.rstrip(" ").endswith("\r")  # cleared at the end: the terminal is left clean
    assert "\n" not in text  # one line, never scrolled


@pytest.mark.timing
@pytest.mark.slow
def test_quiet_draws_nothing_on_a_terminal():
    rc, out, seen = _on_a_terminal(RUN + ["--quiet"])
    assert rc == 0 and "outcome: landed" in out
    assert seen == b""


@pytest.mark.timing
@pytest.mark.slow
def test_nothing_when_stderr_is_not_a_terminal():
    proc = subprocess.run(RUN, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "outcome: landed" in proc.stdout
    assert proc.stderr == ""


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.timing
def test_wanted_only_on_a_terminal_and_not_quiet():
    assert wanted(_Tty()) and not wanted(_Tty(), quiet=True) and not wanted(io.StringIO())


@pytest.mark.timing
@pytest.mark.slow
def test_the_progress_line_does_not_change_the_run():
    sc = scenario.load("hover50")
    stream = _Tty()
    bar = RunProgress(sc.name, sc.sim.duration_s, stream=stream)
    shown = Simulation(sc, listeners=[bar]).run().report
    bar.close()
    plain = Simulation(sc).run().report
    assert "s sim" in stream.getvalue()
    assert deterministic(shown) == deterministic(plain)

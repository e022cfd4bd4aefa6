"""docs/tutorial.md runs as written: its Python blocks, in order, make my_lander.py in an empty
folder; each console block's command is run there, and each line it shows (other than "...")
appears in the command's output, in order: the same words, each number within 5 % + 0.05 of the
one shown (so that the last digits may move with the plant's stepping; a sign, a verdict or a
factor cannot), and on an ``outcome:`` line the verdict alone (the tilt after settling depends on
the contact dynamics). The last step lands hover50."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from mjlander.paths import project_root

TUTORIAL = project_root() / "docs" / "tutorial.md"
MJLANDER = str(Path(sys.executable).parent / "mjlander")  # the console script, as a user types it
_BLOCK = re.compile(r"^```(\w+)\n(.*?)^```$", re.S | re.M)


def blocks(kind: str) -> list[str]:
    return [body for lang, body in _BLOCK.findall(TUTORIAL.read_text()) if lang == kind]


def sessions() -> list[tuple[list[str], list[str]]]:
    """(command argv, the output lines shown) of each console block."""
    out = []
    for body in blocks("console"):
        first, *shown = body.rstrip("\n").splitlines()
        assert first.startswith("$ mjlander "), first
        out.append((shlex.split(first[2:]), shown))
    return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tutorial")
    (folder / "my_lander.py").write_text("\n\n".join(b.strip("\n") for b in blocks("python")) + "\n")
    return folder


def test_the_tutorial_has_its_steps():
    assert len(blocks("python")) == 3
    assert [argv[-1] for argv, _ in sessions()] == [f"my_lander.py:{c}" for c in ("Idle", "Sink", "Lander")]


@pytest.mark.slow
@pytest.mark.parametrize("step", [0, 1, 2], ids=["idle", "sink", "lander"])
def test_each_step_prints_what_the_tutorial_shows(folder, step):
    argv, shown = sessions()[step]
    proc = subprocess.run([MJLANDER, *argv[1:]], cwd=folder,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    at = 0
    for expected in (s for s in shown if s != "..."):
        found = [i for i in range(at, len(lines)) if same(expected, lines[i])]
        assert found, f"{expected!r} not in the output after line {at}:\n{proc.stdout}"
        at = found[0] + 1


_NUMBER = re.compile(r"^[-+]?\d+(\.\d+)?$")


def same(expected: str, actual: str) -> bool:
    if expected.startswith("outcome:"):
        return actual.split(" (")[0] == expected.split(" (")[0]
    want, got = expected.replace(",", " ").split(), actual.replace(",", " ").split()
    return len(want) == len(got) and all(
        abs(float(w) - float(g)) <= 0.05 + 0.05 * abs(float(w)) if _NUMBER.match(w) and _NUMBER.match(g)
        else w == g for w, g in zip(want, got))


def test_the_line_comparison_can_fail():
    assert same("touchdown at t = 38.434 s: vertical -0.501 m/s", "touchdown at t = 38.5 s: vertical -0.52 m/s")
    assert not same("touchdown at t = 38.434 s: vertical -0.501 m/s", "touchdown at t = 38.434 s: vertical +0.501 m/s")
    assert not same("tilt 24.17 deg", "tilt 12.0 deg") and not same("tilt 24.17 deg", "tilt 24.17 rad")
    assert same("outcome: landed (vertical 0.50 m/s)", "outcome: landed (vertical 0.61 m/s)")
    assert not same("outcome: landed (vertical 0.50 m/s)", "outcome: hard_landing (vertical 1.5 m/s)")


def test_the_last_step_lands():
    _, shown = sessions()[-1]
    assert any(line.startswith("outcome: landed (") for line in shown)

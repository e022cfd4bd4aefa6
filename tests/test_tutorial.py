"""docs/tutorial.md runs as written: its Python blocks, in order, make my_lander.py in an empty
folder; each console block's command is run there, and each line it shows (other than "...")
appears in the command's output, in order. The last step lands hover50."""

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


@pytest.mark.parametrize("step", range(3), ids=["idle", "sink", "lander"])
def test_each_step_prints_what_the_tutorial_shows(folder, step):
    argv, shown = sessions()[step]
    proc = subprocess.run([MJLANDER, *argv[1:]], cwd=folder,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    at = 0
    for expected in (s for s in shown if s != "..."):
        assert expected in lines[at:], f"{expected!r} not in the output after line {at}:\n{proc.stdout}"
        at = lines.index(expected, at) + 1


def test_the_last_step_lands():
    _, shown = sessions()[-1]
    assert any(line.startswith("outcome: landed (") for line in shown)

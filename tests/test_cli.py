"""What the command line tells a user: help without markup and with the shipped scenarios, a
missing scenario answered with their names, and --rerun-connect with nothing listening stopped at
once (exit 2, one line)."""

from __future__ import annotations

import ast
import socket
import subprocess
import sys
import time

import pytest

from mjlander import cli, scenario
from mjlander.paths import project_root

SHIPPED = list(scenario.shipped())


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["mc", "--help"]])
def test_help_lists_the_shipped_scenarios_without_markup(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(argv)
    out = capsys.readouterr().out
    assert exit_.value.code == 0
    assert "``" not in out and ":func:" not in out  # no reStructuredText
    assert all(f"  {name} " in out for name in SHIPPED), out
    assert "hover50" in SHIPPED and len(SHIPPED) >= 13


def test_help_says_what_the_exit_codes_mean(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    out = capsys.readouterr().out
    assert "0 the run finished" in out and "1 it ended in error" in out and "2 bad" in out


def test_an_unknown_scenario_names_the_shipped_ones(capsys):
    assert cli.main(["run", "hover5O"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and ("scenario 'hover5O' not found: did you mean 'hover50'? the "
                                      "shipped scenarios are ") in err
    assert all(name in err for name in SHIPPED)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timing
@pytest.mark.slow
def test_rerun_connect_with_nothing_listening_stops_at_once():
    url = f"rerun+http://127.0.0.1:{_free_port()}/proxy"

    def timed(*args: str) -> tuple[subprocess.CompletedProcess, float]:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120)
        return proc, time.perf_counter() - t0

    # start-up and the imports the run needs
    _, floor = timed("-c", "import mjlander.cli, mjlander.sim.simulation, mjlander.viz.recording")
    proc, wall = timed("-m", "mjlander.cli", "run", "hover50", "--rerun-connect", url)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (f"mjlander: error: --rerun-connect: no Rerun viewer is listening at {url} "
                           "(start one with `rerun`, or record to a file with --rerun FILE.rrd)\n")
    # beyond start-up, a probe of the port; the SDK's own retry would add ~30 s of waiting (a
    # difference of two wall times measured in turn, so the machine's load cancels)
    assert wall - floor < 15.0, (wall, floor)


def test_viewer_probe_sees_a_listening_port():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        port = server.getsockname()[1]
        assert cli.viewer_listening(f"rerun+http://127.0.0.1:{port}/proxy")
    assert not cli.viewer_listening(f"rerun+http://127.0.0.1:{_free_port()}/proxy")
    assert not cli.viewer_listening("rerun+http://127.0.0.1:notaport/proxy")


def test_golden_update_outside_a_checkout_says_so(monkeypatch, capsys):
    """An installed package reads its goldens but does not rewrite them."""
    from mjlander.analysis import golden

    monkeypatch.setattr(golden, "in_checkout", lambda: False)
    assert cli.main(["golden", "--update", "droptest"]) == 2
    err = capsys.readouterr().err
    assert "the shipped goldens are written in a checkout" in err and err.count("\n") == 1



SCRIPTS = sorted(project_root().glob("benchmarks/*.py")) + sorted(project_root().glob("docs/*.py"))
DESCRIPTION = 'argparse.ArgumentParser(description=" ".join(__doc__.split("\\n\\n")[0].split()))'


def test_every_script_help_opens_with_its_first_paragraph():
    """Each benchmark's and docs script's --help opens with its docstring's first paragraph,
    whole, not its first line cut mid-sentence; that paragraph is a sentence."""
    assert len(SCRIPTS) >= 10
    for path in SCRIPTS:
        source = path.read_text()
        assert "ArgumentParser(" not in source or DESCRIPTION in source, path.name
        first = " ".join(ast.get_docstring(ast.parse(source)).split("\n\n")[0].split())
        assert first.endswith("."), (path.name, first)


@pytest.mark.slow
def test_bench_plant_help_is_not_cut():
    proc = subprocess.run([sys.executable, str(project_root() / "benchmarks" / "bench_plant.py"),
                           "--help"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "side by side in one process." in " ".join(proc.stdout.split())

"""Bad inputs and faults, each probed as a user meets it: the ``mjlander`` console script run in a
fresh process, in a folder of its own. `tests/campaign/test_robustness.py` asserts every case's contract;
`benchmarks/robustness_report.py` runs the same probes now and against an earlier commit and
writes the table in reports/robustness.md.

A probe builds its inputs under ``folder``, runs the tool (a `Tool`) and returns what it saw
(`Seen`): whether the contract holds, and one line saying what happened.
"""

from __future__ import annotations

import csv
import functools
import json
import os
import re
import resource
import shutil
import signal
import socket
import stat
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "assets" / "scenarios"
DROPTEST = (SCENARIOS / "droptest.toml").read_text()
PONTANI = (SCENARIOS / "pontani2023.toml").read_text()
ERROR_PREFIX = "mjlander: error: "
TRACEBACK = "Traceback (most recent call last)"
# options an earlier tree does not know, and how many values each takes: `Tool` drops them there
NEW_OPTIONS = {"--allow-plugin-code": 0, "--run-wall-limit": 1}


# ---- running the tool ------------------------------------------------------------------------------

@dataclass
class Proc:
    rc: int | None  # None: still running at the time limit (then killed)
    out: str
    err: str
    wall_s: float
    cpu_s: float = 0.0  # user + system time of the process and its children (load-independent)


@dataclass
class Tool:
    """The ``mjlander`` console script (the one beside this Python), from the installed tree or,
    with ``source``, from another checkout's ``mjlander/`` (put first on PYTHONPATH)."""

    source: Path | None = None
    script: Path = field(default_factory=lambda: Path(sys.executable).with_name("mjlander"))

    def argv(self, args: tuple[str, ...]) -> list[str]:
        args = list(args)
        if self.source is not None:  # drop what the earlier tree does not know
            cli = (self.source / "mjlander" / "cli.py").read_text()
            for opt, nvalues in NEW_OPTIONS.items():
                while opt in args and f'"{opt}"' not in cli:
                    i = args.index(opt)
                    del args[i:i + 1 + nvalues]
        return [str(self.script), *args]

    def env(self) -> dict:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        if self.source is not None:
            env["PYTHONPATH"] = str(self.source)
        return env

    def popen(self, *args: str, cwd: Path, **kw) -> subprocess.Popen:
        return subprocess.Popen(self.argv(args), cwd=cwd, env=self.env(), text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True, **kw)

    def __call__(self, *args: str, cwd: Path, timeout: float = 120.0) -> Proc:
        t0, cpu0 = time.perf_counter(), _children_cpu_s()
        proc = self.popen(*args, cwd=cwd)
        try:
            out, err = proc.communicate(timeout=timeout)
            rc = proc.returncode
        except subprocess.TimeoutExpired:
            kill_session(proc.pid)
            out, err = proc.communicate()
            rc = None
        return Proc(rc, out, err, time.perf_counter() - t0, _children_cpu_s() - cpu0)


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def session_pids(sid: int) -> list[int]:
    """Processes alive in session ``sid`` (the tool runs as a session leader: its workers too)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[3]) == sid:  # state, ppid, pgrp, session
            pids.append(int(entry.name))
    return pids


def kill_session(sid: int) -> None:
    for pid in session_pids(sid):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rpartition(")")[2].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def cmdline(pid: int) -> str:
    try:
        return (Path("/proc") / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


# ---- what a probe saw ---------------------------------------------------------------------------------

@dataclass
class Seen:
    ok: bool
    text: str


def shown(text: str, width: int = 110) -> str:
    """One line of the tool's output, control characters escaped, for the table."""
    text = text.encode("unicode_escape").decode("ascii").replace("|", "\\|")
    return text if len(text) <= width else text[:width - 3] + "..."


def describe(p: Proc) -> str:
    if p.rc is None:
        return f"hung: killed after {p.wall_s:.0f} s"
    if TRACEBACK in p.err:
        last = [x for x in p.err.splitlines() if x.strip()][-1]
        return f"traceback ({shown(last, 80)}), exit {p.rc}"
    lines = p.err.strip().splitlines()
    first = f": {shown(lines[0])}" + (f" (+{len(lines) - 1} lines)" if len(lines) > 1 else "") \
        if lines else ""
    return f"exit {p.rc}{first}"


def bad_input(p: Proc, *must: str, extra: str = "", holds: bool = True) -> Seen:
    """The bad-input contract: exit 2, one line on stderr naming the file and the key, nothing on
    stdout, no traceback (what was written is checked by the caller, into ``holds``)."""
    lines = p.err.splitlines()
    ok = (p.rc == 2 and len(lines) == 1 and lines[0].startswith(ERROR_PREFIX)
          and all(m in lines[0] for m in must) and p.out == "" and holds)
    text = describe(p) + (f"; {extra}" if extra else "")
    if ok:
        text += f" ({p.wall_s:.2f} s, {p.cpu_s:.2f} s CPU)"
    return Seen(ok, text)


def scenario(folder: Path, text: str = DROPTEST, name: str = "s.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def nothing_but(folder: Path, *names: str) -> bool:
    """The folder holds the named entries and nothing else (no report, no temporary file)."""
    return sorted(p.name for p in folder.iterdir()) == sorted(names)


def strict_json(path: Path):
    """Parsed JSON, refusing NaN and Infinity (what other JSON readers refuse)."""
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(path.read_text(), parse_constant=refuse)


# ---- plugins written by the probes ----------------------------------------------------------------

MISBEHAVING = '''
import sys
import time
from pathlib import Path
from mjlander_controllers.api import ActuatorCommand


class Base:
    def __init__(self, x=0.0):
        self.x = x

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        return ActuatorCommand()


class InitRaises(Base):
    def __init__(self, x=0.0):
        raise RuntimeError("cannot open the star tracker")


class BadTelemetry(Base):
    def step(self, t_s, sensors):
        return ActuatorCommand(telemetry=[1.0, 2.0])


class Exits(Base):
    def step(self, t_s, sensors):
        sys.exit(3)


class Interrupts(Base):
    def step(self, t_s, sensors):
        raise KeyboardInterrupt


class Slow(Base):
    """Adds a byte to FLYING beside itself at each step (its size: the steps taken), then takes
    50 ms a step."""

    def step(self, t_s, sensors):
        with open(Path(__file__).with_name("FLYING"), "ab") as fh:
            fh.write(b".")
        time.sleep(0.05)
        return ActuatorCommand()


class SleepsWhenHigh(Base):
    """Sleeps for good in its first step when x > 0.7 (x is dispersed by the campaign)."""

    def step(self, t_s, sensors):
        while self.x > 0.7:
            time.sleep(3600)
        return ActuatorCommand()


class QuitsByX(Base):
    """SystemExit when x > 0.6, KeyboardInterrupt when x < 0.3 (x is dispersed by the campaign)."""

    def step(self, t_s, sensors):
        if self.x > 0.6:
            sys.exit(4)
        if self.x < 0.3:
            raise KeyboardInterrupt
        return ActuatorCommand()
'''

# a plugin that leaves a mark beside itself when it is imported
MARKED = MISBEHAVING + '''
Path(__file__).with_name("IMPORTED_" + Path(__file__).stem).write_text("imported")


class Ctl(Base):
    pass
'''


def plugin(folder: Path, name: str = "ctl.py", source: str = MARKED) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(source)
    return path


def imported(folder: Path, stem: str = "ctl") -> bool:
    return (folder / f"IMPORTED_{stem}").exists()


def with_controller(text: str, spec: str, x: float | None = None) -> str:
    params = "" if x is None else f"\nparams = {{ x = {x} }}"
    return edit(text, 'name = "none"', f'name = "{spec}"{params}')


# ---- 1. a scenario runs no code unasked -------------------------------------------------------------

def _scenario_names_code(spec_of: Callable[[Path], str]):
    def probe(folder: Path, tool: Tool) -> Seen:
        sc_dir, elsewhere = folder / "sc", folder / "elsewhere"
        plugin(sc_dir)
        plugin(elsewhere)
        path = scenario(sc_dir, with_controller(DROPTEST, spec_of(folder)))
        p = tool("run", str(path), "--duration", "0.1", cwd=folder)
        ran = imported(sc_dir) or imported(elsewhere)
        return bad_input(p, "controller", "--allow-plugin-code",
                         extra="plugin imported" if ran else "nothing imported", holds=not ran)
    return probe


def probe_module_spec(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder, with_controller(DROPTEST, "this:X"))
    p = tool("run", str(path), "--duration", "0.1", cwd=folder)
    zen = "Beautiful is better than ugly" in p.out + p.err
    return bad_input(p, "'this'", "--allow-plugin-code",
                     extra="module imported (the Zen printed)" if zen else "nothing imported",
                     holds=not zen)


def probe_allowed(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder / "sc", with_controller(DROPTEST, "ctl.py:Ctl"))
    plugin(folder / "sc")
    p = tool("run", str(path), "--duration", "0.1", "--allow-plugin-code", cwd=folder)
    ok = p.rc == 0 and imported(folder / "sc") and TRACEBACK not in p.err
    return Seen(ok, describe(p) + ("; the scenario's plugin ran" if imported(folder / "sc") else ""))


def probe_same_spec_on_controller(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder, with_controller(DROPTEST, "ctl.py:Ctl"))
    plugin(folder)
    p = tool("run", str(path), "--duration", "0.1", "--controller", "ctl.py:Ctl", cwd=folder)
    return Seen(p.rc == 0 and imported(folder), describe(p))


def probe_scenario_folder_wins(folder: Path, tool: Tool) -> Seen:
    sc_dir, cwd = folder / "sc", folder / "cwd"
    plugin(sc_dir)
    plugin(cwd)
    path = scenario(sc_dir, with_controller(DROPTEST, "ctl.py:Ctl"))
    p = tool("run", str(path), "--duration", "0.1", "--allow-plugin-code", cwd=cwd)
    which = ", ".join(w for w, d in (("the scenario's folder", sc_dir), ("the cwd", cwd))
                      if imported(d)) or "none"
    return Seen(p.rc == 0 and imported(sc_dir) and not imported(cwd),
                f"{describe(p)}; plugin loaded from {which}")


def probe_package_from_cwd(folder: Path, tool: Tool) -> Seen:
    pkg = folder / "my_pkg"
    plugin(pkg, "my_module.py")
    (pkg / "__init__.py").write_text("")
    p = tool("run", "droptest", "--duration", "0.1", "--controller", "my_pkg.my_module:Ctl",
             cwd=folder)
    return Seen(p.rc == 0 and imported(pkg, "my_module"), describe(p))


def probe_assets_beside(folder: Path, tool: Tool) -> Seen:
    """A vehicle folder, a gravity file and a reference table of the scenario's own, by path."""
    shutil.copytree(ROOT / "assets" / "peregrine", folder / "sc" / "veh")
    shutil.copytree(ROOT / "assets" / "planets", folder / "sc" / "planets")
    (folder / "sc" / "fields").mkdir()
    shutil.copy(ROOT / "assets" / "gravity" / "LP165P.cof", folder / "sc" / "fields" / "my.cof")
    shutil.copy(ROOT / "assets" / "references" / "pontani2023.toml", folder / "sc" / "ref.toml")
    text = edit(edit(edit(DROPTEST, 'model = "peregrine"', 'model = "./veh"'),
                     'gravity_model = "LP165P"', 'gravity_model = "fields/my.cof"'),
                'name = "droptest"', 'name = "droptest"\nreference = "ref.toml"')
    path = scenario(folder / "sc", text)
    p = tool("run", str(path), cwd=folder)
    ok = p.rc == 0 and "beside ref's reference" in p.out and "my.cof" not in p.err
    return Seen(ok, describe(p) + ("; flew with them, the paper line printed" if ok else ""))


def _asset_outside(key: str, value_of: Callable[[Path], str], *must: str):
    def probe(folder: Path, tool: Tool) -> Seen:
        outside = folder / "outside"
        shutil.copytree(ROOT / "assets" / "peregrine", outside / "veh")
        shutil.copytree(ROOT / "assets" / "planets", outside / "planets")
        (outside / "ref.toml").write_text((ROOT / "assets" / "references" / "pontani2023.toml")
                                          .read_text())
        text = DROPTEST
        value = value_of(folder)
        if key == "scenario.reference":
            text = edit(text, 'name = "droptest"', f'name = "droptest"\nreference = "{value}"')
        elif key == "vehicle.model":
            text = edit(text, 'model = "peregrine"', f'model = "{value}"')
        else:
            text = edit(text, 'gravity_model = "LP165P"', f'gravity_model = "{value}"')
        path = scenario(folder / "sc", text)
        p = tool("run", str(path), "--duration", "0.1", cwd=folder)
        return bad_input(p, str(path), key, *must)
    return probe


# ---- 2. everything checked before the first physics step ---------------------------------------------

def _bad_scenario(make: Callable[[Path], Path], *must: str, key: str = ""):
    """A scenario file (made under the folder) that must fail with exit 2 naming it and ``key``."""
    def probe(folder: Path, tool: Tool) -> Seen:
        path = make(folder)
        out = folder / "out"
        out.mkdir()
        p = tool("run", str(path), "--json", str(out / "r.json"), cwd=folder)
        return bad_input(p, str(path), *([key] if key else []), *must,
                         holds=nothing_but(out), extra="" if nothing_but(out) else "report written")
    return probe


def _edited(old: str, new: str) -> Callable[[Path], Path]:
    return lambda folder: scenario(folder, edit(DROPTEST, old, new))


def _bytes(data: bytes) -> Callable[[Path], Path]:
    def make(folder: Path) -> Path:
        path = folder / "s.toml"
        path.write_bytes(data)
        return path
    return make


def _vehicle_copy(breakage: Callable[[Path], None]) -> Callable[[Path], Path]:
    """A copy of the Peregrine inside the scenario's folder, broken, named by absolute path."""
    def make(folder: Path) -> Path:
        veh = folder / "veh"
        shutil.copytree(ROOT / "assets" / "peregrine", veh)
        shutil.copytree(ROOT / "assets" / "planets", folder / "planets")  # the scenes include it
        breakage(veh)
        return scenario(folder, edit(DROPTEST, 'model = "peregrine"', f'model = "{veh}"'))
    return make


def _truncate_mjcf(veh: Path) -> None:
    text = (veh / "peregrine.xml").read_text()
    (veh / "peregrine.xml").write_text(text[: len(text) // 2])


def _drop_include(veh: Path) -> None:
    (veh / "peregrine.xml").unlink()


def _reference(ref_text: str) -> Callable[[Path], Path]:
    def make(folder: Path) -> Path:
        (folder / "ref.toml").write_text(ref_text)
        return scenario(folder, edit(DROPTEST, 'name = "droptest"',
                                     'name = "droptest"\nreference = "ref.toml"'))
    return make


def _controller_option(cls: str, expect_rc: int, *must: str):
    """``--controller ctl.py:CLS`` (the user's own code, allowed) that misbehaves."""
    def probe(folder: Path, tool: Tool) -> Seen:
        plugin(folder, source=MISBEHAVING)
        report = folder / "out" / "r.json"
        p = tool("run", "droptest", "--duration", "0.2", "--controller", f"ctl.py:{cls}",
                 "--json", str(report), cwd=folder)
        if expect_rc == 2:
            return bad_input(p, "--controller", *must, holds=not report.exists())
        try:
            rep = strict_json(report)
        except (OSError, ValueError):
            rep = {}
        ok = (p.rc == 1 and TRACEBACK not in p.err and rep.get("outcome") == "error"
              and all(m in rep.get("reason", "") for m in must) and "outcome: error" in p.out)
        extra = f"; report: {rep['outcome']} ({shown(rep['reason'], 60)})" if rep else "; no report"
        return Seen(ok, describe(p) + extra)
    return probe


def _json_at(make: Callable[[Path], Path], keeps: Callable[[Path], bool], what: str):
    """``--json`` at a place that is not a new or regular file: refused, the place unchanged."""
    def probe(folder: Path, tool: Tool) -> Seen:
        target = make(folder)
        p = tool("run", "droptest", "--duration", "0.1", "--json", str(target), cwd=folder)
        kept = keeps(target)
        return bad_input(p, "--json", holds=kept, extra=f"{what} {'kept' if kept else 'replaced'}")
    return probe


def _symlink(folder: Path) -> Path:
    (folder / "target.txt").write_text("precious\n")
    (folder / "link.json").symlink_to(folder / "target.txt")
    return folder / "link.json"


def _symlink_kept(path: Path) -> bool:
    return path.is_symlink() and path.with_name("target.txt").read_text() == "precious\n"


def _fifo(folder: Path) -> Path:
    os.mkfifo(folder / "fifo.json")
    return folder / "fifo.json"


def _char_device(folder: Path) -> Path:
    path = folder / "null.json"
    os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a private /dev/null: needs root
    return path


def _is(kind: Callable[[int], bool]) -> Callable[[Path], bool]:
    return lambda path: kind(os.lstat(path).st_mode)


def _json_refused(make: Callable[[Path], Path]):
    """``--json`` that cannot be written (a directory, under a file, an unwritable place)."""
    def probe(folder: Path, tool: Tool) -> Seen:
        target = make(folder)
        before = sorted(p.name for p in folder.iterdir())
        p = tool("run", "droptest", "--duration", "0.1", "--json", str(target), cwd=folder)
        unchanged = sorted(x.name for x in folder.iterdir()) == before and not (
            target.is_dir() and any(target.iterdir()))
        return bad_input(p, "--json", str(target), holds=unchanged)
    return probe


def _mkdir(folder: Path) -> Path:
    (folder / "adir").mkdir()
    return folder / "adir"


def _under_file(folder: Path) -> Path:
    (folder / "afile").write_text("x")
    return folder / "afile" / "r.json"


def probe_interrupt(folder: Path, tool: Tool) -> Seen:
    plugin(folder, source=MISBEHAVING)
    report = folder / "r.json"
    proc = tool.popen("run", "droptest", "--duration", "1000", "--controller", "ctl.py:Slow",
                      "--json", str(report), cwd=folder)
    flying = folder / "FLYING"
    _until(lambda: flying.exists() and flying.stat().st_size >= 3, proc)  # 3 ticks into the flight
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=30)
        p = Proc(proc.returncode, out, err, 0.0)
    except subprocess.TimeoutExpired:
        kill_session(proc.pid)
        out, err = proc.communicate()
        p = Proc(None, out, err, 30.0)
    lines = err.splitlines()
    ok = (p.rc == 130 and len(lines) == 1 and "interrupted" in lines[0] and not report.exists())
    return Seen(ok, describe(p))


def probe_name_escaped(folder: Path, tool: Tool) -> Seen:
    name = r"x\n\u001b[32moutcome: landed\u001b[0m"
    path = scenario(folder, edit(DROPTEST, 'name = "droptest"', f'name = "{name}"'))
    p = tool("run", str(path), "--duration", "0.1", cwd=folder)
    on_screen = re.sub(r"\x1b\[[0-9;]*m", "", p.out)  # what a terminal shows
    outcomes = [x for x in on_screen.splitlines() if x.startswith("outcome:")]
    raw = "\x1b" in p.out + p.err
    ok = p.rc == 0 and outcomes == ["outcome: timeout (no touchdown within 0.1 s)"] and not raw
    return Seen(ok, f"{describe(p)}; outcome lines on screen: {[x[:16] for x in outcomes]}"
                    f"{', raw ESC sent to the terminal' if raw else ''}")


def probe_key_escaped(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder, '"x\\n\\u001b[32mlanded" = 1\n' + DROPTEST)
    p = tool("run", str(path), cwd=folder)
    return bad_input(p, str(path), "unknown key", holds="\x1b" not in p.err,
                     extra="raw ESC on the terminal" if "\x1b" in p.err else "")


# ---- campaigns -----------------------------------------------------------------------------------------

def campaign_scenario(folder: Path, controller: str, extra: str = "") -> Path:
    plugin(folder, source=MISBEHAVING)
    text = with_controller(DROPTEST, f"ctl.py:{controller}", x=0.0)
    return scenario(folder, text + '\n[dispersions.controller.params.x]\nkind = "uniform"\n'
                                   'low = 0.0\nhigh = 1.0\n' + extra)


def rows(out: Path) -> list[dict]:
    with open(out / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def runs_done(out: Path) -> list[int]:
    try:
        return sorted(int(r["run"]) for r in rows(out))
    except (OSError, ValueError, TypeError):
        return []


def probe_summary_overflow(folder: Path, tool: Tool) -> Seen:
    extra = '[dispersions.initial_state.altitude_m]\nkind = "normal"\nsigma = 1e308\n'
    path = scenario(folder, DROPTEST + "\n" + extra)
    out = folder / "c"
    args = ("mc", str(path), "-n", "4", "--workers", "1", "--quiet", "--out", str(out))
    first = tool(*args, cwd=folder)
    again = tool(*args, "--resume", cwd=folder)
    try:
        q = strict_json(out / "summary.json")["quantities"]["initial_state.altitude_m"]
        summary = f"altitude_m summary {json.dumps(q)}"
    except (OSError, ValueError, KeyError) as exc:
        q, summary = None, f"no usable summary.json ({shown(str(exc), 60)})"
    ok = first.rc == 0 and again.rc == 0 and q is not None and TRACEBACK not in first.err + again.err
    return Seen(ok, f"mc {describe(first)}; resume {describe(again)}; {summary}")


def probe_concurrent_resume(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder, PONTANI)
    out = folder / "c"
    args = ("mc", str(path), "-n", "16", "--workers", "1", "--duration", "30", "--quiet",
            "--out", str(out))
    first = tool.popen(*args, cwd=folder)
    try:
        deadline = time.time() + 60
        while not (out / "campaign.json").exists() and time.time() < deadline:
            time.sleep(0.05)
        second = tool(*args, "--resume", cwd=folder, timeout=180)
        out1, err1 = first.communicate(timeout=180)
    finally:
        kill_session(first.pid)
    done = runs_done(out)
    line = second.err.strip().splitlines()[0] if second.err.strip() else ""
    ok = (second.rc == 2 and str(first.pid) in line and socket.gethostname() in line
          and first.returncode == 0 and done == list(range(16)))
    return Seen(ok, f"second: {describe(second)}; first: exit {first.returncode}; runs.csv "
                    f"{len(done)} rows for 16 runs")


def probe_hanging_run(folder: Path, tool: Tool, backend: str = "local") -> Seen:
    path = campaign_scenario(folder, "SleepsWhenHigh")
    out = folder / "c"
    p = tool("mc", str(path), "-n", "6", "--seed", "2", "--workers", "2", "--quiet",
             "--backend", backend, "--allow-plugin-code", "--run-wall-limit", "5", "--out",
             str(out), cwd=folder, timeout=120)
    got = rows(out) if (out / "runs.csv").exists() else []
    limited = [r for r in got if r["outcome"] == "error" and "wall-clock limit" in r["reason"]]
    ok = (p.rc == 0 and sorted(int(r["run"]) for r in got) == list(range(6)) and limited
          and all(r["outcome"] != "error" for r in got if r not in limited))
    return Seen(ok, f"{describe(p)}; {len(got)}/6 rows, {len(limited)} 'wall-clock limit'")


def _workers(proc: subprocess.Popen) -> list[int]:
    """The pids of the campaign workers the parent has spawned."""
    return [pid for pid in children(proc.pid)
            if "spawn_main" in cmdline(pid) and "resource_tracker" not in cmdline(pid)]


def _until(condition: Callable[[], Any], proc: subprocess.Popen, timeout: float = 60.0) -> Any:
    """Poll ``condition`` until it holds (returns its value) or ``proc`` ends (None)."""
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        got = condition()
        if got:
            return got
        time.sleep(0.01)
    return None


def _first_worker(proc: subprocess.Popen, timeout: float = 60.0) -> int | None:
    """The pid of the first campaign worker the parent spawns (None if none comes)."""
    found = _until(lambda: _workers(proc), proc, timeout)
    return found[0] if found else None


def _a_row_written(out: Path) -> bool:
    try:
        return len((out / "runs.csv").read_text().splitlines()) > 1
    except OSError:
        return False


# the moments at which the parent is killed, each a state its processes or files reach
KILL_MOMENTS = {
    "its first worker spawned": lambda proc, out: _workers(proc),
    "both workers spawned": lambda proc, out: len(_workers(proc)) >= 2,
    "the first run's row written": lambda proc, out: _a_row_written(out),
}


def probe_parent_killed_early(folder: Path, tool: Tool) -> Seen:
    path = campaign_scenario(folder, "Base")
    survivors, gone_after, reached = [], [], []
    for i, at in enumerate(KILL_MOMENTS.values()):
        out = folder / f"c{i}"
        proc = tool.popen("mc", str(path), "-n", "4", "--workers", "2", "--quiet",
                          "--allow-plugin-code", "--out", str(out), cwd=folder)
        reached.append(bool(_until(lambda: at(proc, out), proc)))
        proc.kill()
        proc.wait()  # not communicate(): orphans would hold its pipes open
        t0 = time.time()
        while session_pids(proc.pid) and time.time() < t0 + 15.0:
            time.sleep(0.02)
        survivors.append(len(session_pids(proc.pid)))
        gone_after.append(time.time() - t0)
        kill_session(proc.pid)
        proc.communicate()
    moments = ", ".join(f"{m} ({'reached' if r else 'NOT reached'})"
                        for m, r in zip(KILL_MOMENTS, reached))
    return Seen(all(reached) and not any(survivors),
                f"processes left 15 s after the parent's kill at {moments}: {survivors}; all gone "
                f"after {', '.join(f'{t:.2f}' for t in gone_after)} s")


def probe_worker_killed_at_startup(folder: Path, tool: Tool) -> Seen:
    path = campaign_scenario(folder, "Base")
    out = folder / "c"
    proc = tool.popen("mc", str(path), "-n", "4", "--workers", "2", "--quiet",
                      "--allow-plugin-code", "--out", str(out), cwd=folder)
    try:
        killed = _first_worker(proc)
        if killed is not None:
            os.kill(killed, signal.SIGKILL)
        out_text, err = proc.communicate(timeout=120)
    finally:
        kill_session(proc.pid)
    p = Proc(proc.returncode, out_text, err, 0.0)
    got = rows(out) if (out / "runs.csv").exists() else []
    ok = (killed is not None and p.rc == 0 and sorted(int(r["run"]) for r in got) == list(range(4))
          and all(r["outcome"] != "error" for r in got))
    return Seen(ok, f"{describe(p)}; {len(got)}/4 rows, "
                    f"{sum(r['outcome'] == 'error' for r in got)} errors")


def _finished_campaign(folder: Path, tool: Tool, n: int = 3) -> tuple[Path, tuple[str, ...]]:
    path = campaign_scenario(folder, "Base")
    out = folder / "c"
    args = ("mc", str(path), "-n", str(n), "--workers", "1", "--quiet", "--allow-plugin-code",
            "--out", str(out))
    assert tool(*args, cwd=folder).rc == 0
    return out, args


def probe_truncated_run_json(folder: Path, tool: Tool) -> Seen:
    out, args = _finished_campaign(folder, tool)
    js = out / "runs" / "run_00001.json"
    js.write_text(js.read_text()[:200])
    rep = tool("report", str(out), "--no-plots", cwd=folder)
    md = (out / "report.md").read_text() if (out / "report.md").exists() else ""
    resumed = tool(*args, "--resume", cwd=folder)
    try:
        strict_json(js)
        fixed = True
    except ValueError:
        fixed = False
    ok = (rep.rc == 0 and "2 of 3 runs" in md and resumed.rc == 0 and fixed
          and runs_done(out) == [0, 1, 2])
    return Seen(ok, f"report {describe(rep)} ({'2 of 3' if '2 of 3 runs' in md else 'counts it'}); "
                    f"resume {describe(resumed)}; run 1's JSON "
                    f"{'rewritten' if fixed else 'still truncated'}")


def probe_cut_middle_row(folder: Path, tool: Tool) -> Seen:
    out, args = _finished_campaign(folder, tool)
    lines = (out / "runs.csv").read_text().splitlines(keepends=True)
    lines[2] = lines[2][:12] + "\n"  # run 1's row, cut
    (out / "runs.csv").write_text("".join(lines))
    resumed = tool(*args, "--resume", cwd=folder)
    with open(out / "runs.csv", newline="") as fh:
        recs = list(csv.reader(fh))
    width = len(recs[0])
    malformed = sum(len(r) != width for r in recs[1:])
    ok = resumed.rc == 0 and malformed == 0 and runs_done(out) == [0, 1, 2]
    return Seen(ok, f"resume {describe(resumed)}; runs.csv {len(recs) - 1} rows, "
                    f"{malformed} malformed")


def probe_campaign_symlinks(folder: Path, tool: Tool) -> Seen:
    """report.md a link to a notes file, runs.csv a link to another campaign's runs.csv."""
    out, args = _finished_campaign(folder, tool)
    notes, other = folder / "notes.md", folder / "other_runs.csv"
    notes.write_text("precious\n")
    (out / "report.md").symlink_to(notes)
    rep = tool("report", str(out), "--no-plots", cwd=folder)
    shutil.move(out / "runs.csv", other)
    (out / "runs.csv").symlink_to(other)
    before = other.read_text()
    resumed = tool(*args[:3], "5", *args[4:], "--resume", cwd=folder)  # -n 5: two rows to add
    kept = (notes.read_text() == "precious\n" and other.read_text() == before
            and (out / "report.md").is_symlink() and (out / "runs.csv").is_symlink())
    facts = ", ".join(f"{name} {'kept' if ok else 'changed'}" for name, ok in (
        ("notes.md", notes.read_text() == "precious\n"), ("other_runs.csv", other.read_text() == before),
        ("the links", (out / "report.md").is_symlink() and (out / "runs.csv").is_symlink())))
    return bad_input(rep, "report.md", holds=kept and bad_input(resumed, "runs.csv").ok,
                     extra=f"resume {describe(resumed)}; {facts}")


def probe_worker_base_exception(folder: Path, tool: Tool) -> Seen:
    path = campaign_scenario(folder, "QuitsByX")
    out = folder / "c"
    p = tool("mc", str(path), "-n", "8", "--seed", "1", "--workers", "2", "--quiet",
             "--allow-plugin-code", "--out", str(out), cwd=folder)
    got = rows(out) if (out / "runs.csv").exists() else []
    reasons = {r["reason"].split(":")[0] for r in got if r["outcome"] == "error"}
    ok = (p.rc == 0 and sorted(int(r["run"]) for r in got) == list(range(8))
          and {"SystemExit", "KeyboardInterrupt"} <= reasons)
    return Seen(ok, f"{describe(p)}; {len(got)}/8 rows, error reasons {sorted(reasons)}")


# ---- 4. the second round (issue 30): faults, FIFOs, campaigns, the newer surfaces ----------------

HOVER = (SCENARIOS / "hover50.toml").read_text()


def faults_toml(*tables: dict) -> str:
    """``[[faults]]`` tables, written out."""
    return "".join("\n[[faults]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in t.items())
                   for t in tables)


def _flown(folder: Path, tool: Tool, name: str, text: str, *args: str) -> tuple[Proc, dict]:
    path = scenario(folder, text, name=f"{name}.toml")
    report = folder / f"{name}.json"
    p = tool("run", str(path), "--json", str(report), *args, cwd=folder)
    try:
        return p, strict_json(report)
    except (OSError, ValueError):
        return p, {}


def _apart_m(a: dict, b: dict) -> float:
    try:
        return float(sum((x - y) ** 2 for x, y in zip(a["final_state"]["r_pci_m"],
                                                     b["final_state"]["r_pci_m"])) ** 0.5)
    except (KeyError, TypeError):
        return float("inf")


ENGINE_OUT = {"kind": "engine_out", "target": "main_engine"}


def probe_faults_compose(folder: Path, tool: Tool) -> Seen:
    """engine_out all flight plus thrust_scale 0.9 over [0.5, 1.0) s: the engine stays out, so
    the flight is the engine_out-only one (the step cuts at 0.5 and 1.0 s aside)."""
    scale = {"kind": "thrust_scale", "target": "engines", "start_s": 0.5, "duration_s": 0.5,
             "magnitude": 0.9}
    both = _flown(folder, tool, "both", HOVER + faults_toml(ENGINE_OUT, scale), "--duration", "2")
    alone = _flown(folder, tool, "alone", HOVER + faults_toml(ENGINE_OUT), "--duration", "2")
    apart = _apart_m(both[1], alone[1])
    used = [r[1].get("propellant_used_kg", float("nan")) for r in (both, alone)]
    ok = both[0].rc == 0 and alone[0].rc == 0 and apart < 1e-6 and abs(used[0] - used[1]) < 1e-9
    return Seen(ok, f"{describe(both[0])}; final positions {apart:.3g} m apart, propellant "
                    f"{used[0]:.6f} vs {used[1]:.6f} kg")


def probe_many_fault_edges(folder: Path, tool: Tool) -> Seen:
    """450 jet_thrust_scale faults at 1.0 (they change nothing), 1e-4 s apart, 0.01 s each."""
    many = [{"kind": "jet_thrust_scale", "target": "jets", "start_s": float(f"{i * 1e-4:.6g}"),
             "duration_s": 0.01, "magnitude": 1.0} for i in range(450)]
    faulted = _flown(folder, tool, "many", HOVER + faults_toml(*many), "--duration", "0.3")
    plain = _flown(folder, tool, "plain", HOVER, "--duration", "0.3")
    apart = _apart_m(faulted[1], plain[1])
    ok = faulted[0].rc == 0 and faulted[1].get("outcome") == plain[1].get("outcome") and apart < 1e-6
    return Seen(ok, f"{describe(faulted[0])}; outcome {faulted[1].get('outcome')} "
                    f"({shown(str(faulted[1].get('reason')), 50)}), {apart:.3g} m from the "
                    "flight without them")


def _fifo_in_campaign(name: str):
    """A finished campaign with one of its files replaced by a FIFO: `report`, then `--resume`."""
    def probe(folder: Path, tool: Tool) -> Seen:
        out, args = _finished_campaign(folder, tool)
        (out / name).unlink()
        os.mkfifo(out / name)
        rep = tool("report", str(out), "--no-plots", cwd=folder, timeout=30)
        resumed = tool(*args, "--resume", cwd=folder, timeout=30)
        kept = stat.S_ISFIFO(os.lstat(out / name).st_mode)
        md = (out / "report.md").read_text() if (out / "report.md").exists() else ""
        if name == "runs.csv":  # nothing to count without it: refused
            ok = bad_input(rep, name).ok and bad_input(resumed, name).ok
        else:  # one run's report unreadable: the others counted; the resume refuses to write it
            ok = rep.rc == 0 and "2 of 3 runs" in md and bad_input(resumed, name).ok
        return Seen(ok and kept, f"report {describe(rep)}; resume {describe(resumed)}; FIFO "
                                 f"{'kept' if kept else 'replaced'}")
    return probe


def _fifo_mjcf(veh: Path) -> None:
    (veh / "peregrine.xml").unlink()
    os.mkfifo(veh / "peregrine.xml")


def _deep(text: str) -> Callable[[Path], Path]:
    return lambda folder: scenario(folder, text + DROPTEST)


CANUTO = (SCENARIOS / "canuto2013.toml").read_text()


def _run_and_mc(text: str, *must: str):
    """The same scenario to `run` and to `mc`: each exits 2 naming the file and ``must``, before
    any run (no campaign folder made)."""
    def probe(folder: Path, tool: Tool) -> Seen:
        path = scenario(folder, text)
        ran = tool("run", str(path), "--duration", "0.1", cwd=folder)
        mc = tool("mc", str(path), "-n", "2", "--workers", "1", "--quiet", "--duration", "0.1",
                  "--out", str(folder / "c"), cwd=folder)
        r, m = bad_input(ran, str(path), *must), bad_input(mc, str(path), *must)
        made = (folder / "c").exists()
        return Seen(r.ok and m.ok and not made, f"run {r.text}; mc {m.text}"
                    + ("; campaign folder made" if made else ""))
    return probe


def _dispersion(key: str, table: str) -> str:
    return f'\n[dispersions."{key}"]\n{table}\n'


def probe_paths_listed_are_set(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder, DROPTEST + faults_toml(ENGINE_OUT))
    p = tool("mc", str(path), "--paths", cwd=folder)
    bad = [x.strip() for x in p.out.splitlines() if x.strip().startswith("faults[")
           and any(w in x for w in ("nan", "inf", "magnitude", "vector"))]
    return Seen(p.rc == 0 and not bad, f"{describe(p)}; fault paths that cannot take effect "
                                       f"listed: {bad}")


def probe_target_tails(folder: Path, tool: Tool) -> Seen:
    """An unbounded normal on target.latitude_deg: a draw beyond +-90 deg is that run's error
    (the written value's check), never a flight."""
    text = (DROPTEST + '\n[target]\nlatitude_deg = 10.0\nlongitude_deg = 0.0\n'
            + _dispersion("target.latitude_deg", 'kind = "normal"\nsigma = 100.0'))
    path = scenario(folder, text)
    out = folder / "c"
    p = tool("mc", str(path), "-n", "8", "--workers", "1", "--quiet", "--duration", "0.1",
             "--out", str(out), cwd=folder)
    got = rows(out) if (out / "runs.csv").exists() else []
    flown = [float(r["target.latitude_deg"]) for r in got if r["outcome"] != "error"]
    refused = [r for r in got if r["outcome"] == "error" and "target.latitude_deg" in r["reason"]]
    ok = p.rc == 0 and len(got) == 8 and bool(refused) and all(-90.0 <= x <= 90.0 for x in flown)
    return Seen(ok, f"{describe(p)}; flown latitudes {[round(x) for x in flown]}, "
                    f"{len(refused)} draws refused as the file's check refuses them")


def _campaign_json(edit_config: Callable[[dict], object]):
    """A finished campaign whose campaign.json is edited, then `report`: exit 2 naming it (a
    schema break), or a report that does not take the tables of a scenario it did not run."""
    def probe(folder: Path, tool: Tool) -> Seen:
        out, _ = _finished_campaign(folder, tool)
        config = strict_json(out / "campaign.json")
        (out / "campaign.json").write_text(json.dumps(edit_config(config)))
        before = (out / "report.md").read_text() if (out / "report.md").exists() else None
        p = tool("report", str(out), "--no-plots", cwd=folder)
        after = (out / "report.md").read_text() if (out / "report.md").exists() else None
        return bad_input(p, "campaign.json", holds=after == before,
                         extra="" if after == before else "report.md written")
    return probe


def probe_campaign_scenario_edited(folder: Path, tool: Tool) -> Seen:
    """campaign.json's scenario pointed at pontani2023 (a reference table of its own)."""
    out, _ = _finished_campaign(folder, tool)
    config = strict_json(out / "campaign.json")
    config["scenario"] = str(SCENARIOS / "pontani2023.toml")
    (out / "campaign.json").write_text(json.dumps(config))
    p = tool("report", str(out), "--no-plots", cwd=folder)
    md = (out / "report.md").read_text() if (out / "report.md").exists() else ""
    borrowed = "Pontani" in md
    ok = p.rc == 0 and not borrowed and "is not the one this campaign ran" in md
    return Seen(ok, f"{describe(p)}; report {'with' if borrowed else 'without'} Pontani's "
                    "tables" + ("; the mismatch said" if "is not the one" in md else ""))


def probe_runs_folder_a_file(folder: Path, tool: Tool) -> Seen:
    out, args = _finished_campaign(folder, tool)
    shutil.rmtree(out / "runs")
    (out / "runs").write_text("not a folder\n")
    p = tool(*args, "--resume", cwd=folder)
    return bad_input(p, "runs")


def probe_symlinked_run(folder: Path, tool: Tool) -> Seen:
    """runs/run_00001.json a symlink (to a file elsewhere): refused before any run, not after."""
    out, args = _finished_campaign(folder, tool)
    (folder / "elsewhere.json").write_text((out / "runs" / "run_00001.json").read_text())
    (out / "runs" / "run_00001.json").unlink()
    (out / "runs" / "run_00001.json").symlink_to(folder / "elsewhere.json")
    before = (out / "runs.csv").read_text(), (folder / "elsewhere.json").read_text()
    p = tool(*args, "--resume", cwd=folder)
    kept = before == ((out / "runs.csv").read_text(), (folder / "elsewhere.json").read_text())
    return bad_input(p, "run_00001.json", holds=kept, extra="" if kept else "files changed")


def probe_parquet_mode(folder: Path, tool: Tool) -> Seen:
    out, _ = _finished_campaign(folder, tool)
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in out.iterdir() if p.is_file()}
    ok = "runs.parquet" in modes and len(set(modes.values())) == 1
    return Seen(ok, "modes " + ", ".join(f"{k} {v:o}" for k, v in sorted(modes.items())))


def probe_error_line_clipped(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder, edit(DROPTEST, "altitude_m = 2.95",
                                 "altitude_m = [" + ",".join(["1"] * 1_000_000) + "]"))
    p = tool("run", str(path), cwd=folder)
    seen = bad_input(p, str(path), "initial_state.altitude_m", holds=len(p.err) < 5000)
    return Seen(seen.ok, f"{seen.text[:120]}; error line {len(p.err)} characters")


def probe_line_separators(folder: Path, tool: Tool) -> Seen:
    path = scenario(folder, '"a\u2028b\u2029c" = 1\n' + DROPTEST)
    p = tool("run", str(path), cwd=folder)
    raw = "\u2028" in p.err or "\u2029" in p.err
    return bad_input(p, str(path), "unknown key", holds=not raw,
                     extra="raw U+2028/U+2029 in the line" if raw else "")


def probe_report_name_escaped(folder: Path, tool: Tool) -> Seen:
    plugin(folder, source=MISBEHAVING)
    text = edit(with_controller(DROPTEST, "ctl.py:Base", x=0.0), 'name = "droptest"',
                'name = "x\\u001b[31my"')
    path = scenario(folder, text)
    out = folder / "c"
    p = tool("mc", str(path), "-n", "1", "--workers", "1", "--quiet", "--allow-plugin-code",
             "--out", str(out), cwd=folder)
    rep = tool("report", str(out), "--no-plots", cwd=folder) if p.rc == 0 else p
    md = (out / "report.md").read_text() if (out / "report.md").exists() else ""
    raw = "\x1b" in md
    ok = rep.rc == 0 and bool(md) and not raw
    return Seen(ok, f"{describe(rep)}; report.md {'holds raw ESC' if raw else 'escaped'}")


def probe_crater_count_planet(folder: Path, tool: Tool) -> Seen:
    text = edit((SCENARIOS / "droptest_planet.toml").read_text(), 'kind = "planet"',
                'kind = "planet"\ncrater_count = 50')
    path = scenario(folder, text)
    return bad_input(tool("run", str(path), "--duration", "0.1", cwd=folder), str(path),
                     "terrain.crater_count")


def probe_env_kwargs(folder: Path, tool: Tool) -> Seen:
    """`gymnasium.make` with bad keywords, a sensor_dropout fault, and an env dropped unclosed
    (a fresh Python with the tool's tree)."""
    code = r'''
import gc, json, math, threading, pathlib
import gymnasium as gym
import mjlander.envs
from mjlander import paths
seen = {}
for key, value in (("target_latitude_deg", math.nan), ("target_latitude_deg", 500.0),
                   ("target_latitude_deg", 1e308)):
    try:
        gym.make("mjlander/Pontani2023Terminal-v0", **{key: value}, duration_s=1.0)
        seen[f"{key}={value}"] = "accepted"
    except ValueError as exc:
        seen[f"{key}={value}"] = "refused" if str(exc).startswith(key) else f"refused: {exc}"
text = paths.asset_path("scenarios", "baseline_peregrine_zem_zev.toml").read_text()
pathlib.Path("d.toml").write_text(text + '\n[[faults]]\nkind = "sensor_dropout"\ntarget = "all"\nstart_s = 0.0\n')
try:
    env = gym.make("mjlander/Pontani2023Terminal-v0", scenario="d.toml", duration_s=5.0)
    obs, _ = env.reset(seed=0)
    bad = 0
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        bad += not env.observation_space.contains(obs)
    env.close()
    seen["sensor_dropout"] = f"{bad} of 5 observations outside the space"
except ValueError as exc:
    seen["sensor_dropout"] = "refused"
env = gym.make("mjlander/Pontani2023Terminal-v0", duration_s=5.0)
env.reset(seed=0)
del env
gc.collect()
seen["threads left"] = sum(t.name == "mjlander-run" and t.is_alive() for t in threading.enumerate())
print(json.dumps(seen))
'''
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], cwd=folder, env=tool.env(), text=True,
                          capture_output=True, timeout=300)
    try:
        seen = json.loads(proc.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return Seen(False, f"exit {proc.returncode}: {shown(proc.stderr.strip()[-100:])}")
    ok = all(v == "refused" for k, v in seen.items() if k != "threads left") and \
        seen["threads left"] == 0
    return Seen(ok, shown(", ".join(f"{k}: {v}" for k, v in seen.items()), 200)
                + f" ({time.perf_counter() - t0:.1f} s)")


def _planet_terrain(**values) -> str:
    text = (SCENARIOS / "droptest_planet.toml").read_text()
    return "\n".join(f"{line.split('=')[0].strip()} = {values[line.split('=')[0].strip()]}"
                     if line.split("=")[0].strip() in values else line
                     for line in text.splitlines()) + "\n"


# ---- the catalogue --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    id: str
    section: str
    fault: str
    contract: str
    probe: Callable[[Path, Tool], Seen]
    test: str = ""  # the test that holds it, when not test_robustness.py::test_case[id]

    @property
    def holder(self) -> str:
        return self.test or f"tests/campaign/{MODULE_OF_SECTION[self.section]}.py::test_case[{self.id}]"


# the test module of each section: two, so that two workers can share the cases
MODULE_OF_SECTION = {"1": "test_robustness", "2": "test_robustness",
                     "3": "test_robustness_campaigns", "4": "test_robustness_campaigns"}


EXIT2 = "exit 2, one line naming the file and key, nothing written"

CASES = [
    # 1. trust
    Case("plugin-beside-scenario", "1", "`[controller] name = \"ctl.py:Ctl\"`, the file beside the "
         "scenario (it writes a marker when imported)", "exit 2 naming the file and "
         "`--allow-plugin-code`; nothing imported", _scenario_names_code(lambda f: "ctl.py:Ctl")),
    Case("plugin-absolute", "1", "controller name: an absolute path to a `.py` elsewhere",
         "as above", _scenario_names_code(lambda f: f"{f / 'elsewhere' / 'ctl.py'}:Ctl")),
    Case("plugin-parent-dir", "1", "controller name: `../elsewhere/ctl.py:Ctl`", "as above",
         _scenario_names_code(lambda f: "../elsewhere/ctl.py:Ctl")),
    Case("plugin-module", "1", "controller name: `this:X` (an importable module)",
         "exit 2; the module is not imported", probe_module_spec),
    Case("plugin-allowed", "1", "the same with `--allow-plugin-code`", "exit 0, the plugin runs",
         probe_allowed),
    Case("plugin-on-controller", "1", "the same spec given by `--controller`", "exit 0",
         probe_same_spec_on_controller),
    Case("plugin-scenario-folder-wins", "1", "`ctl.py` both in the cwd and beside the scenario",
         "the scenario's folder only", probe_scenario_folder_wins),
    Case("plugin-package-from-cwd", "1", "`--controller my_pkg.my_module:Ctl` from the folder "
         "holding my_pkg (console script)", "exit 0", probe_package_from_cwd),
    Case("assets-beside-scenario", "1", "`vehicle.model = \"./veh\"`, `gravity_model = "
         "\"fields/my.cof\"`, `reference = \"ref.toml\"`, all under the scenario's folder",
         "exit 0: they are used", probe_assets_beside),
    Case("gravity-outside", "1", "`gravity_model = \"/etc/passwd\"`", EXIT2,
         _asset_outside("environment.gravity_model", lambda f: "/etc/passwd")),
    Case("vehicle-outside", "1", "`vehicle.model` an absolute folder outside the scenario's",
         EXIT2, _asset_outside("vehicle.model", lambda f: str(f / "outside" / "veh"))),
    Case("reference-outside", "1", "`reference = \"../outside/ref.toml\"`", EXIT2,
         _asset_outside("scenario.reference", lambda f: "../outside/ref.toml")),
    # 2. checks before the first step
    Case("binary-scenario", "2", "a binary scenario file", EXIT2,
         _bad_scenario(_bytes(b"\x00\x9c\xff\xfe binary \x89PNG\r\n"), "UTF-8")),
    Case("non-utf8-scenario", "2", "a Latin-1 byte in a comment", EXIT2,
         _bad_scenario(_bytes(DROPTEST.replace("# assumption", "# \xe9 assumption", 1)
                              .encode("latin-1")), "UTF-8")),
    Case("gravity-unknown", "2", "`gravity_model = \"LP999\"`", EXIT2,
         _bad_scenario(_edited('"LP165P"', '"LP999"'), key="environment.gravity_model")),
    Case("gravity-degree-500", "2", "`degree = 500` (LP165P has 165)", EXIT2,
         _bad_scenario(_edited("degree = 30 ", "degree = 500 "), key="environment.degree")),
    Case("gravity-degree-1e30", "2", "`degree = 10^30`", EXIT2,
         _bad_scenario(_edited("degree = 30 ", f"degree = {10 ** 30} "),
                       key="environment.degree")),
    Case("mjcf-broken", "2", "a vehicle whose MJCF does not parse", EXIT2,
         _bad_scenario(_vehicle_copy(_truncate_mjcf), key="vehicle.model")),
    Case("mjcf-missing-include", "2", "a scene whose include is missing", EXIT2,
         _bad_scenario(_vehicle_copy(_drop_include), key="vehicle.model")),
    Case("altitude-1e308", "2", "`altitude_m = 1e308`", EXIT2,
         _bad_scenario(_edited("altitude_m = 2.95", "altitude_m = 1e308"),
                       key="initial_state.altitude_m")),
    Case("controller-init-raises", "2", "a controller whose `__init__` raises",
         "exit 2 naming `--controller`", _controller_option("InitRaises", 2, "star tracker")),
    Case("controller-telemetry-list", "2", "a controller whose telemetry is a list",
         "exit 1: the run's `error` outcome, report written (a command, known only in flight)",
         _controller_option("BadTelemetry", 1, "telemetry")),
    Case("reference-malformed", "2", "`[scenario] reference` a file with a TOML error", EXIT2,
         _bad_scenario(_reference("[reference\n"), key="scenario.reference")),
    Case("reference-wrong-schema", "2", "a reference file with no tables", EXIT2,
         _bad_scenario(_reference('[reference]\ntitle = "x"\n'), key="scenario.reference")),
    Case("json-directory", "2", "`--json` an existing directory", "exit 2 naming `--json`",
         _json_refused(_mkdir)),
    Case("json-under-file", "2", "`--json` a path under a regular file", "exit 2 naming `--json`",
         _json_refused(_under_file)),
    Case("json-unwritable", "2", "`--json` in an unwritable place (`/proc`)",
         "exit 2 naming `--json`", _json_refused(lambda f: Path("/proc/mjlander-r.json"))),
    Case("json-symlink", "2", "`--json` a symlink to a file", "refused (exit 2), link and file kept",
         _json_at(_symlink, _symlink_kept, "link")),
    Case("json-fifo", "2", "`--json` a FIFO", "refused (exit 2), the FIFO kept",
         _json_at(_fifo, _is(stat.S_ISFIFO), "FIFO")),
    Case("json-char-device", "2", "`--json` a character device (a private /dev/null)",
         "refused (exit 2), the device kept", _json_at(_char_device, _is(stat.S_ISCHR), "device")),
    Case("interrupt-run", "2", "Ctrl-C (SIGINT) during `mjlander run`",
         "exit 130, one line, no report", probe_interrupt),
    Case("controller-sys-exit", "2", "a controller calling `sys.exit(3)` in `step`",
         "exit 1, the run's `error` outcome", _controller_option("Exits", 1, "SystemExit")),
    Case("controller-keyboard-interrupt", "2", "a controller raising `KeyboardInterrupt` in `step`",
         "exit 1, the run's `error` outcome",
         _controller_option("Interrupts", 1, "KeyboardInterrupt")),
    Case("name-escape", "2", "scenario name holding a newline and ANSI escapes",
         "printed escaped: one real outcome line", probe_name_escaped),
    Case("key-escape", "2", "a TOML key holding a newline and an escape", "the error line escaped",
         probe_key_escaped),
    Case("summary-overflow", "2", "dispersion `sigma = 1e308` (summary overflows), then `--resume`",
         "exit 0 both; the column reported, strict JSON", probe_summary_overflow),
    # 3. campaigns
    Case("concurrent-resume", "3", "a second `mc --resume` on a folder in use",
         "exit 2 naming the holder's PID and host; 16 rows for 16 runs", probe_concurrent_resume),
    Case("hanging-run", "3", "a controller that sleeps forever in some runs",
         "`error` rows 'wall-clock limit', worker replaced, exit 0", probe_hanging_run),
    Case("hanging-run-ray", "3", "the same on the Ray backend",
         "`error` rows 'wall-clock limit', the Ray worker killed, exit 0",
         functools.partial(probe_hanging_run, backend="ray")),
    Case("parent-killed-early", "3", "the parent SIGKILLed once its first worker spawned, once both did, and once "
         "the first run's row is written",
         "no process of the campaign left", probe_parent_killed_early),
    Case("worker-killed-at-startup", "3", "a worker SIGKILLed while it starts",
         "restarted; exit 0, every run recorded, none an error", probe_worker_killed_at_startup),
    Case("truncated-run-json", "3", "a truncated `runs/run_00001.json`, then `report`, `--resume`",
         "report counts 2 of 3; resume reruns run 1", probe_truncated_run_json),
    Case("cut-middle-row", "3", "a row in the middle of runs.csv cut short, then `--resume`",
         "the run rerun, runs.csv clean (one row per run)", probe_cut_middle_row),
    Case("campaign-folder-symlinks", "3", "a campaign folder whose report.md and runs.csv are "
         "symlinks to a file elsewhere; `report`, `--resume -n 5`", "exit 2 each, the file "
         "elsewhere untouched", probe_campaign_symlinks),
    # 4. the second round (issue 30)
    Case("faults-compose", "4", "`engine_out` on main_engine all flight plus `thrust_scale` 0.9 "
         "from 0.5 s for 0.5 s (hover50)", "the engine stays out: the flight of engine_out alone",
         probe_faults_compose),
    Case("many-fault-edges", "4", "450 `jet_thrust_scale` faults at 1.0, 1e-4 s apart, 0.01 s "
         "each (hover50)", "the flight without them (exit 0, same outcome, < 1 um apart)",
         probe_many_fault_edges),
    Case("fifo-runs-csv", "4", "`runs.csv` replaced by a FIFO; `report`, `--resume`",
         "exit 2 each naming it, no hang, the FIFO kept", _fifo_in_campaign("runs.csv")),
    Case("fifo-run-json", "4", "`runs/run_00001.json` replaced by a FIFO; `report`, `--resume`",
         "report counts 2 of 3; resume exit 2 naming it before any run; no hang",
         _fifo_in_campaign("runs/run_00001.json")),
    Case("fifo-mjcf-include", "4", "a vehicle whose included MJCF is a FIFO", EXIT2,
         _bad_scenario(_vehicle_copy(_fifo_mjcf), "FIFO", key="vehicle.model")),
    Case("toml-deep-table", "4", "a 5000-deep inline table", EXIT2,
         _bad_scenario(_deep("x = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n"), "nested")),
    Case("toml-deep-array", "4", "a 100000-deep array", EXIT2,
         _bad_scenario(_deep("x = " + "[" * 100000 + "]" * 100000 + "\n"), "nested")),
    Case("toml-5000-digits", "4", "a 5000-digit integer", EXIT2,
         _bad_scenario(_deep("x = " + "9" * 5000 + "\n"), "digits")),
    Case("jet-fault-no-jets", "4", "`jet_stuck_open` on `jets` of canuto4000 (no side jets), "
         "`run` and `mc`", "exit 2 each naming `faults[0].target`, no campaign started",
         _run_and_mc(CANUTO + faults_toml({"kind": "jet_stuck_open", "target": "jets"}),
                     "faults[0].target")),
    Case("mc-gimbal-stuck", "4", "`gimbal_stuck` on the Peregrine (no gimbal), `run` and `mc`",
         "exit 2 each naming `faults[0].target`, no campaign started",
         _run_and_mc(DROPTEST + faults_toml({"kind": "gimbal_stuck"}), "faults[0].target")),
    Case("mc-disperse-unset-key", "4", "`faults[0].magnitude` dispersed on `engine_out`",
         "exit 2 naming the dispersion, no campaign started",
         _run_and_mc(DROPTEST + faults_toml(ENGINE_OUT) + _dispersion(
             "faults[0].magnitude", 'kind = "normal"\nsigma = 0.1'),
             "dispersions.faults[0].magnitude")),
    Case("mc-disperse-start-under-altitude", "4", "`faults[0].start_s` dispersed on an "
         "altitude-triggered fault", "exit 2 naming the dispersion, no campaign started",
         _run_and_mc(DROPTEST + faults_toml({**ENGINE_OUT, "start_altitude_m": 1.0}) + _dispersion(
             "faults[0].start_s", 'kind = "uniform"\nlow = 0.0\nhigh = 1.0'),
             "dispersions.faults[0].start_s")),
    Case("mc-target-latitude-bounds", "4", "`target.latitude_deg` 10 dispersed uniform on "
         "[-100, 100]", "exit 2 naming the dispersion's bound",
         _run_and_mc(DROPTEST + '\n[target]\nlatitude_deg = 10.0\nlongitude_deg = 0.0\n'
                     + _dispersion("target.latitude_deg", 'kind = "uniform"\nlow = -100.0\n'
                                   'high = 100.0'), "dispersions.target.latitude_deg.high")),
    Case("mc-target-latitude-tails", "4", "`target.latitude_deg` dispersed normal, sigma 100 deg",
         "no run flies beyond +-90 deg: those draws are error rows naming the key; exit 0",
         probe_target_tails),
    Case("mc-paths-unset", "4", "`mc --paths` with an `engine_out` fault",
         "lists no NaN or inf value, no key the fault does not take", probe_paths_listed_are_set),
    Case("campaign-json-array", "4", "campaign.json a top-level array; `report`",
         "exit 2 naming it, report.md kept", _campaign_json(lambda c: [c])),
    Case("campaign-json-n-negative", "4", "`n = -3` in campaign.json; `report`",
         "exit 2 naming it (not '0 of -3 runs')", _campaign_json(lambda c: {**c, "n": -3})),
    Case("campaign-json-wrong-type", "4", "`seed` a string in campaign.json; `report`",
         "exit 2 naming it", _campaign_json(lambda c: {**c, "seed": "0"})),
    Case("campaign-json-key-missing", "4", "`scenario_hash` removed from campaign.json; `report`",
         "exit 2 naming it", _campaign_json(lambda c: {k: v for k, v in c.items()
                                                       if k != "scenario_hash"})),
    Case("campaign-json-scenario-edited", "4", "campaign.json's `scenario` pointed at "
         "pontani2023; `report`", "exit 0: the report says the file is not the one run, and "
         "takes none of its tables", probe_campaign_scenario_edited),
    Case("runs-folder-a-file", "4", "`runs/` replaced by a plain file; `--resume`",
         "exit 2 naming it", probe_runs_folder_a_file),
    Case("symlinked-run-json", "4", "`runs/run_00001.json` a symlink; `--resume`",
         "exit 2 naming it, before any run", probe_symlinked_run),
    Case("parquet-mode", "4", "the files of a campaign folder", "runs.parquet with the others' "
         "mode (0666 less the umask)", probe_parquet_mode),
    Case("error-line-1e6-list", "4", "`altitude_m` a list of 10^6 numbers", "exit 2, one line "
         "under 5000 characters", probe_error_line_clipped),
    Case("line-separators", "4", "a TOML key holding U+2028 and U+2029",
         "the error line escaped", probe_line_separators),
    Case("report-md-escaped", "4", "scenario name holding an ESC; `mc`, `report`",
         "report.md holds no raw control character", probe_report_name_escaped),
    Case("crater-count-planet", "4", "`crater_count` under `kind = \"planet\"`", EXIT2,
         probe_crater_count_planet),
    Case("env-kwargs", "4", "`gymnasium.make` with a NaN, 500 or 1e308 target latitude; a "
         "`sensor_dropout` scenario; an env dropped without `close()`", "each refused at "
         "construction (ValueError naming it); no thread left", probe_env_kwargs),
    Case("starts-inside-terrain", "4", "droptest_rough with `altitude_m = 0.5` (pads 0.4 m into "
         "the heightfield)", EXIT2, _bad_scenario(lambda folder: scenario(folder, edit(
             (SCENARIOS / "droptest_rough.toml").read_text(), "altitude_m = 2.5 ",
             "altitude_m = 0.5 ")), "inside the ground", key="initial_state")),
    Case("starts-inside-planet-terrain", "4", "droptest_planet with `altitude_m = 0.5`", EXIT2,
         _bad_scenario(lambda folder: scenario(folder, edit(
             (SCENARIOS / "droptest_planet.toml").read_text(), "altitude_m = 2.95 ",
             "altitude_m = 0.5 ")), "inside the ground", key="initial_state")),
    Case("terrain-work-budget", "4", "droptest_planet with `crater_density_scale = 10`, craters "
         "0.5-100 m, `size_m = 100`, `resolution = 401`, no rocks (each inside its range)", EXIT2,
         _bad_scenario(lambda folder: scenario(folder, _planet_terrain(
             crater_density_scale=10.0, crater_diameter_min_m=0.5, crater_diameter_max_m=100.0,
             size_m=100.0, resolution=401, rock_abundance=0.0)), "crater-samples",
             key="terrain.crater_density_scale")),
    Case("worker-base-exception", "3", "`SystemExit` / `KeyboardInterrupt` from a controller in a "
         "worker", "that run's `error` row; exit 0", probe_worker_base_exception),
]

BY_ID = {c.id: c for c in CASES}
assert len(BY_ID) == len(CASES)


# ---- as tests (test_robustness.py, test_robustness_campaigns.py) ---------------------------------

NEEDS = {"hanging-run-ray": ("ray", "ray"), "env-kwargs": ("gymnasium", "gym")}  # case -> (module, extra)
# cases that wait on their processes: a signal at a moment, a wall-clock limit, a lock's holder
TIMING = {"interrupt-run", "concurrent-resume", "hanging-run", "hanging-run-ray", "parent-killed-early",
          "worker-killed-at-startup"}


def params(sections: set[str]) -> list:
    """The cases of these sections as test parameters, the timing ones marked."""
    import pytest

    return [pytest.param(c, id=c.id, marks=[pytest.mark.timing] * (c.id in TIMING))
            for c in CASES if c.section in sections]


def check(case: Case, folder: Path) -> None:
    """The case run in ``folder``: skipped without the extra it needs, else its contract held."""
    import importlib.util

    import pytest

    if case.id in NEEDS and importlib.util.find_spec(NEEDS[case.id][0]) is None:
        pytest.skip(f"needs the '{NEEDS[case.id][1]}' extra (pip install 'mjlander[{NEEDS[case.id][1]}]')")
    seen = case.probe(folder, Tool())
    assert seen.ok, f"{case.fault}: want {case.contract}; saw {seen.text}"

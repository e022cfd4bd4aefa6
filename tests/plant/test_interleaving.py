"""Simulations stepped tick by tick (`Simulation.reset`, `Simulation.step`) in one process, in any
order and from several threads at once, with unrelated MuJoCo models compiled and stepped between
their ticks: each run ends bit for bit as the same run alone, and the unrelated models get no
mjlander force (each plant's forces are bound to its own MjData, `mjlander.plant.callbacks`)."""

from __future__ import annotations

import pytest

import dataclasses
import threading

import mujoco
import numpy as np

from mjlander.plant import callbacks
from mjlander.plant.callbacks import compiled
from mjlander.sim import run_report
from mjlander import scenario as scenario_mod
from mjlander.sim.simulation import Simulation

# 4 runs of 3 scenarios: the Moon with a degree-30 field and PWM jets, Mars with an atmosphere,
# gusts and navigation noise, and a 50-m hover at both steppings (multi-rate and the fixed reference)
RUNS = (("baseline_peregrine_zem_zev", 3, None, 8.0), ("canuto2013", 1, None, 8.0),
        ("hover50", 0, None, None), ("hover50", 2, "fixed", 12.0))

# an unrelated model: a free body under MuJoCo's own gravity, with userdata slots of its own (the
# last four hold mjlander's marker with no plant behind it), compiled between the runs' ticks
UNRELATED = """<mujoco><size nuserdata="6"/><option timestep="0.002"/><worldbody>
<body pos="0 0 10"><freejoint/><geom size="0.1" mass="2"/></body></worldbody></mujoco>"""


def _scenario(name: str, stepping: str | None, duration_s: float | None):
    sc = scenario_mod.load(name).with_duration(duration_s)
    if stepping is not None:
        sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, stepping=stepping))
    return sc


def _build(run):
    name, seed, stepping, duration_s = run
    return Simulation(_scenario(name, stepping, duration_s), seed=seed)


def _alone(run) -> dict:
    return run_report.deterministic(_build(run).run().report)


def _unrelated_state(steps: int = 25) -> np.ndarray:
    """Compile the unrelated model, mark its userdata as mjlander's would be, step it."""
    m = mujoco.MjModel.from_xml_string(UNRELATED)
    d = mujoco.MjData(m)
    d.userdata.view(np.int64)[-4:] = (callbacks.MARKER, 12345, 0, 0)  # bound to no plant
    mujoco.mj_step(m, d, steps)
    return np.concatenate([d.qpos, d.qvel, d.qfrc_passive, d.xfrc_applied.ravel()])


class _Driver:
    """One run flown a tick at a time by its scenario's controller."""

    def __init__(self, run):
        self.sim = _build(run)
        self.packet = self.sim.reset()
        self.sim.controller.reset(self.sim.vehicle, self.sim.scenario.sim.control_period_s,
                                  self.sim.controller_seed)

    def tick(self) -> None:
        self.packet = self.sim.step(self.sim.controller.step(self.sim.t_s, self.packet))


def test_a_run_stepped_by_hand_is_closed_by_its_with_block_however_the_block_ends():
    """No other run is open (`tests/conftest.py` fails a test that leaves one)."""
    assert mujoco.get_mjcb_passive() is None
    driver = _Driver(("hover50", 0, None, None))
    with pytest.raises(ZeroDivisionError):
        with driver.sim as sim:
            driver.tick()
            assert mujoco.get_mjcb_passive() is not None and not sim.done
            1 / 0
    assert sim.done and sim.report is None
    assert mujoco.get_mjcb_passive() is None


@pytest.mark.slow
def test_runs_interleaved_tick_by_tick_end_as_alone_and_leave_other_models_alone():
    free_fall = _unrelated_state()  # no mjlander callback installed yet
    assert mujoco.get_mjcb_passive() is None
    drivers = [_Driver(run) for run in RUNS]
    rng = np.random.default_rng(7)
    unrelated = []
    while not all(d.sim.done for d in drivers):
        flying = [d for d in drivers if not d.sim.done]
        flying[int(rng.integers(len(flying)))].tick()  # any order
        if rng.random() < 0.1:  # a compile and a user's steps between ticks
            unrelated.append(_unrelated_state())
    assert len(unrelated) > 20
    for state in unrelated:
        np.testing.assert_array_equal(state, free_fall)
    assert mujoco.get_mjcb_passive() is None  # put back once the last run ended
    assert mujoco.get_mju_user_warning() is None
    for d, run in zip(drivers, RUNS):
        assert run_report.deterministic(d.sim.report) == _alone(run), run


@pytest.mark.slow
def test_runs_in_threads_at_once_end_as_alone():
    """Each run in a thread of its own (its MuJoCo calls one at a time), all at once, and a fifth
    thread compiling and stepping unrelated models meanwhile."""
    reports, errors, free_fall = {}, [], _unrelated_state()
    stop = threading.Event()

    def fly(k, run):
        try:
            d = _Driver(run)
            while not d.sim.done:
                d.tick()
            reports[k] = run_report.deterministic(d.sim.report)
        except BaseException as exc:  # reported below, with the run
            errors.append((run, exc))

    def meddle():
        while not stop.is_set():
            if not np.array_equal(_unrelated_state(), free_fall):
                errors.append(("unrelated model", "felt a force"))

    threads = [threading.Thread(target=fly, args=(k, run)) for k, run in enumerate(RUNS)]
    other = threading.Thread(target=meddle)
    other.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stop.set()
    other.join()
    assert not errors, errors
    for k, run in enumerate(RUNS):
        assert reports[k] == _alone(run), run


def _fresh_cache(tmp_path) -> dict[str, str]:
    """The environment of a process whose cache of compiled code is a new, empty folder (as after
    an install from source): the callback is compiled by the first such process, loaded by the
    next."""
    import os

    return dict(os.environ, MJLANDER_CACHE_DIR=str(tmp_path / "cache"),
                NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))


# `mjlander run` in a process with no shipped object file, then where the compiled callback came
# from (compiled, or the cache) and whether numba was imported
_RUN = ("import sys; from pathlib import Path; "
        "from mjlander.plant.callbacks import compiled, machine_code; "
        "machine_code.SHIPPED = Path('no-shipped-code'); "
        "from mjlander.cli import main; rc = main(sys.argv[1:]); "
        "print('origin', compiled._compiled_passive().linked.origin, 'numba' in sys.modules); "
        "sys.exit(rc)")


@pytest.mark.slow
def test_scenarios_in_processes_one_after_another_from_a_fresh_cache(tmp_path):
    """Compiled once per install: the callback holds no address of the process that compiled
    it, so from an empty cache the first process compiles it and every later one links the object
    file it wrote, without importing numba. .ci/wheel_smoke's sequence: one scenario, another,
    the first again; each exits 0 with a verdict, not an error (a crash once came in the
    second)."""
    import json
    import subprocess
    import sys

    env = _fresh_cache(tmp_path)
    for k, name in enumerate(("hover50", "droptest", "hover50")):
        out = tmp_path / f"{k}-{name}.json"
        r = subprocess.run([sys.executable, "-X", "faulthandler", "-c", _RUN, "run", name,
                            "--duration", "0.5", "--quiet", "--json", str(out)],
                           capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
        assert r.returncode == 0, (name, r.returncode, r.stderr[-3000:])
        report = json.loads(out.read_text())
        assert report["outcome"] != "error", (name, report.get("reason"))
        expected = ["origin", "compiled", "True"] if k == 0 else ["origin", "cache", "False"]
        assert r.stdout.split()[-3:] == expected, (name, r.stdout)
    assert len(list((tmp_path / "cache").glob("mjlander_passive-*.o"))) == 1


def _is_module(name: str) -> bool:
    import importlib.util

    try:
        return name.startswith("mjlander.") and importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def test_the_callback_cache_key_follows_every_source_it_is_compiled_from(tmp_path):
    """The callback's key holds a hash of every plant module it is compiled from, so a change to
    any of them compiles it again instead of loading stale code. The list holds every module of the plant with numba
    code and every module those import from the plant."""
    import ast
    from pathlib import Path

    plant = Path(compiled.__file__).parents[1]
    modules = {".".join(p.relative_to(plant).with_suffix("").parts).removesuffix(".__init__"): p
               for p in plant.rglob("*.py")}  # the plant's modules, by their names under it

    def imported(path: Path) -> set[str]:
        """What a module imports: numba (as ``numba``) and the plant's modules."""
        out = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                # from PACKAGE import MODULE imports the module; from MODULE import NAME, the module
                names = [f"{node.module}.{a.name}" if _is_module(f"{node.module}.{a.name}")
                         else node.module for a in node.names]
            else:
                continue
            for name in names:
                if name.split(".")[0] == "numba":
                    out.add("numba")
                elif name.startswith("mjlander.plant.") and name[len("mjlander.plant."):] in modules:
                    out.add(name[len("mjlander.plant."):])
        return out

    numba_modules = {name for name, path in modules.items() if "numba" in imported(path)}
    assert {"callbacks.compiled", "callbacks.kernels", "gravity_kernels"} <= numba_modules, (
        numba_modules)
    assert numba_modules <= set(compiled.COMPILED_FROM), numba_modules
    for name in numba_modules:
        assert imported(modules[name]) - {"numba"} <= set(compiled.COMPILED_FROM), (
            name, imported(modules[name]))

    copies = []
    for path in compiled._source_files():
        copies.append(tmp_path / path.name)
        copies[-1].write_bytes(path.read_bytes())
    stamps = {compiled.recipe(files=copies).key()}
    assert stamps == {compiled.recipe().key()}
    for copy in copies:
        text = copy.read_bytes()
        copy.write_bytes(text.replace(b"\n", b"\n ", 1))  # one byte more, anywhere
        stamps.add(compiled.recipe(files=copies).key())
        copy.write_bytes(text)
    assert len(stamps) == 1 + len(copies)


def test_struct_offsets_locate_the_fields_the_callback_reads():
    import ctypes

    offsets = callbacks.struct_offsets()
    m = mujoco.MjModel.from_xml_string(UNRELATED)
    d = mujoco.MjData(m)
    d.time = 12.5
    assert ctypes.c_int64.from_address(m._address + offsets["nuserdata"]).value == 6
    assert ctypes.c_double.from_address(d._address + offsets["time"]).value == 12.5
    assert ctypes.c_int64.from_address(d._address + offsets["userdata"]).value == (
        d.userdata.ctypes.data)

"""Controller plugins: lookup, rejection of non-controllers, the MuJoCo-free flight-software side,
the example plugin landing hover50, and a misbehaving controller ending a run in ``error``."""

from __future__ import annotations

import ast
import dataclasses
import importlib.metadata
import json
import subprocess
import sys
import textwrap
import uuid

import mujoco
import pytest

from helpers import shortened
from mjlander_controllers.api import ActuatorCommand, NoneController
from mjlander import cli, plugins, registry, scenario
from mjlander.paths import project_root
from mjlander.plugins import PluginError
from mjlander.sim import simulation as sim_module
from mjlander.sim.simulation import Simulation

ROOT = project_root()

PLUGIN_SOURCE = textwrap.dedent('''
    from mjlander_controllers.api import ActuatorCommand

    class Good:
        def __init__(self, gain=1.0):
            if gain < 0:
                raise ValueError(f"gain must be >= 0, got {gain}")
            self.gain = gain

        def reset(self, vehicle, control_period_s, seed):
            self.vehicle = vehicle

        def step(self, t_s, sensors):
            return ActuatorCommand()

    class NoStep:
        def reset(self, vehicle, control_period_s, seed):
            pass

    class StepNotCallable:
        reset = staticmethod(lambda *a: None)
        step = 3

    def a_function(t_s, sensors):
        return ActuatorCommand()

    class Boom(Good):
        def step(self, t_s, sensors):
            raise RuntimeError("flight software fault 42")
''')


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    """A plugin module on sys.path, under a name no other test has imported."""
    name = f"mjl_test_plugin_{uuid.uuid4().hex[:8]}"
    (tmp_path / f"{name}.py").write_text(PLUGIN_SOURCE)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield name
    sys.modules.pop(name, None)


@pytest.fixture
def plugin_file(tmp_path):
    path = tmp_path / "my_controller.py"
    path.write_text(PLUGIN_SOURCE)
    return path


# ---- lookup ---------------------------------------------------------------------------------------

def test_none_is_builtin():
    assert plugins.controller_class("none") is NoneController
    ctl = plugins.make_controller("none", {})
    assert type(ctl) is NoneController
    ctl.reset(None, 0.05, 0)
    assert ctl.step(0.0, None) == ActuatorCommand(tick_period_s=1.0)


def test_module_class_path(plugin_module):
    cls = plugins.controller_class(f"{plugin_module}:Good")
    assert cls.__name__ == "Good" and cls.__module__ == plugin_module
    ctl = plugins.make_controller(f"{plugin_module}:Good", {"gain": 2.5})
    assert ctl.gain == 2.5


def test_file_class_path(plugin_file, tmp_path, monkeypatch):
    cls = plugins.controller_class(f"{plugin_file}:Good")
    assert cls.__name__ == "Good" and cls.reset.__code__.co_filename == str(plugin_file)
    # relative to base_dir (the scenario's folder) only, not the working directory ...
    monkeypatch.chdir(ROOT)
    assert plugins.controller_class("my_controller.py:Good", base_dir=tmp_path).__name__ == "Good"
    with pytest.raises(PluginError, match="not found"):
        plugins.controller_class("my_controller.py:Good", base_dir=ROOT)
    # ... and without one, relative to the working directory
    monkeypatch.chdir(tmp_path)
    assert plugins.controller_class("my_controller.py:Good").__name__ == "Good"


def test_entry_point(plugin_module, monkeypatch):
    group = registry.CONTROLLERS.group
    eps = [importlib.metadata.EntryPoint("mjl-test-good", f"{plugin_module}:Good", group),
           importlib.metadata.EntryPoint("mjl-test-nostep", f"{plugin_module}:NoStep", group)]
    real = importlib.metadata.entry_points

    def fake(**kw):
        return [ep for ep in eps if ep.group == kw.get("group")] if "group" in kw else real(**kw)

    monkeypatch.setattr(importlib.metadata, "entry_points", fake)
    assert plugins.controller_class("mjl-test-good").__name__ == "Good"
    with pytest.raises(PluginError, match="mjl-test-nostep"):
        plugins.controller_class("mjl-test-nostep")
    with pytest.raises(PluginError, match="not a built-in or an entry point"):
        plugins.controller_class("mjl-test-absent")


@pytest.mark.parametrize("attr", ["NoStep", "StepNotCallable", "a_function", "ActuatorCommand"])
def test_non_controller_rejected(plugin_module, plugin_file, attr):
    for spec in (f"{plugin_module}:{attr}", f"{plugin_file}:{attr}"):
        with pytest.raises(PluginError, match="reset\\(\\) and step\\(\\)") as info:
            plugins.controller_class(spec)
        assert spec in str(info.value)


def test_unknown_parameters(plugin_module):
    with pytest.raises(PluginError) as info:
        plugins.make_controller("none", {"bogus_gain": 1.0})
    assert "controller 'none'" in str(info.value) and "bogus_gain" in str(info.value)
    spec = f"{plugin_module}:Good"
    with pytest.raises(PluginError) as info:
        plugins.make_controller(spec, {"bogus_gain": 1.0})
    assert f"controller '{spec}'" in str(info.value) and "bogus_gain" in str(info.value)
    with pytest.raises(PluginError, match="gain must be >= 0"):  # a value the controller refuses
        plugins.make_controller(spec, {"gain": -1.0})


@pytest.mark.parametrize("spec, text", [
    ("no_such_controller", "not a built-in"),
    ("No ne", "not a built-in"),
    ("mjl_no_such_module_xyz:Ctl", "cannot import"),
    ("mjlander_controllers.api:NoSuchClass", "no attribute 'NoSuchClass'"),
    ("no/such/file.py:Ctl", "not found"),
])
def test_unresolvable_names(spec, text):
    with pytest.raises(PluginError, match=text) as info:
        plugins.controller_class(spec)
    assert f"'{spec}'" in str(info.value)


# ---- flight software never imports MuJoCo ---------------------------------------------------------

def _mujoco_imports(source: str, filename: str = "<src>") -> list[str]:
    """'file:line' of every import of mujoco (import, from-import, __import__/import_module)."""
    hits = []
    for node in ast.walk(ast.parse(source, filename)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module or ""]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            func = node.func
            fname = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if fname in ("__import__", "import_module") and isinstance(node.args[0].value, str):
                names = [node.args[0].value]
        if any(n == "mujoco" or n.startswith("mujoco.") for n in names):
            hits.append(f"{filename}:{node.lineno}")
    return hits


def test_import_checker_finds_mujoco_imports():
    for src in ("import mujoco", "import numpy, mujoco.viewer as v", "from mujoco import mj_step",
                "from mujoco.viewer import launch", "def f():\n    import mujoco",
                "importlib.import_module('mujoco')", "__import__('mujoco')"):
        assert _mujoco_imports(src), src
    for src in ("import mujoco_menagerie", "from .mujoco import x", "import numpy as mujoco",
                "x = 'mujoco'"):
        assert not _mujoco_imports(src), src


FLIGHT_SOFTWARE = sorted((ROOT / "controllers").rglob("*.py"))


def test_flight_software_sources_do_not_import_mujoco():
    assert ROOT / "controllers" / "api.py" in FLIGHT_SOFTWARE
    assert ROOT / "controllers" / "hover_descent.py" in FLIGHT_SOFTWARE
    hits = [h for p in FLIGHT_SOFTWARE for h in _mujoco_imports(p.read_text(), str(p.relative_to(ROOT)))]
    assert not hits, hits


_IMPORT_CONTROLLERS = """
import importlib, pkgutil
import mjlander_controllers, mjlander_controllers.api
names = [m.name for m in pkgutil.walk_packages(mjlander_controllers.__path__, "mjlander_controllers.")]
for name in names:
    importlib.import_module(name)
assert {"mjlander_controllers.api", "mjlander_controllers.hover_descent"} <= set(names)
"""


@pytest.mark.slow
@pytest.mark.parametrize("code", [
    pytest.param("import mjlander", id="mjlander-package"),
    pytest.param(_IMPORT_CONTROLLERS, id="controllers-and-example"),
])
def test_flight_software_imports_do_not_load_mujoco(code):
    probe = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    modules = json.loads(proc.stdout.splitlines()[-1])
    assert "mjlander" in modules or "mjlander_controllers.api" in modules  # the probe really imported them
    assert [m for m in modules if m == "mujoco" or m.startswith("mujoco.")] == []


# ---- the example plugin, and misbehaving controllers ----------------------------------------------

@pytest.mark.slow
def test_example_plugin_lands_hover50():
    sc = scenario.load("hover50")
    assert sc.controller.name == "hover_descent"
    report = Simulation(sc).run().report
    assert report["outcome"] == "landed", report["reason"]
    td = report["touchdown"]
    assert 0.0 < -td["com_velocity_surface_mps"]["vertical"] <= sc.touchdown.max_vertical_speed_mps
    assert td["com_velocity_surface_mps"]["horizontal"] <= sc.touchdown.max_horizontal_speed_mps
    assert sorted(p["name"] for p in td["pads"]) == ["pad_1", "pad_2", "pad_3", "pad_4"]
    assert all(p["first_contact_t_s"] is not None for p in td["pads"]), td["pads"]
    assert report["mujoco_warnings"] == {}
    assert report["propellant_used_kg"] > 0.0


class _Scripted:
    def __init__(self, step):
        self._step = step
        self.calls = 0

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        self.calls += 1
        return self._step(t_s)


def _run_with(controller):
    report = Simulation(shortened("droptest", 0.3), controller=controller).run().report
    assert controller.calls >= 1
    assert set(report["final_state"]) >= {"t_s", "r_pci_m", "v_pci_mps", "q_pci_wxyz", "mass_kg"}
    assert mujoco.get_mjcb_passive() is None and mujoco.get_mjcb_act_gain() is None  # restored
    return report


def test_bad_command_ends_run_in_error():
    report = _run_with(_Scripted(lambda t: ActuatorCommand(main_throttle=2.0)))
    assert report["outcome"] == "error"
    assert "main_throttle" in report["reason"]


def test_wrong_return_type_ends_run_in_error():
    report = _run_with(_Scripted(lambda t: {"main_throttle": 0.5}))
    assert report["outcome"] == "error"
    assert "ActuatorCommand" in report["reason"]


def test_controller_exception_ends_run_in_error():
    def fail_later(t):
        if t > 0.1:
            raise RuntimeError("flight software fault 42")
        return ActuatorCommand()

    controller = _Scripted(fail_later)
    report = _run_with(controller)
    assert controller.calls > 1  # it flew a few ticks first
    assert report["outcome"] == "error"
    assert "RuntimeError" in report["reason"] and "flight software fault 42" in report["reason"]
    assert report["final_state"]["t_s"] == pytest.approx(report["sim_time_s"])
    assert report["final_state"]["t_s"] > 0.1
    # the plant is still usable after the failed run (callbacks released)
    assert Simulation(shortened("droptest", 0.1)).run().report["outcome"] == "timeout"


def test_cli_exit_code_1_on_controller_error(plugin_file, tmp_path, capsys):
    out_json = tmp_path / "out" / "r.json"
    rc = cli.main(["run", "droptest", "--duration", "0.2", "--controller", f"{plugin_file}:Boom",
                   "--json", str(out_json)])
    out, err = capsys.readouterr()
    assert rc == 1, (out, err)
    report = json.loads(out_json.read_text())
    assert report["outcome"] == "error" and "flight software fault 42" in report["reason"]
    assert report["controller"] == f"{plugin_file}:Boom"
    assert "outcome: error" in out
    # where it was raised: the plugin's file and the line of its raise statement
    line = 1 + [s.strip() for s in PLUGIN_SOURCE.splitlines()].index('raise RuntimeError("flight software fault 42")')
    err = report["error"]
    assert (err["type"], err["message"]) == ("RuntimeError", "flight software fault 42")
    assert err["traceback"][-1] == {"file": str(plugin_file), "line": line, "function": "step",
                                    "code": 'raise RuntimeError("flight software fault 42")'}
    assert all(f["file"] != sim_module.__file__ for f in err["traceback"])
    assert f"{plugin_file}:{line} in step" in report["reason"] and f"{plugin_file}:{line}" in out


def test_a_run_without_an_exception_has_no_error_entry():
    assert Simulation(shortened("droptest", 0.1)).run().report["error"] is None


def test_report_times_the_flight_software_and_keeps_its_last_telemetry():
    """The run report's ``gnc`` block: one call per tick (pontani2023 asks for its 0.2-s phase-1 duty
    cycle), wall times that add up, and the last command's numeric telemetry (pontani2023 counts
    its guidance solves there)."""
    sc = scenario.load("pontani2023")
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=3.0))
    rep = Simulation(sc).run().report
    gnc = rep["gnc"]
    assert gnc["calls"] == round(3.0 / 0.2)
    assert 0.0 < gnc["wall_max_s"] <= gnc["wall_total_s"] < rep["wall_time_s"]
    assert gnc["wall_mean_s"] == pytest.approx(gnc["wall_total_s"] / gnc["calls"])
    tel = gnc["telemetry_final"]
    assert tel["phase"] == 1.0 and tel["solver_calls"] == 3.0 and tel["solver_failures"] == 0.0

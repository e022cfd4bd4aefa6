"""Scenario files and the CLI's bad-input path.

* every shipped scenario loads, and every number in a scenario (or vehicle) file carries a comment
  on its line (the house rule: every number cites its source or says ``# assumption``);
* bad input, whether in the scenario file or on the command line, ends ``mjlander run`` with exit
  code 2, one line on stderr naming the offending key, and no JSON report.

Bad scenarios are built from the text of assets/scenarios/droptest.toml, edited line by line.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mjlander import cli, scenario
from mjlander.paths import asset_path
from mjlander.plugins import PluginError
from mjlander.sim.simulation import Simulation

SCENARIOS = sorted(asset_path("scenarios").glob("*.toml"))
VEHICLE_FILES = sorted(asset_path().glob("*/vehicle.toml"))
DROPTEST = asset_path("scenarios", "droptest.toml").read_text()


# ---- every shipped scenario loads, every number is cited ------------------------------------------

def test_there_are_scenarios():
    assert {p.stem for p in SCENARIOS} >= {"droptest", "hover50", "pontani2023"}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenario_loads(path):
    sc = scenario.load(path)
    assert sc.name == path.stem, "the CLI finds a scenario by file name; keep [scenario] name equal"
    assert scenario.load(path.stem) == sc  # by name, through assets/scenarios


_NUM = (r"[+-]?(?:inf|nan|0x[0-9a-fA-F_]+|0o[0-7_]+|0b[01_]+|"
        r"(?:\d[\d_]*)(?:\.\d[\d_]*)?(?:[eE][+-]?\d[\d_]*)?)")
_NUMBER_LINE = re.compile(
    rf"^\s*(?P<key>[A-Za-z0-9_.-]+)\s*=\s*(?:{_NUM}|\[\s*{_NUM}(?:\s*,\s*{_NUM})*\s*,?\s*\])"
    r"\s*(?P<comment>#.*)?$")
_HEADER = re.compile(r'^\s*\[(?P<name>(?:[A-Za-z0-9_.-]|"[^"]*")+)\]\s*(?:#.*)?$')  # quoted keys too
_ARRAY_HEADER = re.compile(r'^\s*\[\[(?P<name>[A-Za-z0-9_.-]+)\]\]\s*(?:#.*)?$')  # [[faults]]


def _numeric_leaves(table: dict, prefix: str = "") -> set[str]:
    """Dotted names of every number and list of numbers in a parsed TOML table."""
    out = set()
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out |= _numeric_leaves(value, name)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):  # an array of tables: name[i]
                out |= _numeric_leaves(item, f"{name}[{i}]")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out.add(name)
        elif isinstance(value, list) and any(isinstance(v, (int, float)) and not isinstance(v, bool)
                                             for v in value):
            out.add(name)
    return out


def _number_lines(text: str) -> dict[str, tuple[int, str | None]]:
    """Dotted name -> (line number, comment or None) of every single-line ``key = number(s)``."""
    out, section, arrays = {}, "", {}
    for no, line in enumerate(text.splitlines(), start=1):
        if m := _ARRAY_HEADER.match(line):
            arrays[m["name"]] = arrays.get(m["name"], -1) + 1
            section = f"{m['name']}[{arrays[m['name']]}]"
        elif m := _HEADER.match(line):
            section = m["name"].replace('"', "")
        elif m := _NUMBER_LINE.match(line):
            name = f"{section}.{m['key']}" if section else m["key"]
            out[name] = (no, m["comment"])
    return out


def test_number_line_parser_sees_uncommented_numbers():
    """The checker below must be able to fail: it flags a bare number and a bare list."""
    text = "[a]\nx = 1.5  # assumption\ny = -2e-3\nz = [1, 2.0, 3]\nw = true\ns = \"7\"\n"
    lines = _number_lines(text)
    assert set(lines) == _numeric_leaves(tomllib.loads(text)) == {"a.x", "a.y", "a.z"}
    assert [n for n, (_, c) in lines.items() if c is None] == ["a.y", "a.z"]


def test_number_line_parser_reads_arrays_of_tables():
    text = "[[faults]]\nx = 1.0  # assumption\n[[faults]]\nx = 2.0\n[d.\"faults[1].x\"]\nlow = 1\n"
    lines = _number_lines(text)
    assert set(lines) == _numeric_leaves(tomllib.loads(text)) == {"faults[0].x", "faults[1].x",
                                                                  "d.faults[1].x.low"}
    assert [n for n, (_, c) in lines.items() if c is None] == ["faults[1].x", "d.faults[1].x.low"]


def _study_texts() -> list[tuple[str, str]]:
    """The fault study's scenarios (benchmarks/faults_study.py: shipped files with a fault)."""
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "faults_study.py"
    spec = importlib.util.spec_from_file_location("faults_study", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    return [(name, study.scenario_text(name)) for name in study.STUDY]


@pytest.mark.parametrize("path", SCENARIOS + VEHICLE_FILES + _study_texts(),
                         ids=lambda p: p[0] if isinstance(p, tuple) else f"{p.parent.name}/{p.name}")
def test_every_number_is_cited(path):
    name, text = path if isinstance(path, tuple) else (path.name, path.read_text())
    path = Path(name)
    lines = _number_lines(text)
    # every number tomllib sees sits on a 'key = number' line this checker reads (no multi-line
    # arrays or inline tables slipping numbers past it)
    assert _numeric_leaves(tomllib.loads(text)) == set(lines)
    uncited = [f"{path.name}:{no}: {name}" for name, (no, comment) in lines.items()
               if comment is None or not comment.lstrip("#").strip()]
    assert not uncited, "numbers without a citation or '# assumption' comment:\n" + "\n".join(uncited)


# ---- editing droptest.toml ------------------------------------------------------------------------

def set_key(text: str, section: str, key: str, value: str | None) -> str:
    """Set ``key = value`` (raw TOML text) in ``[section]`` ("" = top level), adding it if absent;
    ``value=None`` deletes the key, which must exist. A missing section is appended."""
    out, current, done = [], "", False
    key_re = re.compile(rf"^\s*{re.escape(key)}\s*=")
    for line in text.splitlines():
        header = _HEADER.match(line)
        if header:
            if current == section and not done and value is not None:
                out.append(f"{key} = {value}")
                done = True
            current = header["name"]
        elif current == section and key_re.match(line):
            if value is not None:
                out.append(f"{key} = {value}")
            done = True
            continue
        out.append(line)
    if not done:
        assert value is not None, f"[{section}] {key} not in the text"
        if current != section:
            out.append(f"[{section}]")
        out.append(f"{key} = {value}")
    return "\n".join(out) + "\n"


def drop_section(text: str, section: str) -> str:
    out, current = [], ""
    for line in text.splitlines():
        if header := _HEADER.match(line):
            current = header["name"]
        if current != section:
            out.append(line)
    assert len(out) < len(text.splitlines()), f"no [{section}] in the text"
    return "\n".join(out) + "\n"


def test_set_key_edits_only_its_section():
    text = set_key(DROPTEST, "sim", "timestep_s", "0.002")
    data = tomllib.loads(text)
    assert data["sim"]["timestep_s"] == 0.002
    assert data["sim"]["control_period_s"] == tomllib.loads(DROPTEST)["sim"]["control_period_s"]
    assert "timestep" not in tomllib.loads(set_key(DROPTEST, "sim", "timestep", "0.001"))["vehicle"]
    assert "timestep_s" not in tomllib.loads(set_key(DROPTEST, "sim", "timestep_s", None))["sim"]
    assert tomllib.loads(set_key(DROPTEST, "vehicle.jets", "noise", "false"))["vehicle"]["jets"] == {
        "noise": False}
    assert "controller" not in tomllib.loads(drop_section(DROPTEST, "controller"))


def rename(section: str, old: str, new: str):
    def edit(text):
        value = tomllib.loads(text)[section][old] if section else tomllib.loads(text)[old]
        return set_key(set_key(text, section, old, None), section, new, json.dumps(value))
    return edit


def setting(section: str, key: str, value: str | None):
    return lambda text: set_key(text, section, key, value)


# (id, edit of the droptest text, substrings the error line must contain)
BAD_FILES = [
    # unknown keys, top level and nested
    ("unknown-top-table", setting("simulation", "timestep_s", "0.001"), ["simulation:", "unknown key"]),
    ("unknown-top-key", setting("", "title", '"x"'), ["title:", "unknown key"]),
    ("unknown-sim-key", rename("sim", "timestep_s", "timestep"), ["sim.timestep:", "unknown key"]),
    ("unknown-scenario-key", setting("scenario", "title", '"x"'), ["scenario.title:"]),
    ("unknown-initial-key", setting("initial_state", "altitude", "2.0"), ["initial_state.altitude:"]),
    ("other-kind-key", setting("initial_state", "periapsis_altitude_m", "1.0"),
     ["initial_state.periapsis_altitude_m:", "not a key of kind 'surface_relative'"]),
    ("unknown-controller-key", setting("controller", "nam", '"none"'), ["controller.nam:"]),
    ("unknown-vehicle-key", setting("vehicle", "mass_kg", "1283.0"), ["vehicle.mass_kg:"]),
    ("unknown-vehicle-jets-key", setting("vehicle.jets", "thrust0", "200.0"),
     ["vehicle.jets.thrust0:"]),
    ("unknown-touchdown-key", setting("touchdown", "max_speed_mps", "1.0"),
     ["touchdown.max_speed_mps:"]),
    # a section given as a value
    ("section-not-a-table", lambda t: set_key(drop_section(t, "controller"), "", "controller",
                                              '"none"'), ["controller:", "table"]),
    ("subsection-not-a-table", setting("vehicle", "jets", "5"), ["vehicle.jets:", "table"]),
    # wrong types
    ("string-for-number", setting("sim", "timestep_s", '"0.001"'), ["sim.timestep_s:", "number"]),
    ("bool-for-number", setting("sim", "timestep_s", "true"), ["sim.timestep_s:", "number"]),
    ("nan-for-number", setting("sim", "timestep_s", "nan"), ["sim.timestep_s:", "finite"]),
    ("float-for-int", setting("environment", "degree", "30.5"), ["environment.degree:", "integer"]),
    ("bool-for-int", setting("environment", "degree", "true"), ["environment.degree:", "integer"]),
    ("int-for-bool", setting("environment", "rotation", "1"), ["environment.rotation:"]),
    ("number-for-string", setting("environment", "planet", "3"), ["environment.planet:", "string"]),
    ("short-vector", setting("initial_state", "velocity_enu_mps", "[0.0, 0.0]"),
     ["initial_state.velocity_enu_mps:"]),
    ("string-in-vector", setting("initial_state", "velocity_enu_mps", '[0.0, "a", 0.0]'),
     ["initial_state.velocity_enu_mps[1]:"]),
    ("vehicle-override-type", setting("vehicle", "propellant_kg", '"lots"'),
     ["vehicle.propellant_kg:"]),
    ("controller-params-not-table", setting("controller", "params", "3"), ["controller.params:"]),
    ("controller-name-not-string", setting("controller", "name", "3"), ["controller.name:"]),
    # required keys
    ("missing-timestep", setting("sim", "timestep_s", None), ["sim.timestep_s:", "missing"]),
    ("missing-planet", setting("environment", "planet", None), ["environment.planet:", "missing"]),
    ("missing-kind", setting("initial_state", "kind", None), ["initial_state.kind:", "missing"]),
    ("missing-model", setting("vehicle", "model", None), ["vehicle.model:"]),
    # out of range
    ("negative-timestep", setting("sim", "timestep_s", "-0.001"), ["sim.timestep_s:", "outside"]),
    ("tilt-200", setting("initial_state", "tilt_deg", "200.0"), ["initial_state.tilt_deg:", "outside"]),
    ("latitude-91", setting("initial_state", "latitude_deg", "91.0"), ["initial_state.latitude_deg:"]),
    ("zero-duration", setting("sim", "duration_s", "0.0"), ["sim.duration_s:", "outside"]),
    ("zero-thrust", setting("vehicle.main_engine", "thrust_N", "0.0"),
     ["vehicle.main_engine.thrust_N:", "outside"]),
    ("negative-propellant", setting("vehicle", "propellant_kg", "-1.0"), ["vehicle.propellant_kg:"]),
    ("order-above-degree", setting("environment", "order", "31"), ["environment.order:"]),
    # cross-field checks and names
    ("control-period-not-multiple", setting("sim", "control_period_s", "0.0015"),
     ["sim.control_period_s:", "integer multiple"]),
    ("control-period-below-timestep", setting("sim", "control_period_s", "0.0005"),
     ["sim.control_period_s:"]),
    ("unknown-integrator", setting("sim", "integrator", '"RK5"'), ["sim.integrator:", "RK5"]),
    ("unknown-stepping", setting("sim", "stepping", '"adaptive"'), ["sim.stepping:", "adaptive"]),
    ("implicit-multirate", setting("sim", "integrator", '"implicit"'),
     ["sim.integrator:", "multi-rate stepping"]),
    ("coarse-steps-zero", setting("sim", "coarse_steps_per_period", "0"),
     ["sim.coarse_steps_per_period:", ">= 1"]),
    ("step-beyond-stability-limit", lambda t: set_key(set_key(t, "sim", "integrator", '"RK4"'),
                                                      "sim", "timestep_s", "0.005"),
     ["sim.timestep_s:", "exceeds the stability limit 0.002769 s", "strut_1"]),
    ("unknown-initial-kind", setting("initial_state", "kind", '"hover"'),
     ["initial_state.kind:", "hover"]),
    ("unknown-planet", setting("environment", "planet", '"venus"'), ["environment.planet:", "venus"]),
    ("missing-vehicle-model", setting("vehicle", "model", '"no_such_lander"'),
     ["vehicle.model:", "no_such_lander"]),
    ("toml-syntax", setting("sim", "timestep_s", "= 0.001"), ["TOML syntax error", "line"]),
    ("unknown-controller-in-file", setting("controller", "name", '"no_such_controller"'),
     ["no_such_controller"]),
    ("unimportable-controller-in-file", setting("controller", "name", '"no_such_module_xyz:Ctl"'),
     ["no_such_module_xyz"]),
    ("unknown-controller-param", setting("controller.params", "bogus_gain", "1.0"),
     ["controller 'none'", "bogus_gain"]),
    ("camera-without-a-patch", setting("sensors.camera", "enabled", "true"),
     ["sensors.camera:", "terrain.kind 'slope', 'heightfield' or 'planet'", "'flat'"]),
    ("camera-image-size", lambda t: set_key(setting("sensors.camera", "enabled", "true")(t),
                                            "sensors.camera", "width", "0"),
     ["sensors.camera:", "width and height need 1..1024"]),
]
CONTROLLER_CASES = {"unknown-controller-in-file", "unimportable-controller-in-file",
                    "unknown-controller-param"}


def run_cli(argv, tmp_path, capsys):
    report = tmp_path / "r.json"
    rc = cli.main(["run", *argv, "--json", str(report)])
    out, err = capsys.readouterr()
    return rc, out, err, report


def assert_bad_input(rc, out, err, report, must_contain):
    assert rc == 2, (rc, out, err)
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), f"want one error line, got {err!r}"
    assert lines[0].startswith("mjlander: error: "), lines[0]
    for text in must_contain:
        assert text in lines[0], f"{text!r} not in {lines[0]!r}"
    assert out == ""
    assert not report.exists()
    assert not list(report.parent.glob(f".{report.name}*")), "temporary report left behind"


@pytest.mark.slow
@pytest.mark.parametrize("case_id, edit, must_contain", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_bad_scenario_file(case_id, edit, must_contain, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    text = edit(DROPTEST)
    assert text != DROPTEST
    path.write_text(text)
    rc, out, err, report = run_cli([str(path)], tmp_path, capsys)
    # scenario errors name the file; controller-resolution errors (PluginError) name the controller
    where = [] if case_id in CONTROLLER_CASES else [str(path)]
    assert_bad_input(rc, out, err, report, [*must_contain, *where])
    with pytest.raises((scenario.ScenarioError, PluginError)):  # the documented errors, no others
        Simulation(scenario.load(path))


def test_missing_scenario_file(tmp_path, capsys):
    path = tmp_path / "nope.toml"
    rc, out, err, report = run_cli([str(path)], tmp_path, capsys)
    assert_bad_input(rc, out, err, report, [str(path), "not found"])


def test_unknown_scenario_name(tmp_path, capsys):
    rc, out, err, report = run_cli(["no_such_scenario"], tmp_path, capsys)
    assert_bad_input(rc, out, err, report, ["no_such_scenario", "not found"])


BAD_OPTIONS = [
    ("duration-zero", ["--duration", "0"], ["--duration"]),
    ("duration-negative", ["--duration", "-1"], ["--duration"]),
    ("duration-nan", ["--duration", "nan"], ["--duration"]),
    ("duration-inf", ["--duration", "inf"], ["--duration"]),
    ("duration-huge", ["--duration", "2e6"], ["--duration"]),
    ("seed-negative", ["--seed", "-1"], ["--seed"]),
    ("controller-unknown", ["--controller", "no_such_controller"], ["no_such_controller"]),
    ("controller-module-missing", ["--controller", "no_such_module_xyz:Ctl"], ["no_such_module_xyz"]),
    ("controller-file-missing", ["--controller", "no_such_file.py:Ctl"], ["no_such_file.py"]),
    ("controller-not-a-controller", ["--controller", "mjlander_controllers.api:VehicleInfo"],
     ["mjlander_controllers.api:VehicleInfo", "reset() and step()"]),
]


@pytest.mark.parametrize("case_id, options, must_contain", BAD_OPTIONS, ids=[c[0] for c in BAD_OPTIONS])
def test_bad_option(case_id, options, must_contain, tmp_path, capsys):
    path = tmp_path / "droptest.toml"
    path.write_text(DROPTEST)
    rc, out, err, report = run_cli([str(path), *options], tmp_path, capsys)
    assert_bad_input(rc, out, err, report, must_contain)


@pytest.mark.slow
def test_good_input_runs_and_writes_report(tmp_path, capsys):
    """The same harness with the unedited file: exit 0 and a report (so the checks above can fail)."""
    path = tmp_path / "droptest.toml"
    path.write_text(DROPTEST)
    rc, out, err, report = run_cli([str(path), "--duration", "0.2", "--seed", "3"], tmp_path, capsys)
    assert rc == 0, err
    assert err == ""
    data = json.loads(report.read_text())
    assert data["outcome"] == "timeout" and data["seed"] == 3
    assert data["sim_time_s"] == pytest.approx(0.2, abs=1e-9)
    assert str(report) in out


@pytest.mark.slow
def test_cli_process_exit_code_on_bad_input(tmp_path):
    """The real exit path: ``python -m mjlander.cli`` returns 2 to the shell."""
    path = tmp_path / "bad.toml"
    path.write_text(rename("sim", "timestep_s", "timestep")(DROPTEST))
    report = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, "-m", "mjlander.cli", "run", str(path), "--json", str(report)],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith("mjlander: error: ") and "sim.timestep:" in proc.stderr
    assert not report.exists()


ZEM_ZEV = asset_path("scenarios", "baseline_peregrine_zem_zev.toml").read_text()
HAZARD = "\n[controller.params.hazard]\ngate_height_m = 60.0             # assumption\n"


def test_hazard_detection_without_a_lidar_is_bad_input(tmp_path, capsys):
    """``[controller.params.hazard]`` without ``[sensors.lidar]`` enabled: exit 2 before any run,
    one line naming the key; the same file with the lidar on loads (so the check can fail)."""
    path = tmp_path / "no_lidar.toml"
    path.write_text(ZEM_ZEV + HAZARD)
    rc, out, err, report = run_cli([str(path)], tmp_path, capsys)
    assert_bad_input(rc, out, err, report, [str(path), "controller.params.hazard:", "[sensors.lidar]"])
    path.write_text(ZEM_ZEV + HAZARD + "\n[sensors.lidar]\nenabled = true\n")
    assert scenario.load(path).controller.params["hazard"] == {"gate_height_m": 60.0}

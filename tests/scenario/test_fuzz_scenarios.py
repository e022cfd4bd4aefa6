"""Generated scenario files (hypothesis): values and structure mutated from droptest.toml, and
now and then bytes. Whatever the file, ``mjlander run`` exits 0, 1 or 2, never with a traceback;
on 2 it prints one line and writes nothing; otherwise it writes one whole report and nothing else.

Bounded for CI: a fixed number of derandomized examples, each run stopped by ``--duration 0.02``,
and the keys that set the cost of a run (step, control period, settling, heightfield size) drawn
from small sets that keep one run under a second. Everything else is drawn freely.
"""

from __future__ import annotations

import pytest

import json
import math
import tempfile
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjlander import cli
from mjlander.paths import asset_path

BASE = tomllib.loads(asset_path("scenarios", "droptest.toml").read_text())
EXAMPLES = 600

# keys a run's cost grows with: drawn from bounded sets (bad values included)
BOUNDED = {
    ("sim", "timestep_s"): [0.001, 0.002, 0.0005, 0.0, -0.001, 0.2, math.nan, "0.001", True],
    ("sim", "control_period_s"): [0.05, 0.01, 0.0015, 0.0, -1.0, 11.0, math.inf, [0.05]],
    ("sim", "settle_time_s"): [0.0, 0.5, -1.0, 61.0, math.nan, "3"],
    ("terrain", "resolution"): [3, 51, 2, 2002, -1, 1.5, "51"],
}
KEYS = {  # section -> keys to mutate (the schema's, plus a stranger)
    "scenario": ["name", "description", "reference", "title"],
    "vehicle": ["model", "propellant_kg", "jdot_torque", "landing_gear", "main_engine", "jets",
                "despin", "aero", "mass_kg"],
    "environment": ["planet", "gravity_model", "degree", "order", "rotation", "mu_m3ps2",
                    "gravity_gradient_torque", "atmosphere", "g"],
    "initial_state": ["kind", "latitude_deg", "longitude_deg", "altitude_m", "velocity_enu_mps",
                      "tilt_deg", "tilt_azimuth_deg", "omega_body_degps", "periapsis_altitude_m",
                      "apoapsis_altitude_m", "position_x_r_theta", "euler_psi_theta_phi_deg"],
    "controller": ["name", "params"],
    "sim": ["timestep_s", "integrator", "control_period_s", "duration_s", "settle_time_s",
            "stepping", "coarse_integrator"],
    "touchdown": ["max_vertical_speed_mps", "max_tilt_deg", "tipped_tilt_deg", "bogus"],
    "terrain": ["kind", "size_m", "slope_deg", "resolution", "crater_count", "rock_count"],
    "sensors": ["model", "angular_rate", "position_sigma_m", "attitude_sigma_rad", "params"],
    "dispersions": ["initial_state", "sim", "controller", "x"],
}
NAMES = ["none", "hover_descent", "pontani2023", "no_such", "this:X", "evil.py:Evil", "", ":",
         "../x.py:Y", "mjlander_controllers.api:VehicleInfo", "peregrine", "canuto4000", "LP165P",
         "point_mass", "mars_constants", "/etc/passwd", "../..", "moon", "mars", "flat", "slope",
         "heightfield", "surface_relative", "orbit_periapsis", "cylindrical", "RK4", "gaussian",
         "cortes2021", "normal", "uniform", "sphere", "pontani2023.toml", "fixed", "multirate",
         "x\n\x1b[31my"]

text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(-1e4, 1e4), st.integers(-10 ** 30, 10 ** 30), st.integers(-5, 200))
scalars = st.one_of(numbers, st.booleans(), text, st.sampled_from(NAMES))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.sampled_from(NAMES[:12] + ["kind", "sigma",
                                                                             "low", "high"]),
                                                 inner, max_size=3)), max_leaves=6)


def plausible(v):
    """A value of the kind the key holds, of a moderate size (so that half the files fly)."""
    if isinstance(v, bool):
        return st.booleans()
    if isinstance(v, (int, float)):
        bound = max(2.0 * abs(v), 1.0)
        return st.integers(-int(bound), int(bound)) if isinstance(v, int) else st.floats(
            -bound, bound)
    if isinstance(v, list):
        return st.lists(st.floats(-10.0, 10.0), min_size=len(v), max_size=len(v))
    return st.one_of(st.sampled_from(NAMES), st.floats(0.0, 100.0), st.booleans())


@st.composite
def scenarios(draw) -> bytes:
    data = json.loads(json.dumps(BASE))  # a deep copy
    for _ in range(draw(st.sampled_from([1, 1, 2, 3, 4]))):
        section = draw(st.sampled_from(sorted(KEYS)))
        key = draw(st.sampled_from(KEYS[section]))
        action = draw(st.sampled_from(["set", "set", "set", "drop", "drop-section", "scalar"]))
        if action == "drop-section":
            data.pop(section, None)
        elif action == "scalar":
            data[section] = draw(scalars)
        else:
            table = data.setdefault(section, {}) if isinstance(data.get(section, {}), dict) else {}
            if action == "drop":
                table.pop(key, None)
            else:
                table[key] = draw(st.sampled_from(BOUNDED[(section, key)])
                                  if (section, key) in BOUNDED else
                                  st.one_of(plausible(table.get(key)), values))
    raw = to_toml(data).encode()
    if draw(st.integers(0, 9)) == 0:  # now and then, damage the bytes
        i = draw(st.integers(0, len(raw)))
        raw = raw[:i] + draw(st.binary(max_size=3)) + raw[i + draw(st.integers(0, 3)):]
    return raw


def to_toml(data: dict) -> str:
    """TOML text for a table of tables, scalars and lists (keys quoted, strings escaped)."""
    lines: list[str] = []

    def emit(prefix: str, table: dict) -> None:
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f"{key(k)} = {value(v)}" for k, v in table.items() if k not in subs)
        for k, v in subs.items():
            emit(f"{prefix}.{key(k)}" if prefix else key(k), v)

    emit("", data)
    return "\n".join(lines) + "\n"


def key(k: str) -> str:
    return json.dumps(k, ensure_ascii=False)


def value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, str)):
        return str(v) if isinstance(v, int) else json.dumps(v, ensure_ascii=False)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(value(x) for x in v) + "]"
    return "{" + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + "}"


def test_to_toml_round_trips_the_base_scenario():
    assert tomllib.loads(to_toml(BASE)) == BASE


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])  # capsys: read each time
@given(raw=scenarios())
def test_any_scenario_file_exits_0_1_or_2_with_a_whole_report_or_none(raw, capsys):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "s.toml").write_bytes(raw)
        report = folder / "r.json"
        rc = cli.main(["run", str(folder / "s.toml"), "--duration", "0.02", "--json", str(report)])
        out, err = capsys.readouterr()
        assert rc in (0, 1, 2), (rc, err)
        assert "\x1b" not in out + err
        if rc == 2:
            assert len(err.splitlines()) == 1 and err.startswith("mjlander: error: "), err
            assert sorted(p.name for p in folder.iterdir()) == ["s.toml"]
        else:
            assert sorted(p.name for p in folder.iterdir()) == ["r.json", "s.toml"]
            assert json.loads(report.read_text())["outcome"] in (
                "landed", "hard_landing", "crashed", "tipped_over", "timeout", "error")


# ---- the newer tables: [[faults]], [terrain] of kind planet, [target], dispersion specs ----------

from mjlander.scenario.faults import KINDS as FAULT_KINDS  # noqa: E402

EXTENDED_EXAMPLES = 200
FAULT_TARGETS = ["jets", "jet_01", "jet_12", "jet_99", "engines", "main_engine", "engine_2",
                 "gimbal", "vehicle", "all", "position", "velocity", "attitude", "rate", "", "x"]
FAULT_KEYS = ["target", "start_s", "start_altitude_m", "start_phase", "delay_s", "duration_s",
              "magnitude", "vector", "probability", "pick_one", "bogus"]
PLANET_TERRAIN = {  # key -> values (in range, out of it, of the wrong type); cost-bounded sets
    "kind": ["planet", "planet", "flat", "heightfield", "slope", "moon"],
    "crater_density_scale": [0.0, 0.5, 10.0, 10.5, -1.0, math.nan, "1"],
    "crater_diameter_min_m": [2.0, 0.5, 40.0, 0.1, 1e4],
    "crater_diameter_max_m": [40.0, 100.0, 1.0, 101.0, math.inf],
    "rock_abundance": [0.0, 0.05, 0.5, 1e-300, 0.6],
    "size_m": [24.0, 1.0, 100.0, 101.0],
    "resolution": [3, 51, 97, 401, 402, 2],
    "seed": [0, 1, -1, 2 ** 70],
    "crater_count": [6, 50],
    "load_altitude_m": [300.0, 50.0, 1e6],
}
DISPERSED = ["initial_state.altitude_m", "faults[0].start_s", "faults[0].magnitude",
             "faults[0].vector", "faults[1].duration_s", "target.latitude_deg",
             "target.longitude_deg", "terrain.crater_density_scale", "sim.duration_s", "x.y"]
fault_values = st.one_of(st.sampled_from([0.0, 0.5, 1.0, 2.0, -1.0, 1e6, math.inf, math.nan]),
                         st.floats(-10.0, 10.0), st.integers(-2, 5),
                         st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
                         st.booleans(), st.sampled_from(FAULT_TARGETS), values)


@st.composite
def fault_tables(draw) -> list:
    out = []
    for _ in range(draw(st.integers(0, 3))):
        table = {"kind": draw(st.sampled_from(list(FAULT_KINDS) + ["bogus"]))}
        for k in draw(st.lists(st.sampled_from(FAULT_KEYS), max_size=4, unique=True)):
            table[k] = draw(st.sampled_from(FAULT_TARGETS)) if k == "target" else draw(fault_values)
        if draw(st.integers(0, 9)) == 0:
            table = draw(values)  # not a table at all
        out.append(table)
    return out


@st.composite
def extended_scenarios(draw) -> bytes:
    data = json.loads(json.dumps(BASE))
    if draw(st.booleans()):
        data["faults"] = draw(fault_tables())
    if draw(st.booleans()):
        data["target"] = draw(st.one_of(
            st.fixed_dictionaries({"site": st.sampled_from(["jezero", "shackleton", "x", ""])}),
            st.fixed_dictionaries({"latitude_deg": numbers, "longitude_deg": numbers},
                                  optional={"height_m": numbers, "site": text})))
    if draw(st.booleans()):
        terrain = data.setdefault("terrain", {})
        for k in draw(st.lists(st.sampled_from(sorted(PLANET_TERRAIN)), max_size=5, unique=True)):
            terrain[k] = draw(st.sampled_from(PLANET_TERRAIN[k]))
    if draw(st.booleans()):
        disp = data.setdefault("dispersions", {})
        for path in draw(st.lists(st.sampled_from(DISPERSED), min_size=1, max_size=3, unique=True)):
            spec = {"kind": draw(st.sampled_from(["normal", "uniform", "sphere", "beta"]))}
            for k in draw(st.lists(st.sampled_from(["sigma", "mean", "low", "high", "bogus"]),
                                   max_size=4, unique=True)):
                spec[k] = draw(st.one_of(st.sampled_from([0.0, 1.0, -1.0, 100.0, math.nan,
                                                          math.inf, -math.inf]), numbers))
            disp[path] = spec
    return to_toml(data).encode()


@pytest.mark.slow
@settings(max_examples=EXTENDED_EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(raw=extended_scenarios())
def test_faults_terrain_target_and_dispersions_exit_0_1_or_2(raw, capsys):
    test_any_scenario_file_exits_0_1_or_2_with_a_whole_report_or_none.hypothesis.inner_test(
        raw=raw, capsys=capsys)

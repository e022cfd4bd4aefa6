"""The scenario key reference cannot drift: every field of every scenario dataclass is documented
in its docstring, every key the loader accepts in a table is on the page (and no other), and
docs/scenario-keys.md is what docs/make_scenario_reference.py generates."""

from __future__ import annotations

import copy
import dataclasses
import importlib.util
import re
import typing

import pytest

from mjlander.scenario import faults
from mjlander.scenario import initial
from mjlander import scenario
from mjlander.scenario import loading
from mjlander.paths import asset_path, project_root

_spec = importlib.util.spec_from_file_location(
    "make_scenario_reference", project_root() / "docs" / "make_scenario_reference.py")
ref = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref)

CLASSES = [cls for _, cls, _ in ref.SECTIONS]


def _reachable(cls: type, seen: set) -> set:
    """The dataclasses a scenario is built of, from the Scenario's type hints down."""
    if cls in seen or not dataclasses.is_dataclass(cls):
        return seen
    seen.add(cls)
    hints = typing.get_type_hints(cls, {**vars(scenario), **vars(faults)})
    for hint in hints.values():
        for arg in (hint, *typing.get_args(hint)):
            if isinstance(arg, type):
                _reachable(arg, seen)
    return seen


def test_every_dataclass_of_a_scenario_has_its_section():
    from mjlander.scenario.sites import Site  # [target]: its keys are listed by hand (TARGET_KEYS)

    assert _reachable(scenario.Scenario, set()) - {Site} <= set(CLASSES)
    assert set(ref.INITIAL_KINDS) <= set(CLASSES) and len(ref.INITIAL_KINDS) == 3


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_documented_in_its_docstring(cls):
    missing, extra = ref.fields_documented(cls)
    assert not missing, f"{cls.__name__}: fields without an 'Attributes:' entry: {missing}"
    assert not extra, f"{cls.__name__}: 'Attributes:' entries that are no field: {extra}"
    _, entries = ref.split_docstring(cls)
    assert all(len(text) > 5 for text in entries.values()), entries


def test_an_undocumented_field_is_caught():
    @dataclasses.dataclass(frozen=True)
    class Sim(scenario.SimSettings):
        """Sim with one key more.

        Attributes:
            timestep_s: documented.
        """

        new_key_s: float = 0.0

    missing, _ = ref.fields_documented(Sim)
    assert "new_key_s" in missing and "control_period_s" in missing


# (section of the page, shipped scenario whose table is probed, where the unknown key goes)
PROBES = [
    ("scenario", "hover50", ("scenario",)),
    ("vehicle", "hover50", ("vehicle",)),
    ("vehicle.main_engine", "hover50", ("vehicle", "main_engine")),
    ("vehicle.jets", "hover50", ("vehicle", "jets")),
    ("vehicle.despin", "hover50", ("vehicle", "despin")),
    ("vehicle.aero", "hover50", ("vehicle", "aero")),
    ("environment", "hover50", ("environment",)),
    ("environment.atmosphere", "hover50", ("environment", "atmosphere")),
    ('initial_state (kind = "orbit_periapsis")', "pontani2023", ("initial_state",)),
    ('initial_state (kind = "surface_relative")', "hover50", ("initial_state",)),
    ('initial_state (kind = "cylindrical")', "cortes2021", ("initial_state",)),
    ("controller", "hover50", ("controller",)),
    ("sim", "hover50", ("sim",)),
    ("touchdown", "hover50", ("touchdown",)),
    ("terrain", "hover50", ("terrain",)),
    ("sensors", "hover50", ("sensors",)),
    ("sensors.imu", "hover50", ("sensors", "imu")),
    ("sensors.star_tracker", "hover50", ("sensors", "star_tracker")),
    ("sensors.altimeter", "hover50", ("sensors", "altimeter")),
    ("sensors.velocimeter", "hover50", ("sensors", "velocimeter")),
    ("sensors.lidar", "hover50", ("sensors", "lidar")),
    ("sensors.camera", "hover50", ("sensors", "camera")),
    ("dispersions.PATH", "hover50", ("dispersions", "sim", "settle_time_s")),
    ("[[faults]]", "hover50", ("faults", 0)),
    ("target", "hover50", ("target",)),
]


def documented_keys(section: str) -> set[str]:
    if section == "target":
        return set(ref.TARGET_KEYS)
    (cls, shown), = [(c, s) for name, c, s in ref.SECTIONS if name == section]
    names = {f.name for f in ref.keys(cls, shown)}
    return names | ({"kind"} if cls in ref.INITIAL_KINDS else set())


def accepted_keys(name: str, where: tuple, monkeypatch) -> set[str]:
    """The keys the loader allows in that table, read from its error for an unknown one."""
    path = asset_path("scenarios", f"{name}.toml")
    real = loading._read_toml
    data = copy.deepcopy(real(path))
    table = data
    fill = {"faults": [{"kind": "propellant_leak", "magnitude": 0.1}],
            "dispersions": {"sim": {"settle_time_s": {"kind": "normal", "sigma": 0.1}}},
            "target": {"site": "apollo11"}}
    for key in where:
        if isinstance(table, dict) and key not in table:
            table[key] = copy.deepcopy(fill.get(key, {}))
        table = table[key]
    table["zz_unknown"] = 1.0
    monkeypatch.setattr(loading, "_read_toml", lambda p: data if p == path else real(p))
    with pytest.raises(scenario.ScenarioError) as exc:
        scenario.load(name)
    match = re.search(r"zz_unknown: (?:unknown key|not a key of kind .*) \(allowed: ([^)]*)\)",
                      str(exc.value))
    assert match, str(exc.value)
    return set(match.group(1).split(", "))


@pytest.mark.parametrize("section, name, where", PROBES, ids=[p[0] for p in PROBES])
def test_the_page_lists_exactly_the_keys_the_loader_accepts(section, name, where, monkeypatch):
    assert accepted_keys(name, where, monkeypatch) == documented_keys(section)


def test_every_section_is_probed():
    assert {p[0] for p in PROBES} == {name for name, _, _ in ref.SECTIONS} | {"target"}


def test_units_follow_the_names():
    assert ref.unit("thrust0_N") == "N" and ref.unit("omega_body_degps") == "deg/s"
    assert ref.unit("density0_kgpm3") == "kg/m³" and ref.unit("torque_Nm") == "N m"
    assert ref.unit("friction") == ""


def test_docs_scenario_keys_md_is_current():
    assert ref.OUT.read_text() == ref.render(), "run: python docs/make_scenario_reference.py"

"""Scenario files -> a validated `Scenario`: a scenario found by name or path, its tables read
through the binder (`mjlander.scenario.binding`) into the schema (`mjlander.scenario.schema`), the
checks across keys (`validate`), the files a scenario names by path kept inside its folder, and
dispersed values applied (`apply_values`).

Bad input raises `ScenarioError` with one line naming the file and the key.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
from pathlib import Path
from typing import Any

from mjlander.fileio import mjcf_files
from mjlander.paths import asset_path
from mjlander.registry import INITIAL_STATES, SENSOR_MODELS
from mjlander.scenario import sites
from mjlander.scenario.binding import ScenarioError, _build, _check_keys, _deep_merge, _read_toml, _typed
from mjlander.scenario.dispersions import locate, parse_dispersions, set_path
from mjlander.scenario.faults import check as check_fault, parse as parse_faults
from mjlander.scenario.schema import (ATMOSPHERES, HEIGHTFIELD_ONLY, INTEGRATORS,
                                      MULTIRATE_INTEGRATORS, STEPPINGS, TARGET_RANGES, TERRAINS,
                                      ControllerSpec, Environment, InitialState, Scenario,
                                      SimSettings, Terrain, TouchdownLimits, Vehicle)
from mjlander.scenario.sensors import Sensors
from mjlander.scenario.sites import Site


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario name (``hover50``) resolves to ``assets/scenarios/hover50.toml``; else a path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return asset_path("scenarios", f"{name_or_path}.toml")


def shipped() -> dict[str, str]:
    """The shipped scenarios (``assets/scenarios/*.toml``): name -> its ``[scenario] description``."""
    return {path.stem: _read_toml(path).get("scenario", {}).get("description", "")
            for path in sorted(asset_path("scenarios").glob("*.toml"))}


def shipped_text(name: str) -> str:
    """The TOML text of the shipped scenario ``name`` (``mjlander scenario show``)."""
    from mjlander.terminal import did_you_mean

    names = shipped()
    if name not in names:
        raise ScenarioError(f"scenario '{name}' not shipped: {did_you_mean(name, names)}the shipped "
                            f"scenarios are {', '.join(names)}")
    return asset_path("scenarios", f"{name}.toml").read_text(encoding="utf-8")


def load(name_or_path: str | Path) -> Scenario:
    """The scenario of a shipped name (``hover50``) or a .toml path: read, each table bound and
    checked, then `validate`d."""
    path = scenario_path(name_or_path)
    if not path.is_file() and path.parent == asset_path("scenarios"):
        from mjlander.terminal import did_you_mean

        raise ScenarioError(f"scenario '{name_or_path}' not found: "
                            f"{did_you_mean(str(name_or_path), shipped())}the shipped scenarios are "
                            f"{', '.join(shipped())}; or give a path to a .toml file")
    data = _read_toml(path)
    where = str(path)
    _check_keys(data, {"scenario", "vehicle", "environment", "initial_state", "controller", "sim",
                       "touchdown", "terrain", "sensors", "dispersions", "faults", "target"},
                "", where)
    for section, table in data.items():
        if not isinstance(table, dict) and section != "faults":
            raise ScenarioError(f"{where}: {section}: expected a table ([{section}]), got {table!r}")
    head = data.get("scenario", {})
    _check_keys(head, {"name", "description", "reference"}, "scenario", where)
    merged = _vehicle_table(data.get("vehicle", {}), where)
    controller = _controller(data.get("controller", {}), where)
    sc = Scenario(
        name=_typed(head.get("name", path.stem), str, "scenario.name", where),
        reference=_typed(head.get("reference", ""), str, "scenario.reference", where),
        description=_typed(head.get("description", ""), str, "scenario.description", where),
        vehicle=_build(Vehicle, merged, "vehicle", where),
        environment=_build(Environment, data.get("environment", {}), "environment", where),
        initial_state=_initial_state(data.get("initial_state", {}), where),
        controller=controller,
        sim=_build(SimSettings, data.get("sim", {}), "sim", where),
        touchdown=_build(TouchdownLimits, data.get("touchdown", {}), "touchdown", where),
        terrain=_build(Terrain, data.get("terrain", {}), "terrain", where),
        sensors=_build(Sensors, data.get("sensors", {}), "sensors", where),
        source=where,
    )
    if sc.terrain.kind == "planet":
        for key in HEIGHTFIELD_ONLY:
            if key in data.get("terrain", {}):
                raise ScenarioError(f"{where}: terrain.{key}: not a key of kind 'planet' (it draws "
                                    "craters and rocks from crater_density_scale, rock_abundance "
                                    "and their diameter ranges)")
    sc = dataclasses.replace(sc, faults=parse_faults(data.get("faults", []), where))
    if "target" in data:
        sc = dataclasses.replace(sc, target=_target(data["target"], sc.environment.planet, where))
    sc = dataclasses.replace(sc, dispersions=parse_dispersions(data.get("dispersions", {}), sc, where))
    sc = dataclasses.replace(sc, environment=_gravity_field(sc.environment, where))
    _check_reference(sc, where)
    validate(sc, where)
    return sc


def _vehicle_table(table: dict, where: str) -> dict:
    """``[vehicle]`` over the ``vehicle.toml`` of the vehicle it names (a shipped one, or a folder
    of the scenario's own, kept as its resolved path)."""
    vehicle_table = dict(table)
    model = vehicle_table.get("model")
    if not isinstance(model, str):
        raise ScenarioError(f"{where}: vehicle.model: required string (e.g. 'peregrine')")
    if _is_path(model):  # a vehicle folder of the scenario's own
        vehicle_table["model"] = model = str(local_path(where, "vehicle.model", model))
    vehicle_file = asset_path(model, "vehicle.toml")
    if not os.path.lexists(vehicle_file):
        raise ScenarioError(f"{where}: vehicle.model: no vehicle '{model}' ({vehicle_file} missing)")
    if not vehicle_file.resolve().is_relative_to(vehicle_file.parent.resolve()):
        raise ScenarioError(f"{where}: vehicle.model: {vehicle_file} is a symlink out of its "
                            "folder; not read")
    base = _read_toml(vehicle_file).get("vehicle", {})
    if not isinstance(base, dict):
        raise ScenarioError(f"{vehicle_file}: vehicle: expected a table ([vehicle])")
    return _deep_merge(base, vehicle_table)


def _controller(controller: dict, where: str) -> ControllerSpec:
    """``[controller]``: a name and a table of parameters."""
    _check_keys(controller, {"name", "params"}, "controller", where)
    if not isinstance(controller.get("name"), str):
        raise ScenarioError(f"{where}: controller.name: required string")
    if not isinstance(controller.get("params", {}), dict):
        raise ScenarioError(f"{where}: controller.params: expected a table")
    return ControllerSpec(controller["name"], dict(controller.get("params", {})))


def _check_reference(sc: Scenario, where: str) -> None:
    """The table ``[scenario] reference`` names reads as a reference table
    (`mjlander.scenario.references`)."""
    if (ref := reference_path(sc)) is not None:
        from mjlander.scenario.references import ReferenceTableError, load as load_reference

        try:
            load_reference(ref)
        except ReferenceTableError as exc:
            raise ScenarioError(f"{where}: scenario.reference: {exc}") from None


def _is_path(value: str) -> bool:
    """An asset key's value that is a path (of the scenario's own), not a shipped asset's name."""
    return "/" in value or "\\" in value or value.startswith(".") or Path(value).suffix != ""


def local_path(where: str, key: str, value: str) -> Path:
    """A file or folder a scenario names by path: relative to the scenario's folder, and inside it
    once symlinks are followed (a scenario file may name the shipped assets and its own files,
    nothing else)."""
    base = Path(where).resolve().parent
    path = (base / value).resolve()
    if not path.is_relative_to(base):
        raise ScenarioError(f"{where}: {key}: '{value}' is outside the scenario's folder {base} "
                            "(a scenario names shipped assets or files under its own folder)")
    return path


def gravity_models() -> list[str]:
    """The gravity fields a scenario may name: the coefficient and constants files shipped in
    assets/gravity (by stem), ``none`` and ``point_mass``."""
    shipped = [p.stem for p in asset_path("gravity").iterdir() if p.suffix in (".cof", ".txt")]
    return sorted(shipped) + ["none", "point_mass"]


def _gravity_field(env: "Environment", where: str) -> "Environment":
    """``environment.gravity_model``: a shipped field's name, or a ``.cof`` / SHADR ``.txt`` file
    under the scenario's folder (kept as its resolved path)."""
    name = env.gravity_model
    if not _is_path(name):
        if name not in gravity_models():
            raise ScenarioError(f"{where}: environment.gravity_model: '{name}' not one of "
                                f"{gravity_models()} (or a .cof/.txt file beside the scenario)")
        return env
    path = local_path(where, "environment.gravity_model", name)
    if path.suffix not in (".cof", ".txt") or not path.is_file():
        raise ScenarioError(f"{where}: environment.gravity_model: no .cof or .txt file {path}")
    return dataclasses.replace(env, gravity_model=str(path))


@contextlib.contextmanager
def keyed(source: str, key: str):
    """Errors raised while the plant is built from the scenario of file ``source`` (a model that
    does not compile, a field file that cannot be read, an initial state that is not finite) as
    the one-line ScenarioError of ``key``; an error naming its ``parameter`` is that sibling key's
    (``environment.degree`` for a gravity field's truncation)."""
    try:
        yield
    except ScenarioError:
        raise
    except (ValueError, KeyError, OSError) as exc:
        if getattr(exc, "parameter", None):
            key = f"{key.rpartition('.')[0]}.{exc.parameter}"
        text = " ".join(str(exc).split())
        raise ScenarioError(f"{source}: {key}: {text}") from None


def validate(sc: Scenario, where: str) -> None:
    """Cross-field checks that a single key's type and range cannot express."""
    _check_sim(sc, where)
    problem = sc.initial_state.problem()
    if problem:
        raise ScenarioError(f"{where}: initial_state.{problem}")
    if sc.target is not None:
        check_target(sc.target, where)
    _check_environment(sc, where)
    if sc.vehicle.landing_gear not in ("compliant", "rigid"):
        raise ScenarioError(f"{where}: vehicle.landing_gear: '{sc.vehicle.landing_gear}' not one of "
                            "('compliant', 'rigid')")
    _check_terrain(sc, where)
    _check_sensors(sc, where)
    for i, fault in enumerate(sc.faults):
        check_fault(fault, f"faults[{i}]", where)
    _check_scene(sc, where)


def _check_sim(sc: Scenario, where: str) -> None:
    """``[sim]``: the integrators and stepping named, the control period a whole number of steps."""
    if sc.sim.integrator not in INTEGRATORS:
        raise ScenarioError(f"{where}: sim.integrator: '{sc.sim.integrator}' not one of {INTEGRATORS}")
    if sc.sim.stepping not in STEPPINGS:
        raise ScenarioError(f"{where}: sim.stepping: '{sc.sim.stepping}' not one of {STEPPINGS}")
    if sc.sim.stepping == "multirate":
        for key in ("integrator", "coarse_integrator"):
            if getattr(sc.sim, key) not in MULTIRATE_INTEGRATORS:
                raise ScenarioError(f"{where}: sim.{key}: '{getattr(sc.sim, key)}' not one of "
                                    f"{MULTIRATE_INTEGRATORS} (multi-rate stepping)")
    if sc.sim.coarse_steps_per_period < 1:
        raise ScenarioError(f"{where}: sim.coarse_steps_per_period: must be >= 1, got "
                            f"{sc.sim.coarse_steps_per_period}")
    ratio = sc.sim.control_period_s / sc.sim.timestep_s
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ScenarioError(
            f"{where}: sim.control_period_s: {sc.sim.control_period_s} is not an integer multiple "
            f"of sim.timestep_s {sc.sim.timestep_s}")


def _check_environment(sc: Scenario, where: str) -> None:
    """``[environment]``: a known planet and atmosphere, ``mu_m3ps2`` only for a point mass, the
    field's truncation."""
    from mjlander.plant.planets import PLANETS  # local: planets is cheap, keeps this module's imports minimal

    if sc.environment.planet not in PLANETS:
        raise ScenarioError(f"{where}: environment.planet: '{sc.environment.planet}' not one of "
                            f"{sorted(PLANETS)}")
    env = sc.environment
    if env.mu_m3ps2 > 0.0 and env.gravity_model != "point_mass":
        raise ScenarioError(f"{where}: environment.mu_m3ps2: only for gravity_model = 'point_mass' "
                            f"(got '{env.gravity_model}', whose file sets mu)")
    if env.degree < 0 or env.order < 0 or env.order > env.degree:
        raise ScenarioError(f"{where}: environment.order: need 0 <= order <= degree, got "
                            f"degree {env.degree}, order {env.order}")
    if env.atmosphere.model not in ATMOSPHERES:
        raise ScenarioError(f"{where}: environment.atmosphere.model: '{env.atmosphere.model}' not "
                            f"one of {ATMOSPHERES}")


def _check_terrain(sc: Scenario, where: str) -> None:
    """``[terrain]``: a known kind, a site patch only at a surface_relative start, its sizes."""
    ter = sc.terrain
    if ter.kind not in TERRAINS:
        raise ScenarioError(f"{where}: terrain.kind: '{ter.kind}' not one of {TERRAINS}")
    if ter.kind in ("slope", "heightfield") and sc.initial_state.kind != "surface_relative":
        raise ScenarioError(f"{where}: terrain.kind: a '{ter.kind}' patch needs a surface_relative "
                            "initial state (the patch is laid at its site)")
    if not 3 <= ter.resolution <= 2001 or ter.crater_count < 0 or ter.rock_count < 0:
        raise ScenarioError(f"{where}: terrain.resolution: need 3..2001 samples and counts >= 0")
    if ter.kind == "planet":
        from mjlander.plant.planet_terrain import problem as terrain_problem  # local: numpy and scipy only

        if (problem := terrain_problem(ter)) is not None:
            raise ScenarioError(f"{where}: terrain.{problem}")


def _check_sensors(sc: Scenario, where: str) -> None:
    """``[sensors]``: a registered model; each instrument's period and latency whole control
    ticks, its boresight not zero, its beam count and image size; the lidar on board where
    ``[controller.params.hazard]`` asks for hazard detection."""
    if sc.sensors.model not in SENSOR_MODELS:
        raise ScenarioError(f"{where}: sensors.model: '{sc.sensors.model}' not one of "
                            f"{SENSOR_MODELS.names()}")
    for name, spec in sc.sensors.instruments().items():
        for key in ("period_s", "latency_s"):
            ratio = getattr(spec, key) / sc.sim.control_period_s
            if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
                raise ScenarioError(f"{where}: sensors.{name}.{key}: {getattr(spec, key)} is not a "
                                    f"whole multiple of sim.control_period_s "
                                    f"({sc.sim.control_period_s})")
        for key in ("boresight_body",):
            if hasattr(spec, key) and math.hypot(*getattr(spec, key)) == 0.0:
                raise ScenarioError(f"{where}: sensors.{name}.{key}: a zero vector")
    vel = sc.sensors.velocimeter
    if vel.enabled and vel.beam_count not in (3, 4):
        raise ScenarioError(f"{where}: sensors.velocimeter.beam_count: {vel.beam_count} not 3 or 4")
    lid = sc.sensors.lidar
    if "hazard" in sc.controller.params and not lid.enabled:  # hazard detection (baselines, canuto2013)
        raise ScenarioError(f"{where}: controller.params.hazard: hazard detection needs the flash "
                            "lidar ([sensors.lidar] with enabled = true)")
    if lid.enabled and not (1 <= lid.rows <= 512 and 1 <= lid.cols <= 512):
        raise ScenarioError(f"{where}: sensors.lidar: rows and cols need 1..512, got "
                            f"{lid.rows} x {lid.cols}")
    cam = sc.sensors.camera
    if cam.enabled and not (1 <= cam.width <= 1024 and 1 <= cam.height <= 1024):
        raise ScenarioError(f"{where}: sensors.camera: width and height need 1..1024, got "
                            f"{cam.width} x {cam.height}")
    if cam.enabled and sc.terrain.kind == "flat":
        raise ScenarioError(f"{where}: sensors.camera: needs terrain.kind 'slope', 'heightfield' or "
                            "'planet' (the ground it renders), not 'flat'")
    if cam.enabled and not cam.near_m < cam.max_range_m:
        raise ScenarioError(f"{where}: sensors.camera.near_m: {cam.near_m} not below max_range_m "
                            f"({cam.max_range_m})")


def _check_scene(sc: Scenario, where: str) -> None:
    """The vehicle's scene for the planet, its MJCF includes inside the assets (or, for a
    vehicle of the scenario's own, inside the scenario's folder)."""
    scene = asset_path(sc.vehicle.model, f"scene_{sc.environment.planet}.xml")
    if not scene.is_file():
        raise ScenarioError(f"{where}: vehicle.model: no scene file {scene}")
    local = _is_path(sc.vehicle.model)
    try:
        mjcf_files(scene, ScenarioError, inside=Path(where).resolve().parent if local
                   else asset_path().resolve())
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: vehicle.model: {exc}") from None




def _initial_state(table: Any, where: str) -> InitialState:
    """``[initial_state]`` built as its ``kind``'s class: a key of another kind is an error."""
    if "kind" not in table:
        raise ScenarioError(f"{where}: initial_state.kind: required key missing (one of "
                            f"{', '.join(INITIAL_STATES.names())})")
    kind = _typed(table["kind"], str, "initial_state.kind", where)
    if kind not in INITIAL_STATES:
        raise ScenarioError(f"{where}: initial_state.kind: '{kind}' not one of "
                            f"{INITIAL_STATES.names()}")
    cls = INITIAL_STATES.load(kind)
    keys = sorted(f.name for f in dataclasses.fields(cls))
    for key in table:
        if key != "kind" and key not in keys:
            raise ScenarioError(f"{where}: initial_state.{key}: not a key of kind '{kind}' "
                                f"(allowed: kind, {', '.join(keys)})")
    return _build(cls, {k: v for k, v in table.items() if k != "kind"}, "initial_state", where)


def _target(table: dict, planet: str, where: str) -> Site:
    """``[target]``: ``site = "NAME"`` from `mjlander.scenario.sites.table`, or ``latitude_deg`` and
    ``longitude_deg``; the site must be on the scenario's planet. ``height_m`` (default 0) puts the
    aim point over the reference sphere (`mjlander.scenario.sites.target_error`)."""
    _check_keys(table, {"site", "latitude_deg", "longitude_deg", "height_m"}, "target", where)
    height = _typed(table.get("height_m", 0.0), float, "target.height_m", where)
    lo, hi = TARGET_RANGES["height_m"]
    if not lo <= height <= hi:
        raise ScenarioError(f"{where}: target.height_m: {height} outside [{lo}, {hi}]")
    if "site" in table:
        name = _typed(table["site"], str, "target.site", where)
        if set(table) - {"site", "height_m"}:
            raise ScenarioError(f"{where}: target.site: give a site or a latitude and longitude, "
                                "not both")
        site = sites.table().get(name)
        if site is None:
            raise ScenarioError(f"{where}: target.site: '{name}' not one of "
                                f"{', '.join(sorted(sites.table()))} (assets/planets/sites.toml)")
        if site.planet != planet:
            raise ScenarioError(f"{where}: target.site: '{name}' is on {site.planet}, the scenario "
                                f"flies over {planet}")
        return dataclasses.replace(site, height_m=height)
    for key in ("latitude_deg", "longitude_deg"):
        if key not in table:
            raise ScenarioError(f"{where}: target.{key}: required key missing (or give target.site)")
    lat = _typed(table["latitude_deg"], float, "target.latitude_deg", where)
    lon = _typed(table["longitude_deg"], float, "target.longitude_deg", where)
    site = Site("", planet, lat, lon, height_m=height)
    check_target(site, where)
    return site


def check_target(site: Site, where: str) -> None:
    """``[target]``'s numbers within `TARGET_RANGES` (written or dispersed)."""
    for key, (lo, hi) in TARGET_RANGES.items():
        value = getattr(site, key)
        if not lo <= value <= hi:  # NaN fails too
            raise ScenarioError(f"{where}: target.{key}: {value} outside [{lo}, {hi}]")



def apply_values(sc: "Scenario", values: dict[str, Any]) -> "Scenario":
    """The scenario with each path set to its value (a number, or a tuple for a whole list), each
    value checked against its key's allowed range and the whole re-validated. ScenarioError names
    the path."""
    where = f"{sc.source} (dispersed)"
    for path, value in values.items():
        sc = set_path(sc, path, value)
        _, _, fld = locate(sc, path)
        lo, hi, lo_open = (fld.metadata.get("range", (-math.inf, math.inf, False))
                           if fld is not None else (-math.inf, math.inf, False))
        for x in (value if isinstance(value, tuple) else (value,)):
            if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
                bracket = "(" if lo_open else "["
                raise ScenarioError(f"{where}: {path}: drawn value {x} outside {bracket}{lo}, {hi}]")
    validate(sc, where)
    return sc



def reference_path(sc: "Scenario") -> Path | None:
    """The reference table ``[scenario] reference`` names: ``NAME`` is
    ``assets/references/NAME.toml``; a path is relative to the scenario's folder, and inside it."""
    if not sc.reference:
        return None
    if _is_path(sc.reference):
        return local_path(sc.source, "scenario.reference", sc.reference)
    return asset_path("references", f"{sc.reference}.toml")

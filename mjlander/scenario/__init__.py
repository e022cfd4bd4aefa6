"""Scenarios: TOML files -> frozen, validated dataclasses.

A scenario names a vehicle (``assets/<model>/vehicle.toml``, whose keys it may override under
``[vehicle]``), an environment, an initial state, a controller with its parameters, step sizes and
stop conditions. Every number in a scenario file cites its source or says ``# assumption``.

Bad input raises `ScenarioError` with one line naming the file and the key.

The package's modules: `schema` (a dataclass per table, `Scenario` the whole), `sensors` (the
``[sensors]`` tables), `faults` (the ``[[faults]]`` entries), `binding` (the typed TOML table ->
dataclass binder), `loading` (files -> a validated `Scenario`), `dispersions` (``[dispersions]``
and the path tools), `initial` (the ``[initial_state]`` kinds), `sites` (landing sites) and
`references` (published results). The names below are the ones the rest of mjlander uses.
"""

from mjlander.scenario.binding import ScenarioError
from mjlander.scenario.dispersions import DISPERSION_KINDS, dispersible_paths, locate
from mjlander.scenario.faults import Fault
from mjlander.scenario.loading import (apply_values, keyed, load, reference_path, scenario_path,
                                       shipped, shipped_text)
from mjlander.scenario.schema import (INTEGRATORS, TARGET_RANGES, Aero, Atmosphere,
                                      ControllerSpec, Despin, Dispersion, Environment,
                                      InitialState, Jets, MainEngine, Scenario, SimSettings,
                                      Terrain, TouchdownLimits, Vehicle, check_duration)
from mjlander.scenario.sensors import (INSTRUMENTS, Altimeter, Camera, Imu, Lidar, Sensors,
                                       StarTracker, Velocimeter)
from mjlander.scenario.sites import Site

__all__ = [
    # the schema: a dataclass per table, and the types of Scenario's fields
    "Scenario", "Vehicle", "MainEngine", "Jets", "Despin", "Aero", "Environment", "Atmosphere",
    "InitialState", "ControllerSpec", "SimSettings", "TouchdownLimits", "Terrain", "Sensors",
    "Imu", "StarTracker", "Altimeter", "Velocimeter", "Lidar", "Camera", "Dispersion", "Site", "Fault",
    "INSTRUMENTS", "INTEGRATORS", "TARGET_RANGES", "DISPERSION_KINDS",
    # loading and checking
    "ScenarioError", "load", "scenario_path", "shipped", "shipped_text", "reference_path",
    "keyed", "check_duration",
    # dispersions and paths
    "apply_values", "locate", "dispersible_paths",
]

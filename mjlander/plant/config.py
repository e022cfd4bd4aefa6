"""What the plant is built from (`PlantConfig`): the values of a scenario that the plant reads, and
nothing of the run around it (the loop's own settings, `mjlander.sim`, it reads from the scenario
itself). Imports no MuJoCo, so that a scenario's plant is described before the simulator is loaded."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from mjlander.scenario import Environment, Scenario, Site, Terrain, Vehicle


@dataclasses.dataclass(frozen=True, eq=False)
class PlantConfig:
    """The values `mjlander.plant.physics.Physics` is built from and reads while it flies, taken
    from a scenario by `of`."""

    vehicle: Vehicle  # [vehicle]: the model, its engines, jets, despin, drag, gear, propellant
    environment: Environment  # [environment]: the planet, its rotation, gravity and atmosphere
    terrain: Terrain  # [terrain]: the ground compiled at the site
    instruments: dict[str, Any]  # the instruments on board, by table name (`Sensors.instruments`)
    target: Site | None  # [target]: the landing site handed to flight software
    site_rad: tuple[float, float]  # the initial state's site: latitude, longitude [rad]
    timestep_s: float  # [sim] timestep_s: the step the model is compiled with
    integrator: str  # [sim] integrator: the integrator it is compiled with
    multirate: bool  # [sim] stepping = "multirate": the callbacks advance the lags in closed form
    source: str  # the scenario's file, named in its errors (`mjlander.scenario.keyed`)

    @classmethod
    def of(cls, sc: Scenario) -> "PlantConfig":
        """The plant's values of a scenario."""
        return cls(vehicle=sc.vehicle, environment=sc.environment, terrain=sc.terrain,
                   instruments=sc.sensors.instruments(), target=sc.target, site_rad=_site_rad(sc),
                   timestep_s=sc.sim.timestep_s, integrator=sc.sim.integrator,
                   multirate=sc.sim.stepping == "multirate", source=sc.source)


def _site_rad(sc: Scenario) -> tuple[float, float]:
    """Latitude and longitude [rad] of the initial state's site (0, 0 for orbital starts)."""
    if sc.initial_state.kind != "surface_relative":
        return 0.0, 0.0
    return np.radians(sc.initial_state.latitude_deg), np.radians(sc.initial_state.longitude_deg)

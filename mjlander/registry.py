"""Names a scenario may give to code: controllers, sensor models, initial-state kinds.

Each registry maps its built-in names to ``"module:attribute"`` strings and imports a module only
when a run asks for that name (importing `mjlander.sim` imports no paper's flight software). Other
names come from the entry points of installed distributions, in the registry's group (e.g.
``[project.entry-points."mjlander.controllers"]``), also loaded on use. A controller may besides be
named by ``package.module:Class`` or ``path/to/file.py:Class`` (`mjlander.plugins`): that is code
the scenario's author chose, which `Registry.origin` tells apart from the two kinds above.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from dataclasses import dataclass
from typing import Any, Literal, Mapping

Origin = Literal["builtin", "entry_point", "code"]


class RegistryError(ValueError):
    """A name that no registry entry resolves, or one whose target cannot be imported."""


@dataclass(frozen=True)
class Registry:
    what: str  # "controller", "sensor model", ... (for messages)
    group: str  # entry-point group of installed distributions
    builtins: Mapping[str, str]  # name -> "module:attribute"

    def is_builtin(self, name: str) -> bool:
        """A name this project ships (its code is part of the installed mjlander)."""
        return name in self.builtins

    def origin(self, name: str) -> Origin:
        """``builtin``, ``entry_point`` (an installed distribution's), else ``code`` (a name the
        registry does not hold: for controllers, a module or file the scenario points at)."""
        if self.is_builtin(name):
            return "builtin"
        return "entry_point" if self._entry_point(name) is not None else "code"

    def __contains__(self, name: str) -> bool:
        return self.origin(name) != "code"

    def names(self) -> list[str]:
        """Built-in names, then the installed entry points' (sorted)."""
        extra = sorted({ep.name for ep in importlib.metadata.entry_points(group=self.group)}
                       - set(self.builtins))
        return list(self.builtins) + extra

    def load(self, name: str) -> Any:
        """The object a registered name stands for, imported now."""
        if name in self.builtins:
            return load_target(self.builtins[name])
        ep = self._entry_point(name)
        if ep is None:
            raise RegistryError(f"{self.what} '{name}': not one of {', '.join(self.names())}")
        try:
            return ep.load()
        except (ImportError, AttributeError) as exc:
            raise RegistryError(f"{self.what} '{name}': entry point {ep.value!r} in "
                                f"'{self.group}' does not load: {exc}") from None

    def _entry_point(self, name: str) -> importlib.metadata.EntryPoint | None:
        for ep in importlib.metadata.entry_points(group=self.group):
            if ep.name == name:
                return ep
        return None


def load_target(target: str) -> Any:
    """Import ``"package.module:attribute"`` and return the attribute."""
    module_name, _, attr = target.partition(":")
    return getattr(importlib.import_module(module_name), attr)


CONTROLLERS = Registry("controller", "mjlander.controllers", {
    "none": "mjlander_controllers.api:NoneController",
    "pontani2023": "mjlander_controllers.pontani2023:Pontani2023",
    "canuto2013": "mjlander_controllers.canuto2013:Canuto2013",
    "cortes2021": "mjlander_controllers.cortes2021:Cortes2021",
    "hover_descent": "mjlander_controllers.hover_descent:HoverDescent",
    "navigated": "mjlander_controllers.navigation:Navigated",  # the EKF around a stack
    "zem_zev": "mjlander_controllers.baselines.zem_zev:ZemZev",
    "polynomial": "mjlander_controllers.baselines.polynomial:Polynomial",
    "lcvx": "mjlander_controllers.baselines.lcvx:Lcvx",  # needs the baselines extra (cvxpy, clarabel)
})

# a factory taking (spec: scenario.Sensors, rng) -> an object with read(physics) -> SensorPacket
SENSOR_MODELS = Registry("sensor model", "mjlander.sensors", {
    "ideal": "mjlander.plant.sensors:IdealSensors",
    "gaussian": "mjlander.plant.sensors:GaussianSensors",
    "suite": "mjlander.plant.sensors:SuiteSensors",
    "cortes2021": "mjlander.papers.cortes2021:Cortes2021Sensors",
})

# a frozen dataclass of the kind's keys with kind, problem() and build() (`mjlander.scenario.initial`)
INITIAL_STATES = Registry("initial-state kind", "mjlander.initial_states", {
    "orbit_periapsis": "mjlander.scenario.initial:OrbitPeriapsis",
    "surface_relative": "mjlander.scenario.initial:SurfaceRelative",
    "cylindrical": "mjlander.scenario.initial:Cylindrical",
})

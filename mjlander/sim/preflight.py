"""The checks of a run's input that take more than its scenario file, made before the simulator is
imported (`mjlander.cli`): the controller constructed, the vehicle's model compiled, the gravity
file read. Each imports only what it checks (the controller's own module, MuJoCo, the coefficient
reader), so an error found here costs a fraction of a second; `mjlander.sim.Simulation` builds the
same things again for the run (a 2-ms compile; the coefficient file is read once, cached)."""

from __future__ import annotations

from pathlib import Path

from mjlander_controllers.api import Controller

from mjlander.plant.gravity_files import check_named
from mjlander.plant.config import PlantConfig
from mjlander.plant.model import plant_model
from mjlander.plugins import PluginError, check_allowed, make_controller
from mjlander.scenario import Scenario, ScenarioError, keyed


def controller_for(sc: Scenario, given: str | None, allow_code: bool) -> Controller:
    """The run's controller: ``given`` (``--controller``, the user's own choice: code it names is
    imported relative to the working directory) or the scenario's (its code imported only with
    ``allow_code``, `mjlander.plugins`); a failure is a PluginError naming the option or key."""
    if given is not None:
        where, base, allow_code = "--controller", Path.cwd(), True
    else:
        where, base = f"{sc.source}: controller.name", Path(sc.source).parent
    name = given or sc.controller.name
    params = sc.controller.params if given in (None, sc.controller.name) else {}
    try:
        check_allowed(name, base, allow_code)
        return make_controller(name, params, base)
    except PluginError as exc:
        raise PluginError(f"{where}: {exc}") from None


def check_plant(sc: Scenario) -> None:
    """The scenario's model compiles and its gravity file gives the degree and order asked for; a
    ScenarioError naming the key otherwise."""
    plant_model(PlantConfig.of(sc))
    env = sc.environment
    with keyed(sc.source, "environment.gravity_model"):
        check_named(env.gravity_model, env.degree, env.order)


def check_faults(sc: Scenario) -> None:
    """Each ``[[faults]]`` target is on the vehicle (a jet fault on a vehicle without jets, a
    gimbal fault without a gimbal): the plant built as a run builds it, a ScenarioError naming
    the entry's key otherwise (`mjlander.sim.faults.members`)."""
    if not sc.faults:
        return
    from mjlander.sim.faults import FaultSpecError, members
    from mjlander.plant.physics import Physics

    physics = Physics(PlantConfig.of(sc))
    for i, fault in enumerate(sc.faults):
        try:
            members(fault, physics)
        except FaultSpecError as exc:
            raise ScenarioError(f"{sc.source}: faults[{i}].{exc}") from None

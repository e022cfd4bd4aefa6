"""mjlander: a MuJoCo 6-DOF sandbox for powered descent and landing on the Moon and Mars.

Importing the package is cheap and does not import MuJoCo. Its rooms (docs/layout.md):

* ``mjlander.scenario``: the scenario schema, its loading and checks, dispersions, initial states,
  sites and reference trajectories (data in, nothing flown);
* ``mjlander.plant``: the vehicle and its world as MuJoCo steps them (physics, the compiled force
  callbacks, gravity, atmosphere, actuators, sensors and instruments, ground and terrain);
* ``mjlander.sim``: one run: ``mjlander.sim.Simulation`` (reset/step/run), the stepping layout, the
  touchdown monitor, the fault schedule, preflight and the run report;
* ``mjlander.campaign``: Monte Carlo campaigns, local and on Ray;
* ``mjlander.viz``: Rerun recordings and the progress line;
* ``mjlander.analysis``: campaign reports, fault tables, goldens;
* ``mjlander.envs`` (Gymnasium), ``mjlander.papers``, ``mjlander.cli``, and shared helpers
  (``paths``, ``fileio``, ``terminal``, ``environment``, ``registry``, ``plugins``).

The flight-software door is ``mjlander_controllers.api``. The modules' earlier flat names
(``mjlander.physics``, ``mjlander.recording``, ...) still import, with a DeprecationWarning that
names the new place (``MOVED``).
"""

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

MOVED = {  # earlier module -> where it is now
    "mjlander.initial": "mjlander.scenario.initial",
    "mjlander.sites": "mjlander.scenario.sites",
    "mjlander.references": "mjlander.scenario.references",
    **{f"mjlander.{m}": f"mjlander.plant.{m}" for m in (
        "physics", "model", "callbacks", "gravity", "gravity_files", "atmosphere", "actuators",
        "sensors", "instruments", "terrain", "planet_terrain", "planets", "mujoco_log")},
    **{f"mjlander.{m}": f"mjlander.sim.{m}" for m in (
        "stepping", "touchdown", "preflight", "run_report")},
    "mjlander.faults": "mjlander.scenario.faults",  # the [[faults]] spec; its schedule: mjlander.sim.faults
    "mjlander.workers": "mjlander.campaign.workers",
    **{f"mjlander.{m}": f"mjlander.viz.{m}" for m in ("recording", "rerun_layout", "progress")},
    **{f"mjlander.{m}": f"mjlander.analysis.{m}" for m in ("report", "fault_report", "golden")},
}


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an earlier module name as the module now in its place (one object, two names)."""

    def find_spec(self, fullname, path=None, target=None):
        return importlib.util.spec_from_loader(fullname, self) if fullname in MOVED else None

    def exec_module(self, module):
        new = MOVED[module.__name__]
        warnings.warn(f"{module.__name__} moved to {new}", DeprecationWarning, stacklevel=2)
        sys.modules[module.__name__] = importlib.import_module(new)  # the import returns this


sys.meta_path.append(_Moved())


def __getattr__(name: str):
    """``__version__``, read on use from the installed distribution's metadata (pyproject.toml's
    ``version`` is the one place it is written)."""
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("mjlander")
        except PackageNotFoundError:  # a source tree on sys.path, not installed
            return "0+unknown"
    raise AttributeError(f"module 'mjlander' has no attribute {name!r}")

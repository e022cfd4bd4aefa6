"""One run of a scenario: `Simulation` (``reset``/``step``/``run``, in ``simulation``), the stepping
layout of a control tick (``stepping``), the touchdown monitor (``touchdown``), the fault schedule
(``faults``), the preflight checks (``preflight``) and the run report (``run_report``).

``mjlander.sim.Simulation`` and the other names of ``simulation`` are read from it on use, so that
importing one of this package's modules (the plant imports ``stepping``) does not import the run.
"""

import importlib.util


def __getattr__(name: str):
    if name.startswith("__") or importlib.util.find_spec(f"{__name__}.{name}") is not None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")  # a submodule: imported
    from mjlander.sim import simulation

    try:
        return getattr(simulation, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None

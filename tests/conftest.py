"""The suite's set-up: SIGINT restored, and the markers' tiers (``pytest -m "not slow"``: the fast
tier; ``timing``: a test that waits on another process or the clock, each on a condition)."""

from __future__ import annotations

import signal

# Tests send SIGINT to the processes they start (the Ctrl-C contracts). A shell without job control
# starts a background command with SIGINT ignored, and every process it starts inherits that, so
# the suite restores Python's own handler (children then start with SIGINT at its default).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_collection_modifyitems(config, items):
    """Modules with the most ``slow`` tests first (the order within each module kept): the
    workers of ``-n auto --dist loadscope`` take whole modules in this order, so the longest start
    first and none is left to run alone at the end (longest processing time first)."""
    slow: dict[str, int] = {}
    for item in items:
        module = item.nodeid.split("::")[0]
        slow[module] = slow.get(module, 0) + (item.get_closest_marker("slow") is not None)
    items.sort(key=lambda item: -slow[item.nodeid.split("::")[0]])


def pytest_configure(config):
    """Before any test, in the one process that starts the workers: numba's disk cache of the
    compiled callback and kernels filled (loaded where it is current, compiled once where it is
    not), so that the workers and the processes tests start load it rather than each compiling
    it at once on a fresh checkout."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    from mjlander import scenario
    from mjlander.sim import Simulation

    for name in ("droptest", "pontani2023"):  # the point-mass and the spherical-harmonic fields
        Simulation(scenario.load(name).with_duration(0.1), seed=0).run()

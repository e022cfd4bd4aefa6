"""The suite's set-up: SIGINT restored, and the markers' tiers (``pytest -m "not slow"``: the fast
tier; ``timing``: a test that waits on another process or the clock, each on a condition)."""

from __future__ import annotations

import gc
import signal
import sys

import pytest

# Tests send SIGINT to the processes they start (the Ctrl-C contracts). A shell without job control
# starts a background command with SIGINT ignored, and every process it starts inherits that, so
# the suite restores Python's own handler (children then start with SIGINT at its default).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True)
def _no_run_left_open():
    """A test that leaves a run open (reset, never ended nor closed) fails itself: its hold on
    MuJoCo's global ``mjcb_passive`` would otherwise last until the garbage collector, and fail
    whichever test the worker took next that checks the callback was put back."""
    yield
    compiled = sys.modules.get("mjlander.plant.callbacks.compiled")
    if compiled is not None and (left_open := compiled._holders):
        gc.collect()  # the abandoned runs released, so that the tests after this one start clean
        pytest.fail(f"{left_open} run(s) left open: end each run, or close it "
                    "(`with Simulation(...) as sim:`)", pytrace=False)


# The modules that take longest, longest first (`python -m pytest -n auto --dist loadscope
# --durations=0`, summed by module, 2026-12-23, under load): robustness 412 s, campaign 162, fuzz
# 95, plant physics 88, interleaving 79, stepping 75, envs 74, faults 64 (of 1498 s in all); the
# golden cases ~85 s on an idle machine.
LONGEST = ("campaign/test_robustness_campaigns.py", "campaign/test_robustness.py",
           "campaign/test_campaign.py", "analysis/test_golden.py",
           "scenario/test_fuzz_scenarios.py",
           "plant/test_plant_physics.py", "plant/test_interleaving.py", "sim/test_stepping.py",
           "envs/test_envs.py", "sim/test_faults.py")


def pytest_collection_modifyitems(config, items):
    """The longest modules first (``LONGEST``), then those with the most ``slow`` tests, the order
    within each module kept: the workers of ``-n auto --dist loadscope`` take whole modules in
    this order, so the longest start first and none is left to run alone at the end (longest
    processing time first). A stale list costs time, never a result."""
    slow: dict[str, int] = {}
    for item in items:
        module = item.nodeid.split("::")[0]
        slow[module] = slow.get(module, 0) + (item.get_closest_marker("slow") is not None)

    def rank(item) -> tuple[int, int]:
        module = item.nodeid.split("::")[0]
        known = [i for i, name in enumerate(LONGEST) if module.endswith(name)]
        return (known[0] if known else len(LONGEST), -slow[module])

    items.sort(key=rank)


def pytest_configure(config):
    """Before any test, in the one process that starts the workers: the plant's compiled
    functions linked (from the shipped object files, or the cache) or, where neither holds them
    (compilers other than the shipped files'), compiled once into the cache, with numba's cache of
    the gravity kernels, so that the workers and the processes tests start load them rather than
    each compiling them at once."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    from mjlander import scenario
    from mjlander.plant.gravity import load_gravity
    from mjlander.plant.planets import PLANETS
    from mjlander.sim import Simulation

    for name in ("droptest", "pontani2023"):  # the point-mass and the spherical-harmonic fields
        Simulation(scenario.load(name).with_duration(0.1), seed=0).run()
    load_gravity("LP165P", 2, 2, PLANETS["moon"]).acceleration([1.8e6, 0.0, 0.0])  # numba's rows

"""The example plugin hover_descent (controllers/hover_descent.py) when the sink-rate loop asks
for less than gravity's acceleration (the lander climbing at the start): the engine off, the
thrust axis held on the vertical, no NaN command (it was 0/0 in the tilt limit)."""

from __future__ import annotations

from mjlander import scenario
from mjlander.sim.simulation import Simulation


def test_a_climbing_start_is_flown_without_a_nan_command():
    sc = scenario.apply_values(scenario.load("hover50"), {"initial_state.velocity_enu_mps[2]": 0.3})
    report = Simulation(sc.with_duration(3.0), seed=0).run().report
    assert report["outcome"] == "timeout", report["reason"]  # not error: main_throttle nan
    assert report["final_state"]["mass_kg"] < report["initial_state"]["mass_kg"]  # it brakes later

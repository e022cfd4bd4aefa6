"""Helpers shared by the test modules (``from helpers import ...``): a stand-in controller, and
scenarios with some of their tables' fields replaced."""

from __future__ import annotations

import dataclasses

from mjlander import scenario as scenario_mod


class Constant:
    """A controller that holds one command (an `ActuatorCommand`) for the whole run."""

    def __init__(self, cmd):
        self.cmd = cmd

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        return self.cmd


def with_tables(sc: scenario_mod.Scenario, **tables: dict) -> scenario_mod.Scenario:
    """``sc`` with fields of its tables replaced: ``with_tables(sc, sim={"duration_s": 1.0})``."""
    return sc.with_overrides(**{k: dataclasses.replace(getattr(sc, k), **v) for k, v in tables.items()})


def shortened(name: str, duration_s: float, **sim) -> scenario_mod.Scenario:
    """A shipped scenario stopped after ``duration_s`` simulated seconds (other [sim] keys too)."""
    return with_tables(scenario_mod.load(name), sim={"duration_s": duration_s, **sim})

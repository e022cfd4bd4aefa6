"""The run report, schema ``mjlander.run/1``: built here and only here, for a run that flew
(`mjlander.sim`) and for one that never got to (`error`: a campaign run whose drawn values or
plugin failed, or whose worker died). Every report has every key; what a run could not measure is
null. ``run.schema.json`` beside this module is its JSON Schema (draft 2020-12), against which the
tests validate every kind of report (a single run, campaign runs, error reports, replays).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mjlander import environment

SCHEMA = "mjlander.run/1"
SCHEMA_FILE = Path(__file__).with_name("run.schema.json")
WALL_CLOCK_KEYS = ("wall_time_s", "gnc")  # report entries that depend on the machine, not the run


def build(*, scenario: str, controller: str | None, seed: int, outcome: str, reason: str,
          wall_time_s: float, sim_time_s: float | None = None, initial_state: dict | None = None,
          final_state: dict | None = None, touchdown: dict | None = None,
          engine_cutoff: dict | None = None, error: dict | None = None,
          stepping: dict | None = None, gnc: dict | None = None,
          propellant_used_kg: float | None = None, mujoco_warnings: dict | None = None,
          mujoco_warning_messages: list[str] | None = None, settings: dict | None = None,
          target: dict | None = None, faults: list[dict] | None = None) -> dict:
    """A report with every key of the schema, in its order."""
    return {"schema": SCHEMA, "scenario": scenario, "controller": controller, "seed": seed,
            "outcome": outcome, "reason": reason, "sim_time_s": sim_time_s,
            "wall_time_s": wall_time_s, "initial_state": initial_state, "final_state": final_state,
            "target": target, "touchdown": touchdown, "engine_cutoff": engine_cutoff, "error": error,
            "stepping": stepping, "gnc": gnc, "propellant_used_kg": propellant_used_kg,
            "mujoco_warnings": mujoco_warnings, "mujoco_warning_messages": mujoco_warning_messages,
            "environment": environment.fingerprint(), "settings": settings, "faults": faults}


def error(scenario: str, controller: str | None, seed: int, reason: str,
          wall_time_s: float = 0.0) -> dict:
    """The report of a run that did not fly: outcome ``error``, nothing measured."""
    return build(scenario=scenario, controller=controller, seed=seed, outcome="error",
                 reason=reason, wall_time_s=wall_time_s)


def deterministic(report: dict) -> dict:
    """The report without its wall-clock entries: what a scenario, a controller and a seed fix."""
    return {k: v for k, v in report.items() if k not in WALL_CLOCK_KEYS}


def json_schema() -> dict:
    return json.loads(SCHEMA_FILE.read_text())


def validate(report: Any) -> None:
    """Raise ``jsonschema.ValidationError`` unless the report (a dict, or one read back from JSON)
    follows the schema. Needs the ``jsonschema`` package (the ``dev`` extra)."""
    import jsonschema

    jsonschema.validate(report, json_schema(), cls=jsonschema.Draft202012Validator)

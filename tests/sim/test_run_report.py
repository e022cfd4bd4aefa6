"""The run report ``mjlander.run/1``: one builder (`mjlander.sim.run_report`), one JSON Schema
(``mjlander/run.schema.json``) that every kind of report follows. Campaign runs, their error rows
and replays are validated in tests/campaign/test_campaign.py, every golden case in tests/analysis/test_golden.py."""

from __future__ import annotations

import copy
import json

import jsonschema
import pytest

from helpers import shortened
from mjlander import campaign, scenario
from mjlander.sim import run_report
from mjlander.paths import project_root
from mjlander.sim.simulation import Simulation

ROOT = project_root()


def test_the_builder_is_the_only_place_the_schema_is_named():
    hits = [p.relative_to(ROOT).as_posix() for p in sorted((ROOT / "mjlander").rglob("*.py"))
            if run_report.SCHEMA in p.read_text()]
    assert hits == ["mjlander/sim/run_report.py"]
    schema = run_report.json_schema()
    assert schema["properties"]["schema"] == {"const": run_report.SCHEMA}
    built = run_report.error("x", "none", 0, "why")
    assert list(built) == schema["required"]  # every key, in the schema's order
    assert set(schema["properties"]) == set(built) | {"campaign"}


@pytest.mark.parametrize("case", ["timeout", "multirate", "controller-error"])
def test_flown_reports_follow_the_schema(case, tmp_path):
    if case == "timeout":  # no touchdown: touchdown null, the rest measured (fixed: no stepping)
        sc = shortened("hover50", 0.5, stepping="fixed")
    elif case == "multirate":  # stepping and the coarse settings present (still in flight at 1 s)
        sc = shortened("hover50", 1.0, stepping="multirate")
    else:  # a controller that raises: outcome error, the states still measured
        plugin = tmp_path / "boom.py"
        plugin.write_text("class Boom:\n    def reset(self, *a):\n        pass\n"
                          "    def step(self, t, s):\n        raise RuntimeError('boom')\n")
        sc = shortened("droptest", 1.0)
        sc = sc.with_overrides(controller=scenario.ControllerSpec(f"{plugin}:Boom"))
    report = Simulation(sc, allow_plugin_code=True).run().report  # boom.py: code it names
    expected = {"timeout": "timeout", "multirate": "timeout", "controller-error": "error"}[case]
    assert report["outcome"] == expected and report["touchdown"] is None
    assert (report["stepping"] is not None) == ("coarse_integrator" in report["settings"]) == (
        sc.sim.stepping == "multirate")
    assert ("boom" in report["reason"]) == (case == "controller-error")
    run_report.validate(report)
    run_report.validate(json.loads(json.dumps(report)))  # as written to a file


def test_error_reports_follow_the_schema():
    run_report.validate(run_report.error("droptest", "none", 3, "ValueError: bad draw", 0.01))
    spec = {"seed": 5, "scenario_name": "droptest"}
    report, row = campaign.failed(spec, 2, "worker process died")
    run_report.validate(report)
    assert report["campaign"] == {"run": 2, "campaign_seed": 5, "values": None}
    assert row["seed"] == report["seed"] == campaign.run_seeds(5, 2)[1]


@pytest.mark.slow
def test_the_schema_refuses_what_the_builder_would_not_make():
    good = run_report.error("droptest", "none", 3, "why")
    bad = [{**good, "extra": 1}, {k: v for k, v in good.items() if k != "touchdown"},
           {**good, "outcome": "exploded"}, {**good, "seed": -1},
           {**good, "final_state": {"t_s": 0.0}}]
    for report in bad:
        with pytest.raises(jsonschema.ValidationError):
            run_report.validate(report)
    copy_ = copy.deepcopy(good)
    copy_["environment"]["mujoco"] = 3
    with pytest.raises(jsonschema.ValidationError):
        run_report.validate(copy_)

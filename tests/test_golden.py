"""Regression on terminal states: every golden case agrees with its file within the per-quantity
tolerances (regenerate only with `mjlander golden --update`), and runs are deterministic, in one
process and across processes, bit for bit."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from mjlander import golden, run_report
from mjlander.paths import asset_path
from mjlander.run_report import deterministic
from mjlander.sim import Simulation
from mjlander import scenario as scenario_mod

CASES = golden.all_cases()


@pytest.mark.parametrize("scenario, seed, stepping", CASES,
                         ids=[f"{s}-seed{k}" + (f"-{st}" if st else "") for s, k, st in CASES])
def test_terminal_state_matches_golden(scenario, seed, stepping):
    path = golden.path_for(scenario, seed, stepping)
    assert path.is_file(), f"no golden file {path}: run `mjlander golden --update`"
    doc = json.loads(path.read_text())
    assert doc["schema"] == golden.SCHEMA and {"commit", "mujoco", "date", "settings"} <= set(doc["provenance"])
    report = golden.run_case(scenario, seed, stepping)
    run_report.validate(report)
    rows = golden.compare(doc["quantities"], report)
    assert not rows, "\n" + golden.table(rows)


def test_compare_reports_a_changed_quantity():
    report = golden.run_case("droptest", 0)
    q = golden.quantities(report)
    q["touchdown.com_velocity.vertical"] += 1e-3
    q["outcome"] = "landed"
    rows = golden.compare(q, report)
    names = [r[0] for r in rows]
    assert names == ["outcome", "touchdown.com_velocity.vertical"]
    assert "touchdown.com_velocity.vertical" in golden.table(rows)


_CHILD = """
import json, sys
from mjlander import run_report, scenario, sim
rep = sim.Simulation(scenario.load("hover50"), seed=3).run().report
print(json.dumps(run_report.deterministic(rep)))
"""


def test_runs_are_bit_identical_in_one_process_and_across_processes():
    sc = scenario_mod.load("hover50")
    here = [deterministic(Simulation(sc, seed=3).run().report) for _ in range(2)]
    there = [json.loads(subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                                       check=True).stdout) for _ in range(2)]
    assert here[0] == here[1]
    assert json.loads(json.dumps(here[0])) == there[0] == there[1]  # floats round-trip exactly


def test_every_shipped_scenario_has_a_golden_case():
    shipped = sorted(p.stem for p in asset_path("scenarios").glob("*.toml"))
    assert shipped and [s for s, _ in golden.cases()] == shipped
    extra = tomllib.loads(golden.SEEDS_FILE.read_text())  # more seeds only for shipped scenarios
    fixed = extra.pop(golden.FIXED_TABLE)
    assert extra and set(extra) <= set(shipped) and fixed and set(fixed) <= set(shipped)
    assert dict(golden.cases())["hover50"] == tuple(extra["hover50"])
    assert [c for c in golden.all_cases() if c[2] == "fixed"] == [
        (s, k, "fixed") for s in sorted(fixed) for k in fixed[s]]


def test_only_selects_one_scenarios_cases():
    """`mjlander golden --only hover50`: its three seeds and its fixed-stepping case, nothing else."""
    assert golden._selected({"hover50"}) == [("hover50", 0, None), ("hover50", 1, None),
                                             ("hover50", 2, None), ("hover50", 0, "fixed")]
    assert golden._selected(None) == golden.all_cases()

"""Regression on terminal states: every golden case agrees with its file (bit for bit where the
environment is the golden's, consistent with its reference ensemble where it is not); the
ensemble test flags what it should; runs are deterministic, in one process and across processes.

With MJLANDER_GOLDEN_LOCKED=1 (CI's locked lane, requirements/) the package versions must be the
goldens' own, so every case is compared exactly, unless the platform itself (C library, CPU)
differs from the one that wrote them."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import tomllib
import warnings
from dataclasses import replace

import numpy as np
import pytest

from mjlander import cli, environment
from mjlander.analysis import golden
from mjlander.sim import run_report
from mjlander import scenario as scenario_mod
from mjlander.sim.run_report import deterministic
from mjlander.sim.simulation import Simulation

CASES = golden.all_cases()
PLATFORM_FIELDS = ("libc", "cpu")  # what a lock file cannot pin


class GoldenEnvironmentDiffers(UserWarning):
    """The goldens were written in another environment: compared against their ensembles."""


@pytest.mark.slow  # every shipped golden case flown
@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_terminal_state_matches_golden(case):
    doc = golden.load(golden.path_for(case))
    assert doc["case"] == {"scenario": case.scenario, "seed": case.seed, "stepping": case.stepping}
    try:
        report = golden.run_case(case)
    except golden.MissingExtra as exc:
        pytest.skip(f"{case.label}: {exc}")
    run_report.validate(report)
    cmp = golden.confirmed(case, doc, report)
    if os.environ.get("MJLANDER_GOLDEN_LOCKED"):
        pinned = [c for c in cmp.environment_changes if c.split()[0] not in PLATFORM_FIELDS]
        assert not pinned, ("the locked environment is not the goldens': "
                            f"{', '.join(pinned)} (regenerate the lock or the goldens)")
    if cmp.mode == "ensemble":
        warnings.warn(cmp.note(), GoldenEnvironmentDiffers)
    assert cmp.ok, f"{case.label}: {cmp.note()}\n" + golden.table(cmp.rows)


def _other_environment() -> dict:
    return {**environment.fingerprint(), "mujoco": "0.0.0"}


@pytest.fixture(scope="module")
def hover50():
    """The hover50 golden file and its nominal run's report."""
    case = golden.Case("hover50")
    return golden.load(golden.path_for(case)), golden.run_case(case)


def test_an_exact_comparison_names_a_changed_quantity(hover50):
    doc, report = hover50
    doc = copy.deepcopy(doc)
    doc["quantities"]["touchdown.com_velocity_surface_mps.vertical"] += 1e-15
    doc["quantities"]["outcome"] = "crashed"
    cmp = golden.compare(doc, report)
    assert cmp.mode == "exact" and [r[0] for r in cmp.rows] == ["outcome", "touchdown.com_velocity_surface_mps.vertical"]
    assert "touchdown.com_velocity_surface_mps.vertical" in golden.table(cmp.rows)


def test_another_environment_is_compared_against_the_ensemble_and_says_so(hover50):
    doc, report = hover50
    cmp = golden.compare(doc, report, _other_environment())
    assert cmp.mode == "ensemble" and cmp.ok, golden.table(cmp.rows)
    assert cmp.note() == (f"environment differs from the golden's: mujoco {doc['environment']['mujoco']} "
                          "-> 0.0.0; comparing against the reference ensemble")


def test_a_planted_physics_change_fails_the_ensemble_test_and_names_the_quantities(hover50, monkeypatch):
    """hover50 with its engine 0.5 % stronger is not a run of the ensemble's distribution: its
    nominal run and every re-run fail, and the test names the quantities that moved."""
    doc, _ = hover50
    load = scenario_mod.load

    def stronger(source):
        sc = load(source)
        me = sc.vehicle.main_engine
        return sc.with_overrides(vehicle=replace(sc.vehicle, main_engine=replace(me, thrust_N=me.thrust_N * 1.005)))

    monkeypatch.setattr(scenario_mod, "load", stronger)
    case = golden.Case("hover50")
    cmp = golden.confirmed(case, doc, golden.run_case(case), env=_other_environment())
    names = [r[0] for r in cmp.rows]
    assert not cmp.ok and cmp.confirmations == [False, False], golden.table(cmp.rows)  # decided
    assert len(names) >= 3 and all("spreads from the mean" in r[3] for r in cmp.rows)
    assert all(n in golden.table(cmp.rows) for n in names)
    assert "the nominal run outside it, and 2 of 2 re-runs (members 1001, 1002)" in cmp.note()


def test_one_run_outside_the_ensemble_is_confirmed_by_re_runs():
    """Only 3 of 5 runs outside fail a case: a nominal run in a mode the ensemble missed, with
    most re-runs inside, passes; exact comparisons take no re-run."""
    cmp = golden.Comparison("ensemble", ["mujoco a -> b"], [("x", 1.0, 2.0, "why")])
    assert not cmp.ok  # not yet confirmed
    cmp.confirmations = [True, False, True, True]
    assert cmp.ok
    cmp.confirmations = [False, True, False, True]
    assert not cmp.ok
    assert not golden.Comparison("exact", [], [("x", 1.0, 2.0, "exact")], [True, True]).ok


def test_the_ensemble_test_on_drawn_samples():
    """A draw from the ensemble's own (bimodal) distribution passes; a value 20 spreads out, an
    unseen category and a missing quantity do not."""
    rng = np.random.default_rng(0)
    draws = lambda n: np.where(rng.random(n) < 0.8, rng.normal(-0.4, 0.02, n), rng.normal(-0.85, 0.02, n))
    ensemble = {"v": list(draws(21)), "outcome": ["landed"] * 21, "t_s": [375.2] * 21,
                "pad": [1.0] * 21}
    x = np.asarray(ensemble["v"])
    flagged = sum(bool(golden.ensemble_rows({"v": ensemble["v"]}, {"v": float(v)}, 1e-3))
                  for v in draws(2000))
    assert flagged <= 2000 / golden.K_SIGMA**2  # the sample Chebyshev bound, on this distribution
    far = float(x.mean() + 20 * x.std(ddof=1))
    rows = golden.ensemble_rows(ensemble, {"v": far, "outcome": "crashed", "t_s": 375.2005}, 1e-3)
    assert [r[0] for r in rows] == ["outcome", "pad", "v"]
    assert golden.ensemble_rows(ensemble, {"v": -0.4, "outcome": "landed", "t_s": 375.201, "pad": 1.0}, 1e-3) == []
    assert golden.ensemble_rows(ensemble, {"v": -0.4, "outcome": "landed", "t_s": 375.22, "pad": 1.0}, 1e-3)


def test_a_member_starts_the_perturbation_away_from_the_nominal_run():
    case = golden.Case("droptest")
    nominal = golden.run_case(case)["initial_state"]["r_pci_m"]
    starts = [np.subtract(golden.run_case(case, member=k)["initial_state"]["r_pci_m"], nominal)
              for k in (1, 2)]
    ulp = np.spacing(np.linalg.norm(nominal))  # each component rounds to the lunar radius's ulp
    for offset in starts:
        assert abs(np.linalg.norm(offset) - golden.PERTURBATION_M) <= 2 * ulp
    assert np.linalg.norm(starts[0] - starts[1]) > golden.PERTURBATION_M / 2


def test_every_shipped_scenario_has_a_golden_case_and_file():
    shipped = sorted(scenario_mod.shipped())
    assert shipped and [s for s, _ in golden.cases()] == shipped
    extra = tomllib.loads(golden.SEEDS_FILE.read_text())  # more seeds only for shipped scenarios
    fixed = extra.pop(golden.FIXED_TABLE)
    assert extra and set(extra) <= set(shipped) and fixed and set(fixed) <= set(shipped)
    assert [c.seed for c in CASES if c.scenario == "hover50" and c.stepping is None] == extra["hover50"]
    assert sorted(p.name for p in golden.SHIPPED_DIR.glob("*.json")) == sorted(
        f"{c.stem}.json" for c in CASES)
    for case in CASES:
        doc = golden.load(golden.path_for(case))
        members = doc["ensemble"]["quantities"]["sim_time_s"]
        assert len(members) == doc["ensemble"]["members"] + 1 >= golden.MEMBERS + 1


def test_select_names_cases():
    assert golden.select(["hover50"]) == [golden.Case("hover50", 0), golden.Case("hover50", 1),
                                          golden.Case("hover50", 2), golden.Case("hover50", 0, "fixed")]
    assert golden.select() == CASES
    with pytest.raises(golden.GoldenError, match="no shipped scenario nonesuch"):
        golden.select(["nonesuch"])


def test_damaged_golden_files_are_refused_in_one_line(tmp_path):
    good = golden.path_for(golden.Case("droptest")).read_text()
    (tmp_path / "target.json").write_text(good)
    os.symlink(tmp_path / "target.json", tmp_path / "link.json")
    os.mkfifo(tmp_path / "fifo.json")
    (tmp_path / "cut.json").write_text(good[: len(good) // 2])
    (tmp_path / "array.json").write_text("[1, 2]")
    (tmp_path / "old.json").write_text(json.dumps({"schema": "mjlander.golden/2", "quantities": {}}))
    for name, what in (("link", "not a regular file"), ("fifo", "not a regular file"),
                       ("cut", "not JSON"), ("array", "not a mjlander.golden/3"),
                       ("old", "not a mjlander.golden/3"), ("absent", "no golden file")):
        with pytest.raises(golden.GoldenError, match=what) as info:
            golden.load(tmp_path / f"{name}.json")
        assert "\n" not in str(info.value)


def test_missing_extras_are_told_apart():
    try:
        try:
            raise ImportError("the lcvx controller needs cvxpy and clarabel: pip install 'mjlander[baselines]'")
        except ImportError as inner:
            raise RuntimeError("controller.name: lcvx") from inner
    except RuntimeError as exc:
        assert golden._missing_extra(exc).startswith("needs the 'baselines' extra")
    assert golden._missing_extra(ValueError("bad")) is None


@pytest.mark.slow
def test_golden_for_ones_own_scenario(tmp_path, capsys, monkeypatch):
    """`mjlander golden --update --dir DIR SCENARIO`, then a check of DIR: exact, exit 0; a file
    from another environment: the ensemble, said so; a changed quantity: exit 1, named. A link
    planted where a file goes is refused, never followed."""
    mine = tmp_path / "mine.toml"  # a scenario of one's own, by path
    mine.write_text(scenario_mod.scenario_path("droptest").read_text())
    gd = tmp_path / "goldens"
    gd.mkdir()
    outside = tmp_path / "outside.json"
    outside.write_text("keep")
    os.symlink(outside, gd / "mine_seed0.json")
    argv = ["golden", "--update", "--dir", str(gd), "--members", "2", str(mine)]
    assert cli.main(argv) == 2 and outside.read_text() == "keep"  # a planted link: refused
    (gd / "mine_seed0.json").unlink()
    assert cli.main(argv) == 0
    assert [p.name for p in gd.iterdir()] == ["mine_seed0.json"]  # no temporary left
    assert json.loads((gd / "mine_seed0.json").read_text())["case"]["scenario"] == "../mine.toml"
    capsys.readouterr()
    assert cli.main(["golden", "--dir", str(gd)]) == 0
    out = capsys.readouterr().out
    assert "../mine.toml seed 0: ok: same environment as the golden's: compared exactly" in out
    assert out.strip().endswith("golden: 1 passed, 0 failed, 0 skipped (exact comparison)")
    monkeypatch.chdir(tmp_path)  # the file's scenario path is the folder's, wherever one runs
    doc = json.loads((gd / "mine_seed0.json").read_text())
    doc["environment"]["numpy"] = "0.0.0"
    (gd / "mine_seed0.json").write_text(json.dumps(doc))
    assert cli.main(["golden", "--dir", str(gd)]) == 0
    assert "environment differs from the golden's: numpy 0.0.0 -> " in capsys.readouterr().out
    doc["ensemble"]["quantities"]["sim_time_s"] = [v + 1.0 for v in doc["ensemble"]["quantities"]["sim_time_s"]]
    (gd / "mine_seed0.json").write_text(json.dumps(doc))
    assert cli.main(["golden", "--dir", str(gd)]) == 1
    out = capsys.readouterr().out
    assert "../mine.toml seed 0: failed" in out and "sim_time_s" in out and "1 failed" in out


def test_golden_bad_options_exit_2(capsys):
    for argv in (["golden", "nonesuch"], ["golden", "--jobs", "0"], ["golden", "--seed", "1"],
                 ["golden", "--dir", "/nonexistent/folder"]):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("mjlander: ") and err.count("\n") == 1, err


_CHILD = """
import json, sys
from mjlander import run_report, scenario, sim
rep = sim.Simulation(scenario.load("hover50"), seed=3).run().report
print(json.dumps(run_report.deterministic(rep)))
"""


@pytest.mark.slow
def test_runs_are_bit_identical_in_one_process_and_across_processes():
    sc = scenario_mod.load("hover50")
    here = [deterministic(Simulation(sc, seed=3).run().report) for _ in range(2)]
    there = [json.loads(subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                                       check=True).stdout) for _ in range(2)]
    assert here[0] == here[1]
    assert json.loads(json.dumps(here[0])) == there[0] == there[1]  # floats round-trip exactly


def test_a_package_one_side_lacks_is_no_difference_of_environment():
    """Without the baselines extra (no cvxpy) the other cases are still compared exactly."""
    here = environment.fingerprint()
    assert environment.differences({**here, "cvxpy": "1.9.4"}, {**here, "cvxpy": None}) == []
    assert environment.differences({**here, "numpy": "1.0"}, here) == [f"numpy 1.0 -> {here['numpy']}"]

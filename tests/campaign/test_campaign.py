"""Monte Carlo campaigns (`mjlander.campaign`, `mjlander.analysis.report`, ``mjlander mc|report``).

* ``[dispersions]`` loads into typed `Dispersion`s, and every bad table fails with the key named;
* the draws have the stated distributions, and run k's draws and seed depend on (seed, k) alone;
* a real campaign (a droptest variant, 6 runs, 2 spawned workers) records one row and one JSON per
  run, an ``error`` row for a run whose controller raises, and goes on;
* ``mjlander run --campaign DIR --run K`` reproduces run K's report (wall time aside);
* a campaign killed with SIGKILL mid-way, resumed, interrupted with SIGINT, resumed, has every
  run once;
* a worker process that dies costs its run an ``error`` row, not the campaign;
* the Ray backend gives the same per-run reports as the local one (skipped without ray);
* ``mjlander report`` sets the statistics beside a reference table.

Campaign scenarios are written to a temporary folder from the text of droptest.toml / hover50.toml.
"""

from __future__ import annotations

import csv
import functools
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mjlander import campaign, cli, scenario
from mjlander.sim import run_report
from mjlander.campaign import workers
from mjlander.paths import asset_path
from mjlander.sim.run_report import deterministic
from mjlander.sim.simulation import Simulation

DROPTEST = asset_path("scenarios", "droptest.toml").read_text()
HOVER50 = asset_path("scenarios", "hover50.toml").read_text()
FLAKY = '''
from mjlander_controllers.api import ActuatorCommand


class Flaky:
    """Engines off; raises from its first step when x > 0.6 (x is dispersed by the campaign)."""

    def __init__(self, x=0.0):
        self.x = x

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        if self.x > 0.6:
            raise RuntimeError(f"flaky controller: x = {self.x:.3f}")
        return ActuatorCommand()
'''
DISPERSED = '''
[dispersions.initial_state.altitude_m]
kind = "uniform"
low = 0.0
high = 1.0
[dispersions.initial_state]
tilt_deg = { kind = "normal", sigma = 2.0, low = 0.0, high = 5.0 }
omega_body_degps = { kind = "normal", sigma = 1.0 }
"velocity_enu_mps[2]" = { kind = "normal", mean = -0.5, sigma = 0.2 }
[dispersions.controller.params.x]
kind = "uniform"
low = 0.0
high = 1.0
'''
N_RUNS, SEED = 6, 11


def _droptest_variant(folder: Path, extra: str = DISPERSED, reference: str = "") -> Path:
    text = DROPTEST.replace('name = "none"', 'name = "flaky.py:Flaky"\nparams = { x = 0.0 }')
    if reference:
        text = text.replace('name = "droptest"', f'name = "droptest"\nreference = "{reference}"')
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "flaky.py").write_text(FLAKY)
    path = folder / "droptest_mc.toml"
    path.write_text(text + extra)
    return path


def _strip(report: dict) -> dict:
    return deterministic(report)


def _rows(out: Path) -> list[dict]:
    with open(out / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


# ---- [dispersions] in the scenario ------------------------------------------------------------------

def test_dispersions_load_as_typed_data(tmp_path):
    sc = scenario.load(_droptest_variant(tmp_path))
    got = {d.path: d for d in sc.dispersions}
    assert list(got) == ["initial_state.altitude_m", "initial_state.tilt_deg",
                         "initial_state.omega_body_degps", "initial_state.velocity_enu_mps[2]",
                         "controller.params.x"]
    assert got["initial_state.tilt_deg"] == scenario.Dispersion(
        "initial_state.tilt_deg", "normal", 2.0, 0.0, 0.0, 5.0, 1)
    assert got["initial_state.omega_body_degps"].size == 3
    assert got["initial_state.velocity_enu_mps[2]"].mean == -0.5
    assert scenario.load("droptest").dispersions == ()
    paths = dict(scenario.dispersible_paths(sc))
    assert paths["initial_state.altitude_m"] == 2.95 and paths["controller.params.x"] == 0.0
    assert "environment.degree" not in paths and "vehicle.model" not in paths


def test_mc_paths_lists_the_dispersible_parameters(tmp_path, capsys):
    assert cli.main(["mc", str(_droptest_variant(tmp_path)), "--paths"]) == 0
    out = capsys.readouterr().out
    assert "  initial_state.altitude_m = 2.95\n" in out and "  vehicle.jets.thrust0_N = " in out
    assert "  initial_state.tilt_deg: normal sigma 2.0 mean 0.0 low 0.0 high 5.0" in out


BAD_DISPERSIONS = [
    ('[dispersions.initial_state.altitude_m]\nkind = "normal"\nsigma = -1.0',
     "dispersions.initial_state.altitude_m.sigma"),
    ('[dispersions.initial_state.altitude_m]\nkind = "gauss"\nsigma = 1.0',
     "dispersions.initial_state.altitude_m.kind"),
    ('[dispersions.initial_state.altitude_m]\nsigma = 1.0',
     "dispersions.initial_state.altitude_m.kind"),
    ('[dispersions.initial_state.altitude_m]\nkind = "normal"\nsigma = 1.0\nspread = 2.0',
     "dispersions.initial_state.altitude_m.spread"),
    ('[dispersions.initial_state.altitude_m]\nkind = "uniform"\nlow = 1.0',
     "dispersions.initial_state.altitude_m.high"),
    ('[dispersions.initial_state.altitude_m]\nkind = "uniform"\nlow = 1.0\nhigh = 0.0',
     "dispersions.initial_state.altitude_m.high"),
    ('[dispersions.initial_state.altitude_m]\nkind = "normal"\nsigma = 1.0\nlow = 50.0\nhigh = 60.0',
     "dispersions.initial_state.altitude_m.low"),
    ('[dispersions.initial_state.altitud_m]\nkind = "normal"\nsigma = 1.0',
     "dispersions.initial_state.altitud_m"),
    ('[dispersions.environment.degree]\nkind = "normal"\nsigma = 1.0', "dispersions.environment.degree"),
    ('[dispersions.initial_state.kind]\nkind = "normal"\nsigma = 1.0', "dispersions.initial_state.kind"),
    ('[dispersions.initial_state.altitude_m]\nkind = "sphere"\nsigma = 1.0',
     "dispersions.initial_state.altitude_m.kind"),
    ('[dispersions.initial_state."omega_body_degps[3]"]\nkind = "normal"\nsigma = 1.0',
     "dispersions.initial_state.omega_body_degps[3]"),
    ('[dispersions.initial_state]\nomega_body_degps = { kind = "normal", sigma = 1.0 }\n'
     '"omega_body_degps[1]" = { kind = "normal", sigma = 1.0 }',
     "dispersions.initial_state.omega_body_degps[1]"),
    ('[dispersions.initial_state.altitude_m]\nkind = "normal"\nsigma = "big"',
     "dispersions.initial_state.altitude_m.sigma"),
    ('[dispersions]\naltitude_m = 3.0', "dispersions.altitude_m"),
    ('[dispersions.controller.params.y]\nkind = "normal"\nsigma = 1.0', "dispersions.controller.params.y"),
]


@pytest.mark.parametrize("table,key", BAD_DISPERSIONS, ids=[k for _, k in BAD_DISPERSIONS])
def test_bad_dispersions_name_the_key(tmp_path, capsys, table, key):
    path = _droptest_variant(tmp_path, "\n" + table + "\n")
    with pytest.raises(scenario.ScenarioError) as exc:
        scenario.load(path)
    assert f": {key}:" in str(exc.value) or f": {key} " in str(exc.value), str(exc.value)
    assert cli.main(["mc", str(path), "-n", "2", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjlander: error: ") and key in err and err.count("\n") == 1
    assert not (tmp_path / "c").exists()


# ---- draws and seeds ---------------------------------------------------------------------------------

@pytest.mark.slow
def test_draws_have_the_stated_distributions(tmp_path):
    extra = DISPERSED + ('[dispersions.vehicle.jets.thrust0_N]\nkind = "normal"\nsigma = 10.0\n'
                         '[dispersions.initial_state.velocity_enu_mps]\nkind = "sphere"\nsigma = 50.0\n')
    extra = extra.replace('"velocity_enu_mps[2]" = { kind = "normal", mean = -0.5, sigma = 0.2 }\n', "")
    sc = scenario.load(_droptest_variant(tmp_path, extra))
    n = 20000
    draws = [campaign.draw(sc, campaign.run_seeds(SEED, k)[0]) for k in range(n)]
    alt = np.array([d["initial_state.altitude_m"] for d in draws]) - 2.95
    assert alt.min() >= 0.0 and alt.max() <= 1.0 and abs(alt.mean() - 0.5) < 0.01
    tilt = np.array([d["initial_state.tilt_deg"] for d in draws])
    assert tilt.min() >= 0.0 and tilt.max() <= 5.0
    # half-normal(2) truncated at 5 (2.5 sigma): mean 2 sqrt(2/pi) phi-corrected
    from scipy.stats import truncnorm

    assert abs(tilt.mean() - truncnorm(0.0, 2.5, scale=2.0).mean()) < 0.03
    omega = np.array([d["initial_state.omega_body_degps"] for d in draws])
    assert np.allclose(omega.std(axis=0), 1.0, atol=0.03)
    assert np.allclose(omega.mean(axis=0), 0.0, atol=0.03)  # nominal is (0, 0, 0)
    assert abs(np.corrcoef(omega.T)[0, 1]) < 0.03
    thrust = np.array([d["vehicle.jets.thrust0_N"] for d in draws])
    assert abs(thrust.mean() - 200.0) < 0.3 and abs(thrust.std() - 10.0) < 0.2
    v = np.array([d["initial_state.velocity_enu_mps"] for d in draws])
    speed = np.linalg.norm(v, axis=1)
    assert abs(speed.mean() - 50.0 * math.sqrt(2.0 / math.pi)) < 1.0  # |N(0, 50)|
    assert np.allclose((v / speed[:, None]).mean(axis=0), 0.0, atol=0.02)  # direction isotropic
    assert np.allclose(v.std(axis=0), 50.0 / math.sqrt(3.0), rtol=0.03)


def test_run_k_depends_on_seed_and_k_only(tmp_path):
    sc = scenario.load(_droptest_variant(tmp_path))
    kids = np.random.SeedSequence(SEED).spawn(5)
    for k in (0, 4):
        rng, sim_seed = campaign.run_seeds(SEED, k)
        ref_draws, ref_sim = kids[k].spawn(2)
        assert sim_seed == int(ref_sim.generate_state(1, np.uint32)[0])
        assert campaign.draw(sc, rng) == campaign.draw(sc, np.random.default_rng(ref_draws))
    assert campaign.run_seeds(SEED, 1)[1] != campaign.run_seeds(SEED, 2)[1]
    assert campaign.run_seeds(SEED, 1)[1] != campaign.run_seeds(SEED + 1, 1)[1]


def test_a_drawn_value_out_of_range_is_an_error_row(tmp_path):
    extra = '[dispersions.initial_state.altitude_m]\nkind = "normal"\nmean = -100.0\nsigma = 1.0\n'
    sc = scenario.load(_droptest_variant(tmp_path, extra))
    report, row = campaign.run_one(sc, SEED, 0)
    run_report.validate(report)
    assert row["outcome"] == "error" and "initial_state.altitude_m: drawn value" in row["reason"]
    assert report["campaign"]["values"]["initial_state.altitude_m"] == row["initial_state.altitude_m"]


# ---- a real campaign -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def local(tmp_path_factory):
    folder = tmp_path_factory.mktemp("local")
    path = _droptest_variant(folder, reference="pontani2023")
    out = folder / "campaign"
    t0 = time.perf_counter()
    summary = campaign.run_campaign(path, N_RUNS, seed=SEED, out=out, workers=2, progress=False,
                                    allow_plugin_code=True)
    return path, out, summary, time.perf_counter() - t0


@pytest.mark.slow
def test_campaign_records_each_run_once_and_goes_on_past_errors(local):
    path, out, summary, _ = local
    rows = _rows(out)
    assert sorted(int(r["run"]) for r in rows) == list(range(N_RUNS))
    sc = scenario.load(path)
    for r in rows:
        k = int(r["run"])
        values = campaign.draw(sc, campaign.run_seeds(SEED, k)[0])
        assert float(r["controller.params.x"]) == values["controller.params.x"]
        assert float(r["initial_state.omega_body_degps[1]"]) == values["initial_state.omega_body_degps"][1]
        assert int(r["seed"]) == campaign.run_seeds(SEED, k)[1]
        report = json.loads(campaign.run_json_path(out, k).read_text())
        run_report.validate(report)
        assert report["outcome"] == r["outcome"] and report["campaign"]["run"] == k
        if values["controller.params.x"] > 0.6:
            assert r["outcome"] == "error" and "flaky controller" in r["reason"]
        else:  # the same drawn scenario and seed flown directly, outside the campaign
            alone = Simulation(scenario.apply_values(sc, values), seed=int(r["seed"]),
                               allow_plugin_code=True).run().report
            assert deterministic(report) == {**deterministic(alone), "campaign": report["campaign"]}
            assert float(r["touchdown.com_velocity_surface_mps.vertical"]) < 0.0
            assert r["touchdown.pads.pad_1.velocity_surface_mps.vertical"] != ""
    outcomes = {}
    for r in rows:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    assert summary["outcomes"] == dict(sorted(outcomes.items())) and "error" in outcomes
    assert len(outcomes) > 1, "the seed should give both errors and landings"
    assert json.loads((out / "summary.json").read_text())["runs"] == N_RUNS
    mass = [float(r["final_state.mass_kg"]) for r in rows if r["final_state.mass_kg"]]
    q = summary["quantities"]["final_state.mass_kg"]
    assert q["n"] == len(mass) and q["mean"] == pytest.approx(np.mean(mass))
    assert len({r["worker"] for r in rows}) == 2  # both workers ran


def test_runs_parquet_holds_runs_csv_with_typed_columns(local):
    pq = pytest.importorskip("pyarrow.parquet", reason="the optional extra mjlander[parquet]")
    _, out, _, _ = local
    table = pq.read_table(out / "runs.parquet")
    rows = _rows(out)
    assert table.column_names == list(rows[0]) and table.num_rows == N_RUNS == len(rows)
    types = {f.name: str(f.type) for f in table.schema}
    assert types["run"] == types["seed"] == types["worker"] == "int64"
    assert types["outcome"] == types["reason"] == "string" and types["touchdown.hull_contact"] == "bool"
    for column in ("wall_time_s", "initial_state.altitude_m", "touchdown.com_velocity_surface_mps.vertical"):
        assert types[column] == "double", column
    got = table.to_pylist()
    for r, g in zip(sorted(rows, key=lambda r: int(r["run"])), got):
        assert g["run"] == int(r["run"]) and g["outcome"] == r["outcome"]
        for column, text in r.items():  # every cell: the CSV's text, typed
            if text == "":
                assert g[column] is None, column
            elif types[column] == "double":
                assert g[column] == float(text), column
            elif types[column] == "int64":
                assert g[column] == int(text), column
            elif types[column] == "bool":
                assert g[column] is (text == "True"), column
            else:
                assert g[column] == text, column
    assert any(g["touchdown.com_velocity_surface_mps.vertical"] is None for g in got)  # error rows


def test_without_pyarrow_a_campaign_writes_no_parquet(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow now raises ImportError
    store = campaign.RunStore(tmp_path)
    assert store.write_parquet() is None and not (tmp_path / "runs.parquet").exists()


@pytest.mark.slow
def test_replay_reproduces_the_run_report(local, tmp_path, capsys):
    path, out, _, _ = local
    rows = {int(r["run"]): r for r in _rows(out)}
    picks = [min(k for k, r in rows.items() if r["outcome"] == "error"),
             min(k for k, r in rows.items() if r["outcome"] != "error")]
    for k in picks:
        replayed = tmp_path / f"replay_{k}.json"
        rc = cli.main(["run", str(path), "--campaign", str(out), "--run", str(k),
                       "--json", str(replayed), "--allow-plugin-code"])
        assert rc == (1 if rows[k]["outcome"] == "error" else 0)
        run_report.validate(json.loads(replayed.read_text()))
        assert _strip(json.loads(replayed.read_text())) == _strip(
            json.loads(campaign.run_json_path(out, k).read_text()))
    capsys.readouterr()
    assert cli.main(["run", "droptest", "--campaign", str(out), "--run", "0"]) == 2
    assert "--campaign: scenario" in capsys.readouterr().err
    assert cli.main(["run", str(path), "--campaign", str(out), "--run", str(N_RUNS),
                     "--allow-plugin-code"]) == 2
    assert "--run:" in capsys.readouterr().err
    assert cli.main(["run", str(path), "--campaign", str(out), "--run", "0", "--seed", "3",
                     "--allow-plugin-code"]) == 2
    assert "--seed" in capsys.readouterr().err


def test_cli_refuses_to_mix_campaigns(local, tmp_path, capsys):
    path, out, _, _ = local
    mc = ["mc", str(path), "--allow-plugin-code"]
    assert cli.main(mc + ["-n", "2", "--out", str(out)]) == 2
    assert "holds a campaign already" in capsys.readouterr().err
    assert cli.main(mc + ["-n", "2", "--out", str(out), "--resume", "--seed", "1"]) == 2
    assert "--resume: seed" in capsys.readouterr().err
    assert cli.main(mc + ["-n", "2", "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "no campaign" in capsys.readouterr().err
    assert not (tmp_path / "none").exists()  # bad input writes nothing
    assert cli.main(mc + ["--out", str(tmp_path / "x")]) == 2
    assert "-n: required" in capsys.readouterr().err
    assert cli.main(["mc", str(path), "-n", "2", "--out", str(tmp_path / "y")]) == 2  # not allowed
    assert "--allow-plugin-code" in capsys.readouterr().err and not (tmp_path / "y").exists()
    # resuming a finished campaign runs nothing and keeps the rows
    before = (out / "runs.csv").read_text()
    assert cli.main(mc + ["-n", str(N_RUNS), "--out", str(out), "--resume",
                          "--seed", str(SEED), "--quiet"]) == 0
    assert (out / "runs.csv").read_text() == before


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _start_and_stop(cmd: list[str], out: Path, rows_at_least: int, sig: int) -> int:
    """Start ``mjlander mc`` in a subprocess; once runs.csv holds enough rows, send it ``sig``."""
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    try:
        while time.time() < deadline and proc.poll() is None:
            if (out / "runs.csv").exists() and len(_rows(out)) >= rows_at_least:
                break
            time.sleep(0.02)
        proc.send_signal(sig)
        return proc.wait(30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.mark.timing
@pytest.mark.slow
def test_resume_after_sigkill_and_sigint_runs_each_missing_run_once(tmp_path):
    path = tmp_path / "hover50_mc.toml"
    path.write_text(HOVER50 + '\n[dispersions.initial_state.altitude_m]\nkind = "normal"\nsigma = 2.0\n')
    out, n = tmp_path / "killed", 10
    cmd = [sys.executable, "-m", "mjlander.cli", "mc", str(path), "-n", str(n), "--seed", "5",
           "--out", str(out), "--duration", "20", "--quiet", "--workers", "1"]
    # one worker: a run in flight and one queued at the kill (2 workers: see the `local` fixture)
    assert _start_and_stop(cmd, out, 2, signal.SIGKILL) == -signal.SIGKILL  # the parent alone
    killed = _rows(out)
    assert 2 <= len(killed) < n, "the kill should land mid-campaign"
    workers = {int(r["worker"]) for r in killed}
    deadline = time.time() + 60  # a condition; the deadline only bounds a failure
    while any(_alive(w) for w in workers) and time.time() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "orphaned workers should exit"
    with open(out / "runs.csv", "ab") as fh:  # as if killed in the middle of writing a row
        fh.write(b"9,123,landed,half a ro")
    assert _start_and_stop(cmd + ["--resume"], out, len(killed) + 2, signal.SIGINT) == 130
    interrupted = _rows(out)
    assert len(killed) + 2 <= len(interrupted) < n
    summary = campaign.run_campaign(path, n, seed=5, out=out, workers=1, resume=True,
                                    duration_s=20.0, progress=False)
    after = _rows(out)
    assert sorted(int(r["run"]) for r in after) == list(range(n))  # none lost, none duplicated
    assert after[:len(interrupted)] == interrupted  # rows written before are untouched
    assert summary["runs"] == n and summary["complete"]
    assert sorted(p.name for p in (out / "runs").glob("run_*.json")) == [
        f"run_{k:05d}.json" for k in range(n)]


def _dies_on_2(spec: dict, k: int):
    """A stand-in task for `local_results`: the worker process dies on run 2."""
    if k == 2:
        os._exit(3)
    time.sleep(0.05)
    return k, {"outcome": "landed", "run": k}, {"run": k, "outcome": "landed"}


@pytest.mark.slow
def test_a_dying_worker_costs_its_run_only():
    spec = {"seed": 0, "scenario_name": "stand-in"}
    results = list(campaign.local_results(spec, list(range(6)), 2, fn=_dies_on_2))
    ks = sorted(k for k, _, _ in results)
    assert ks == list(range(6))
    by_k = {k: row for k, _, row in results}
    assert by_k[2]["outcome"] == "error" and "worker process died" in by_k[2]["reason"]
    assert all(by_k[k]["outcome"] == "landed" for k in ks if k != 2)


_PREPARED: list = []  # in a worker: set by its prepare


def _slow_prepare() -> None:
    time.sleep(1.5)
    _PREPARED.append(True)


def _reports_prepared(spec: dict, k: int):
    outcome = "landed" if _PREPARED else "error"
    return k, {"outcome": outcome, "run": k}, {"run": k, "outcome": outcome}


@pytest.mark.timing
@pytest.mark.slow
def test_a_workers_prepare_runs_once_before_its_first_run_and_outside_the_wall_clock_limit(
        monkeypatch):
    """The one-off set-up (loading the compiled callback) is not charged to the first run: a
    prepare three times the limit kills no run."""
    monkeypatch.setattr(workers, "KILL_GRACE_S", 0.0)  # the parent's watch: the limit alone
    failed = functools.partial(campaign._failed_result, {"seed": 0, "scenario_name": "stand-in"})
    results = list(workers.results(_reports_prepared, {}, [0, 1, 2, 3], 2, failed,
                                   wall_limit_s=0.5, prepare=_slow_prepare))
    assert sorted(k for k, _, _ in results) == [0, 1, 2, 3]
    assert all(row["outcome"] == "landed" for _, _, row in results), results


class _KillsItsWorker:
    """Unpickled in a worker (as the task's argument), it ends that process: a worker that dies
    while it starts, every time."""

    def __reduce__(self):
        return (os._exit, (5,))


@pytest.mark.slow
def test_workers_that_never_start_end_the_campaign_in_one_error():
    failed = functools.partial(campaign._failed_result, {"seed": 0, "scenario_name": "stand-in"})
    with pytest.raises(workers.WorkersFailed, match="die before they start"):  # after 3 a slot
        list(workers.results(_dies_on_2, _KillsItsWorker(), [0, 1, 2], 2, failed))


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray not installed "
                    "(pip install 'mjlander[ray]')")
def test_ray_backend_gives_the_local_results(local, tmp_path):
    import ray

    path, out, _, _ = local
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    try:
        ray_out = tmp_path / "ray"
        summary = campaign.run_campaign(path, N_RUNS, seed=SEED, out=ray_out, backend="ray",
                                        progress=False, allow_plugin_code=True)
    finally:
        ray.shutdown()
    assert summary["outcomes"] == json.loads((out / "summary.json").read_text())["outcomes"]
    for k in range(N_RUNS):
        assert _strip(json.loads(campaign.run_json_path(ray_out, k).read_text())) == _strip(
            json.loads(campaign.run_json_path(out, k).read_text()))
    skip = {"wall_time_s", "worker", "rss_mib"}
    local_rows = {r["run"]: {c: v for c, v in r.items() if c not in skip} for r in _rows(out)}
    ray_rows = {r["run"]: {c: v for c, v in r.items() if c not in skip} for r in _rows(ray_out)}
    assert ray_rows == local_rows


# ---- the report ------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_report_sets_ours_beside_the_reference(local, capsys):
    path, out, _, _ = local
    assert cli.main(["report", str(out)]) == 0
    md = (out / "report.md").read_text()
    assert "# Monte Carlo campaign: droptest" in md and f"{N_RUNS} of {N_RUNS} runs" in md
    assert "## Beside Pontani, Celani & Carletta (2023), Tables 3 and 4" in md
    assert "| v_r,f (m/s) |" in md and "| Pad 1 | Pad 2 | Pad 3 | Pad 4 |" in md
    assert "`initial_state.omega_body_degps[2]` | normal" in md
    assert "## Runs that ended in error" in md
    rows = [r for r in _rows(out) if r["touchdown.com_velocity_surface_mps.vertical"]]
    vz = np.array([float(r["touchdown.com_velocity_surface_mps.vertical"]) for r in rows])
    line = next(x for x in md.splitlines() if x.startswith("| v_r,f (m/s) |"))
    cells = [c.strip().strip("*") for c in line.split("|")[1:-1]]
    assert float(cells[1]) == pytest.approx(vz.mean(), rel=1e-3)
    assert float(cells[5]) == pytest.approx((vz.mean() + 0.53) / 0.20, abs=0.01)
    assert int(cells[7]) == len(rows)
    if importlib.util.find_spec("matplotlib") is None:
        assert "matplotlib is not installed" in md
    else:
        assert (out / "plots" / "hist_velocity_vertical.png").stat().st_size > 0
    assert cli.main(["report", str(out), "--reference", "nosuch"]) == 2
    assert "--reference: no reference table" in capsys.readouterr().err


@pytest.mark.slow
def test_mc_rerun_records_the_chosen_runs_and_changes_nothing(tmp_path, capsys):
    import rerun as rr

    path = _droptest_variant(tmp_path / "sc")
    plain, recorded, rrd = tmp_path / "plain", tmp_path / "recorded", tmp_path / "rrd"
    base = ["mc", str(path), "-n", "3", "--workers", "1", "--duration", "1.0", "--quiet",
            "--allow-plugin-code"]
    assert cli.main(base + ["--out", str(plain)]) == 0
    assert cli.main(base + ["--out", str(recorded), "--rerun", str(rrd), "--rerun-runs", "0,2"]) == 0
    assert sorted(p.name for p in rrd.iterdir()) == ["run_00000.rrd", "run_00002.rrd"]
    ids = {rr.chunk.RrdReader(p).recordings()[0].application_id for p in rrd.iterdir()}
    assert len(ids) == 1  # one application: the runs overlay in one viewer
    for k in range(3):  # recording is a sink: the same reports either way
        a = json.loads(campaign.run_json_path(plain, k).read_text())
        b = json.loads(campaign.run_json_path(recorded, k).read_text())
        assert _strip(a) == _strip(b)
    assert cli.main(base + ["--out", str(tmp_path / "x"), "--rerun-runs", "1"]) == 2
    assert "--rerun-runs" in capsys.readouterr().err


def test_scenario_hash_ignores_fields_left_at_their_default_and_sees_every_change():
    """A field added to the schema with a default leaves old scenarios' hashes (and so their
    campaigns' resume and replay) alone; any explicit value changes the hash."""
    import dataclasses as dc

    from mjlander.campaign import scenario_hash

    sc = scenario.load("pontani2023")
    h = scenario_hash(sc)
    assert scenario_hash(dc.replace(sc, source="elsewhere.toml")) == h
    assert scenario_hash(dc.replace(sc, sensors=dc.replace(sc.sensors))) == h  # defaults, spelled out
    assert scenario_hash(dc.replace(sc, sensors=dc.replace(sc.sensors, position_sigma_m=1.0))) != h
    assert scenario_hash(dc.replace(sc, sim=dc.replace(sc.sim, duration_s=sc.sim.duration_s + 1))) != h
    params = {**sc.controller.params, "pwm_impulse_carry": False}
    assert scenario_hash(dc.replace(sc, controller=dc.replace(sc.controller, params=params))) != h


def test_the_environment_is_recorded_once_per_campaign_and_per_run_and_a_mix_is_reported(local, tmp_path):
    """campaign.json holds the environment of the process that started the campaign; every row
    that of the process that ran it; `mjlander report` says when the rows' environments differ."""
    import shutil

    from mjlander import environment
    from mjlander.analysis.report import write_report

    _, out, _, _ = local
    assert json.loads((out / "campaign.json").read_text())["environment"] == environment.fingerprint()
    rows = _rows(out)
    assert {r["environment"] for r in rows} == {environment.label(environment.fingerprint())}
    mixed = tmp_path / "mixed"
    shutil.copytree(out, mixed)
    assert "different environments" not in write_report(mixed, plots=False).read_text()
    rows[0]["environment"] = rows[0]["environment"].replace(
        f"mujoco {environment.fingerprint()['mujoco']}", "mujoco 0.0.0")
    with open(mixed / "runs.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    md = write_report(mixed, plots=False).read_text()
    assert (f"The runs came from 2 different environments** (mujoco: 0.0.0, "
            f"{environment.fingerprint()['mujoco']})") in md


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray not installed "
                    "(pip install 'mjlander[ray]')")
def test_a_ray_head_node_needs_the_token_the_campaign_guide_says_to_generate(tmp_path):
    """docs/campaigns.md: Ray starts clusters with token authentication, so `ray start --head`
    stops until `ray get-auth-token --generate` has written a token (in a fresh home here)."""
    from shutil import which

    ray_cli = which("ray", path=str(Path(sys.executable).parent))
    if ray_cli is None:
        pytest.skip("the ray command is not beside this Python")
    env = {**os.environ, "HOME": str(tmp_path), "RAY_USAGE_STATS_ENABLED": "0"}
    start = subprocess.run([ray_cli, "start", "--head", "--num-cpus", "1",
                            "--include-dashboard=false"], capture_output=True, text=True,
                           env=env, timeout=120)
    if "authentication" not in start.stdout + start.stderr:  # an older Ray without tokens
        subprocess.run([ray_cli, "stop"], capture_output=True, env=env, timeout=120)
        pytest.skip("this Ray starts a head node without a token")
    assert "ray get-auth-token --generate" in start.stdout + start.stderr
    generate = subprocess.run([ray_cli, "get-auth-token", "--generate"], capture_output=True,
                              text=True, env=env, timeout=120)
    assert generate.returncode == 0, generate.stderr
    assert (tmp_path / ".ray" / "auth_token").stat().st_size > 0


@pytest.mark.parametrize("duration_s", [-1.0, 0.0, math.inf, math.nan, 2e6])
def test_a_bad_duration_override_is_bad_input_before_any_work(tmp_path, duration_s):
    """`run_campaign(duration_s=...)` goes through the one duration check (`check_duration`), as
    ``--duration`` does: a ScenarioError naming it, and no campaign folder written."""
    out = tmp_path / "mc"
    with pytest.raises(scenario.ScenarioError, match="duration_s: must be in"):
        campaign.run_campaign("droptest", 2, duration_s=duration_s, out=out, progress=False)
    assert not out.exists()

"""A campaign run, or finished with ``resume``: its arguments checked, its folder settled and
locked, what it lacks run on a backend and recorded as it comes, summary.json written."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from pathlib import Path

from mjlander import environment
from mjlander import scenario as scenario_mod
from mjlander.campaign.backends import local_results, ray_results
from mjlander.campaign.progress import Progress
from mjlander.campaign.store import (SCHEMA, CampaignError, FolderLock, RunStore, load_config,
                                     scenario_hash)
from mjlander.campaign.summary import summarize
from mjlander.fileio import check_folder, write_json
from mjlander.plugins import check_scenario
from mjlander.scenario import Scenario


class CampaignInterrupted(RuntimeError):
    """SIGINT: the runs finished so far are recorded; ``--resume`` finishes the rest."""


def default_out(sc: Scenario, seed: int) -> Path:
    return Path("out") / "mc" / f"{sc.name}_s{seed}"


def default_wall_limit(sc: Scenario) -> float:
    """A run's default wall-clock limit [s]: its simulated duration in real time, at least a
    minute. The shipped scenarios run 6 (cortes2021_landing, 199 s in 32 s) to 80 (pontani2023,
    378 s in 4.7 s) times faster than real time on a loaded 2-core machine, so only a run that
    hangs or crawls meets it."""
    return max(60.0, sc.sim.duration_s)


def run_campaign(scenario: str | Path, n: int, seed: int = 0, out: str | Path | None = None,
                 workers: int | None = None, backend: str = "local",
                 ray_address: str | None = None, resume: bool = False,
                 duration_s: float | None = None, progress: bool = True,
                 stream=None, rerun_dir: str | Path | None = None,
                 rerun_runs: list[int] | None = None, wall_limit_s: float | None = None,
                 allow_plugin_code: bool = False, controller: str | None = None) -> dict:
    """Run (or, with ``resume``, finish) a campaign of ``n`` runs; returns summary.json's content.
    ``wall_limit_s``: each run's wall-clock limit (default: `default_wall_limit`, or what the
    campaign being resumed had). ``allow_plugin_code``: import the code the scenario names as its
    controller (asked at each invocation: campaign.json does not keep it). ``controller``: fly
    every run with this controller (``--controller``: a built-in, an entry point,
    ``package.module:Class`` or ``path/to/file.py:Class`` from the working directory), kept in
    campaign.json so that ``--resume`` and a replay fly it too.

    Raises ScenarioError / CampaignError on bad input (before anything is written or run),
    CampaignInterrupted on SIGINT (the finished runs are recorded)."""
    _check_arguments(n, seed, workers, backend, rerun_dir, rerun_runs, wall_limit_s)
    workers = workers or os.cpu_count() or 1
    sc = scenario_mod.load(scenario)
    if duration_s is not None:
        scenario_mod.check_duration(duration_s, "duration_s")  # bad input, before any work
    check_scenario(sc, allow_plugin_code)
    from mjlander.sim import preflight  # what `mjlander run` checks before its first step

    preflight.check_plant(sc)
    preflight.check_faults(sc)
    if controller is not None:
        controller = _absolute_plugin(controller)
        preflight.controller_for(sc, controller, True)  # a bad name fails here, before any run
    out = Path(out) if out is not None else default_out(sc, seed)
    spec = {"schema": SCHEMA, "scenario": str(Path(sc.source).resolve()), "scenario_name": sc.name,
            "scenario_hash": scenario_hash(sc), "seed": int(seed), "n": int(n),
            "duration_s": duration_s, "wall_limit_s": wall_limit_s,
            "dispersions": [dataclasses.asdict(d) for d in sc.dispersions],
            "rerun_dir": str(Path(rerun_dir).resolve()) if rerun_dir is not None else None,
            "rerun_runs": sorted(set(rerun_runs)) if rerun_runs is not None else None,
            "controller": controller}
    check_folder(out, "--out")
    if rerun_dir is not None:
        check_folder(rerun_dir, "--rerun")
    _settle(out, spec, resume)  # bad input fails here, before the folder is touched
    sc = sc.with_duration(duration_s)
    spec["wall_limit_s"] = spec["wall_limit_s"] or default_wall_limit(sc)
    out.mkdir(parents=True, exist_ok=True)
    with FolderLock(out):
        _settle(out, spec, resume)  # again, now that no one else can change it
        write_json(out / "campaign.json", spec)
        store = RunStore(out)
        outcomes: dict[str, int] = {}
        for k in store.done:
            if k < n:
                o = store.rows[k]["outcome"]
                outcomes[o] = outcomes.get(o, 0) + 1
        bar = Progress(sc.name, n, outcomes, stream=stream, enabled=progress)
        return _run_store({**spec, "allow_plugin_code": allow_plugin_code}, out, store, workers,
                          backend, ray_address, bar)


def _absolute_plugin(name: str) -> str:
    """``path/to/file.py:Class`` with the file's absolute path (a worker, or a resume from another
    folder, finds the same file); other names as given."""
    file, sep, cls = name.rpartition(":")
    if sep and file.endswith(".py"):
        return f"{Path(file).resolve()}:{cls}"
    return name


def _check_arguments(n, seed, workers, backend, rerun_dir, rerun_runs, wall_limit_s) -> None:
    if n < 1:
        raise CampaignError(f"-n: need at least 1 run, got {n}")
    if seed < 0:
        raise CampaignError(f"--seed: must be >= 0, got {seed}")
    if workers is not None and workers < 1:
        raise CampaignError(f"--workers: need at least 1, got {workers}")
    if backend not in ("local", "ray"):
        raise CampaignError(f"--backend: '{backend}' not one of ('local', 'ray')")
    if rerun_runs is not None and rerun_dir is None:
        raise CampaignError("--rerun-runs: give --rerun DIR too")
    if wall_limit_s is not None and not 0.0 < wall_limit_s < math.inf:
        raise CampaignError(f"--run-wall-limit: must be a positive number of seconds, "
                            f"got {wall_limit_s}")


def _settle(out: Path, spec: dict, resume: bool) -> None:
    """Check ``spec`` against what ``out`` holds, and complete it (created, wall limit)."""
    if (out / "campaign.json").exists():
        if not resume:
            raise CampaignError(f"--out: {out} holds a campaign already (--resume to finish it, "
                                "or choose another folder)")
        old = load_config(out)
        for key in ("scenario_hash", "seed", "duration_s", "controller"):
            if old.get(key) != spec[key]:
                raise CampaignError(f"--resume: {key} {spec[key]!r} differs from the campaign's "
                                    f"{old.get(key)!r} in {out}")
        spec["created"] = old.get("created")
        spec["wall_limit_s"] = spec["wall_limit_s"] or old.get("wall_limit_s")
    elif resume:
        raise CampaignError(f"--resume: no campaign in {out} (campaign.json missing)")
    else:
        spec["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    spec["environment"] = environment.fingerprint()  # of the process that started it


def _run_store(spec: dict, out: Path, store: "RunStore", workers: int, backend: str,
               ray_address: str | None, bar: Progress) -> dict:
    """Run what ``store`` lacks of the campaign ``spec``, recording each result as it comes."""
    n = spec["n"]
    todo = [k for k in range(n) if k not in store.done]
    if todo:
        bar.update()
    results = (local_results(spec, todo, workers) if backend == "local"
               else ray_results(spec, todo, workers, ray_address))
    try:
        for k, report, row in results:
            if store.add(k, report, row):
                bar.update(row["outcome"])
    except KeyboardInterrupt:
        results.close()
        bar.close()
        raise CampaignInterrupted(f"interrupted: {len(store.done)} of {n} runs recorded in {out}; "
                                  "finish with --resume") from None
    bar.close()
    summary = summarize(spec, [store.rows[k] for k in sorted(store.rows) if k < n])
    summary["out"] = str(out)
    write_json(out / "summary.json", summary)
    store.write_parquet()
    return summary

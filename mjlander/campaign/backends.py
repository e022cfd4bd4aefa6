"""Where a campaign's runs run: local worker processes (`mjlander.campaign.workers`) or Ray tasks,
each building its MuJoCo state from the scenario's path; results as they finish."""

from __future__ import annotations

import functools
import os
import time
from typing import Any, Callable, Iterator

from mjlander.campaign import workers as workers_mod
from mjlander.campaign.runs import run_one, run_seeds
from mjlander.campaign.store import CampaignError, campaign_scenario
from mjlander.campaign.workers import Result
from mjlander.scenario import Scenario
from mjlander.sim import run_report


_SCENARIOS: dict[tuple, Scenario] = {}  # in a worker: the campaign's scenario, loaded once


def _rss_mib() -> float:
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20
    except OSError:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def task(spec: dict, k: int) -> tuple[int, dict, dict]:
    """Run k in a worker: MuJoCo state is built here, from the scenario path, never shipped."""
    key = (spec["scenario"], spec["scenario_hash"], spec.get("duration_s"))
    try:
        if key not in _SCENARIOS:
            _SCENARIOS[key] = campaign_scenario(spec)
        record = spec.get("rerun_dir") is not None and (
            spec.get("rerun_runs") is None or k in spec["rerun_runs"])
        report, row = run_one(_SCENARIOS[key], spec["seed"], k,
                              spec["rerun_dir"] if record else None, spec.get("wall_limit_s"),
                              spec.get("allow_plugin_code", False), spec.get("controller"))
    except Exception as exc:  # the scenario file changed or vanished under the campaign
        report, row = failed(spec, k, f"{type(exc).__name__}: {exc}")
    row["worker"], row["rss_mib"] = os.getpid(), round(_rss_mib(), 1)
    return k, report, row


def failed(spec: dict, k: int, reason: str) -> tuple[dict, dict]:
    """An ``error`` result for run k made without running it (its worker died, say)."""
    seed = run_seeds(spec["seed"], k)[1]
    report = {**run_report.error(spec["scenario_name"], None, seed, reason),
              "campaign": {"run": k, "campaign_seed": spec["seed"], "values": None}}
    row = {"run": k, "seed": seed, "outcome": "error", "reason": " ".join(reason.split()),
           "wall_time_s": 0.0, "sim_time_s": None}
    return report, row


def local_results(spec: dict, todo: list[int], workers: int,
                  fn: Callable[[dict, int], Result] = task) -> Iterator[Result]:
    """Results as they finish, from ``workers`` spawned processes (`mjlander.campaign.workers`: a dying
    worker costs its run a retry, a run past ``spec["wall_limit_s"]`` its worker)."""
    limit = spec.get("wall_limit_s")
    return workers_mod.results(fn, spec, todo, workers, functools.partial(_failed_result, spec),
                               None if limit is None else limit, prepare=_prepare_worker)


def _prepare_worker() -> None:
    """A worker's one-off set-up before its first run (`mjlander.campaign.workers`, and each Ray task: a
    no-op once done in its process). Should it fail, the run fails with the reason itself."""
    from mjlander.plant.callbacks import warm_up

    try:
        warm_up()
    except Exception:
        pass


def _failed_result(spec: dict, k: int, reason: str) -> Result:
    return (k, *failed(spec, k, reason))


def ray_results(spec: dict, todo: list[int], workers: int,
                address: str | None = None) -> Iterator[Result]:
    """Results as they finish, from Ray tasks (one CPU each). Uses the Ray instance this process
    has already started, else ``ray.init(address)`` (a cluster) or a local instance of ``workers``
    CPUs, shut down again at the end."""
    try:
        import ray
    except ImportError:
        raise CampaignError("--backend ray: ray is not installed "
                            "(pip install 'mjlander[ray]')") from None
    own = not ray.is_initialized()
    if own:
        kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": "ERROR",
                                  "include_dashboard": False}
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=workers, **kwargs)
    remote = ray.remote(num_cpus=1, max_retries=1, num_returns="streaming")(_streamed_task)
    limit = spec.get("wall_limit_s")
    runs = {remote.remote(spec, k): k for k in todo}  # a generator per run: started, then result
    started: dict[Any, float] = {}  # generator -> when its run began (this process's clock)
    try:
        while runs:
            ready, _ = ray.wait(list(runs), num_returns=1, timeout=0.2)
            for gen in ready:
                k = runs[gen]
                try:
                    item = ray.get(next(gen))
                except Exception as exc:  # the task's worker died twice, or Ray lost it
                    del runs[gen]
                    started.pop(gen, None)
                    yield (k, *failed(spec, k, f"{type(exc).__name__}: {exc}"))
                    continue
                if item == _STARTED:
                    started[gen] = time.monotonic()
                else:
                    del runs[gen]
                    started.pop(gen, None)
                    yield item
            for gen, t0 in list(started.items()):
                if limit is not None and time.monotonic() - t0 > limit + workers_mod.KILL_GRACE_S:
                    ray.cancel(gen, force=True)  # kills the worker process that holds the run
                    k = runs.pop(gen)
                    started.pop(gen)
                    yield (k, *failed(spec, k, f"wall-clock limit: {limit:g} s (its Ray worker "
                                               "killed)"))
    finally:
        for gen in runs:
            ray.cancel(gen, force=True)
        if own:
            ray.shutdown()


_STARTED = "started"  # the first item a Ray run yields, as it begins


def _streamed_task(spec: dict, k: int) -> Iterator[Any]:
    """`task` as a Ray generator: first that the run has begun (the wall-clock limit counts from
    there, after the worker's one-off set-up, as a local worker's), then its result."""
    _prepare_worker()  # the compiled callback loaded: the first run of a Ray worker pays it otherwise
    yield _STARTED
    yield task(spec, k)

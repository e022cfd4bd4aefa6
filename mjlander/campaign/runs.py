"""One run of a campaign: its dispersions drawn, its simulation flown, its runs.csv row.

Seeds. Run ``k`` of a campaign with seed ``S`` takes ``SeedSequence(S, spawn_key=(k,))`` (the
``k``-th child of ``SeedSequence(S).spawn``); its two children seed the dispersion draws and the
simulation (jet noise, controller seed). A run therefore depends only on (scenario, S, k): not on
the worker, the backend, the number of runs or the order they finish in.

Columns of runs.csv: ``run, seed, outcome, reason, wall_time_s, sim_time_s``, then each dispersed
value by its scenario path (``initial_state.altitude_m``, ``initial_state.omega_body_degps[1]``,
``faults[0].start_s``: the value the run used, nominal plus offset), what the run drew of each
fault (``faults[0].kind``, ``faults[0].drawn``, ``faults[0].target``, ``faults[0].onset_s``: null
if it never became active), then the report's terminal quantities by their JSON
path (``touchdown.com_velocity_surface_mps.vertical``, ``touchdown.pads.pad_1.velocity_surface_mps.
east``, ``final_state.mass_kg``, derived ``final_state.altitude_m``, ``engine_cutoff.tilt_deg``
where the run has an engine cut-off), then ``worker`` (pid) and
``rss_mib`` (the worker's resident memory after the run). A column first seen after the header was
written (the first touchdown after runs that had none) extends the header (the file is rewritten
atomically).
"""

from __future__ import annotations

import math
import time
from typing import Any

from mjlander import environment
from mjlander import scenario as scenario_mod
from mjlander.scenario import Scenario
from mjlander.sim import run_report


def run_seeds(campaign_seed: int, k: int) -> tuple[Any, int]:
    """(numpy Generator for run k's dispersion draws, run k's simulation seed)."""
    import numpy as np

    draws, sim = np.random.SeedSequence(campaign_seed, spawn_key=(k,)).spawn(2)
    return np.random.default_rng(draws), int(sim.generate_state(1, np.uint32)[0])


def draw(sc: Scenario, rng: Any) -> dict[str, float | tuple[float, ...]]:
    """Each dispersed path's value for one run (nominal + offset), in ``[dispersions]`` order."""
    import numpy as np
    from scipy.special import ndtr, ndtri

    def truncnorm(mean: float, sigma: float, low: float, high: float) -> float:
        u = rng.random() + 2.0 ** -54  # in (0, 1): ndtri never sees 0
        if sigma == 0.0:
            return mean
        a, b = ndtr((low - mean) / sigma), ndtr((high - mean) / sigma)
        return float(min(max(mean + sigma * ndtri(a + u * (b - a)), low), high))

    values: dict[str, float | tuple[float, ...]] = {}
    for d in sc.dispersions:
        nominal, _, _ = scenario_mod.locate(sc, d.path)
        if d.kind == "sphere":
            u = rng.standard_normal(3)
            u /= np.linalg.norm(u)
            offset = (truncnorm(d.mean, d.sigma, d.low, d.high) * u).tolist()
        elif d.kind == "normal":
            offset = [truncnorm(d.mean, d.sigma, d.low, d.high) for _ in range(d.size)]
        else:
            offset = [d.low + (d.high - d.low) * rng.random() for _ in range(d.size)]
        if d.size == 1:
            values[d.path] = float(nominal) + offset[0]
        else:
            values[d.path] = tuple(float(x) + o for x, o in zip(nominal, offset))
    return values


def run_one(sc: Scenario, campaign_seed: int, k: int, rerun_dir: str | None = None,
            wall_limit_s: float | None = None, allow_plugin_code: bool = False,
            controller: str | None = None) -> tuple[dict, dict]:
    """Run k of a campaign over ``sc``: (its report, its runs.csv row). Whatever goes wrong in the
    run (a drawn value out of range, a plugin that fails to load, a controller that raises) is an
    ``error`` report, never an exception. With ``rerun_dir`` the run is recorded to
    ``rerun_dir/run_0000k.rrd`` under the campaign's shared application id (a sink: the run's
    results do not change). ``controller`` (``mjlander mc --controller``) flies the run in place of
    the scenario's, as ``mjlander run --controller`` does."""
    rng, sim_seed = run_seeds(campaign_seed, k)
    values = draw(sc, rng)
    wall0 = time.perf_counter()
    try:
        run_sc = scenario_mod.apply_values(sc, values)
        from mjlander.sim.simulation import Simulation

        listeners = []
        if rerun_dir is not None:
            from mjlander.viz.recording import for_run

            listeners.append(for_run(rerun_dir, k))
        report = Simulation(run_sc, seed=sim_seed, listeners=listeners, wall_limit_s=wall_limit_s,
                            allow_plugin_code=allow_plugin_code,
                            controller_name=controller).run().report
    except Exception as exc:  # one run's failure is a result, not the campaign's end
        report = run_report.error(sc.name, controller or sc.controller.name, sim_seed,
                                  f"{type(exc).__name__}: {exc}", time.perf_counter() - wall0)
    report["campaign"] = {"run": k, "campaign_seed": campaign_seed,
                          "values": {p: list(v) if isinstance(v, tuple) else v
                                     for p, v in values.items()}}
    return report, make_row(sc, k, values, report)


def make_row(sc: Scenario, k: int, values: dict, report: dict) -> dict:
    row: dict[str, Any] = {"run": k, "seed": report["seed"], "outcome": report["outcome"],
                           "reason": " ".join(str(report["reason"]).split()),
                           "wall_time_s": report["wall_time_s"], "sim_time_s": report["sim_time_s"]}
    for path, v in values.items():
        if isinstance(v, tuple):
            row.update({f"{path}[{i}]": x for i, x in enumerate(v)})
        else:
            row[path] = v
    for f in report.get("faults") or ():  # what the run drew of each fault
        row.update({f"faults[{f['index']}].kind": f["kind"], f"faults[{f['index']}].drawn": f["drawn"],
                    f"faults[{f['index']}].target": ",".join(f["targets"]),
                    f"faults[{f['index']}].onset_s": f["onset_s"]})
    row["propellant_used_kg"] = report.get("propellant_used_kg")
    row["environment"] = environment.label(report["environment"])  # of the process that ran it
    fs = report.get("final_state")
    if fs:
        from mjlander.plant.planets import PLANETS

        row["final_state.altitude_m"] = math.hypot(*fs["r_pci_m"]) - PLANETS[
            sc.environment.planet].radius_m
    row.update(terminal_columns(report))
    return row


def terminal_columns(report: dict) -> dict:
    """A run report's terminal quantities as runs.csv columns, named by their JSON path: the final
    state (its ``t_s`` aside), the touchdown (its thresholds aside) and the engine cut-off, each
    where the run has it (`mjlander.analysis.golden` compares a selection of them)."""
    out: dict[str, Any] = {}
    fs = report.get("final_state")
    if fs:
        _flatten("final_state", {k_: v for k_, v in fs.items() if k_ != "t_s"}, out)
    td = report.get("touchdown")
    if td:
        _flatten("touchdown", {k_: v for k_, v in td.items() if k_ != "thresholds"}, out)
    if report.get("engine_cutoff"):
        _flatten("engine_cutoff", report["engine_cutoff"], out)
    return out


def _flatten(prefix: str, value: Any, out: dict) -> None:
    """JSON -> columns by path; lists of named tables (the pads) by name, other lists by index."""
    if isinstance(value, dict):
        for key, v in value.items():
            _flatten(f"{prefix}.{key}", v, out)
    elif isinstance(value, list):
        if value and all(isinstance(x, dict) and "name" in x for x in value):
            for x in value:
                _flatten(f"{prefix}.{x['name']}", {k: v for k, v in x.items() if k != "name"}, out)
        else:
            for i, x in enumerate(value):
                _flatten(f"{prefix}[{i}]", x, out)
    else:
        out[prefix] = value

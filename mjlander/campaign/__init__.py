"""Monte Carlo campaigns: dispersions drawn per run, runs in worker processes or on Ray, results
appended as they finish, resumable after a kill, any run replayable alone.

A campaign is a folder::

    DIR/campaign.json        what was asked: scenario (path and content hash), seed, n, duration
    DIR/runs.csv             one row per finished run, appended at once (see `ROW_LEADING`)
    DIR/runs/run_00042.json  each run's full report (a `mjlander.sim.run_report` with its "campaign" entry)
    DIR/summary.json         counts per outcome, mean/std/min/max of every terminal quantity
    DIR/runs.parquet         runs.csv as an Apache Parquet table with typed columns, written when
                             the campaign call ends (where pyarrow is installed: mjlander[parquet])
    DIR/.lock                held (flock) by the campaign running in DIR; names it (pid, host)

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

Crash safety. The parent alone writes, and one parent per folder (`FolderLock`: a second
``mc --resume`` on a folder in use exits 2 naming the holder). A run's JSON is written atomically
(temporary file + rename), then its row is appended in one write and fsynced; runs.csv is the
record of what is done. A kill at any point leaves at most a partial last line; ``--resume``
checks every row against its run's JSON (`RunStore`), drops what is cut, malformed, repeated or
not backed by a whole report, rewrites runs.csv clean, and runs the runs without a row again, so
none is lost or duplicated. A run that raises (``SystemExit`` and ``KeyboardInterrupt`` from flight
software too) is a row with outcome ``error`` and the reason; a worker process that dies
(segfault, OOM kill) is replaced and its run retried once; a run that kills its worker again, or
runs past its wall-clock limit, is an ``error`` row (`mjlander.campaign.workers`).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import io
import json
import math
import os
import stat
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator

from mjlander import environment
from mjlander.sim import run_report
from mjlander import scenario as scenario_mod
from mjlander.campaign import workers as workers_mod
from mjlander.fileio import check_folder, read_regular, write_atomic, write_json
from mjlander.plugins import check_scenario
from mjlander.scenario import Scenario, ScenarioError
from mjlander.terminal import escape
from mjlander.campaign.workers import Result

SCHEMA = "mjlander.campaign/1"
SUMMARY_SCHEMA = "mjlander.campaign-summary/1"
ROW_LEADING = ("run", "seed", "outcome", "reason", "wall_time_s", "sim_time_s")
NOT_QUANTITIES = {"run", "seed", "outcome", "reason", "worker"}  # not averaged in summary.json


class CampaignError(ValueError):
    """Bad campaign input: a folder that holds another campaign, a resume that does not match."""


class CampaignInterrupted(RuntimeError):
    """SIGINT: the runs finished so far are recorded; ``--resume`` finishes the rest."""


# ---- one run -----------------------------------------------------------------------------------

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
        _flatten("final_state", {k_: v for k_, v in fs.items() if k_ != "t_s"}, row)
    td = report.get("touchdown")
    if td:
        _flatten("touchdown", {k_: v for k_, v in td.items() if k_ != "thresholds"}, row)
    if report.get("engine_cutoff"):
        _flatten("engine_cutoff", report["engine_cutoff"], row)
    return row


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


# ---- the campaign folder -------------------------------------------------------------------------

def scenario_hash(sc: Scenario) -> str:
    """Content hash of a loaded scenario (the vehicle file's values included; not its file path).
    Only values that differ from their field's default enter it, so a scenario keeps its hash when
    the schema gains fields with defaults (and a campaign stays resumable across such versions)."""
    text = json.dumps(_explicit(dataclasses.replace(sc, source="")), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _explicit(obj: Any) -> Any:
    """JSON-ready form of a scenario value, dataclass fields equal to their default left out."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.default is not dataclasses.MISSING and value == f.default:
                continue
            if f.default_factory is not dataclasses.MISSING and value == f.default_factory():
                continue
            out[f.name] = _explicit(value)
        return out
    if isinstance(obj, dict):
        return {str(k): _explicit(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_explicit(v) for v in obj]
    return obj


def load_config(out: Path) -> dict:
    path = Path(out) / "campaign.json"
    if not os.path.lexists(path):
        raise CampaignError(f"{out}: no campaign here (campaign.json missing)")
    try:
        config = json.loads(read_regular(path, CampaignError))
    except RecursionError:
        raise CampaignError(f"{path}: not valid JSON: nested too deeply") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CampaignError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(config, dict):
        raise CampaignError(f"{path}: expected a JSON object, got {type(config).__name__}")
    if config.get("schema") != SCHEMA:
        raise CampaignError(f"{path}: schema {escape(repr(config.get('schema')))[:80]}, expected "
                            f"{SCHEMA!r}")
    for key, (types, required, ok, want) in CONFIG_KEYS.items():
        if key not in config:
            if required:
                raise CampaignError(f"{path}: {key}: required key missing")
            continue
        value = config[key]
        if isinstance(value, bool) and bool not in types or not isinstance(value, types) or (
                value is not None and not ok(value)):
            raise CampaignError(f"{path}: {key}: expected {want}, got {escape(repr(value))[:80]}")
    return config


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_dispersion(d: Any) -> bool:
    """A `scenario.Dispersion` as campaign.json holds it (an infinite bound written as null)."""
    def number(x: Any, none_ok: bool = False) -> bool:
        return (x is None and none_ok) or (isinstance(x, (int, float)) and not isinstance(x, bool))

    return (isinstance(d, dict) and isinstance(d.get("path"), str)
            and d.get("kind") in scenario_mod.DISPERSION_KINDS and number(d.get("sigma"))
            and number(d.get("mean")) and number(d.get("low"), True)
            and number(d.get("high"), True) and _is_int(d.get("size")) and 1 <= d["size"] <= 10 ** 6)


# campaign.json's keys: (types, required, check of a value that is not None, what is expected)
CONFIG_KEYS: dict[str, tuple[tuple[type, ...], bool, Callable[[Any], bool], str]] = {
    "scenario": ((str,), True, lambda x: bool(x), "the scenario's path"),
    "scenario_name": ((str,), True, lambda x: True, "a string"),
    "scenario_hash": ((str,), True, lambda x: len(x) == 16 and all(c in "0123456789abcdef"
                                                                   for c in x),
                      "16 hex digits"),
    "seed": ((int,), True, lambda x: 0 <= x < 2 ** 63, "an integer >= 0"),
    "n": ((int,), True, lambda x: 1 <= x <= 10 ** 9, "a number of runs >= 1"),
    "duration_s": ((int, float, type(None)), False, lambda x: 0.0 < x <= 1e6,
                   "null or a duration in (0, 1e6] s"),
    "wall_limit_s": ((int, float, type(None)), False, lambda x: 0.0 < x < math.inf,
                     "null or a positive number of seconds"),
    "controller": ((str, type(None)), False, lambda x: bool(x),
                   "null or a controller name (mjlander mc --controller)"),
    "dispersions": ((list,), False, lambda x: all(_is_dispersion(d) for d in x),
                    "a list of dispersions (path, kind, sigma, mean, low, high, size)"),
    "rerun_dir": ((str, type(None)), False, lambda x: True, "null or a folder"),
    "rerun_runs": ((list, type(None)), False, lambda x: all(_is_int(k) and k >= 0 for k in x),
                   "null or a list of run indices"),
    "created": ((str, type(None)), False, lambda x: True, "a time stamp"),
    "versions": ((dict,), False, lambda x: True, "an object"),
}


def campaign_scenario(config: dict, name_or_path: str | Path | None = None) -> Scenario:
    """The scenario a campaign runs (from its recorded path, or the one given), checked against
    the campaign's content hash and with its duration override applied."""
    sc = scenario_mod.load(name_or_path if name_or_path is not None else config["scenario"])
    if scenario_hash(sc) != config["scenario_hash"]:
        raise CampaignError(f"--campaign: scenario {sc.source} differs from the one campaign "
                            f"{config['scenario']} ran (content hash {scenario_hash(sc)} != "
                            f"{config['scenario_hash']})")
    return sc.with_duration(config.get("duration_s"))


def replay(config: dict, k: int, name_or_path: str | Path | None = None,
           allow_plugin_code: bool = False) -> dict:
    """Run k of a campaign again, in this process: the same report, its wall-clock entries aside
    (`mjlander.sim.run_report.deterministic`)."""
    if not 0 <= k < config["n"]:
        raise CampaignError(f"--run: {k} not in 0..{config['n'] - 1}")
    sc = campaign_scenario(config, name_or_path)
    check_scenario(sc, allow_plugin_code)
    return run_one(sc, config["seed"], k, allow_plugin_code=allow_plugin_code,
                   controller=config.get("controller"))[0]


def run_json_path(out: Path, k: int) -> Path:
    return Path(out) / "runs" / f"run_{k:05d}.json"


class RunStore:
    """runs.csv and runs/: the parent's append-only record of finished runs.

    On opening, a row counts only if it is whole and its run's JSON report parses and agrees with
    it (run, outcome): a row cut by a kill, a malformed or repeated row, or a damaged report is
    dropped, so that run is run again. A writer (``repair``) rewrites runs.csv without them
    (atomically), so the file stays clean for other readers; a reader leaves it as it is."""

    def __init__(self, out: Path, repair: bool = True):
        self.out = Path(out)
        self.csv = self.out / "runs.csv"
        for path in (self.out / "runs", self.csv, self.out / "runs.parquet"):  # written in,
            if path.is_symlink():  # never through: a campaign folder is data
                raise CampaignError(f"{path}: a symlink; not written through")
        runs = self.out / "runs"
        if os.path.lexists(runs) and not runs.is_dir():
            raise CampaignError(f"{runs}: not a directory (the runs' reports go there); move it "
                                "away")
        if repair:
            runs.mkdir(parents=True, exist_ok=True)
            for entry in os.scandir(runs):  # written in: refused before any run, not after one
                if entry.name.startswith("run_") and not entry.is_file(follow_symlinks=False):
                    raise CampaignError(f"{entry.path}: not a regular file (a symlink, FIFO or "
                                        "folder); not written through; move it away")
        self.header: list[str] = []
        self.rows: dict[int, dict] = {}
        if self.csv.exists():
            self._load(repair)

    def _load(self, repair: bool) -> None:
        lines = read_regular(self.csv, CampaignError).decode(errors="replace").splitlines(
            keepends=True)
        if not lines:
            return
        self.header = next(csv.reader([lines[0]]), [])
        if not lines[0].endswith("\n") or not set(ROW_LEADING) <= set(self.header):
            raise CampaignError(f"{self.csv}: header damaged (want {', '.join(ROW_LEADING)}, ...); "
                                "move the file away and --resume runs every run again")
        kept = lines[:1]
        for line in lines[1:]:
            rec = self._valid(line)
            if rec is not None and rec["run"] not in self.rows:
                self.rows[rec["run"]] = rec
                kept.append(line)
        if repair and len(kept) != len(lines):
            write_atomic(self.csv, "".join(kept), newline=False)

    def _valid(self, line: str) -> dict | None:
        """The row on ``line``, parsed, if it is whole and its run's report backs it."""
        try:
            fields = next(csv.reader([line]))
        except (csv.Error, StopIteration):
            return None
        if not line.endswith("\n") or len(fields) != len(self.header):
            return None
        rec = {c: _parse(v) for c, v in zip(self.header, fields)}
        k, outcome = rec["run"], rec["outcome"]
        if isinstance(k, bool) or not isinstance(k, int) or k < 0 or not isinstance(outcome, str):
            return None
        try:
            report = json.loads(read_regular(run_json_path(self.out, k)))
        except (OSError, ValueError, RecursionError):
            return None
        if not (isinstance(report, dict) and report.get("outcome") == outcome
                and (report.get("campaign") or {}).get("run") == k):
            return None
        return rec

    @property
    def done(self) -> set[int]:
        return set(self.rows)

    def add(self, k: int, report: dict, row: dict) -> bool:
        """Record one finished run; False (and nothing written) if it is recorded already."""
        if k in self.rows:
            return False
        write_json(run_json_path(self.out, k), report)
        new = [c for c in row if c not in self.header]
        if new or not self.csv.exists():
            self.header += new
            text = _csv_lines([self.header] + [[_fmt(r.get(c)) for c in self.header]
                                               for r in self._ordered()] +
                              [[_fmt(row.get(c)) for c in self.header]])
            write_atomic(self.csv, text, newline=False)
        else:
            line = _csv_lines([[_fmt(row.get(c)) for c in self.header]])
            fd = os.open(self.csv, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW | os.O_NONBLOCK)
            try:
                if not stat.S_ISREG(os.fstat(fd).st_mode):  # a FIFO put there since it was read
                    raise CampaignError(f"{self.csv}: not a regular file; not written")
                os.write(fd, line.encode())
                os.fsync(fd)
            finally:
                os.close(fd)
        self.rows[k] = {c: row.get(c) for c in self.header}
        return True

    def _ordered(self) -> list[dict]:
        return [self.rows[k] for k in self.rows]

    def write_parquet(self) -> Path | None:
        """runs.parquet: the rows by run index, each column typed (int64, float64, bool or string;
        an empty cell is null). None, and nothing written, without pyarrow."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            return None
        rows = [self.rows[k] for k in sorted(self.rows)]
        table = pa.table({c: _arrow_column(pa, [r.get(c) for r in rows]) for c in self.header})
        path = self.out / "runs.parquet"
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        write_atomic(path, sink.getvalue().to_pybytes())  # the other files' mode, never a link
        return path


def _arrow_column(pa, values: list):
    """One typed column: int64 if every value is an int, float64 if every value is a number,
    bool if every value is a bool, else string (None is null in each)."""
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, pa.bool_())
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, pa.int64())
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    return pa.array([None if v is None else str(v) for v in values], pa.string())


def _csv_lines(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    return str(v)


def _parse(s: str) -> Any:
    if s == "":
        return None
    if s in ("True", "False"):
        return s == "True"
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        return s


def summarize(config: dict, rows: list[dict]) -> dict:
    """summary.json: counts per outcome and mean/std (sample)/min/max of each numeric column."""
    outcomes: dict[str, int] = {}
    for r in rows:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    stats = {}
    columns = list(dict.fromkeys(c for r in rows for c in r))
    for c in columns:
        if c in NOT_QUANTITIES:
            continue
        values = [float(r[c]) for r in rows if isinstance(r.get(c), (int, float))
                  and not isinstance(r.get(c), bool)]
        xs = [x for x in values if math.isfinite(x)]
        if xs:
            stats[c] = _stats(xs)
        if len(xs) < len(values):
            stats.setdefault(c, {"n": 0})["non_finite"] = len(values) - len(xs)
    return {"schema": SUMMARY_SCHEMA, "scenario": config["scenario_name"], "seed": config["seed"],
            "n": config["n"], "runs": len(rows), "complete": len(rows) >= config["n"],
            "outcomes": dict(sorted(outcomes.items())), "quantities": stats}


def _stats(xs: list[float]) -> dict:
    """n, mean, sample std, min and max of finite numbers. Summed scaled by a power of two (exact:
    the same result as unscaled), so no sum overflows; a std beyond the float range (values near
    1e308 of both signs) is None, with ``"overflow": ["std"]``."""
    n = len(xs)
    k = math.frexp(max(abs(x) for x in xs))[1]
    ys = [math.ldexp(x, -k) for x in xs]  # |y| < 1
    mean_y = math.fsum(ys) / n
    var_y = math.fsum((y - mean_y) ** 2 for y in ys) / (n - 1) if n > 1 else 0.0
    out = {"n": n, "mean": math.ldexp(mean_y, k), "std": None, "min": min(xs), "max": max(xs)}
    try:
        out["std"] = math.ldexp(math.sqrt(var_y), k)
    except OverflowError:
        out["overflow"] = ["std"]
    return out


# ---- workers -------------------------------------------------------------------------------------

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


# ---- progress --------------------------------------------------------------------------------------

class Progress:
    """One status line on stderr: runs done, outcomes so far, rate and ETA (redrawn in place on a
    terminal; elsewhere a line per tenth of the campaign)."""

    def __init__(self, name: str, total: int, outcomes: dict[str, int], stream=None,
                 enabled: bool = True):
        self.name, self.total, self.outcomes = name, total, dict(outcomes)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start_done = sum(self.outcomes.values())
        self.t0 = time.perf_counter()
        self._last_decile = -1

    def update(self, outcome: str | None = None) -> None:
        if outcome is not None:
            self.outcomes[outcome] = self.outcomes.get(outcome, 0) + 1
        if not self.enabled:
            return
        done = sum(self.outcomes.values())
        decile = done * 10 // max(self.total, 1)
        if not self.tty and decile == self._last_decile and done < self.total:
            return
        self._last_decile = decile
        new, dt = done - self.start_done, time.perf_counter() - self.t0
        rate = new / dt if dt > 0 and new else 0.0
        eta = _clock((self.total - done) / rate) if rate else "--:--"
        counts = ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        line = escape(f"mc {self.name}: {done}/{self.total} runs [{counts or 'none yet'}] "
                      f"{rate * 60:.1f} runs/min, ETA {eta}")
        self.stream.write(("\r" + line + "\x1b[K") if self.tty else line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class FolderLock:
    """One campaign at a time per folder: an exclusive ``flock`` on ``DIR/.lock``, a file that
    names its holder (pid, host, since when). The kernel releases the lock when the holder exits,
    however it exits, so a killed campaign leaves nothing to clean up."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self.fd: int | None = None

    def __enter__(self) -> "FolderLock":
        import fcntl
        import socket

        try:
            fd = os.open(self.out / ".lock", os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
        except OSError as exc:
            raise CampaignError(f"--out: {self.out / '.lock'}: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 300).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise CampaignError(f"--out: {self.out} is in use by {holder} (one campaign per "
                                "folder at a time)") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on host {socket.gethostname()} since "
                     f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n".encode())
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        os.close(self.fd)


# ---- the campaign ---------------------------------------------------------------------------------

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


def read_rows(out: str | Path) -> list[dict]:
    """runs.csv as parsed rows, by run index (the rows `RunStore` counts)."""
    store = RunStore(out, repair=False)
    return [store.rows[k] for k in sorted(store.rows)]


__all__ = ["CampaignError", "CampaignInterrupted", "RunStore", "draw", "load_config",
           "local_results", "ray_results", "read_rows", "replay", "run_campaign", "run_one",
           "run_seeds", "scenario_hash", "summarize", "ScenarioError"]

"""The campaign folder: campaign.json (what was asked), runs.csv and runs/ (`RunStore`: what is
done), its lock (`FolderLock`), and a run replayed from it.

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
import hashlib
import io
import json
import math
import os
import stat
import time
from pathlib import Path
from typing import Any, Callable

from mjlander import scenario as scenario_mod
from mjlander.campaign.runs import run_one
from mjlander.fileio import read_regular, write_atomic, write_json
from mjlander.plugins import check_scenario
from mjlander.scenario import Scenario
from mjlander.terminal import escape

SCHEMA = "mjlander.campaign/1"
ROW_LEADING = ("run", "seed", "outcome", "reason", "wall_time_s", "sim_time_s")


class CampaignError(ValueError):
    """Bad campaign input: a folder that holds another campaign, a resume that does not match."""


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


def read_rows(out: str | Path) -> list[dict]:
    """runs.csv as parsed rows, by run index (the rows `RunStore` counts)."""
    store = RunStore(out, repair=False)
    return [store.rows[k] for k in sorted(store.rows)]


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

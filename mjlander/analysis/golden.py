"""Golden terminal states: regression tests on the run report's touchdown and final-state
quantities, built for a simulator whose terminal state is decided by discrete events.

A golden file holds one case (a scenario at a seed, at its own stepping or the fixed reference):
the nominal run's quantities, the environment that wrote it (`mjlander.environment`), and a
reference ensemble: the same case re-run ``members`` times with the initial position moved by
`PERTURBATION_M` along a seeded random direction (member k: ``numpy.random.default_rng(k)``).
1e-9 m is a few units in the last place of a lunar radius: the ensemble samples the spread that a
change of round-off alone gives the terminal state, once the flight's discrete events (which
control tick cuts the engine, which pad touches first, a jet pulse's width) have amplified it.

Comparison:
* the environment equals the golden's: every quantity exactly, bit for bit;
* it differs (another mujoco, numpy, CPU, ...): the ensemble consistency test (after Baker et al.
  2015, GMD 8:2829). Each quantity's distance from the ensemble mean in ensemble standard
  deviations (with a floor: one fine step for event times, `REL_FLOOR` of the value otherwise)
  must be at most `K_SIGMA`; a categorical quantity (the outcome) must be one the ensemble
  produced. By the sample Chebyshev inequality (Saw, Yang & Mo 1984) a run of the ensemble's own
  distribution, whatever its shape, exceeds `K_SIGMA` with probability below ~1/K_SIGMA^2 per
  quantity; what dominates a suite's false alarms is a run landing in a rare mode of the flight
  that the ensemble did not sample, so a case whose nominal run fails is re-run
  (`CONFIRM_MEMBERS`) and fails only when `CONFIRM_FAILS` of its runs do. The false-alarm rate
  and the power are measured in reports/golden.md (benchmarks/golden_consistency.py).

    mjlander golden [SCENARIO ...]             compare the shipped goldens (all, or these scenarios')
    mjlander golden --update [SCENARIO ...]    regenerate them (in a checkout; --extend: add members)
    mjlander golden --dir DIR SCENARIO ...     the same for your own scenarios' goldens in DIR
"""

from __future__ import annotations

import datetime
import json
import os
import re
import stat
import subprocess
import tomllib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from mjlander import environment
from mjlander.campaign import terminal_columns
from mjlander.fileio import strict_json, write_atomic
from mjlander.paths import asset_path, in_checkout, project_root

SHIPPED_DIR = asset_path("golden")
SEEDS_FILE = SHIPPED_DIR / "seeds.toml"  # scenario = [seeds], where a case runs more than seed 0
FIXED_TABLE = "fixed_stepping"  # [fixed_stepping] scenario = [seeds]: cases at the fixed reference
SCHEMA = "mjlander.golden/3"  # 3: the quantities under the names of a campaign's runs.csv

PERTURBATION_M = 1e-9  # [m] initial position offset of each ensemble member
MEMBERS = 40  # ensemble members written by --update (reports/golden.md: what the size buys)
K_SIGMA = 10.0  # ensemble standard deviations a quantity may lie from the ensemble mean
CONFIRM_MEMBERS = (1001, 1002, 1003, 1004)  # re-runs of a case whose nominal run fails the test
CONFIRM_FAILS = 3  # of the 5 runs (nominal and re-runs) outside the ensemble: the case fails
REL_FLOOR = 1e-9  # the spread's floor, relative to the value, where the ensemble barely moves
COMPARED = re.compile(  # the terminal columns compared: final state, touchdown and each pad's
    r"final_state\.((r_pci_m|v_pci_mps|q_pci_wxyz|omega_body_radps)\[\d+\]|mass_kg)"
    r"|touchdown\.(t_s|tilt_deg|com_velocity_surface_mps\.\w+)"
    r"|touchdown\.pads\.[^.]+\.(first_contact_t_s|velocity_surface_mps\.\w+|peak_normal_force_N"
    r"|max_stroke_m)")


class GoldenError(ValueError):
    """A golden folder or file that cannot be used (bad input: exit 2)."""


class MissingExtra(RuntimeError):
    """The case's controller needs an optional extra that is not installed."""


@dataclass(frozen=True)
class Case:
    scenario: str  # a shipped scenario's name, or a path (relative to the golden folder)
    seed: int = 0
    stepping: str | None = None  # None: the scenario's own; "fixed": the fixed reference

    @property
    def stem(self) -> str:
        return (f"{Path(self.scenario).stem}{'' if self.stepping is None else '_' + self.stepping}"
                f"_seed{self.seed}")

    @property
    def label(self) -> str:
        step = "" if self.stepping is None else f" ({self.stepping} stepping)"
        return f"{self.scenario}{step} seed {self.seed}"


# ---- which cases ---------------------------------------------------------------------------------

def _seeds_file() -> dict:
    return tomllib.loads(SEEDS_FILE.read_text()) if SEEDS_FILE.is_file() else {}


def cases() -> tuple[tuple[str, tuple[int, ...]], ...]:
    """(scenario, seeds): every shipped scenario at seed 0 unless `SEEDS_FILE` lists its seeds."""
    from mjlander.scenario import shipped

    seeds = _seeds_file()
    return tuple((name, tuple(seeds.get(name, (0,)))) for name in sorted(shipped()))


def all_cases() -> list[Case]:
    """The shipped cases: each of `cases` at the scenario's own stepping, then those
    `SEEDS_FILE` lists under [fixed_stepping] at the fixed reference stepping."""
    fixed = _seeds_file().get(FIXED_TABLE, {})
    return ([Case(s, k) for s, seeds in cases() for k in seeds]
            + [Case(s, k, "fixed") for s, seeds in sorted(fixed.items()) for k in seeds])


def select(scenarios: Iterable[str] = (), directory: Path | None = None,
           seeds: Iterable[int] = ()) -> list[Case]:
    """The cases a command names. Shipped goldens (``directory`` None): every case, or those of
    ``scenarios``. A folder of one's own: ``scenarios`` at ``seeds`` (default 0), or, with no
    scenario named, the case of every golden file in it."""
    scenarios, seeds = list(scenarios), list(seeds) or [0]
    if directory is None:
        known = all_cases()
        if unknown := sorted(set(scenarios) - {c.scenario for c in known}):
            raise GoldenError(f"golden: no shipped scenario {', '.join(unknown)}")
        return [c for c in known if not scenarios or c.scenario in scenarios]
    if scenarios:
        return [Case(_relative(s, directory), k) for s in scenarios for k in seeds]
    if not directory.is_dir():
        raise GoldenError(f"golden: --dir {directory}: not a folder")
    return [Case(**load(p)["case"]) for p in sorted(directory.glob("*_seed*.json"))]


def _relative(scenario: str, directory: Path) -> str:
    """A scenario path as the golden folder records it: relative to that folder."""
    from mjlander.scenario.loading import _is_path

    if not _is_path(scenario):
        return scenario
    return os.path.relpath(Path(scenario).resolve(), directory.resolve())


def path_for(case: Case, directory: Path | None = None) -> Path:
    return (SHIPPED_DIR if directory is None else directory) / f"{case.stem}.json"


# ---- running a case --------------------------------------------------------------------------------

def direction(member: int) -> np.ndarray:
    """Member k's unit offset direction (pci): a seeded Gaussian draw, normalised."""
    u = np.random.default_rng(member).normal(size=3)
    return u / np.linalg.norm(u)


def run_case(case: Case, member: int | None = None, directory: Path | None = None,
             plant: Callable | None = None) -> dict:
    """The run report of a case: nominal (``member`` None) or ensemble member k, its initial
    position moved by PERTURBATION_M along `direction` (k). ``plant`` (the simulation, before it
    runs) makes a deliberate change (benchmarks/golden_consistency.py). A controller that needs a
    missing extra raises `MissingExtra`."""
    from mjlander import scenario as scenario_mod
    from mjlander.scenario.loading import _is_path
    from mjlander.sim.simulation import Simulation

    source = case.scenario
    if directory is not None and _is_path(source):
        source = str(directory / source)
    sc = scenario_mod.load(source)
    if case.stepping is not None:
        sc = sc.with_overrides(sim=replace(sc.sim, stepping=case.stepping))
    try:
        sim = Simulation(sc, seed=case.seed)
    except Exception as exc:  # noqa: BLE001 - a missing extra is told apart, the rest re-raised
        if (extra := _missing_extra(exc)) is not None:
            raise MissingExtra(extra) from None
        raise
    if member is not None:
        sim.initial = replace(sim.initial, r_pci_m=sim.initial.r_pci_m + PERTURBATION_M * direction(member))
    if plant is not None:
        plant(sim)
    return sim.run().report


def _missing_extra(exc: BaseException) -> str | None:
    """'name the extra: the message' where ``exc`` (or what caused it) says a module is missing."""
    chain, e = [], exc
    while e is not None and len(chain) < 8:
        chain.append(e)
        e = e.__cause__ or e.__context__
    said = [str(e) for e in chain if "pip install" in str(e)]
    if not said and not any(isinstance(e, ImportError) for e in chain):
        return None
    text = min(said, key=len) if said else str(chain[-1])  # the most direct account
    extra = re.search(r"mjlander\[(\w+)\]", text)
    return f"needs the '{extra.group(1) if extra else '?'}' extra ({text.strip()})"


def quantities(report: dict) -> dict[str, float | str | None]:
    """The compared quantities of a run report, name -> value, under the names of a campaign's
    runs.csv: the outcome, ``sim_time_s``, ``propellant_used_kg`` and the terminal columns
    (`mjlander.campaign.terminal_columns`) that `COMPARED` names, each where the run has it (a
    pad that never touched has no first-contact time and no velocity)."""
    out: dict[str, float | str | None] = {
        "outcome": report["outcome"], "sim_time_s": report["sim_time_s"],
        "propellant_used_kg": report["propellant_used_kg"]}
    out.update({name: v for name, v in terminal_columns(report).items()
                if v is not None and COMPARED.fullmatch(name)})
    return json.loads(strict_json(out))  # as a file holds them: non-finite numbers are null


def _member(job: tuple[Case, int | None, Path | None]) -> tuple[dict, dict]:
    """(quantities, settings) of one run: the process pool's unit of work."""
    report = run_case(*job)
    return quantities(report), report["settings"]


def _parallel(fn: Callable, work: list, jobs: int) -> Iterable:
    """``fn`` over ``work``, results in order, in ``jobs`` spawned processes (1: in this one)."""
    if jobs <= 1:
        return map(fn, work)
    import multiprocessing

    pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"))
    return _closing(pool, pool.map(fn, work))


def _closing(pool: ProcessPoolExecutor, results: Iterable) -> Iterable:
    with pool:
        yield from results


# ---- writing -------------------------------------------------------------------------------------

def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(project_root()), "rev-parse", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def update(selected: list[Case], directory: Path | None = None, members: int = MEMBERS,
           jobs: int = 1, say: Callable[[str], None] = print, extend: bool = False) -> list[Path]:
    """Run each case and its ``members`` ensemble members; write its golden file atomically.
    ``extend``: keep the members of a file this environment wrote, once its nominal run is
    reproduced bit for bit, and run only the members it lacks."""
    target = SHIPPED_DIR if directory is None else directory
    if directory is None and not in_checkout():
        raise GoldenError("golden --update: the shipped goldens are written in a checkout "
                          "(assets/golden); for your own scenarios: mjlander golden --update "
                          "--dir DIR SCENARIO ...")
    target.mkdir(parents=True, exist_ok=True)
    written = []
    for case in selected:
        path = path_for(case, target)
        try:
            old = _kept(case, path, directory) if extend else None
            have = len(old["ensemble"]["quantities"]["sim_time_s"]) - 1 if old else 0
            todo = list(range(have + 1, members + 1)) if old else [None, *range(1, members + 1)]
            runs = list(_parallel(_member, [(case, m, directory) for m in todo], jobs))
        except MissingExtra as exc:
            say(f"{case.label}: skipped: {exc}")
            continue
        if old:
            nominal, settings = old["quantities"], old["provenance"]["settings"]
        else:
            nominal, settings = runs[0]
        kept = old["ensemble"]["quantities"] if old else {}
        fresh = [q for q, _ in runs]
        names = sorted(set(kept) | {n for q in fresh for n in q})
        ensemble = {n: kept.get(n, [None] * (have + 1) if old else []) + [q.get(n) for q in fresh]
                    for n in names}
        doc = {"schema": SCHEMA, "case": {"scenario": case.scenario, "seed": case.seed,
                                          "stepping": case.stepping},
               "environment": environment.fingerprint(),
               "provenance": {"commit": _commit(), "settings": settings,
                              "date": datetime.datetime.now(datetime.timezone.utc).isoformat(
                                  timespec="seconds"),
                              "command": "mjlander golden --update" + (" --extend" if extend else "")},
               "quantities": nominal,
               "ensemble": {"perturbation_m": PERTURBATION_M, "members": max(members, have),
                            "note": "member 0 is the nominal run; member k moves the initial "
                                    "position by perturbation_m along default_rng(k)'s unit draw",
                            "quantities": ensemble}}
        write_atomic(path, strict_json(doc, indent=1))
        say(f"wrote {path}" + (f" (members {have + 1}-{members} added)" if old else ""))
        written.append(path)
    return written


def _kept(case: Case, path: Path, directory: Path | None) -> dict:
    """The golden file at ``path``, to extend, if this environment wrote it and reproduces its
    nominal run exactly; a GoldenError otherwise."""
    doc = load(path)
    if changes := environment.differences(doc["environment"], environment.fingerprint()):
        raise GoldenError(f"{path}: --extend: written in another environment ({', '.join(changes)}): "
                          "run --update without --extend")
    if _exact_rows(doc["quantities"], quantities(run_case(case, None, directory))):
        raise GoldenError(f"{path}: --extend: the nominal run no longer reproduces the file's: "
                          "run --update without --extend")
    return doc


# ---- reading and comparing -------------------------------------------------------------------------

def load(path: Path) -> dict:
    """A golden file, checked: a regular file (not a link, FIFO or folder) holding this schema."""
    try:
        mode = os.lstat(path).st_mode
    except OSError as exc:
        raise GoldenError(f"{path}: no golden file ({exc.strerror}): run mjlander golden --update") from None
    if not stat.S_ISREG(mode):
        raise GoldenError(f"{path}: not a regular file")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GoldenError(f"{path}: not a golden file (not JSON: {exc})") from None
    ok = (isinstance(doc, dict) and doc.get("schema") == SCHEMA
          and isinstance(doc.get("case"), dict) and isinstance(doc.get("environment"), dict)
          and isinstance(doc.get("quantities"), dict)
          and isinstance(doc.get("ensemble"), dict)
          and isinstance(doc["ensemble"].get("quantities"), dict))
    if not ok:
        raise GoldenError(f"{path}: not a {SCHEMA} golden file (regenerate it: mjlander golden --update)")
    return doc


@dataclass
class Comparison:
    mode: str  # "exact" or "ensemble"
    environment_changes: list[str]  # `environment.differences` from the golden's to this one
    rows: list[tuple[str, object, object, str]]  # (quantity, golden, actual, why it fails)
    confirmations: list[bool] | None = None  # ensemble mode, rows found: each re-run passed?

    @property
    def ok(self) -> bool:
        """Exact: no row. Ensemble: no row, or fewer than `CONFIRM_FAILS` of the runs (nominal
        and the `CONFIRM_MEMBERS` re-runs) outside the ensemble."""
        if not self.rows:
            return True
        return self.mode == "ensemble" and self.confirmations is not None and (
            1 + self.confirmations.count(False) < CONFIRM_FAILS)

    def note(self) -> str:
        if self.mode == "exact":
            return "same environment as the golden's: compared exactly"
        runs = "" if self.confirmations is None else (
            f"; the nominal run outside it, and {self.confirmations.count(False)} of "
            f"{len(self.confirmations)} re-runs (members "
            f"{', '.join(map(str, CONFIRM_MEMBERS[:len(self.confirmations)]))})")
        return ("environment differs from the golden's: " + ", ".join(self.environment_changes)
                + "; comparing against the reference ensemble" + runs)


def compare(doc: dict, report: dict, env: dict | None = None) -> Comparison:
    """The report against a golden file: exact where ``env`` (this process's) equals the
    golden's, the ensemble consistency test where it does not."""
    changes = environment.differences(doc["environment"], env or environment.fingerprint())
    actual = quantities(report)
    if not changes:
        return Comparison("exact", [], _exact_rows(doc["quantities"], actual))
    timestep_s = float((doc.get("provenance") or {}).get("settings", {}).get("timestep_s") or 0.0)
    return Comparison("ensemble", changes,
                      ensemble_rows(doc["ensemble"]["quantities"], actual, timestep_s))


def confirmed(case: Case, doc: dict, report: dict, directory: Path | None = None,
              env: dict | None = None) -> Comparison:
    """`compare`, and where the nominal run fails the ensemble test, the `CONFIRM_MEMBERS`
    re-runs of the case compared too: the case fails when `CONFIRM_FAILS` of the 5 runs do (as
    Baker et al. 2015 confirm a failure over several runs), so that a run landing by chance in a
    rare mode of the flight (an engine cut one tick later, a pad's hard bounce) that the ensemble
    did not sample is not a failure, while a change of the simulator, which moves every run, is."""
    cmp = compare(doc, report, env)
    if cmp.mode == "ensemble" and cmp.rows:
        cmp.confirmations = []
        for m in CONFIRM_MEMBERS:  # until the verdict is decided
            cmp.confirmations.append(compare(doc, run_case(case, m, directory), env).ok)
            fails, left = 1 + cmp.confirmations.count(False), len(CONFIRM_MEMBERS) - len(cmp.confirmations)
            if fails >= CONFIRM_FAILS or fails + left < CONFIRM_FAILS:
                break
    return cmp


def _exact_rows(golden: dict, actual: dict) -> list[tuple[str, object, object, str]]:
    return [(n, golden.get(n), actual.get(n), "exact" if n in golden and n in actual else "present in both")
            for n in sorted(set(golden) | set(actual))
            if n not in golden or n not in actual or golden[n] != actual[n]]


def spread_floor(name: str, mean: float, timestep_s: float) -> float:
    """The smallest spread a quantity is measured against: one fine step for an event time (they
    are quantised to it), `REL_FLOOR` of the value (and of 1) otherwise."""
    if name.endswith("t_s"):
        return max(timestep_s, REL_FLOOR)
    return REL_FLOOR * max(abs(mean), 1.0)


def score(values: list, actual: float, name: str, timestep_s: float) -> float:
    """|actual - mean| over max(standard deviation, `spread_floor`), of the ensemble's values."""
    x = np.asarray(values, float)
    mean = float(x.mean())
    sd = float(x.std(ddof=1)) if x.size > 1 else 0.0
    return abs(actual - mean) / max(sd, spread_floor(name, mean, timestep_s))


def ensemble_rows(ensemble: dict, actual: dict, timestep_s: float,
                  k_sigma: float = K_SIGMA) -> list[tuple[str, object, object, str]]:
    """The quantities of ``actual`` that the ensemble (name -> members' values) does not explain:
    a number more than ``k_sigma`` spreads from the members' mean, a category no member gave, a
    quantity every member had and the run lacks (or the reverse)."""
    rows = []
    for name in sorted(set(ensemble) | set(actual)):
        members = ensemble.get(name, [])
        values = [v for v in members if v is not None]
        a = actual.get(name)
        if a is None:
            if values and len(values) == len(members):
                rows.append((name, _summary(values), a, "every member has it"))
            continue
        if not values:
            rows.append((name, "absent", a, "no member has it"))
            continue
        if isinstance(a, str) or any(isinstance(v, str) for v in values):
            if a not in values:
                rows.append((name, _summary(values), a, "a value of the ensemble"))
            continue
        z = score(values, float(a), name, timestep_s)
        if not z <= k_sigma:
            rows.append((name, _summary(values), a, f"{z:.1f} spreads from the mean > {k_sigma:g}"))
    return rows


def _summary(values: list) -> str:
    if not values:
        return "absent"
    if any(isinstance(v, str) for v in values):
        return "{" + ", ".join(sorted({str(v) for v in values})) + "}"
    x = np.asarray(values, float)
    return f"{x.mean():.10g} +/- {x.std(ddof=1) if x.size > 1 else 0.0:.3g} (n {x.size})"


def table(rows: list[tuple[str, object, object, str]]) -> str:
    lines = [f"{'quantity':<44} {'golden':>34} {'actual':>22}  test"]
    for name, g, a, why in rows:
        lines.append(f"{name:<44} {_fmt(g):>34} {_fmt(a):>22}  {why}")
    return "\n".join(lines)


def _fmt(v) -> str:
    return f"{v:.15g}" if isinstance(v, float) else str(v)


@dataclass
class Result:
    case: Case
    status: str  # "ok", "failed", "skipped"
    text: str  # the one-line reason (skipped), the comparison's note, or what is wrong
    comparison: Comparison | None = None


def check(selected: list[Case], directory: Path | None = None, jobs: int = 1) -> list[Result]:
    """Each case run and compared with its golden file; a missing or damaged file, and a case
    whose controller needs a missing extra, are results of their own."""
    results, runnable = [], []
    for case in selected:
        try:
            runnable.append((case, load(path_for(case, directory))))
        except GoldenError as exc:
            results.append(Result(case, "failed", str(exc)))
    for (case, doc), report in zip(runnable, _parallel(_report_or_missing, [(c, directory) for c, _ in runnable], jobs)):
        if isinstance(report, MissingExtra):
            results.append(Result(case, "skipped", str(report)))
            continue
        cmp = confirmed(case, doc, report, directory)
        results.append(Result(case, "ok" if cmp.ok else "failed", cmp.note(), cmp))
    order = {c: i for i, c in enumerate(selected)}
    return sorted(results, key=lambda r: order[r.case])


def _report_or_missing(job: tuple[Case, Path | None]) -> dict | MissingExtra:
    try:
        return run_case(job[0], directory=job[1])
    except MissingExtra as exc:
        return exc


def summary(results: list[Result]) -> str:
    n = {s: sum(r.status == s for r in results) for s in ("ok", "failed", "skipped")}
    modes = sorted({r.comparison.mode for r in results if r.comparison is not None})
    return (f"golden: {n['ok']} passed, {n['failed']} failed, {n['skipped']} skipped"
            + (f" ({' and '.join(modes)} comparison)" if modes else ""))

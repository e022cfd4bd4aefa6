"""Golden terminal states: the run report's touchdown and final-state quantities for every scenario at
a few seeds, stored with their provenance, compared with per-quantity tolerances.

    mjlander golden            compare, print a table of quantity, golden, actual, tolerance
    mjlander golden --update   regenerate the files (the only way they change; tests never write)
    --only NAME                either, for one scenario's cases (repeatable)
"""

from __future__ import annotations

import datetime
import json
import math
import subprocess
import tomllib
from dataclasses import dataclass
from pathlib import Path

import mujoco

from . import __version__
from .fileio import strict_json
from .paths import asset_path, project_root

GOLDEN_DIR = project_root() / "tests" / "golden"
SCHEMA = "mjlander.golden/1"

SEEDS_FILE = GOLDEN_DIR / "seeds.toml"  # scenario = [seeds], where a case runs more than seed 0
FIXED_TABLE = "fixed_stepping"  # [fixed_stepping] scenario = [seeds]: cases at the fixed reference


def _seeds_file() -> dict:
    return tomllib.loads(SEEDS_FILE.read_text()) if SEEDS_FILE.is_file() else {}


def cases() -> tuple[tuple[str, tuple[int, ...]], ...]:
    """(scenario, seeds): every shipped scenario (assets/scenarios/), at seed 0 unless
    `SEEDS_FILE` lists its seeds."""
    seeds = _seeds_file()
    names = sorted(p.stem for p in asset_path("scenarios").glob("*.toml"))
    return tuple((name, tuple(seeds.get(name, (0,)))) for name in names)


def all_cases() -> list[tuple[str, int, str | None]]:
    """(scenario, seed, stepping) of every golden file: each of `cases` at the scenario's own
    stepping (None), then those `SEEDS_FILE` lists under [fixed_stepping] at the fixed reference
    stepping (the setting of every scenario before multi-rate stepping)."""
    fixed = _seeds_file().get(FIXED_TABLE, {})
    return ([(s, k, None) for s, seeds in cases() for k in seeds]
            + [(s, k, "fixed") for s, seeds in sorted(fixed.items()) for k in seeds])


@dataclass(frozen=True)
class Tolerance:
    rel: float
    abs: float
    why: str

    def allows(self, golden: float, actual: float) -> bool:
        return abs(actual - golden) <= self.abs + self.rel * abs(golden)


# The same build on the same machine reproduces every number bit for bit (tests/test_golden.py
# checks that too). The tolerances cover another CPU or compiler (libm, SIMD, fused multiply-add:
# ~1e-16 per operation), amplified by what lies between the start and the quantity.
FLIGHT = Tolerance(1e-7, 1e-9, "smooth flight dynamics: round-off grows slowly (coast: ~1e-12 s^-1)")
CONTACT = Tolerance(1e-3, 1e-6, "contact solves amplify round-off; pad-force peaks are sampled")
SETTLED = Tolerance(1e-3, 1e-4, "after settling on the pads: contact-dominated")
TIMES = Tolerance(0.0, 2e-3, "event times are quantised to the 1-ms step: one step either way")


def quantities(report: dict) -> dict[str, float | str]:
    """The compared quantities of a run report, flattened to name -> value."""
    out: dict[str, float | str] = {"outcome": report["outcome"], "sim_time_s": report["sim_time_s"],
                                   "propellant_used_kg": report["propellant_used_kg"]}
    for key in ("r_pci_m", "v_pci_mps", "q_pci_wxyz", "omega_body_radps"):
        for i, v in enumerate(report["final_state"][key]):
            out[f"final.{key}[{i}]"] = v
    out["final.mass_kg"] = report["final_state"]["mass_kg"]
    td = report["touchdown"]
    if td is not None:
        out["touchdown.t_s"] = td["t_s"]
        out["touchdown.tilt_deg"] = td["tilt_deg"]
        for k, v in td["com_velocity_surface_mps"].items():
            out[f"touchdown.com_velocity.{k}"] = v
        for pad in td["pads"]:
            name = pad["name"]
            if pad["first_contact_t_s"] is not None:
                out[f"touchdown.{name}.first_contact_t_s"] = pad["first_contact_t_s"]
                for k, v in pad["velocity_surface_mps"].items():
                    out[f"touchdown.{name}.velocity.{k}"] = v
            out[f"touchdown.{name}.peak_normal_force_N"] = pad["peak_normal_force_N"]
            out[f"touchdown.{name}.max_stroke_m"] = pad["max_stroke_m"]
    return out


def tolerance(name: str, report: dict) -> Tolerance | None:
    """None: compared exactly (the outcome)."""
    if name == "outcome":
        return None
    if name.endswith("t_s"):
        return TIMES
    if name.startswith("final.") and report["touchdown"] is not None:
        return SETTLED
    if name.startswith("touchdown.") and any(k in name for k in ("peak_normal_force", "max_stroke")):
        return CONTACT
    if name.startswith("touchdown.pad_"):
        return CONTACT  # a pad's first contact may come after others have touched
    return FLIGHT


def path_for(scenario: str, seed: int, stepping: str | None = None) -> Path:
    return GOLDEN_DIR / f"{scenario}{'' if stepping is None else '_' + stepping}_seed{seed}.json"


def run_case(scenario: str, seed: int, stepping: str | None = None) -> dict:
    """The run of a case; ``stepping`` replaces the scenario's [sim] stepping."""
    import dataclasses

    from . import scenario as scenario_mod
    from .sim import Simulation

    sc = scenario_mod.load(scenario)
    if stepping is not None:
        sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, stepping=stepping))
    return Simulation(sc, seed=seed).run().report


def provenance(report: dict) -> dict:
    try:
        commit = subprocess.run(["git", "-C", str(project_root()), "rev-parse", "HEAD"],
                                capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {"mjlander": __version__, "commit": commit, "mujoco": mujoco.__version__,
            "settings": report["settings"],
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "command": "mjlander golden --update"}


def update(only: set[str] | None = None) -> list[Path]:
    """Rewrite the golden files (only those of the scenarios in ``only``, when given)."""
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    written = []
    for scenario, seed, stepping in _selected(only):
        report = run_case(scenario, seed, stepping)
        path = path_for(scenario, seed, stepping)
        doc = {"schema": SCHEMA, "provenance": provenance(report), "scenario": scenario,
               "seed": seed, "quantities": quantities(report)}
        tmp = path.with_suffix(".tmp")
        tmp.write_text(strict_json(doc, indent=1) + "\n")
        tmp.replace(path)
        written.append(path)
    return written


def compare(golden: dict, report: dict) -> list[tuple[str, object, object, str]]:
    """Mismatches as (quantity, golden, actual, tolerance) rows; empty when all agree."""
    actual = quantities(report)
    rows = []
    for name in sorted(set(golden) | set(actual)):
        g, a = golden.get(name), actual.get(name)
        tol = tolerance(name, report)
        if g is None or a is None:
            rows.append((name, g, a, "present in both"))
        elif tol is None:
            if g != a:
                rows.append((name, g, a, "exact"))
        elif not (isinstance(a, float) and math.isfinite(a) and tol.allows(g, a)):
            rows.append((name, g, a, f"{tol.abs:g} + {tol.rel:g}|golden|"))
    return rows


def table(rows: list[tuple[str, object, object, str]]) -> str:
    lines = [f"{'quantity':<44} {'golden':>22} {'actual':>22}  tolerance"]
    for name, g, a, tol in rows:
        lines.append(f"{name:<44} {_fmt(g):>22} {_fmt(a):>22}  {tol}")
    return "\n".join(lines)


def _fmt(v) -> str:
    return f"{v:.15g}" if isinstance(v, float) else str(v)


def _selected(only: set[str] | None) -> list[tuple[str, int, str | None]]:
    return [case for case in all_cases() if only is None or case[0] in only]


def check(only: set[str] | None = None) -> list[tuple[str, int, str | None, list]]:
    """Run every case (of the scenarios in ``only``, when given); (scenario, seed, stepping,
    mismatch rows) per case, a missing golden file a row of its own."""
    results = []
    for scenario, seed, stepping in _selected(only):
        path = path_for(scenario, seed, stepping)
        if not path.is_file():
            results.append((scenario, seed, stepping, [("golden file", str(path), None, "missing")]))
            continue
        golden = json.loads(path.read_text())["quantities"]
        results.append((scenario, seed, stepping, compare(golden, run_case(scenario, seed, stepping))))
    return results

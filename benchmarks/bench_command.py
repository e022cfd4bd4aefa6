"""Whole commands against their floors, side by side in one run: the wall time of each process from
start to exit, medians of ``--reps``, alternating.

The commands and their floors:

* ``mjlander run SCENARIO --quiet`` against the floor: a bare script that imports mujoco, compiles
  the same vehicle's scene (contacts off) and calls ``mj_step`` as many times as the run steps
  (four per coarse RK4 step, one per fine or settling step, the counts from the run's report);
* the same run cold (``--cold``), as the first run after ``pip install``: the user's cache of
  compiled code (``MJLANDER_CACHE_DIR``, a new empty folder each time) and numba's caches of the
  package empty, the object files the package ships in place; and the same with nothing shipped
  either (a source checkout whose sources changed, or compilers other than the shipped files'),
  so that the run compiles the plant's functions;
* ``mjlander --help`` against ``python -c "import mujoco"``.

Each mjlander command runs as ``python -m mjlander.cli ...`` (what the ``mjlander`` script runs).
``--before DIR``: the same commands from another source tree too (``git archive REV | tar -x -C
DIR``, with ``DIR/mjlander_controllers`` a link to ``DIR/controllers`` and ``DIR/mjlander/_assets``
to ``DIR/assets``), on PYTHONPATH, in the same alternation.

``--breakdown``: also where a warm run's wall time goes, in a fresh process each time: importing
mujoco, importing mjlander, the run's set-up and report (the scenario, the preflight checks, the
plant's model and compiled code, the report), and the run itself split into the time inside
MuJoCo (`mujoco_clock.MujocoClock`), the flight software's and the rest (the sandbox's loop).

    nice -n 10 python benchmarks/bench_command.py [--scenario hover50] [--reps 5] [--cold] [--before DIR] [--breakdown]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# `mjlander ...` with no shipped object files (the cold case that compiles)
UNSHIPPED = ("import sys; from pathlib import Path; from mjlander.plant.callbacks import machine_code; "
             "machine_code.SHIPPED = Path('no-shipped-code'); from mjlander.cli import main; "
             "sys.exit(main(sys.argv[1:]))")

FLOOR = """
import sys, mujoco
path, n = sys.argv[1], int(sys.argv[2])
m = mujoco.MjModel.from_xml_path(path)
m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
d = mujoco.MjData(m)
mujoco.mj_step(m, d, n)
"""


# one `mjlander run SCENARIO` in this process, timed in parts; prints them as JSON
BREAKDOWN = """
import json, sys, tempfile, time
t0 = time.perf_counter()
import mujoco
t1 = time.perf_counter()
from mjlander.cli import main
from mujoco_clock import MujocoClock
t2 = time.perf_counter()
with tempfile.TemporaryDirectory() as tmp, MujocoClock() as clock:
    main(["run", sys.argv[1], "--quiet", "--json", tmp + "/run.json"])
    rep = json.load(open(tmp + "/run.json"))
t3 = time.perf_counter()
print(json.dumps({"import mujoco": t1 - t0, "import mjlander": t2 - t1,
                  "the run's set-up and report": (t3 - t2) - rep["wall_time_s"],
                  "the run: in MuJoCo (mj_step, mj_forward, the compiled callback)": clock.seconds,
                  "the run: flight software (the controller's step)": rep["gnc"]["wall_total_s"],
                  "the run: the sandbox's loop": rep["wall_time_s"] - clock.seconds
                  - rep["gnc"]["wall_total_s"]}))
"""


def user_env(env: dict) -> dict:
    """``env`` as a user's shell has it: Python writes and reads its bytecode (an installed wheel
    has it from the install, a checkout from its first run), whatever this shell says."""
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def breakdown(scenario: str, reps: int) -> None:
    """Where a warm ``mjlander run SCENARIO`` spends its wall time (medians of ``reps`` fresh
    processes; the interpreter's own start-up is the rest of the whole command)."""
    here = str(Path(__file__).resolve().parent)
    env = user_env(dict(os.environ, PYTHONPATH=os.pathsep.join(
        filter(None, [here, os.environ.get("PYTHONPATH")]))))
    parts: dict[str, list[float]] = {}
    for _ in range(reps):
        with tempfile.TemporaryDirectory() as cwd:
            out = subprocess.run([sys.executable, "-c", BREAKDOWN, scenario], check=True, env=env,
                                 cwd=cwd, capture_output=True, text=True).stdout
        for k, v in json.loads(out.splitlines()[-1]).items():
            parts.setdefault(k, []).append(v)
    print(f"| part of a warm `mjlander run {scenario}` | wall, median of {reps} [s] |")
    print("|---|---|")
    for k, v in parts.items():
        print(f"| {k} | {statistics.median(v):.3f} |")


def wall(cmd: list[str], tree: str | None = None, cold: bool = False) -> float:
    """Seconds from start to exit, run from an empty folder (as a user would: ``python -m`` puts
    the working folder first on sys.path, before PYTHONPATH); ``cold``: with an empty cache of
    compiled code."""
    env = user_env(dict(os.environ, PYTHONPATH=tree) if tree else dict(os.environ))
    with tempfile.TemporaryDirectory() as cwd:
        if cold:
            env["MJLANDER_CACHE_DIR"] = str(Path(cwd) / "cache")
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       env=env, cwd=cwd)
        return time.perf_counter() - t0


def steps_of(scenario: str) -> tuple[str, int]:
    """The scene file and the mj_step calls of one run of the scenario."""
    from mjlander import scenario as scenario_mod
    from mjlander.paths import asset_path
    from mjlander.plant.planets import PLANETS

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.json"
        subprocess.run([sys.executable, "-m", "mjlander.cli", "run", scenario, "--quiet", "--json",
                        str(out)], check=True, stdout=subprocess.DEVNULL)
        rep = json.loads(out.read_text())
    sc = scenario_mod.load(scenario)
    st = rep["stepping"] or {"coarse": 0, "fine": round(rep["sim_time_s"] / sc.sim.timestep_s)}
    stages = 4 if sc.sim.coarse_integrator == "RK4" else 1
    settle = round(sc.sim.settle_time_s / sc.sim.timestep_s) if rep["touchdown"] else 0
    scene = asset_path(sc.vehicle.model, f"scene_{PLANETS[sc.environment.planet].name}.xml")
    return str(scene), stages * st["coarse"] + st["fine"] + settle


def numba_cache_files(tree: str | None = None) -> list[Path]:
    """The numba cache files of the package imported (or of the source tree ``tree``)."""
    if tree is None:
        import mjlander

        package = Path(mjlander.__file__).parent
    else:
        package = Path(tree) / "mjlander"
    return sorted(package.rglob("__pycache__/*.nb[ic]"))


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--scenario", default="hover50")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--cold", action="store_true", help="also the first runs after an install (empty caches; and nothing shipped)")
    ap.add_argument("--before", metavar="DIR", help="also the commands from this source tree")
    ap.add_argument("--breakdown", action="store_true", help="also where a warm run's time goes")
    args = ap.parse_args()
    scene, n = steps_of(args.scenario)
    cli = [sys.executable, "-m", "mjlander.cli"]
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as f:
        f.write(FLOOR)
    run = f"mjlander run {args.scenario} (warm)"
    cases = {  # name: (command, source tree)
        "floor: import mujoco, compile, mj_step": ([sys.executable, f.name, scene, str(n)], None),
        run: (cli + ["run", args.scenario, "--quiet"], None),
        'python -c "import mujoco"': ([sys.executable, "-c", "import mujoco"], None),
        "mjlander --help": (cli + ["--help"], None),
    }
    if args.cold:
        cases[f"mjlander run {args.scenario} (cold: a fresh install)"] = cases[run]
        cases[f"mjlander run {args.scenario} (cold, nothing shipped: compiles)"] = (
            [sys.executable, "-c", UNSHIPPED, "run", args.scenario, "--quiet"], None)
    if args.before:
        cases[f"before: {run}"] = (cases[run][0], args.before)
        if args.cold:
            cases[f"before: mjlander run {args.scenario} (cold: a fresh install)"] = (
                cases[run][0], args.before)
        cases["before: mjlander --help"] = (cases["mjlander --help"][0], args.before)
    times: dict[str, list[float]] = {k: [] for k in cases}
    for cmd, tree in {(tuple(c), t) for c, t in cases.values()}:
        wall(list(cmd), tree)  # caches written, files in the OS cache
    for _ in range(args.reps):
        for name, (cmd, tree) in cases.items():
            if "cold" in name:
                for p in numba_cache_files(tree):
                    p.unlink()
            times[name].append(wall(cmd, tree, cold="cold" in name))
    os.unlink(f.name)
    med = {k: statistics.median(v) for k, v in times.items()}
    floor, imp = med["floor: import mujoco, compile, mj_step"], med['python -c "import mujoco"']
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the end; {args.reps} "
          f"repetitions, alternating; {n} mj_step calls in the floor")
    print("| command | wall, median (range) [s] | ratio |")
    print("|---|---|---|")
    for name, v in times.items():
        base = imp if name.endswith("mjlander --help") else floor
        ratio = "1.00 (floor)" if name.startswith(("floor", "python")) else f"{med[name] / base:.2f}x"
        print(f"| {name} | {med[name]:.3f} ({min(v):.3f}-{max(v):.3f}) | {ratio} |")
    if args.breakdown:
        print()
        breakdown(args.scenario, args.reps)


if __name__ == "__main__":
    main()

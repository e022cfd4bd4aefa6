"""``mjlander run SCENARIO [--seed N] [--controller NAME] [--duration S] [--json FILE]``

Exit codes: 0 the run finished (whatever the verdict), 1 the run ended in ``error``, 2 bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
from pathlib import Path

from .plugins import PluginError
from .scenario import ScenarioError, Sim


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjlander", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run one scenario headless and write its JSON report")
    run.add_argument("scenario", help="scenario name (assets/scenarios/NAME.toml) or path to a .toml")
    run.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    run.add_argument("--controller", help="controller: built-in name, entry point, or module:Class")
    run.add_argument("--duration", type=float, help="stop after this many simulated seconds")
    run.add_argument("--json", type=Path, help="write the run report here (default: print only)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.duration is not None:
            field = {f.name: f for f in dataclasses.fields(Sim)}["duration_s"]
            lo, hi, _ = field.metadata["range"]  # the range sim.duration_s has in a scenario file
            if not lo < args.duration <= hi:  # also rejects nan and inf
                raise ScenarioError(f"--duration: must be in ({lo}, {hi}] s, got {args.duration}")
        if args.seed < 0:
            raise ScenarioError(f"--seed: must be >= 0, got {args.seed}")
        return _run(args)
    except (ScenarioError, PluginError) as exc:
        print(f"mjlander: error: {exc}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    from . import scenario as scenario_mod

    sc = scenario_mod.load(args.scenario)  # before importing the simulator: bad input fails fast
    from .sim import Simulation

    if args.duration is not None:
        sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=args.duration))
    if args.json is not None and not args.json.parent.exists():
        args.json.parent.mkdir(parents=True, exist_ok=True)
    report = Simulation(sc, seed=args.seed, controller_name=args.controller).run().report
    print(summary(report))
    if args.json is not None:
        _write_atomic(args.json, json.dumps(report, indent=2))
        print(f"report: {args.json}")
    return 1 if report["outcome"] == "error" else 0


def summary(report: dict) -> str:
    lines = [f"{report['scenario']} | controller {report['controller']} | seed {report['seed']}",
             f"outcome: {report['outcome']} ({report['reason']})",
             f"simulated {report['sim_time_s']:.3f} s in {report['wall_time_s']:.2f} s wall, "
             f"final mass {report['final_state']['mass_kg']:.2f} kg"]
    td = report["touchdown"]
    if td is not None:
        v = td["com_velocity_surface_mps"]
        lines.append(f"touchdown at t = {td['t_s']:.3f} s: vertical {v['vertical']:+.3f} m/s, "
                     f"horizontal {v['horizontal']:.3f} m/s, tilt {td['tilt_deg']:.2f} deg, "
                     f"lat {td['latitude_deg']:.5f} lon {td['longitude_deg']:.5f} deg")
        for pad in td["pads"]:
            if pad["first_contact_t_s"] is not None:
                lines.append(f"  {pad['name']}: t = {pad['first_contact_t_s']:.3f} s, vertical "
                             f"{pad['velocity_surface_mps']['vertical']:+.3f} m/s, peak "
                             f"{pad['peak_normal_force_N']:.0f} N")
    return "\n".join(lines)


def _write_atomic(path: Path, text: str) -> None:
    """Write to a temporary file beside ``path`` and rename: nothing half-written on failure."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text + "\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


if __name__ == "__main__":
    sys.exit(main())

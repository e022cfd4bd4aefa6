"""``mjlander run SCENARIO [--seed N] [--controller NAME] [--duration S] [--json FILE]``
``[--rerun FILE.rrd] [--rerun-connect [ADDR]] [--rerun-rate HZ]`` (a Rerun recording, `mjlander.viz.recording`)

Exit codes: 0 the run finished (whatever the verdict), 1 the run ended in ``error``, 2 bad input
(one line, before any work, nothing written), 130 interrupted (Ctrl-C).

``mjlander run SCENARIO --campaign DIR --run K [--json FILE]`` replays run K of a campaign.
``mjlander mc SCENARIO -n N [--seed S] [--workers W] [--backend local|ray] [--ray-address ADDR]
[--out DIR] [--resume] [--duration S] [--run-wall-limit S]``: a Monte Carlo campaign
(`mjlander.campaign`); exit 0 when all N runs are recorded, 1 when no worker could start, 2 bad
input, 130 interrupted (finish with ``--resume``).
``mjlander mc SCENARIO --paths`` lists the parameters a ``[dispersions]`` table may name.
``mjlander report DIR [--reference NAME|FILE] [--no-plots]`` writes DIR/report.md (`mjlander.analysis.report`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from mjlander.campaign import CampaignError, CampaignInterrupted
from mjlander.fileio import OutputError, check_output, write_json
from mjlander.plugins import PluginError, check_scenario
from mjlander.scenario.references import ReferenceTableError
from mjlander.registry import CONTROLLERS
from mjlander.scenario import ScenarioError, check_duration
from mjlander.terminal import clip, escape
from mjlander.campaign.workers import WorkersFailed


DESCRIPTION = """\
A MuJoCo 6-DOF sandbox for powered descent and landing on the Moon and Mars.

  mjlander run hover50                  a 50-m hover to touchdown, in a few seconds
  mjlander run SCENARIO --json FILE     one run: its verdict, and its report in FILE
  mjlander mc SCENARIO -n N             a Monte Carlo campaign over the scenario's [dispersions]
  mjlander report DIR                   DIR/report.md for a campaign
  mjlander COMMAND --help               the options of a command

exit codes: 0 done (whatever the verdict), 1 the run ended in error, 2 bad input (nothing run),
130 interrupted"""


def _scenario_list() -> str:
    from mjlander.scenario import shipped

    scenarios = shipped()
    width = max(map(len, scenarios), default=0) + 2  # the longest name still leaves a column gap
    return "shipped scenarios:\n" + "\n".join(f"  {name:<{width}} {text}" for name, text in scenarios.items())


class _Parser(argparse.ArgumentParser):
    """An argument parser whose help may end with the shipped scenarios (``scenarios=True``), read
    when the help is shown rather than at every command (their files take a quarter second)."""

    def __init__(self, *args, scenarios: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.scenarios = scenarios

    def format_help(self) -> str:
        if self.scenarios:
            self.epilog = _scenario_list()
        return super().format_help()


def _parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    p = _Parser(prog="mjlander", description=DESCRIPTION, formatter_class=raw, scenarios=True)
    from mjlander import __version__

    p.add_argument("--version", action="version", version=f"mjlander {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run one scenario headless: its verdict and (--json) its report",
                         description="Run one scenario headless and print its verdict.\nexit codes: "
                         "0 the run finished (whatever the verdict), 1 it ended in error, 2 bad "
                         "input (nothing run)",
                         formatter_class=raw, scenarios=True)
    run.add_argument("scenario", help="a shipped scenario's name (listed below) or a path to a .toml")
    run.add_argument("--seed", type=int, help="random seed (default 0)")
    run.add_argument("--controller", help=f"controller: a built-in ({', '.join(CONTROLLERS.builtins)}), an entry "
                     "point, package.module:Class or path/to/file.py:Class")
    run.add_argument("--duration", type=float, help="stop after this many simulated seconds")
    run.add_argument("--json", type=Path, help="write the run report here (default: print only); "
                     "a missing folder is created")
    run.add_argument("--campaign", type=Path, metavar="DIR",
                     help="replay a run of the campaign in DIR (with --run)")
    run.add_argument("--run", type=int, metavar="K", help="the campaign run to replay")
    run.add_argument("--allow-plugin-code", action="store_true",
                     help="import the code (module or .py file) the scenario names as its "
                          "controller; without it such a scenario is refused")
    run.add_argument("--rerun", type=Path, metavar="FILE.rrd",
                     help="record the run to Rerun (a missing folder is created)")
    run.add_argument("--rerun-connect", nargs="?", metavar="ADDR",
                     const="rerun+http://127.0.0.1:9876/proxy",
                     help="stream the run to a running Rerun viewer (default %(const)s); "
                          "exit 2 at once if nothing listens there")
    run.add_argument("--rerun-rate", type=float, metavar="HZ",
                     help="poses and plots per simulated second in the recording (default 20)")
    run.add_argument("--quiet", action="store_true",
                     help="no progress line on stderr (there is none when stderr is not a terminal)")
    mc = sub.add_parser("mc", help="Monte Carlo campaign over the scenario's [dispersions]",
                        formatter_class=raw, scenarios=True)
    mc.add_argument("scenario", help="a shipped scenario's name (listed below) or a path to a .toml")
    mc.add_argument("-n", "--runs", type=int, help="number of runs")
    mc.add_argument("--controller", help="fly every run with this controller (as run's --controller; "
                    "default: the scenario's)")
    mc.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    mc.add_argument("--workers", type=int, help="worker processes / Ray CPUs (default: all cores)")
    mc.add_argument("--backend", choices=("local", "ray"), default="local")
    mc.add_argument("--ray-address", help="an existing Ray cluster (default: a local instance)")
    mc.add_argument("--out", type=Path, help="campaign folder (default out/mc/NAME_sSEED)")
    mc.add_argument("--resume", action="store_true", help="finish the campaign in --out")
    mc.add_argument("--duration", type=float, help="stop each run after this many simulated s")
    mc.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    mc.add_argument("--allow-plugin-code", action="store_true",
                    help="import the code the scenario names as its controller, in every worker")
    mc.add_argument("--run-wall-limit", type=float, metavar="S",
                    help="a run that takes longer than S s of wall clock is an error row, its "
                         "worker replaced (default: its simulated duration, at least 60 s)")
    mc.add_argument("--rerun", type=Path, metavar="DIR",
                    help="record runs to DIR/run_NNNNN.rrd (one application id: they overlay)")
    mc.add_argument("--rerun-runs", type=lambda v: [int(x) for x in v.split(",")], metavar="K,K,..",
                    help="record only these run indices (default: all, with --rerun)")
    mc.add_argument("--paths", action="store_true",
                    help="list the dispersible parameters and the scenario's dispersions, and exit")
    scn = sub.add_parser("scenario", help="list the shipped scenarios, or print one's TOML")
    scn_sub = scn.add_subparsers(dest="action", required=True)
    scn_sub.add_parser("list", help="the shipped scenarios, a line each")
    show = scn_sub.add_parser("show", help="print a shipped scenario's TOML (a start for your own)")
    show.add_argument("name", help="a shipped scenario's name")
    rep = sub.add_parser("report", help="write DIR/report.md for a campaign")
    rep.add_argument("dir", type=Path, help="campaign folder")
    rep.add_argument("--reference", help="reference table: name (assets/references/NAME.toml) or "
                                         "path (default: the scenario's [scenario] reference)")
    rep.add_argument("--no-plots", action="store_true", help="no PNG plots even with matplotlib")
    gold = sub.add_parser(
        "golden", help="regression on terminal states: compare runs with their golden files",
        description="Run golden cases and compare their terminal states with the golden files: "
        "exactly where the environment (python, platform, mujoco, numpy, scipy, numba, ...) is the "
        "golden's, against the golden's reference ensemble where it differs.\nexit codes: 0 every "
        "case passed or was skipped, 1 a case failed, 2 bad input",
        formatter_class=raw)
    gold.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                      help="only these scenarios' cases (shipped goldens), or the scenarios whose "
                           "goldens DIR holds (--dir; default: every golden file in DIR)")
    gold.add_argument("--dir", type=Path, metavar="DIR",
                      help="a golden folder of your own (default: the shipped scenarios' goldens)")
    gold.add_argument("--seed", type=int, action="append", default=None, metavar="N",
                      help="with --dir and SCENARIO: the seeds (repeatable; default 0)")
    gold.add_argument("--update", action="store_true",
                      help="run the cases and their reference ensembles and (re)write the files")
    gold.add_argument("--extend", action="store_true",
                      help="with --update: keep the members of files this environment wrote (their "
                           "nominal run reproduced exactly) and add the members they lack")
    gold.add_argument("--members", type=int, metavar="N",
                      help="ensemble members per case written by --update (default 40)")
    gold.add_argument("--jobs", type=int, default=1, metavar="N",
                      help="processes to run the cases in (default 1)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "golden":
            return _golden(args)
        if args.command == "scenario":
            return _scenario(args)
        if args.command == "report":
            from mjlander.analysis.report import write_report

            path = write_report(args.dir, args.reference, plots=not args.no_plots)
            print(escape(f"report: {path}"))
            return 0
        if args.duration is not None:
            check_duration(args.duration)
        if args.seed is not None and args.seed < 0:
            raise ScenarioError(f"--seed: must be >= 0, got {args.seed}")
        if args.command == "mc":
            return _mc(args)
        if args.campaign is not None or args.run is not None:
            return _replay(args)
        args.seed = 0 if args.seed is None else args.seed
        return _run(args)
    except (ScenarioError, PluginError, CampaignError, OutputError, ReferenceTableError) as exc:
        print(f"mjlander: error: {clip(escape(str(exc)))}", file=sys.stderr)
        return 2
    except CampaignInterrupted as exc:
        print(f"\nmjlander: {escape(str(exc))}", file=sys.stderr)
        return 130
    except WorkersFailed as exc:  # the campaign could not run at all
        print(f"mjlander: {escape(str(exc))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C of `run`: nothing was written
        print("mjlander: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (| head): the work is done, say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _scenario(args: argparse.Namespace) -> int:
    from mjlander.scenario import shipped_text

    if args.action == "list":
        print("\n".join(escape(line) for line in _scenario_list().splitlines()[1:]))
        return 0
    sys.stdout.write(shipped_text(args.name))
    return 0


def _mc(args: argparse.Namespace) -> int:
    from mjlander import campaign
    from mjlander import scenario as scenario_mod

    if args.paths:
        sc = scenario_mod.load(args.scenario)
        lines = [f"{sc.name}: dispersible parameters (path = nominal)"]
        lines += [f"  {path} = {value}" for path, value in scenario_mod.dispersible_paths(sc)]
        lines.append("dispersions:" if sc.dispersions else "dispersions: none ([dispersions] table)")
        lines += [f"  {d.path}: {d.kind} sigma {d.sigma} mean {d.mean} low {d.low} high {d.high}"
                  for d in sc.dispersions]
        print("\n".join(escape(line) for line in lines))
        return 0
    if args.runs is None:
        raise campaign.CampaignError("-n: required (the number of runs)")
    s = campaign.run_campaign(args.scenario, args.runs, seed=args.seed, out=args.out,
                              workers=args.workers, backend=args.backend,
                              ray_address=args.ray_address, resume=args.resume,
                              duration_s=args.duration, progress=not args.quiet,
                              rerun_dir=args.rerun, rerun_runs=args.rerun_runs,
                              wall_limit_s=args.run_wall_limit,
                              allow_plugin_code=args.allow_plugin_code, controller=args.controller)
    counts = ", ".join(f"{k} {v}" for k, v in s["outcomes"].items())
    print(escape(f"{s['scenario']}: {s['runs']} runs ({counts}) in {s['out']}"))
    return 0


def _replay(args: argparse.Namespace) -> int:
    from mjlander import campaign

    if args.campaign is None or args.run is None:
        raise campaign.CampaignError("--campaign and --run: give both to replay a campaign run")
    for flag, value in (("--seed", args.seed), ("--controller", args.controller),
                        ("--duration", args.duration), ("--rerun", args.rerun),
                        ("--rerun-connect", args.rerun_connect), ("--rerun-rate", args.rerun_rate)):
        if value is not None:
            raise campaign.CampaignError(f"{flag}: not with --campaign (the campaign fixes it)")
    if args.json is not None:
        check_output(args.json, "--json")
    report = campaign.replay(campaign.load_config(args.campaign), args.run, args.scenario,
                             args.allow_plugin_code)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.json, report)
    print(summary(report) if report.get("final_state") else
          escape(f"{report['scenario']} | seed {report['seed']}") + "\n" +
          escape(f"outcome: error ({report['reason']})"))
    if args.json is not None:
        print(escape(f"report: {args.json}"))
    return 1 if report["outcome"] == "error" else 0


def _golden(args: argparse.Namespace) -> int:
    from mjlander.analysis import golden

    for option, value in (("--jobs", args.jobs), ("--members", args.members)):
        if value is not None and value < 1:
            raise ScenarioError(f"golden: {option}: must be >= 1, got {value}")
    if args.extend and not args.update:
        raise ScenarioError("golden: --extend: only with --update")
    if args.seed is not None and (args.dir is None or not args.scenarios):
        raise ScenarioError("golden: --seed: only with --dir DIR SCENARIO ...")
    if args.seed is not None and min(args.seed) < 0:
        raise ScenarioError(f"golden: --seed: must be >= 0, got {min(args.seed)}")
    try:
        selected = golden.select(args.scenarios, args.dir, args.seed or ())
        if args.update:
            golden.update(selected, args.dir, args.members or golden.MEMBERS, args.jobs,
                          say=lambda line: print(escape(line)), extend=args.extend)
            return 0
        results = golden.check(selected, args.dir, args.jobs)
    except golden.GoldenError as exc:
        raise ScenarioError(str(exc)) from None
    for r in results:
        print(escape(f"{r.case.label}: {r.status}: {r.text}"))
        if r.comparison is not None and r.comparison.rows:
            print(golden.table(r.comparison.rows))
    print(golden.summary(results))
    return 1 if any(r.status == "failed" for r in results) else 0


def _run(args: argparse.Namespace) -> int:
    from mjlander import scenario as scenario_mod

    for option, path in (("--json", args.json), ("--rerun", args.rerun)):
        if path is not None:
            check_output(path, option)
    rate = _rerun_rate(args)
    sc = scenario_mod.load(args.scenario)  # before importing the simulator: bad input fails fast
    if args.controller is None:  # code named by the scenario: refused before anything is imported
        check_scenario(sc, args.allow_plugin_code)
    if args.rerun_connect is not None and not viewer_listening(args.rerun_connect):
        raise ScenarioError(f"--rerun-connect: no Rerun viewer is listening at {args.rerun_connect} "
                            "(start one with `rerun`, or record to a file with --rerun FILE.rrd)")
    from mjlander.sim import preflight

    preflight.check_plant(sc)
    controller = preflight.controller_for(sc, args.controller, args.allow_plugin_code)
    from mjlander.sim.simulation import Simulation

    sc = sc.with_duration(args.duration)
    sim = Simulation(sc, seed=args.seed, controller=controller,  # the last checks
                     controller_name=args.controller)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
    listeners = _recorders(args, rate)
    from mjlander.viz import progress

    if progress.wanted(quiet=args.quiet):
        listeners.append(progress.RunProgress(escape(sc.name), sc.sim.duration_s))
    sim.listeners = tuple(listeners)
    try:
        report = sim.run().report
    finally:
        for listener in sim.listeners:
            listener.close()
    if args.json is not None:  # before printing: a closed stdout must not lose the report
        write_json(args.json, report)
    print(summary(report))
    if (line := paper_line(sc, report)) is not None:
        print(escape(line))
    if args.json is not None:
        print(escape(f"report: {args.json}"))
    if args.rerun is not None:
        print(escape(f"recording: {args.rerun}"))
    return 1 if report["outcome"] == "error" else 0


def _rerun_rate(args: argparse.Namespace) -> float | None:
    """--rerun-rate, checked (None: no recording asked for)."""
    if args.rerun is None and args.rerun_connect is None:
        if args.rerun_rate is not None:
            raise ScenarioError("--rerun-rate: give --rerun FILE.rrd or --rerun-connect too")
        return None
    rate = 20.0 if args.rerun_rate is None else args.rerun_rate
    if not 0.0 < rate < float("inf"):
        raise ScenarioError(f"--rerun-rate: must be a positive number of Hz, got {rate}")
    return rate


def _recorders(args: argparse.Namespace, rate: float | None) -> list:
    """The Rerun recorder asked for by --rerun / --rerun-connect / --rerun-rate (or none)."""
    if rate is None:
        return []
    from mjlander.viz.recording import RerunRecorder

    if args.rerun is not None:
        args.rerun.parent.mkdir(parents=True, exist_ok=True)
    return [RerunRecorder(args.rerun, connect=args.rerun_connect, rate_hz=rate)]


def viewer_listening(url: str, timeout_s: float = 1.0) -> bool:
    """Does anything accept a TCP connection at the viewer's address (``rerun+http://HOST:PORT/...``)?
    Without it the Rerun SDK retries for ~30 s and the run streams to nowhere."""
    import socket
    import urllib.parse

    parts = urllib.parse.urlsplit(url.removeprefix("rerun+"))
    try:
        host, port = parts.hostname or "127.0.0.1", parts.port or 9876
    except ValueError:  # a port that is not a number
        return False
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def summary(report: dict) -> str:
    lines = [f"{report['scenario']} | controller {report['controller']} | seed {report['seed']}",
             f"outcome: {report['outcome']} ({report['reason']})",
             f"simulated {report['sim_time_s']:.3f} s in {report['wall_time_s']:.2f} s wall, "
             f"final mass {report['final_state']['mass_kg']:.2f} kg"]
    gnc = report.get("gnc")
    if gnc and gnc["calls"]:
        lines.append(f"flight software: {gnc['calls']} control ticks, {gnc['wall_total_s']:.2f} s wall, "
                     f"mean {1e6 * gnc['wall_mean_s']:.0f} us, max {1e3 * gnc['wall_max_s']:.1f} ms per tick")
    for f in report.get("faults") or ():
        when = ("not drawn" if not f["drawn"] else "never triggered" if f["onset_s"] is None
                else f"from t = {f['onset_s']:.3f} s" + (f" to {f['end_s']:.3f} s" if f["end_s"] else ""))
        lines.append(f"fault {f['index']}: {f['kind']} on {', '.join(f['targets'])}, {when}")
    td = report["touchdown"]
    if td is not None:
        v = td["com_velocity_surface_mps"]
        lines.append(f"touchdown at t = {td['t_s']:.3f} s: vertical {v['vertical']:+.3f} m/s, "
                     f"horizontal {v['horizontal']:.3f} m/s, tilt {td['tilt_deg']:.2f} deg, "
                     f"lat {td['latitude_deg']:.5f} lon {td['longitude_deg']:.5f} deg")
        if (err := td["target_error_m"]) is not None:
            tg = report["target"]
            name = tg["site"] or f"lat {tg['latitude_deg']:.5f} lon {tg['longitude_deg']:.5f} deg"
            lines.append(f"target {name}: {err['surface']:.2f} m away (east {err['east']:+.2f} m, "
                         f"north {err['north']:+.2f} m; CoM {err['up']:+.2f} m over the aim point)")
        for pad in td["pads"]:
            if pad["first_contact_t_s"] is not None:
                lines.append(f"  {pad['name']}: t = {pad['first_contact_t_s']:.3f} s, vertical "
                             f"{pad['velocity_surface_mps']['vertical']:+.3f} m/s, peak "
                             f"{pad['peak_normal_force_N']:.0f} N")
    return "\n".join(escape(line) for line in lines)  # names and reasons are user strings


PAPER_LINE_COLUMNS = ("touchdown.t_s", "touchdown.mass_kg")  # time of flight, final mass


def paper_line(sc, report: dict) -> str | None:
    """Time of flight and final mass beside the published values, for a scenario whose
    ``[scenario] reference`` table has rows for them (pontani2023: Table 3, 377.0 s, 647.8 kg); a
    row's ``why`` (the known reason it differs) follows its value."""
    from mjlander.scenario.references import load as load_reference
    from mjlander.scenario import reference_path

    ref, td = reference_path(sc), report.get("touchdown")
    if ref is None or td is None:
        return None
    rows = [r for t in load_reference(ref)["tables"] for r in t["rows"]
            if r["column"] in PAPER_LINE_COLUMNS]
    if not rows:
        return None
    parts = [f"{r['label']} {td[r['column'].split('.', 1)[1]]:.1f} (paper {r['mean']} +/- {r['std']}"
             + (f"; {r['why']})" if r.get("why") else ")") for r in rows]
    return f"beside {ref.stem}'s reference: " + ", ".join(parts)


if __name__ == "__main__":
    sys.exit(main())

"""reports/robustness.md: every bad input and fault of `tests/campaign/robustness_cases.py`, what the tool
does with it now and what it did at an earlier commit, and the test that holds it.

    python benchmarks/robustness_report.py --before REV [--only ID,ID] [--out reports/robustness.md]

The earlier tree is exported with ``git archive REV mjlander`` and run by the same console script
with that ``mjlander/`` first on PYTHONPATH (options it does not know are dropped: `NEW_OPTIONS`).
"""

from __future__ import annotations

import argparse
import io
import platform
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "tests" / "campaign"), str(ROOT / "tests")]

import robustness_cases as rc  # noqa: E402


def export(rev: str, into: Path) -> Path:
    """The tree at ``rev`` (package, assets, flight software, examples), importable from ``into``."""
    top = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", rev], check=True,
                         capture_output=True, text=True).stdout.split()
    paths = [p for p in ("mjlander", "assets", "controllers", "examples") if p in top]
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev, *paths], check=True,
                          capture_output=True).stdout
    tarfile.open(fileobj=io.BytesIO(data)).extractall(into, filter="data")
    (into / "mjlander_controllers").symlink_to("controllers")  # as pyproject's package-dir maps it
    return into


def probe(case: rc.Case, tool: rc.Tool) -> rc.Seen:
    with tempfile.TemporaryDirectory(prefix=f"mjl-{case.id}-") as tmp:
        try:
            seen = case.probe(Path(tmp), tool)
            return rc.Seen(bool(seen.ok), seen.text)  # a probe's `ok` may be a truthy list
        except Exception as exc:  # a probe that cannot even set up says so in the table
            return rc.Seen(False, f"probe failed: {type(exc).__name__}: {rc.shown(str(exc), 80)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--before", required=True, help="the earlier commit to compare with")
    ap.add_argument("--only", help="comma-separated case ids")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "robustness.md")
    args = ap.parse_args()
    cases = [rc.BY_ID[i] for i in args.only.split(",")] if args.only else rc.CASES
    now_rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True).stdout.strip()
    rows = []
    with tempfile.TemporaryDirectory(prefix="mjl-before-") as tmp:
        before_tool = rc.Tool(source=export(args.before, Path(tmp)))
        for case in cases:
            t0 = time.perf_counter()
            before, now = probe(case, before_tool), probe(case, rc.Tool())
            rows.append((case, before, now))
            print(f"{case.id}: before {'ok' if before.ok else 'FAILS'}, now "
                  f"{'ok' if now.ok else 'FAILS'} ({time.perf_counter() - t0:.0f} s)", flush=True)
    floor = rc.Tool()("run", str(Path(tmp) / "no-such.toml"), cwd=ROOT)
    md = ["# Robustness: bad inputs and faults", "",
          f"Made by `python benchmarks/robustness_report.py --before {args.before}` at {now_rev} "
          f"({time.strftime('%Y-%m-%d')}, Python {platform.python_version()}, "
          f"{platform.system()} {platform.machine()}). Each case is a probe in "
          "`tests/campaign/robustness_cases.py`: the `mjlander` console script in a fresh process, in a "
          "folder of its own; *before* is the same probe against the tree at "
          f"`{args.before}`. Times are the probe's whole process, Python start-up included: wall "
          "clock, then CPU (user + system, which other jobs on the machine do not inflate); a "
          f"missing scenario file takes {floor.wall_s:.2f} s, {floor.cpu_s:.2f} s CPU here.", "",
          f"Contract held now: {sum(n.ok for _, _, n in rows)} of {len(rows)}; before: "
          f"{sum(b.ok for _, b, _ in rows)} of {len(rows)}.", "",
          "| § | case | input or fault | contract | before | now | held by |",
          "|---|---|---|---|---|---|---|"]
    for case, before, now in rows:
        md.append(f"| {case.section} | `{case.id}` | {case.fault} | {case.contract} | "
                  f"{'✓' if before.ok else '✗'} {before.text} | {'✓' if now.ok else '✗'} "
                  f"{now.text} | `{case.holder}` |")
    md += ["", "The fuzz test `tests/scenario/test_fuzz_scenarios.py` adds generated scenario files "
               "(values and structure; and `[[faults]]`, `[target]`, planet `[terrain]` and "
               "dispersion specs): exit 0, 1 or 2 only, never a traceback, never a partial "
               "file."]
    if not args.only:
        args.out.write_text("\n".join(md) + "\n")
        print(f"wrote {args.out}")
    else:
        print("\n".join(md))


if __name__ == "__main__":
    main()

"""CPU a bad input costs before its one-line error, now and at an earlier commit, side by side.

    python benchmarks/bench_input_errors.py --before adbc63a [--repeat 3]

Each case is a probe of `tests/campaign/robustness_cases.py` (the console script in a fresh process); CPU is
user + system time of the process and its children, which other jobs on the machine do not inflate
as they do wall time. A scenario-file error (binary-scenario) is the floor: Python, numpy, MuJoCo.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import robustness_cases as rc  # noqa: E402
from robustness_report import export  # noqa: E402

CASES = ("binary-scenario", "gravity-unknown", "gravity-degree-500", "mjcf-broken",
         "mjcf-missing-include", "controller-init-raises")


def cpu_s(case: str, tool: rc.Tool) -> float:
    with tempfile.TemporaryDirectory() as folder:
        cpu0 = rc._children_cpu_s()
        seen = rc.BY_ID[case].probe(Path(folder), tool)
        if not seen.ok:
            raise SystemExit(f"{case}: the contract does not hold: {seen.text}")
        return rc._children_cpu_s() - cpu0


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--before", required=True, help="the earlier commit")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tools = {"before": rc.Tool(source=export(args.before, Path(tmp))), "now": rc.Tool()}
        got = {(c, k): [] for c in CASES for k in tools}
        for _ in range(args.repeat):  # interleaved
            for case in CASES:
                for key, tool in tools.items():
                    got[case, key].append(cpu_s(case, tool))
    print(f"| case | CPU at {args.before} [s] | CPU now [s] |\n|---|---:|---:|")
    for case in CASES:
        print(f"| {case} | {statistics.median(got[case, 'before']):.2f} | "
              f"{statistics.median(got[case, 'now']):.2f} |")


if __name__ == "__main__":
    main()

"""The flight-software stacks as baselines on the Gymnasium environments (`mjlander.envs`): each
controller flown through `mjlander.envs.policy.ControllerPolicy`, 100 seeded episodes each.

    nice -n 10 python benchmarks/env_baselines.py --episodes 100 --out reports/env_baselines.jsonl
    python benchmarks/env_baselines.py --table reports/env_baselines.jsonl

Episode k is ``reset(seed=k)``, run k of ``mjlander mc SCENARIO -n 100 --seed 0`` (the same
dispersions, noise and seeds for every controller on an environment). One line per episode is
appended to the output as it finishes (a rerun skips what is there); ``--table`` prints the
README's table: mean and standard deviation of the return, landings (outcome ``landed``), each
outcome's count, and the propellant and touchdown terms of the landings.
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
import time
from pathlib import Path

BASELINES = {  # environment -> the scenarios whose [controller] (with its params) is the baseline
    "mjlander/Pontani2023Terminal-v0": ["baseline_peregrine_zem_zev", "baseline_peregrine_polynomial",
                                        "baseline_peregrine_lcvx"],
    "mjlander/Canuto2013Mars-v0": ["canuto2013", "baseline_canuto4000_zem_zev",
                                   "baseline_canuto4000_polynomial", "baseline_canuto4000_lcvx"],
}


def fly(out: Path, episodes: int, only: list[str] | None) -> None:
    import gymnasium as gym

    import mjlander.envs  # noqa: F401  (registers the ids)
    from mjlander.envs.policy import ControllerPolicy, run_episode

    done = {(r["env"], r["baseline"], r["seed"]) for r in read(out)} if out.exists() else set()
    for env_id, scenarios in BASELINES.items():
        env = gym.make(env_id).unwrapped
        for name in scenarios:
            if only and name not in only:
                continue
            policy = ControllerPolicy.from_scenario(name, env.layout)
            for k in range(episodes):
                if (env_id, name, k) in done:
                    continue
                wall0 = time.perf_counter()
                ret, info = run_episode(env, policy, k)
                report = info["report"]
                row = {"env": env_id, "baseline": name, "controller": policy.controller.__class__.__name__,
                       "seed": k, "return": ret, "outcome": info["outcome"],
                       "terms": info["reward_terms"], "sim_time_s": report["sim_time_s"],
                       "propellant_used_kg": report["propellant_used_kg"],
                       "wall_s": time.perf_counter() - wall0}
                with out.open("a") as f:
                    f.write(json.dumps(row) + "\n")
                print(f"{name} seed {k}: {info['outcome']}, return {ret:.1f}", flush=True)
        env.close()


def read(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def table(rows: list[dict]) -> str:
    groups = collections.defaultdict(list)
    for r in rows:
        groups[(r["env"], r["baseline"])].append(r)
    lines = ["| environment | baseline (scenario's controller) | episodes | return, mean ± sd | "
             "landed | other outcomes | propellant of the landings (kg) | mean wall per episode (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for (env_id, name), rs in groups.items():
        returns = [r["return"] for r in rs]
        counts = collections.Counter(r["outcome"] for r in rs)
        landed = [r for r in rs if r["outcome"] == "landed"]
        other = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()) if k != "landed") or "none"
        prop = (f"{statistics.mean(r['propellant_used_kg'] for r in landed):.1f}" if landed else "-")
        sd = statistics.stdev(returns) if len(returns) > 1 else 0.0
        lines.append(f"| `{env_id}` | `{name}` | {len(rs)} | {statistics.mean(returns):.1f} ± {sd:.1f} | "
                     f"{len(landed)}/{len(rs)} | {other} | {prop} | "
                     f"{statistics.mean(r['wall_s'] for r in rs):.2f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--out", type=Path, default=Path("reports/env_baselines.jsonl"))
    ap.add_argument("--only", nargs="*", help="scenario names to fly (default: all)")
    ap.add_argument("--table", type=Path, help="print the table of this file and exit")
    args = ap.parse_args()
    if args.table is not None:
        print(table(read(args.table)))
        return
    fly(args.out, args.episodes, args.only)
    print(table(read(args.out)))


if __name__ == "__main__":
    main()

"""Environment steps per second of `mjlander.envs` beside Gymnasium's LunarLander-v3, on one machine
in one run: a single environment, a `gymnasium.vector.SyncVectorEnv` of 8 and an
`gymnasium.vector.AsyncVectorEnv` of 2 workers; and the memory of 64 environments in one process
(the resident set after each is built and reset, less before, over 64).

    nice -n 10 python benchmarks/bench_envs.py [--seconds 20]

Random actions (the action space's own sampler, seeded), which is what a learner starts with: the
mjlander episodes then crash after ~700 (Peregrine) or ~500 (Mars) steps and are reset, each reset
building the plant as a campaign run does (model compile, initial state). LunarLander needs Box2D
(``pip install 'gymnasium[box2d]'``); without it its rows say so. After a warm-up of 200 steps
(numba's compilation, the gravity field, worker start-up are not counted), steps are counted for
``--seconds`` of wall time; a vector step of n workers counts n environment steps. Each
configuration is measured ``--reps`` times, alternating; the table gives the median and the range.
A second table gives, for the mjlander envs, the time a single env's steps spend inside MuJoCo
(``mj_step`` and ``mj_forward``, the plant's compiled callbacks included) and the rate that alone
would allow: a ceiling for any Python around the plant.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym

import mjlander.envs  # noqa: F401  (registers the ids)
from mujoco_clock import MujocoClock

ENVS = ("LunarLander-v3", "mjlander/Pontani2023Terminal-v0", "mjlander/Canuto2013Mars-v0")
WARMUP_STEPS = 200


def single_rate(env_id: str, seconds: float) -> float:
    env = gym.make(env_id)
    env.action_space.seed(0)
    env.reset(seed=0)
    n, t_end = -WARMUP_STEPS, None
    while True:
        if n == 0:
            t0 = time.perf_counter()
            t_end = t0 + seconds
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
        n += 1
        if t_end is not None and time.perf_counter() >= t_end:
            break
    rate = n / (time.perf_counter() - t0)
    env.close()
    return rate


def mujoco_share(env_id: str, seconds: float) -> tuple[float, float]:
    """(MuJoCo's seconds per env step, its calls per env step) over random steps of one env, after
    the warm-up; 1 / the first is the rate MuJoCo alone would allow."""
    env = gym.make(env_id)
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(WARMUP_STEPS):
        if any(env.step(env.action_space.sample())[2:4]):
            env.reset()
    n, t0 = 0, time.perf_counter()
    with MujocoClock() as clock:
        while time.perf_counter() - t0 < seconds:
            if any(env.step(env.action_space.sample())[2:4]):
                env.reset()
            n += 1
    env.close()
    return clock.seconds / n, clock.calls / n


def vector_rate(env_id: str, workers: int, seconds: float, sync: bool = False) -> float:
    kind = gym.vector.SyncVectorEnv if sync else gym.vector.AsyncVectorEnv
    envs = kind([lambda: gym.make(env_id)] * workers)
    envs.action_space.seed(0)
    envs.reset(seed=list(range(workers)))
    for _ in range(WARMUP_STEPS // workers):
        envs.step(envs.action_space.sample())  # autoreset: the next step after an end resets
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        envs.step(envs.action_space.sample())
        n += workers
    rate = n / (time.perf_counter() - t0)
    envs.close()
    return rate


def rss_kib() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))


def memory_per_env_mib(env_id: str, n: int = 64) -> float:
    """Resident memory per environment of n built and reset in a fresh process [MiB] (one env
    built and reset first: the imports and the compiled code are not counted)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, __file__, "--memory-of", env_id, "--n", str(n)],
                         capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def _memory_here(env_id: str, n: int) -> None:
    first = gym.make(env_id)
    first.reset(seed=0)
    before = rss_kib()
    envs = [gym.make(env_id) for _ in range(n)]
    for k, env in enumerate(envs):
        env.reset(seed=k)
    print((rss_kib() - before) / n / 1024.0)


def available(env_id: str) -> str | None:
    try:
        gym.make(env_id).close()
    except Exception as exc:  # Box2D missing: gymnasium's DependencyNotInstalled
        return f"{type(exc).__name__}: {exc}".splitlines()[0]
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--memory-of", metavar="ENV_ID", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, default=64, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_of:
        return _memory_here(args.memory_of, args.n)
    configs = [("single env", 0), ("SyncVectorEnv, 8", -8), ("AsyncVectorEnv, 2 workers", 2)]
    missing = {e: why for e in ENVS if (why := available(e)) is not None}
    rates: dict[tuple[str, int], list[float]] = {}
    shares: dict[str, list[tuple[float, float]]] = {}
    for _ in range(args.reps):
        for env_id in ENVS:
            if env_id in missing:
                continue
            for _, w in configs:
                r = (single_rate(env_id, args.seconds) if w == 0 else
                     vector_rate(env_id, abs(w), args.seconds, sync=w < 0))
                rates.setdefault((env_id, w), []).append(r)
            if env_id.startswith("mjlander/"):
                shares.setdefault(env_id, []).append(mujoco_share(env_id, args.seconds))
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the end; "
          f"{args.seconds:g} s per measurement, {args.reps} repetitions")
    memory = {e: memory_per_env_mib(e) for e in ENVS if e not in missing}
    print("| environment | " + " | ".join(c for c, _ in configs) + " | RSS per env of 64 [MiB] |")
    print("|---|" + "---|" * (len(configs) + 1))
    for env_id in ENVS:
        if env_id in missing:
            print(f"| `{env_id}` | not measured: {missing[env_id]} |")
            continue
        cells = [f"{statistics.median(rates[env_id, w]):,.0f} ({min(rates[env_id, w]):,.0f}-"
                 f"{max(rates[env_id, w]):,.0f})" for _, w in configs]
        print(f"| `{env_id}` | " + " | ".join(cells) + f" | {memory[env_id]:.1f} |")
    print()
    print("| environment | MuJoCo calls per env step | MuJoCo's time per env step [us] | "
          "the rate MuJoCo alone allows [steps/s] |")
    print("|---|---|---|---|")
    for env_id, got in shares.items():
        per_step = statistics.median(s for s, _ in got)
        calls = statistics.median(c for _, c in got)
        print(f"| `{env_id}` | {calls:.1f} | {1e6 * per_step:,.0f} | {1.0 / per_step:,.0f} |")


if __name__ == "__main__":
    main()

"""A stress test of `mjlander.envs`, run on demand (minutes): many environments, checkers and steps in
one process, in fresh processes in a row.

What it runs:

* each round, in a fresh ``python -X faulthandler`` process: both environments through
  Gymnasium's ``check_env`` and, where installed, Stable-Baselines3's, then ``--steps`` random
  steps on each (reset at every episode's end), all in that one process; a round passes when
  the process exits 0 (no signal: a segfault or an abort is a negative code) and its stderr holds
  no "Exception ignored" and no faulthandler dump;
* then ``--vector-workers`` environments in one ``gymnasium.vector.SyncVectorEnv`` through
  ``--resets`` environment resets (vector resets of all workers), with a step between each.

    python benchmarks/stress_envs.py [--rounds 20] [--steps 1000] [--vector-workers 8] [--resets 1000]

Exit 0 when every round and the vector run pass.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

ROUND = """
import sys
import gymnasium as gym
from gymnasium.utils.env_checker import check_env
try:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
except ImportError:
    sb3_check_env = None
steps = int(sys.argv[1])
for env_id in ("mjlander.envs:mjlander/Pontani2023Terminal-v0",
               "mjlander.envs:mjlander/Canuto2013Mars-v0"):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)
    if sb3_check_env is not None:
        sb3_check_env(gym.make(env_id), warn=False)
    env = gym.make(env_id)
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    env.close()
print("round done", "sb3" if sb3_check_env is not None else "no sb3")
"""

VECTOR = """
import sys
import gymnasium as gym
import numpy as np
workers, resets = int(sys.argv[1]), int(sys.argv[2])
envs = gym.vector.SyncVectorEnv([lambda: gym.make("mjlander.envs:mjlander/Canuto2013Mars-v0")] * workers)
envs.action_space.seed(0)
done = 0
k = 0
while done < resets:
    envs.reset(seed=list(range(k, k + workers)))
    k += workers
    done += workers
    envs.step(envs.action_space.sample())
envs.close()
print("vector done", done)
"""


def python(*args: str) -> subprocess.CompletedProcess:
    """``python -X faulthandler ARGS`` from an empty folder (``-c`` puts the working folder first
    on sys.path: a checkout there would shadow the installed package or PYTHONPATH)."""
    with tempfile.TemporaryDirectory() as cwd:
        return subprocess.run([sys.executable, "-X", "faulthandler", *args], capture_output=True,
                              text=True, cwd=cwd)


def failed(proc: subprocess.CompletedProcess) -> str | None:
    if proc.returncode != 0:
        return f"exit {proc.returncode}" + (" (a signal)" if proc.returncode < 0 else "")
    for marker in ("Exception ignored", "Fatal Python error", "Segmentation fault"):
        if marker in proc.stderr:
            return f"stderr has {marker!r}"
    return None


def _round(label: str, *argv: str) -> bool:
    """One child process: its verdict printed (its stderr's tail where it failed); True if it failed."""
    t0 = time.perf_counter()
    proc = python(*argv)
    why = failed(proc)
    out = proc.stdout.strip()
    print(f"{label}: {why or 'clean'} ({time.perf_counter() - t0:.0f} s{'; ' + out if out else ''})", flush=True)
    if why:
        print(proc.stderr[-4000:], file=sys.stderr)
    return why is not None


def main() -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--vector-workers", type=int, default=8)
    ap.add_argument("--resets", type=int, default=1000)
    args = ap.parse_args()
    bad = 0
    for k in range(args.rounds):
        bad += _round(f"round {k + 1}/{args.rounds}", "-c", ROUND, str(args.steps))
    if args.resets:
        bad += _round(f"SyncVectorEnv of {args.vector_workers} through {args.resets} resets", "-c",
                      VECTOR, str(args.vector_workers), str(args.resets))
    print("all clean" if not bad else f"{bad} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

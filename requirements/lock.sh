#!/usr/bin/env bash
# Regenerate the lock files of CI's locked lane, for CPython 3.11 on x86_64 Linux (the platform CI
# runs on), every package at an exact version with its hashes, transitive ones included:
#   lock-py311-linux-x86_64.txt      mjlander and its extras dev, ray, plots, parquet, baselines, gym
#                                    and docs;
#   sb3-py311-linux-x86_64.txt       on top of it, Stable-Baselines3 (the sb3 extra) on PyTorch's CPU
#                                    build, whose wheel the machines CI runs on keep in /opt/wheels
#                                    (elsewhere: --find-links https://download.pytorch.org/whl/cpu/torch/).
#                                    Its other pins are the first file's, but mpmath: torch's sympy
#                                    takes mpmath < 1.4 (the dev extra asks >= 1.3).
# Needs uv (pip install uv). After a change of the first lock, regenerate the goldens in the locked
# environment: mjlander golden --update --jobs 2
set -euo pipefail
cd "$(dirname "$0")/.."
lock=requirements/lock-py311-linux-x86_64.txt
torch_wheels=${TORCH_WHEELS:-/opt/wheels}
platform=(--custom-compile-command "bash requirements/lock.sh" --generate-hashes --python-version 3.11 --python-platform x86_64-manylinux_2_28)
uv pip compile pyproject.toml --extra dev --extra ray --extra plots --extra parquet \
  --extra baselines --extra gym --extra docs "${platform[@]}" -o "$lock"
constraints=$(mktemp)
trap 'rm -f "$constraints"' EXIT
awk '/^[a-z]/ {skip = /^mpmath==/} !skip' "$lock" >"$constraints"
printf 'stable-baselines3\ntorch==2.13.0\n' | uv pip compile - -c "$constraints" \
  --find-links "$torch_wheels" "${platform[@]}" -o requirements/sb3-py311-linux-x86_64.txt

#!/usr/bin/env bash
# Regenerate the lock file of CI's locked lane: every dependency of mjlander and of its extras
# dev, ray, plots, parquet, baselines, gym and docs, transitive ones included, at exact versions with
# their hashes, for CPython 3.11 on x86_64 Linux (the platform CI runs on). Needs uv
# (pip install uv). After a change of the lock, regenerate the goldens in the locked environment:
#   mjlander golden --update --jobs 2
set -euo pipefail
cd "$(dirname "$0")/.."
uv pip compile pyproject.toml --extra dev --extra ray --extra plots --extra parquet \
  --extra baselines --extra gym --extra docs --generate-hashes --python-version 3.11 \
  --python-platform x86_64-manylinux_2_28 -o requirements/lock-py311-linux-x86_64.txt

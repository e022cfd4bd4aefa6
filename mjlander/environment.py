"""The numeric environment a run came from: Python, the platform and the versions of the packages
whose arithmetic reaches a run's numbers. Recorded in every run report, once per campaign folder
and in every golden file; two runs of one scenario and seed agree bit for bit when their
environments are equal (`fingerprint`), and may differ by round-off, amplified by the flight's
discrete events, when they are not."""

from __future__ import annotations

import functools
import importlib.metadata
import platform
import sys
from pathlib import Path

# The distributions whose code computes a run's numbers: the plant (mujoco), its arrays and
# maths (numpy, scipy), the compiled callbacks (numba and its LLVM, llvmlite), and the convex
# solver of the lcvx baseline (cvxpy, clarabel; absent where that extra is not installed).
PACKAGES = ("mjlander", "mujoco", "numpy", "scipy", "numba", "llvmlite", "cvxpy", "clarabel")


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _cpu_model() -> str:
    """The processor's model name (its vector units decide some libm and numpy kernels)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(errors="replace").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


@functools.cache
def fingerprint() -> dict[str, str | None]:
    """This process's environment: python, the platform (system, machine, C library, processor)
    and the version of each of `PACKAGES` (None: not installed)."""
    libc = " ".join(platform.libc_ver()).strip() or None
    env: dict[str, str | None] = {
        "python": f"{platform.python_implementation()} {sys.version.split()[0]}",
        "platform": f"{platform.system()} {platform.machine()}", "libc": libc, "cpu": _cpu_model()}
    env.update({name: _version(name) for name in PACKAGES})
    return env


def differences(before: dict, after: dict) -> list[str]:
    """``name before -> after`` for every field that differs. A package one side lacks is no
    difference: it computed nothing there (a run that needs it cannot run without it)."""
    return [f"{key} {before.get(key)} -> {after.get(key)}"
            for key in sorted(set(before) | set(after))
            if before.get(key) is not None and after.get(key) is not None
            and before.get(key) != after.get(key)]


def mixed(environments: list[dict]) -> list[str]:
    """The fields whose values differ among ``environments``, each with the values seen
    (``mujoco: 4.1.0, 4.2.0``); empty when every one is the same."""
    out = []
    for key in sorted({k for env in environments for k in env}):
        seen = sorted({str(env.get(key)) for env in environments})
        if len(seen) > 1:
            out.append(f"{key}: {', '.join(seen)}")
    return out


def label(env: dict) -> str:
    """One line naming an environment: ``python CPython 3.11.7; mujoco 4.2.0; ...``."""
    return "; ".join(f"{key} {value}" for key, value in env.items())

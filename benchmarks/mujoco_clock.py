"""`MujocoClock`: the wall time a process spends inside MuJoCo's ``mj_step`` and ``mj_forward``
while it is installed (used by `bench_envs.py` and `bench_command.py`)."""

from __future__ import annotations

import time

import mujoco


class MujocoClock:
    """Wall time spent inside ``mujoco.mj_step`` and ``mujoco.mj_forward`` (the plant's compiled
    passive callback, which MuJoCo calls from them, included), for as long as it is installed:
    the part of a run that only fewer or cheaper physics steps could cut. The plant calls both
    through the ``mujoco`` module, so replacing the module's names reaches every call."""

    NAMES = ("mj_step", "mj_forward")

    def __init__(self):
        self.seconds, self.calls = 0.0, 0
        self.originals = {name: getattr(mujoco, name) for name in self.NAMES}

    def __enter__(self) -> "MujocoClock":
        for name, fn in self.originals.items():
            setattr(mujoco, name, self._timed(fn))
        return self

    def __exit__(self, *exc) -> None:
        for name, fn in self.originals.items():
            setattr(mujoco, name, fn)

    def _timed(self, fn):
        def timed(*args):
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                self.seconds += time.perf_counter() - t0
                self.calls += 1
        return timed

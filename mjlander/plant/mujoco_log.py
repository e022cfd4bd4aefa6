"""MuJoCo's warnings during a run go to the run report and to stderr: MuJoCo's default handler
would also append them to MUJOCO_LOG.TXT in the working folder, a stray file in the user's folder.

The handler (``mju_user_warning``) is global to the process: `capture` installs it for one block
and restores the previous one; a run stepped from outside installs its `Capture` around each
step.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from typing import Iterator

import mujoco


_local = threading.local()  # the Capture of the run stepping in this thread, if any
_lock = threading.Lock()
_open = 0  # installed Captures, all threads together
_outer = None  # the handler in place before the first of them


def _dispatch(text: str) -> None:
    """MuJoCo's handler while any Capture is installed: the warning goes to the run whose call
    raised it (MuJoCo calls the handler in the thread of the call)."""
    capture = getattr(_local, "capture", None)
    if capture is not None:
        capture.add(text)
    elif _outer is not None:
        _outer(text)
    else:
        print(f"mjlander: MuJoCo warning (no run): {text}", file=sys.stderr, flush=True)


class Capture:
    """Collects the text of every warning MuJoCo emits in this thread while it is `install`ed, and
    prints each on ``stream`` (default stderr) as ``mjlander: MuJoCo warning: TEXT``. A run
    installs its own around each of its steps, so runs stepped in turn, or at once from several
    threads, each get their own warnings."""

    def __init__(self, stream=None):
        self.messages: list[str] = []
        self.stream = stream

    def add(self, text: str) -> None:
        self.messages.append(text)
        print(f"mjlander: MuJoCo warning: {text}", file=self.stream or sys.stderr, flush=True)

    def install(self):
        """Route this thread's warnings here; returns what to hand `restore`."""
        global _open, _outer
        with _lock:
            if _open == 0:
                _outer = mujoco.get_mju_user_warning()
                mujoco.set_mju_user_warning(_dispatch)
            _open += 1
        previous = getattr(_local, "capture", None)
        _local.capture = self
        return previous

    @staticmethod
    def restore(previous) -> None:
        global _open, _outer
        _local.capture = previous
        with _lock:
            _open -= 1
            if _open == 0:
                mujoco.set_mju_user_warning(_outer)
                _outer = None


@contextlib.contextmanager
def capture(stream=None) -> Iterator[list[str]]:
    """A `Capture` installed while the block runs; yields its list of messages."""
    c = Capture(stream)
    previous = c.install()
    try:
        yield c.messages
    finally:
        c.restore(previous)

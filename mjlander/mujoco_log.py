"""MuJoCo's warnings during a run go to the run report and to stderr: MuJoCo's default handler
would also append them to MUJOCO_LOG.TXT in the working folder, a stray file in the user's folder.

The handler (``mju_user_warning``) is global to the process: `capture` installs it for one block
and restores the previous one, as `mjlander.physics.Physics.callbacks` does for the force
callbacks.
"""

from __future__ import annotations

import contextlib
import sys
from typing import Iterator

import mujoco


@contextlib.contextmanager
def capture(stream=None) -> Iterator[list[str]]:
    """Collect the text of every warning MuJoCo emits while the block runs, and print each on
    ``stream`` (default stderr) as ``mjlander: MuJoCo warning: TEXT``."""
    messages: list[str] = []

    def handler(text: str) -> None:
        messages.append(text)
        print(f"mjlander: MuJoCo warning: {text}", file=stream or sys.stderr, flush=True)

    saved = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(handler)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(saved)

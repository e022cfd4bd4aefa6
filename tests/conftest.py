"""The suite's set-up: SIGINT restored, and the markers' tiers (``pytest -m "not slow"``: the fast
tier; ``timing``: a test that waits on another process or the clock, each on a condition)."""

from __future__ import annotations

import signal

# Tests send SIGINT to the processes they start (the Ctrl-C contracts). A shell without job control
# starts a background command with SIGINT ignored, and every process it starts inherits that, so
# the suite restores Python's own handler (children then start with SIGINT at its default).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

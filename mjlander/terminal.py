"""Text bound for a terminal. Scenario names, TOML keys and the reasons flight software gives are
user strings: printed raw, a newline and an escape sequence in a name can forge a line of output
(a fake ``outcome: landed``). Every line the CLI prints passes through `escape`."""

from __future__ import annotations

import re

# C0 and C1 controls, DEL, and the bidirectional marks and overrides that reorder what is shown
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def escape(text: str) -> str:
    """``text`` with each control character written as its Python escape (``\\n``, ``\\x1b``,
    ``\\u202e``): one line, shown as it is."""
    return _CONTROL.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)


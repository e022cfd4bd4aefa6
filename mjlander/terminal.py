"""Text bound for a terminal. Scenario names, TOML keys and the reasons flight software gives are
user strings: printed raw, a newline and an escape sequence in a name can forge a line of output
(a fake ``outcome: landed``). Every line the CLI prints passes through `escape`."""

from __future__ import annotations

import re

# C0 and C1 controls, DEL, and the bidirectional marks and overrides that reorder what is shown
# and the line and paragraph separators (U+2028, U+2029), which many terminals and readers break on
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028\u2029\u202a-\u202e"
                      "\u2066-\u2069]")
LINE_LIMIT = 2000  # characters of one error line: a value echoed in it is cut beyond


def escape(text: str) -> str:
    """``text`` with each control character written as its Python escape (``\\n``, ``\\x1b``,
    ``\\u202e``): one line, shown as it is."""
    return _CONTROL.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)



def clip(text: str, limit: int = LINE_LIMIT) -> str:
    """``text`` cut to ``limit`` characters, saying how much was left out (an error line that
    echoes a million-element list stays a line)."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} characters more)"


def did_you_mean(name: str, choices) -> str:
    """``"did you mean 'X'? "`` for the choice closest to a misspelt ``name`` (difflib), or ``""``."""
    import difflib

    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'? " if close else ""

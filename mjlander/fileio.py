"""Writing result files: atomically, so a crash or a kill never leaves a half-written one, and as
strict JSON, which every parser reads (JavaScript's JSON.parse, jq, DuckDB): a non-finite number
(NaN, an infinity) is written as null."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any


def strict_json(obj: Any, indent: int = 2) -> str:
    """JSON text of ``obj`` with every non-finite float as ``null`` (json.dumps would write the
    non-standard NaN / Infinity)."""
    return json.dumps(finite(obj), indent=indent, allow_nan=False)


def finite(obj: Any) -> Any:
    """``obj`` with NaN and infinities replaced by None, in nested dicts, lists and tuples."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def write_json(path: str | Path, obj: Any) -> None:
    """``obj`` as strict JSON (`strict_json`), written atomically (`write_atomic`)."""
    write_atomic(path, strict_json(obj))


def write_atomic(path: str | Path, text: str, newline: bool = True) -> None:
    """Write ``text`` to a temporary file beside ``path``, flush it to disk, then rename it over
    ``path``. The file gets the usual permissions (0666 less the umask)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text + ("\n" if newline else ""))
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise

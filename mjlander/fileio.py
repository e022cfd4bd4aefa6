"""Reading input files and writing result files.

Input: a TOML file is read whole or refused with one line naming it (missing, not UTF-8, not TOML).
Output: written atomically, so a crash or a kill never leaves a half-written file; only to a new
path or over a regular file (a directory, a symlink, a FIFO or a device at the path is refused,
`check_output`, never replaced); JSON as strict JSON, which every parser reads (JavaScript's
JSON.parse, jq, DuckDB): a non-finite number (NaN, an infinity) is written as null.
"""

from __future__ import annotations

import json
import math
import os
import stat
import sys
import tempfile
import tomllib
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


def _kind(mode: int) -> str:
    return ("a directory" if stat.S_ISDIR(mode) else "a symlink" if stat.S_ISLNK(mode)
            else "a FIFO" if stat.S_ISFIFO(mode) else "a device or socket")


def _open_regular(path: Path, error: type[Exception]) -> int:
    """A descriptor on a regular file, opened without blocking and checked on the descriptor
    (no race): a FIFO, a device or a directory is refused (``error``, one line naming it)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise error(f"{path} is {_kind(mode)}, not a regular file; not read")
    os.set_blocking(fd, True)
    return fd


def read_regular(path: str | Path, error: type[Exception] = OSError) -> bytes:
    """The bytes of a regular file (symlinks followed); ``error`` naming it otherwise. A FIFO is
    never read: that would wait for a writer for ever."""
    path = Path(path)
    fd = _open_regular(path, error)
    try:
        with os.fdopen(fd, "rb") as fh:
            return fh.read()
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None


def check_regular(path: str | Path, error: type[Exception]) -> None:
    """Refuse (``error``) a path that is not a regular file, without reading or blocking on it
    (for files another library opens: MuJoCo's includes and meshes)."""
    os.close(_open_regular(Path(path), error))


def read_toml(path: str | Path, error: type[Exception]) -> dict:
    """The tables of a TOML file; ``error`` with one line naming the file if it cannot be read."""
    path = Path(path)
    data = read_regular(path, error)
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}: {exc.object[exc.start]:#04x})") \
            from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: TOML syntax error: {exc}") from None
    except RecursionError:
        raise error(f"{path}: TOML nested too deeply (arrays or tables more than "
                    f"{sys.getrecursionlimit()} levels in)") from None
    except ValueError as exc:  # an integer beyond Python's digit limit for str -> int
        raise error(f"{path}: TOML value out of range: {str(exc).split(';')[0]}") from None


class OutputError(ValueError):
    """A result file that cannot be written where it was asked for."""


def check_output(path: str | Path, option: str) -> None:
    """Refuse, before any work, a result path that is not a new or regular file, or whose folder
    cannot take a file (tried: a temporary file is made and removed there). The folder may not
    exist yet (it is made when the result is written)."""
    path = Path(path)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise OutputError(f"{option}: {path}: {exc.strerror}") from None
    if mode is not None and not stat.S_ISREG(mode):
        raise OutputError(f"{option}: {path} is {_kind(mode)}, not a regular file (give a new path)")
    _check_writable(path.parent, path, option)


def check_folder(path: str | Path, option: str) -> None:
    """Refuse, before any work, a results folder that is not a directory or cannot take files
    (it may not exist yet)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option}: {path} is not a directory")
    _check_writable(path, path, option)


def _check_writable(folder: Path, path: Path, option: str) -> None:
    """The nearest existing folder at or above ``folder`` takes a new file."""
    while not folder.exists():
        if folder.is_symlink():  # a dangling link
            raise OutputError(f"{option}: {folder}: a broken symlink")
        folder = folder.parent
    if not folder.is_dir():
        raise OutputError(f"{option}: {path}: {folder} is not a directory")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".mjlander-probe-")
    except OSError as exc:
        raise OutputError(f"{option}: {path}: cannot write in {folder}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(tmp)


def write_atomic(path: str | Path, text: str | bytes, newline: bool = True) -> None:
    """Write ``text`` (or bytes) to a temporary file beside ``path``, flush it to disk, then
    rename it over ``path``. The file gets the usual permissions (0666 less the umask). A path
    that exists and is not a regular file is refused (OutputError), never replaced."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise OutputError(f"{path}: exists and is not a regular file; not replaced")
    data = text if isinstance(text, bytes) else (text + ("\n" if newline else "")).encode()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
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


def mjcf_files(scene: str | Path, error: type[Exception], inside: Path | None = None) -> list[Path]:
    """Every file an MJCF scene names (its ``<include>`` tree, meshes, textures, height fields),
    each checked before MuJoCo opens it: a regular file (a FIFO would hang the compiler), and,
    with ``inside``, under that folder once symlinks are followed. A name is looked up beside
    the file naming it and beside the scene (MuJoCo resolves includes from the scene's folder,
    assets from ``<compiler meshdir | texturedir | assetdir>``); one found at neither is left to
    MuJoCo's own error."""
    import xml.etree.ElementTree as ET

    top = Path(scene).parent
    seen: list[Path] = []
    todo = [Path(scene)]
    while todo:
        path = todo.pop()
        if inside is not None and not path.resolve().is_relative_to(inside):
            raise error(f"{path}: outside {inside} once symlinks are followed; not read")
        try:
            root = ET.fromstring(read_regular(path, error))
        except ET.ParseError:
            seen.append(path)
            continue  # MuJoCo says what is wrong with it
        seen.append(path)
        dirs = {top / (el.get(k) or "") for el in root.iter("compiler")
                for k in ("meshdir", "texturedir", "assetdir")}
        for el in root.iter():
            name = el.get("file")
            if not name:
                continue
            here = [path.parent / name, top / name] + [d / name for d in dirs]
            found = next((p for p in here if os.path.lexists(p)), None)
            if found is None or found in seen or found in todo:
                continue
            if el.tag == "include":
                todo.append(found)
            else:
                if inside is not None and not found.resolve().is_relative_to(inside):
                    raise error(f"{found}: outside {inside} once symlinks are followed; not read")
                check_regular(found, error)
                seen.append(found)
        if len(seen) > 10_000:
            raise error(f"{scene}: more than 10000 files named; not read")
    return seen

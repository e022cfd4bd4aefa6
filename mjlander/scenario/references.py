"""Reference tables: published Monte Carlo statistics beside which `mjlander report` sets a
campaign's (``assets/references/NAME.toml``; the layout is in `mjlander.analysis.report`). Checked when a
scenario names one, so a bad table fails before the run, not after it."""

from __future__ import annotations

from pathlib import Path

from mjlander.fileio import read_toml
from mjlander.paths import asset_path


class ReferenceTableError(ValueError):
    """A reference table that is missing or malformed (one line naming the file and the key)."""


def named(name_or_path: str, scenario_source: str | None = None) -> Path:
    """``--reference``: a name (``assets/references/NAME.toml``) or a ``.toml`` path, relative to
    the working directory or else to the scenario's folder."""
    p = Path(name_or_path)
    if p.suffix == ".toml":
        if not p.is_absolute() and not p.exists() and scenario_source:
            p = Path(scenario_source).parent / p
        return p
    return asset_path("references", f"{name_or_path}.toml")


def load(path: Path) -> dict:
    """A reference table file, checked: errors name the file and the key."""
    if not path.is_file():
        raise ReferenceTableError(f"no reference table {path}")
    data = read_toml(path, ReferenceTableError)
    head = data.get("reference")
    if not isinstance(head, dict) or not isinstance(head.get("title"), str):
        raise ReferenceTableError(f"{path}: reference.title: required string")
    if not isinstance(head.get("note", ""), str):
        raise ReferenceTableError(f"{path}: reference.note: expected a string")
    tables = data.get("tables")
    if not isinstance(tables, list) or not tables:
        raise ReferenceTableError(f"{path}: tables: required, a list of [[tables]]")
    for i, t in enumerate(tables):
        _check_table(t, f"{path}: tables[{i}]")
    return data


def _check_table(t, where: str) -> None:
    if not isinstance(t, dict) or not isinstance(t.get("title"), str):
        raise ReferenceTableError(f"{where}.title: required string")
    cols = t.get("columns")
    if cols is not None and (not isinstance(cols, list) or not cols
                             or not all(isinstance(c, str) for c in cols)):
        raise ReferenceTableError(f"{where}.columns: expected a list of column titles")
    rows = t.get("rows")
    if not isinstance(rows, list) or not rows:
        raise ReferenceTableError(f"{where}.rows: required, a list of [[tables.rows]]")
    for j, r in enumerate(rows):
        w = f"{where}.rows[{j}]"
        if not isinstance(r, dict) or not isinstance(r.get("label"), str):
            raise ReferenceTableError(f"{w}.label: required string")
        width = None if cols is None else len(cols)
        for key, kind in (("column", str), ("mean", (int, float)), ("std", (int, float))):
            v = r.get(key)
            if width is None:
                ok = isinstance(v, kind) and not isinstance(v, bool)
            else:
                ok = isinstance(v, list) and len(v) == width and all(
                    isinstance(x, kind) and not isinstance(x, bool) for x in v)
            if not ok:
                what = "a number" if key != "column" else "a runs.csv column name"
                raise ReferenceTableError(f"{w}.{key}: expected {what}" +
                                          ("" if width is None else f" for each of {width} columns"))
        for key in ("note", "why"):
            if not isinstance(r.get(key, ""), str):
                raise ReferenceTableError(f"{w}.{key}: expected a string")
        scale = r.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)):
            raise ReferenceTableError(f"{w}.scale: expected a number")

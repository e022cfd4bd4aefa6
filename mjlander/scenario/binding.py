"""The generic, type-driven binder: a TOML table -> a frozen dataclass, each key checked against
its field's type hint and the range `_f` puts in the field's metadata. The scenario's tables, its
``[[faults]]`` entries (`mjlander.scenario.faults`) and its ``[dispersions]``
(`mjlander.scenario.dispersions`) are read through it.

Bad input raises `ScenarioError` with one line naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import field
from pathlib import Path
from typing import Any

from mjlander.fileio import read_toml


class ScenarioError(ValueError):
    """A scenario file is missing, malformed, or has a bad key or value."""


def _f(lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False, default: Any = None):
    """A float field with an allowed range (checked on load)."""
    meta = {"range": (lo, hi, lo_open)}
    if default is None:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


def _read_toml(path: Path) -> dict:
    return read_toml(path, ScenarioError)


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _check_keys(table: dict, allowed: set[str], prefix: str, where: str) -> None:
    for key in table:
        if key not in allowed:
            name = f"{prefix}.{key}" if prefix else key
            raise ScenarioError(f"{where}: {name}: unknown key (allowed: {', '.join(sorted(allowed))})")


def _typed(value: Any, typ: Any, name: str, where: str) -> Any:
    origin = typing.get_origin(typ)
    if origin is tuple:
        args = typing.get_args(typ)
        if not isinstance(value, list) or len(value) != len(args):
            raise ScenarioError(f"{where}: {name}: expected a list of {len(args)} numbers, got {value!r}")
        return tuple(_typed(v, a, f"{name}[{i}]", where) for i, (v, a) in enumerate(zip(value, args)))
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where}: {name}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ScenarioError(f"{where}: {name}: must be finite, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where}: {name}: expected an integer, got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: {name}: expected true or false, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: {name}: expected a string, got {value!r}")
        return value
    if typ is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: {name}: expected a table")
        return dict(value)
    raise TypeError(f"unsupported field type {typ}")


def _build(cls: type, table: Any, prefix: str, where: str) -> Any:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: {prefix}: expected a table")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _check_keys(table, set(fields), prefix, where)
    kwargs = {}
    for name, f in fields.items():
        full = f"{prefix}.{name}"
        typ = hints[name]
        if dataclasses.is_dataclass(typ):
            kwargs[name] = _build(typ, table.get(name, {}), full, where)
            continue
        if name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ScenarioError(f"{where}: {full}: required key missing")
            continue
        value = _typed(table[name], typ, full, where)
        lo, hi, lo_open = f.metadata.get("range", (-math.inf, math.inf, False))
        if typ is float and (value < lo or value > hi or (lo_open and value == lo)):
            bracket = "(" if lo_open else "["
            raise ScenarioError(f"{where}: {full}: {value} outside {bracket}{lo}, {hi}]")
        kwargs[name] = value
    return cls(**kwargs)


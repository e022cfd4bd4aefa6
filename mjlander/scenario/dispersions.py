"""``[dispersions]``: what a Monte Carlo campaign draws (sampled by `mjlander.campaign`), parsed
into `Dispersion`s and checked against the scenario; and the path tools that name a value by its
place in a scenario (`locate`, `set_path`, `dispersible_paths`).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any

from mjlander.scenario.binding import ScenarioError, _check_keys, _typed
from mjlander.scenario.faults import VECTOR as FAULT_VECTOR
from mjlander.scenario.schema import TARGET_RANGES, Dispersion, Scenario

DISPERSION_KINDS = ("normal", "uniform", "sphere")
_DISPERSION_KEYS = {"normal": ({"sigma"}, {"mean", "low", "high"}),
                    "uniform": ({"low", "high"}, set()),
                    "sphere": ({"sigma"}, {"mean", "low", "high"})}



def parse_dispersions(table: Any, sc: "Scenario", where: str) -> tuple[Dispersion, ...]:
    """``[dispersions]`` -> validated `Dispersion`s, in file order; errors name the key, e.g.
    ``dispersions.initial_state.altitude_m.sigma``. Leaf tables carry ``kind``; the keys above
    a leaf spell its path (quoted keys may hold dots and ``[i]``)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: dispersions: expected a table")
    out: list[Dispersion] = []
    _walk_dispersions(table, [], sc, where, out)
    claimed: dict[tuple[str, int | None], str] = {}
    for d in out:
        for part in _components(d):
            if part in claimed:
                raise ScenarioError(f"{where}: dispersions.{d.path}: overlaps dispersions."
                                    f"{claimed[part]} (each number is dispersed once)")
            claimed[part] = d.path
    return tuple(out)


def _walk_dispersions(table: dict, keys: list[str], sc: "Scenario", where: str,
                      out: list[Dispersion]) -> None:
    name = ".".join(["dispersions", *keys])
    hint = " | ".join(f"'{k}'" for k in DISPERSION_KINDS)
    if keys and ("kind" in table or any(not isinstance(v, dict) for v in table.values())):
        if "kind" not in table:
            raise ScenarioError(f"{where}: {name}.kind: required key missing ({hint})")
        out.append(_dispersion(table, ".".join(keys), name, sc, where))
        return
    if keys and not table:
        raise ScenarioError(f"{where}: {name}: empty table (a dispersion needs kind = {hint})")
    for key, value in table.items():
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: {name}.{key}: expected a table naming a scenario "
                                f"parameter, e.g. [dispersions.initial_state.altitude_m]")
        _walk_dispersions(value, [*keys, key], sc, where, out)


def _dispersion(t: dict, path: str, name: str, sc: "Scenario", where: str) -> Dispersion:
    """One leaf table ``t`` of ``[dispersions]`` (``name``: its key) -> the checked `Dispersion` of
    the value at ``path``."""
    kind, sigma, mean, low, high = _offset_law(t, name, where)
    value, fld, size = _nominal(sc, path, kind, name, where)
    _check_reach(path, value, fld, kind, low, high, name, where)
    return Dispersion(path, kind, sigma, mean, low, high, size)


def _offset_law(t: dict, name: str, where: str) -> tuple[str, float, float, float, float]:
    """A leaf table's kind and its keys (sigma, mean, low, high: defaults filled in), checked: a
    truncation that holds some probability."""
    kind = _typed(t["kind"], str, f"{name}.kind", where)
    if kind not in DISPERSION_KINDS:
        raise ScenarioError(f"{where}: {name}.kind: '{kind}' not one of {DISPERSION_KINDS}")
    required, optional = _DISPERSION_KEYS[kind]
    _check_keys(t, {"kind"} | required | optional, name, where)
    for key in sorted(required):
        if key not in t:
            raise ScenarioError(f"{where}: {name}.{key}: required key missing for kind = '{kind}'")
    v = {k: _typed(t[k], float, f"{name}.{k}", where) for k in t if k != "kind"}
    sigma, mean = v.get("sigma", 0.0), v.get("mean", 0.0)
    low, high = v.get("low", -math.inf), v.get("high", math.inf)
    if sigma < 0.0:
        raise ScenarioError(f"{where}: {name}.sigma: must be >= 0, got {sigma}")
    if kind == "uniform" and low > high:
        raise ScenarioError(f"{where}: {name}.high: {high} below low {low}")
    if kind != "uniform":
        if low >= high:
            raise ScenarioError(f"{where}: {name}.high: {high} not above low {low}")
        if sigma == 0.0:
            ok = low <= mean <= high
        else:
            cdf = lambda x: 0.5 * math.erfc(-(x - mean) / (sigma * math.sqrt(2.0)))  # noqa: E731
            ok = cdf(high) - cdf(low) > 1e-12
        if not ok:
            raise ScenarioError(f"{where}: {name}.low: truncation [{low}, {high}] holds no "
                                f"probability of normal(mean {mean}, sigma {sigma})")
    return kind, sigma, mean, low, high


def _nominal(sc: "Scenario", path: str, kind: str, name: str, where: str) -> tuple[Any, Any, int]:
    """The scenario's value at ``path``, its dataclass field (or None) and how many numbers it
    holds: a real number or a list of them, set, and one whose change takes effect."""
    try:
        value, typ, fld = locate(sc, path)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {name}: {exc}") from None
    if _is_number(value, typ):
        size = 1
    elif isinstance(value, (tuple, list)) and value and all(
            _is_number(x, a) for x, a in zip(value, _element_types(typ, len(value)))):
        size = len(value)
    else:
        raise ScenarioError(f"{where}: {name}: '{path}' is {value!r}, not a real number or list of "
                            "numbers (see `mjlander mc SCENARIO --paths`)")
    if kind == "sphere" and size != 3:
        raise ScenarioError(f"{where}: {name}.kind: 'sphere' needs a 3-vector, '{path}' has "
                            f"{size} component(s)")
    if (problem := _no_effect(sc, path, value)) is not None:
        raise ScenarioError(f"{where}: {name}: {problem}")
    return value, fld, size


def _check_reach(path: str, value: Any, fld: Any, kind: str, low: float, high: float, name: str,
                 where: str) -> None:
    """Nominal + low and nominal + high within the allowed range of the key at ``path`` (its
    field's, or `TARGET_RANGES`'), where it has one."""
    if fld is not None and "range" in fld.metadata:
        bounds = fld.metadata["range"]
    elif path.startswith("target.") and path[7:] in TARGET_RANGES:
        bounds = (*TARGET_RANGES[path[7:]], False)
    else:
        bounds = None
    if bounds is not None and kind != "sphere":  # a bounded space: nominal + low, + high in range
        lo, hi, lo_open = bounds
        for key, offset in (("low", low), ("high", high)):
            for x in (value if isinstance(value, (tuple, list)) else (value,)):
                y = x + offset
                if math.isfinite(offset) and (y < lo or y > hi or (lo_open and y == lo)):
                    raise ScenarioError(f"{where}: {name}.{key}: nominal {x} + {offset} = {y} "
                                        f"outside '{path}''s range "
                                        f"{'(' if lo_open else '['}{lo}, {hi}]")


def _no_effect(sc: "Scenario", path: str, value: Any) -> str | None:
    """Why a dispersion of ``path`` (nominal ``value``) could not change the flight, or None: a
    value that is not set (NaN: a fault key its kind does not take, a trigger not chosen), a
    fault's onset time under an altitude or phase trigger, a vector of a kind without one."""
    values = value if isinstance(value, tuple) else (value,)
    if not all(math.isfinite(x) for x in values):
        return (f"'{path}' is {value!r} here, not set: nothing to disperse (see `mjlander mc "
                "SCENARIO --paths`)")
    head, _, key = path.partition("].")
    if head.startswith("faults[") and head[7:].isdigit():
        fault = sc.faults[int(head[7:])]
        if key == "start_s" and fault.trigger != "time":
            return (f"faults[{head[7:]}] starts on its {fault.trigger} trigger, so its start_s "
                    "does not take effect")
        if key.startswith("vector") and fault.kind not in FAULT_VECTOR:
            return f"kind '{fault.kind}' takes no vector"
    return None


def _components(d: Dispersion) -> list[tuple[str, int | None]]:
    base, idx = d.path, None
    if d.path.endswith("]"):
        base, _, num = d.path[:-1].rpartition("[")
        idx = int(num)
    if idx is not None or d.size == 1:
        return [(base, idx)]
    return [(base, i) for i in range(d.size)] + [(base, None)]


def _is_number(value: Any, typ: Any) -> bool:
    """A real-valued parameter: a float field, or a number in a free table (controller.params)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return typ is float or (typ is None and isinstance(value, (int, float)))


def _element_types(typ: Any, n: int) -> list[Any]:
    if typing.get_origin(typ) is tuple:
        args = typing.get_args(typ)
        return list(args[:-1]) * n if len(args) == 2 and args[1] is Ellipsis else list(args)
    return [None] * n


def _segments(path: str) -> list[tuple[str, int | None]]:
    segs = []
    for part in path.split("."):
        key, idx = part, None
        if part.endswith("]") and "[" in part:
            key, _, num = part[:-1].partition("[")
            if not num.isdigit():
                raise ValueError(f"bad index in '{part}'")
            idx = int(num)
        if not key.isidentifier():
            raise ValueError(f"bad path segment '{part}' in '{path}'")
        segs.append((key, idx))
    return segs


def locate(obj: Any, path: str) -> tuple[Any, Any, Any]:
    """The value at ``path`` in a scenario, its type hint (None inside free tables) and its
    dataclass field (None inside free tables or lists). ValueError for a path that is not there."""
    typ: Any = None
    fld: Any = None
    for key, idx in _segments(path):
        if dataclasses.is_dataclass(obj):
            fields = {f.name: f for f in dataclasses.fields(obj)}
            if key not in fields or key in ("dispersions", "source"):
                names = ", ".join(n for n in fields if n not in ("dispersions", "source"))
                raise ValueError(f"no '{key}' in {type(obj).__name__} (has: {names})")
            fld, typ = fields[key], _hints(type(obj))[key]
            obj = getattr(obj, key)
        elif isinstance(obj, dict):
            if key not in obj:
                raise ValueError(f"no '{key}' in the table (has: {', '.join(obj) or 'nothing'})")
            fld, typ, obj = None, None, obj[key]
        else:
            raise ValueError(f"'{key}': the path goes on past a {type(obj).__name__}")
        if idx is not None:
            if not isinstance(obj, (tuple, list)):
                raise ValueError(f"'{key}[{idx}]': '{key}' is not a list")
            if idx >= len(obj):
                raise ValueError(f"'{key}[{idx}]': index out of range (length {len(obj)})")
            typ, fld, obj = _element_types(typ, len(obj))[idx], None, obj[idx]
    return obj, typ, fld


_HINTS: dict[type, dict] = {}


def _hints(cls: type) -> dict:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def set_path(obj: Any, path: str, value: Any) -> Any:
    """A copy of ``obj`` with ``value`` at ``path`` (``dataclasses.replace`` all the way down)."""
    return _set(obj, _segments(path), value)


def _set(obj: Any, segs: list[tuple[str, int | None]], value: Any) -> Any:
    (key, idx), rest = segs[0], segs[1:]
    cur = obj[key] if isinstance(obj, dict) else getattr(obj, key)
    if idx is not None:
        items = list(cur)
        items[idx] = _set(items[idx], rest, value) if rest else value
        new = tuple(items) if isinstance(cur, tuple) else items
    else:
        new = _set(cur, rest, value) if rest else value
    if isinstance(obj, dict):
        return {**obj, key: new}
    return dataclasses.replace(obj, **{key: new})


def dispersible_paths(obj: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """Every path a ``[dispersions]`` table may name, with its nominal value (set, finite, and
    one whose change takes effect: `_no_effect`)."""
    out: list[tuple[str, Any]] = []
    if dataclasses.is_dataclass(obj):
        hints = _hints(type(obj))
        items = [(f.name, getattr(obj, f.name), hints[f.name]) for f in dataclasses.fields(obj)
                 if f.name not in ("dispersions", "source")]
    elif isinstance(obj, dict):
        items = [(k, v, None) for k, v in obj.items()]
    else:
        return out
    for name, value, typ in items:
        path = f"{prefix}.{name}" if prefix else name
        if _is_number(value, typ):
            if math.isfinite(value):  # NaN: not set (a fault key its kind does not take)
                out.append((path, value))
        elif isinstance(value, (tuple, list)) and value and all(
                _is_number(x, a) for x, a in zip(value, _element_types(typ, len(value)))):
            if all(math.isfinite(x) for x in value):
                out.append((path, tuple(value)))
        elif dataclasses.is_dataclass(value) or isinstance(value, dict):
            out.extend(dispersible_paths(value, path))
        elif isinstance(value, tuple) and value and all(dataclasses.is_dataclass(v) for v in value):
            for i, item in enumerate(value):  # [[faults]] entries
                out.extend(dispersible_paths(item, f"{path}[{i}]"))
    if isinstance(obj, Scenario):  # what a dispersion could not change is not dispersible
        out = [(p, v) for p, v in out if _no_effect(obj, p, v) is None]
    return out


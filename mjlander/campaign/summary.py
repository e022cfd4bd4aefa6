"""summary.json: counts per outcome, mean/std/min/max of every terminal quantity of runs.csv."""

from __future__ import annotations

import math

SUMMARY_SCHEMA = "mjlander.campaign-summary/1"
NOT_QUANTITIES = {"run", "seed", "outcome", "reason", "worker"}  # not averaged in summary.json


def summarize(config: dict, rows: list[dict]) -> dict:
    """summary.json: counts per outcome and mean/std (sample)/min/max of each numeric column."""
    outcomes: dict[str, int] = {}
    for r in rows:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    stats = {}
    columns = list(dict.fromkeys(c for r in rows for c in r))
    for c in columns:
        if c in NOT_QUANTITIES:
            continue
        values = [float(r[c]) for r in rows if isinstance(r.get(c), (int, float))
                  and not isinstance(r.get(c), bool)]
        xs = [x for x in values if math.isfinite(x)]
        if xs:
            stats[c] = _stats(xs)
        if len(xs) < len(values):
            stats.setdefault(c, {"n": 0})["non_finite"] = len(values) - len(xs)
    return {"schema": SUMMARY_SCHEMA, "scenario": config["scenario_name"], "seed": config["seed"],
            "n": config["n"], "runs": len(rows), "complete": len(rows) >= config["n"],
            "outcomes": dict(sorted(outcomes.items())), "quantities": stats}


def _stats(xs: list[float]) -> dict:
    """n, mean, sample std, min and max of finite numbers. Summed scaled by a power of two (exact:
    the same result as unscaled), so no sum overflows; a std beyond the float range (values near
    1e308 of both signs) is None, with ``"overflow": ["std"]``."""
    n = len(xs)
    k = math.frexp(max(abs(x) for x in xs))[1]
    ys = [math.ldexp(x, -k) for x in xs]  # |y| < 1
    mean_y = math.fsum(ys) / n
    var_y = math.fsum((y - mean_y) ** 2 for y in ys) / (n - 1) if n > 1 else 0.0
    out = {"n": n, "mean": math.ldexp(mean_y, k), "std": None, "min": min(xs), "max": max(xs)}
    try:
        out["std"] = math.ldexp(math.sqrt(var_y), k)
    except OverflowError:
        out["overflow"] = ["std"]
    return out

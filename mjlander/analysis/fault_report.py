"""A campaign's outcomes by fault (`mjlander report DIR`, section "Outcome by fault"): for each
``[[faults]]`` entry, the share of each outcome by fault kind, by target and by onset time, with
Wilson 95 % score intervals on every rate; a plot of the landed rate by target and by onset.

It reads the runs.csv columns `mjlander.campaign` writes for each fault k: ``faults[k].kind``,
``faults[k].drawn``, ``faults[k].target`` and ``faults[k].onset_s`` (empty when the fault never
became active). A run whose fault was not drawn, or never triggered, counts under "no fault".
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from mjlander.sim.touchdown import OUTCOMES as TOUCHDOWN_OUTCOMES

OUTCOMES = (*TOUCHDOWN_OUTCOMES, "timeout", "error")  # every outcome a run report can give
Z95 = 1.959963984540054  # standard normal 97.5 % quantile: a two-sided 95 % interval
ONSET_BINS = 5  # equal-width bins over the onsets the runs drew
NO_FAULT = "no fault"


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson (1927) score interval of a binomial rate k / n."""
    if n == 0:
        return 0.0, 1.0
    p, zz = k / n, z * z
    d = 1.0 + zz / n
    centre = (p + zz / (2.0 * n)) / d
    half = z * math.sqrt(p * (1.0 - p) / n + zz / (4.0 * n * n)) / d
    # the bound is exactly 0 at k = 0 and 1 at k = n (the sum rounds to a few ulp off)
    return (0.0 if k == 0 else centre - half), (1.0 if k == n else centre + half)


def fault_indices(rows: list[dict]) -> list[int]:
    """The fault entries the runs' columns name (k of ``faults[k].drawn``)."""
    found = {int(m[1]) for r in rows for c in r if (m := re.fullmatch(r"faults\[(\d+)\]\.drawn", c))}
    return sorted(found)


def _active(r: dict, k: int) -> bool:
    return bool(r.get(f"faults[{k}].drawn")) and r.get(f"faults[{k}].onset_s") is not None


def groups(rows: list[dict], k: int, by: str) -> dict[str, list[dict]]:
    """Rows by fault k's kind, target or onset bin (``by``), "no fault" for the runs it missed."""
    out: dict[str, list[dict]] = {}
    onsets = [float(r[f"faults[{k}].onset_s"]) for r in rows if _active(r, k)]
    lo, hi = (min(onsets), max(onsets)) if onsets else (0.0, 0.0)
    width = (hi - lo) / ONSET_BINS
    for r in rows:
        if not _active(r, k):
            label = NO_FAULT
        elif by == "onset" and width > 0.0:
            b = min(int((float(r[f"faults[{k}].onset_s"]) - lo) / width), ONSET_BINS - 1)
            label = f"{lo + b * width:.1f}-{lo + (b + 1) * width:.1f} s"
        elif by == "onset":
            label = f"{lo:.1f} s"
        else:
            label = str(r.get(f"faults[{k}].{by}"))
        out.setdefault(label, []).append(r)
    keys = sorted((x for x in out if x != NO_FAULT),
                  key=lambda x: float(x.split("-")[0].split(" ")[0]) if by == "onset" else x)
    return {x: out[x] for x in keys + ([NO_FAULT] if NO_FAULT in out else [])}


def _cell(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{k} ({100.0 * k / n:.0f} % [{100.0 * lo:.0f}, {100.0 * hi:.0f}])"


def outcomes_table(campaigns: dict[str, list[dict]]) -> str:
    """The outcomes of several campaigns (name: its runs.csv rows) as a Markdown table, each count
    with its Wilson 95 % interval (the studies in benchmarks/)."""
    lines = ["| campaign | runs | " + " | ".join(o.replace("_", " ") for o in OUTCOMES) + " |",
             "|---|---:|" + "---:|" * len(OUTCOMES)]
    for name, rows in campaigns.items():
        cells = []
        for o in OUTCOMES:
            lo, hi = wilson(k := sum(r["outcome"] == o for r in rows), len(rows))
            cells.append(f"{k} [{100 * lo:.0f}-{100 * hi:.0f} %]")
        lines.append(f"| {name} | {len(rows)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown(rows: list[dict]) -> list[str]:
    """The section's lines (none when the campaign has no faults)."""
    faults = fault_indices(rows)
    if not faults:
        return []
    seen = [o for o in OUTCOMES if o != "timeout" or any(r["outcome"] == o for r in rows)]
    md = ["", "## Outcome by fault", "",
          "Runs by fault kind, target and onset time; each cell: runs (share [Wilson 95 % "
          "interval]). \"no fault\": the fault was not drawn or never became active."]
    for k in faults:
        for by in ("kind", "target", "onset"):
            md += ["", f"`faults[{k}]` by {by}:", "",
                   f"| {by} | runs | " + " | ".join(o.replace("_", " ") for o in seen) + " |",
                   "|---|---:|" + "---:|" * len(seen)]
            for label, group in groups(rows, k, by).items():
                n = len(group)
                md.append(f"| {label} | {n} | " + " | ".join(
                    _cell(sum(r["outcome"] == o for r in group), n) for o in seen) + " |")
    return md


def plots(folder: Path, rows: list[dict], plt, save) -> list[Path]:
    """The landed rate with its Wilson interval by target and by onset, a figure per fault."""
    made = []
    for k in fault_indices(rows):
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
        for ax, by in zip(axes, ("target", "onset")):
            labels, rate, err = [], [], [[], []]
            for label, group in groups(rows, k, by).items():
                n, landed = len(group), sum(r["outcome"] == "landed" for r in group)
                lo, hi = wilson(landed, n)
                labels.append(label)
                rate.append(landed / n)
                err[0].append(landed / n - lo)
                err[1].append(hi - landed / n)
            ax.errorbar(range(len(labels)), rate, yerr=err, fmt="o", capsize=3)
            ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=7)
            ax.set_ylim(-0.05, 1.05)
            ax.set_ylabel("landed (Wilson 95 %)")
            ax.set_title(f"faults[{k}] by {by}", fontsize=9)
        fig.tight_layout()
        path = folder / f"faults{k}_landed.png"
        save(fig, path)
        plt.close(fig)
        made.append(path)
    return made

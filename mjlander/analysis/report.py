"""``mjlander report DIR``: a campaign's statistics as Markdown (DIR/report.md), beside a paper's
table where the scenario names one, with PNG plots when matplotlib is installed (extra ``plots``);
for a campaign with ``[[faults]]``, the outcomes by fault (`mjlander.analysis.fault_report`).

Reference tables are TOML files (``assets/references/NAME.toml``, named by ``[scenario] reference``
or ``--reference``)::

    [reference]
    title = "Pontani, Celani & Carletta (2023), Tables 3-4"
    runs = 100                                   # the paper's number of runs

    [[tables]]                                   # a list layout: one row per quantity
    title = "Table 3: ..."
    [[tables.rows]]
    label = "t_f (s)"
    column = "touchdown.t_s"                     # a runs.csv column
    scale = 1.0                                  # optional: ours x scale is in the paper's unit
    mean = 377.0
    std = 3.8

    [[tables]]                                   # a grid layout: a row per quantity, a column each
    title = "Table 4: ..."
    columns = ["Pad 1", "Pad 2"]
    [[tables.rows]]
    label = "v_r,f (m/s)"
    column = ["touchdown.pads.pad_1.velocity_surface_mps.vertical", "..."]
    mean = [-0.52, -0.53]
    std = [0.20, 0.20]

Ours are the mean and the sample standard deviation over the runs that have the column (a
touchdown quantity: the runs that touched down); the deviation is (ours - paper) / paper std.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from mjlander import campaign, environment
from mjlander.analysis import fault_report
from mjlander import scenario as scenario_mod
from mjlander.fileio import write_atomic
from mjlander.terminal import escape
from mjlander.scenario.references import ReferenceTableError, load as load_reference
from mjlander.scenario.references import named as reference_file

PLOTTED = (("touchdown.com_velocity_surface_mps.vertical", "touchdown vertical velocity [m/s]"),
           ("touchdown.com_velocity_surface_mps.east", "touchdown east velocity [m/s]"),
           ("touchdown.com_velocity_surface_mps.north", "touchdown north velocity [m/s]"),
           ("touchdown.com_velocity_surface_mps.horizontal", "touchdown horizontal speed [m/s]"),
           ("touchdown.tilt_deg", "tilt at touchdown [deg]"),
           ("touchdown.mass_kg", "mass at touchdown [kg]"))


TARGET_ERROR = "touchdown.target_error_m.surface"
TARGET_EN = ("touchdown.target_error_m.east", "touchdown.target_error_m.north")


def _num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _column(rows: list[dict], name: str, scale: float = 1.0) -> list[float]:
    return [float(r[name]) * scale for r in rows if _num(r.get(name))]


def _g(x: float | None) -> str:
    if x is None:
        return "—"
    if x == 0:
        return "0"
    return f"{x:.3g}" if abs(x) < 1e-2 or abs(x) >= 1e5 else f"{x:.4g}"


def _z(ours: dict | None, mean: float, std: float) -> str:
    if ours is None or not std:
        return "—"
    z = (ours["mean"] - mean) / std
    return f"**{z:+.2f}**" if abs(z) > 1.0 else f"{z:+.2f}"


def _ms(s: dict | None) -> str:
    return "—" if s is None else f"{_g(s['mean'])} ± {_g(s['std'])}"


def _stat(rows: list[dict], name: str, scale: float = 1.0) -> dict | None:
    xs = _column(rows, name, scale)
    return campaign._stats(xs) if xs else None


def _reference_md(ref: dict, rows: list[dict], path: Path) -> list[str]:
    head = ref["reference"]
    out = [f"## Beside {head['title']}", ""]
    if "runs" in head:
        out.append(f"The paper: {head['runs']} runs. Ours: the runs that have the quantity (n). "
                   "Δ: (ours − paper) / paper σ, bold beyond 1σ; σ ratio: ours σ / paper σ.")
    if head.get("note"):
        out += ["", head["note"].strip()]
    out.append(f"Reference data: `{path}`.")
    for t in ref["tables"]:
        out += ["", f"### {t['title']}", ""]
        cols = t.get("columns")
        if cols is None:
            out += ["| quantity | ours mean | ours σ | paper mean | paper σ | Δ (paper σ) | σ ratio "
                    "| n |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
            for r in t["rows"]:
                s = _stat(rows, r["column"], r.get("scale", 1.0))
                ratio = _g(s["std"] / r["std"]) if s and s["std"] is not None and r["std"] else "—"
                out.append(f"| {r['label']} | {_g(s and s['mean'])} | {_g(s and s['std'])} | "
                           f"{_g(r['mean'])} | {_g(r['std'])} | {_z(s, r['mean'], r['std'])} | "
                           f"{ratio} | {s['n'] if s else 0} |")
        else:
            out += ["| quantity | | " + " | ".join(cols) + " |",
                    "|---|---|" + "---:|" * len(cols)]
            for r in t["rows"]:
                stats = [_stat(rows, c, r.get("scale", 1.0)) for c in r["column"]]
                out.append(f"| {r['label']} | ours | " + " | ".join(_ms(s) for s in stats) + " |")
                out.append("| | paper | " + " | ".join(
                    f"{_g(m)} ± {_g(sd)}" for m, sd in zip(r["mean"], r["std"])) + " |")
                out.append("| | Δ (paper σ) | " + " | ".join(
                    _z(s, m, sd) for s, m, sd in zip(stats, r["mean"], r["std"])) + " |")
        notes = [f"{r['label']}: {r['note']}" for r in t["rows"] if r.get("note")]
        if notes:
            out += [""] + [f"* {n}" for n in notes]
    return out


def _landing_points(rows: list[dict]) -> list[tuple[float, float, float, str]]:
    """(east, north, distance, outcome) from the target of every run that touched down."""
    return [(float(r[TARGET_EN[0]]), float(r[TARGET_EN[1]]), float(r[TARGET_ERROR]), r["outcome"])
            for r in rows if all(_num(r.get(c)) for c in (TARGET_ERROR, *TARGET_EN))]


def _target_name(sc) -> str:
    if sc is None or sc.target is None:
        return "the target"
    t = sc.target
    return f"`{t.name}` ({t.latitude_deg:.5g}, {t.longitude_deg:.5g} deg)" if t.name else (
        f"({t.latitude_deg:.5g}, {t.longitude_deg:.5g} deg)")


def _landing_md(rows: list[dict], sc) -> list[str]:
    """The landing points' statistics about the scenario's [target] (nothing without one)."""
    pts = _landing_points(rows)
    if not pts:
        return []
    import numpy as np

    east, north, dist = (np.array([p[i] for p in pts]) for i in range(3))
    sd = (lambda x: float(np.std(x, ddof=1))) if len(pts) > 1 else (lambda x: math.nan)
    return ["", "## Landing points", "",
            f"From {_target_name(sc)} to the point beneath the CoM at touchdown: the great-circle "
            f"distance on the reference sphere and its east and north parts at the target "
            f"(`{TARGET_ERROR}`, `.east`, `.north`); {len(pts)} runs touched down.", "",
            "| | east [m] | north [m] | distance [m] |", "|---|---:|---:|---:|",
            f"| mean | {_g(float(east.mean()))} | {_g(float(north.mean()))} | {_g(float(dist.mean()))} |",
            f"| σ | {_g(sd(east))} | {_g(sd(north))} | {_g(sd(dist))} |",
            f"| min | {_g(float(east.min()))} | {_g(float(north.min()))} | {_g(float(dist.min()))} |",
            f"| max | {_g(float(east.max()))} | {_g(float(north.max()))} | {_g(float(dist.max()))} |",
            "", f"Distance quantiles: 50 % (CEP) {_g(float(np.quantile(dist, 0.5)))} m, 90 % "
            f"{_g(float(np.quantile(dist, 0.9)))} m, 99 % {_g(float(np.quantile(dist, 0.99)))} m "
            "(linear interpolation between order statistics)."]


def _environments(rows: list[dict]) -> list[str]:
    """A warning where the runs came from more than one environment (`mjlander.environment`)."""
    seen = sorted({r["environment"] for r in rows if r.get("environment")})
    if len(seen) < 2:
        return []
    envs = [dict(part.split(" ", 1) for part in label.split("; ")) for label in seen]
    return [f"**The runs came from {len(seen)} different environments** ({'; '.join(environment.mixed(envs))}): "
            "runs of one seed agree bit for bit only within one environment.", ""]


def write_report(out: str | Path, reference: str | None = None, plots: bool = True) -> Path:
    """Write DIR/report.md (and DIR/plots/*.png with matplotlib); return the report's path."""
    out = Path(out)
    config = campaign.load_config(out)
    rows = [r for r in campaign.read_rows(out) if r["run"] < config["n"]]
    try:
        sc = scenario_mod.load(config["scenario"])
    except scenario_mod.ScenarioError:
        sc = None  # moved or changed since: the report still stands on the recorded results
    unlike = sc is not None and campaign.scenario_hash(sc) != config["scenario_hash"]
    if unlike:
        sc = None  # not the scenario the campaign ran (edited, or campaign.json's path edited)
    ref_path = None
    if reference:
        ref_path = reference_file(reference, sc.source if sc else None)
    elif sc is not None:
        ref_path = scenario_mod.reference_path(sc)
    try:
        ref = load_reference(ref_path) if ref_path is not None else None
    except ReferenceTableError as exc:
        raise campaign.CampaignError(f"--reference: {exc}") from None

    cmd = f"mjlander mc {config['scenario']} -n {config['n']} --seed {config['seed']}"
    if config.get("duration_s") is not None:
        cmd += f" --duration {config['duration_s']}"
    md = [f"# Monte Carlo campaign: {config['scenario_name']}", ""]
    if unlike:
        md += [f"The scenario file {config['scenario']} is not the one this campaign ran (its "
               f"content hash is not `{config['scenario_hash']}`): its description and reference "
               "tables are left out.", ""]
    if sc is not None and sc.description:
        md += [sc.description, ""]
    md += [f"Made by `{cmd} --out {out}`, then `mjlander report {out}`.", "",
           f"{len(rows)} of {config['n']} runs recorded"
           f"{'' if len(rows) >= config['n'] else ' (incomplete: finish with --resume)'}; "
           f"campaign seed {config['seed']}; scenario content hash `{config['scenario_hash']}`; "
           f"mjlander {(config.get('environment') or {}).get('mjlander', '?')}; started "
           f"{config.get('created', '?')}.", ""]
    md += _environments(rows)
    md += ["## Outcomes", "", "| outcome | runs | share |", "|---|---:|---:|"]
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    for k, v in sorted(counts.items(), key=lambda kv: -kv[1]):
        md.append(f"| {k} | {v} | {100.0 * v / max(len(rows), 1):.0f} % |")
    md += fault_report.markdown(rows)

    disp = config.get("dispersions") or []
    md += ["", "## Dispersions", ""]
    if not disp:
        md.append("None: the runs differ by their seeds only (jet noise, controller seed).")
    else:
        md += ["Offsets added to the scenario's nominal values; drawn: the values the runs used.",
               "", "| parameter | kind | σ | mean | low | high | drawn mean | drawn σ |",
               "|---|---|---:|---:|---:|---:|---:|---:|"]
        for d in disp:
            names = [d["path"]] if d["size"] == 1 else [f"{d['path']}[{i}]" for i in range(d["size"])]
            for name in names:
                s = _stat(rows, name)
                lo = "—" if d["low"] == -math.inf else _g(d["low"])
                hi = "—" if d["high"] == math.inf else _g(d["high"])
                sig = "—" if d["kind"] == "uniform" else _g(d["sigma"])
                mean = "—" if d["kind"] == "uniform" else _g(d["mean"])
                md.append(f"| `{name}` | {d['kind']} | {sig} | {mean} | {lo} | {hi} | "
                          f"{_g(s and s['mean'])} | {_g(s and s['std'])} |")

    if ref is not None:
        md += [""] + _reference_md(ref, rows, ref_path)

    md += _landing_md(rows, sc)
    md += ["", "## Terminal quantities", "", "Over the runs that have each quantity.", "",
           "| quantity | n | mean | σ | min | max |", "|---|---:|---:|---:|---:|---:|"]
    drawn = {d["path"] for d in disp}
    for name in dict.fromkeys(c for r in rows for c in r):
        base = name.split("[")[0]
        if name in campaign.NOT_QUANTITIES or base in drawn or name == "rss_mib":
            continue
        s = _stat(rows, name)
        if s is not None:
            md.append(f"| `{name}` | {s['n']} | {_g(s['mean'])} | {_g(s['std'])} | "
                      f"{_g(s['min'])} | {_g(s['max'])} |")

    errors = [r for r in rows if r["outcome"] == "error"]
    if errors:
        md += ["", "## Runs that ended in error", ""]
        md += [f"* run {r['run']} (seed {r['seed']}): {r['reason']}" for r in errors[:50]]
        if len(errors) > 50:
            md.append(f"* ... and {len(errors) - 50} more (runs.csv)")

    if plots:
        pngs = _plots(out, rows, sc)
        md += ["", "## Plots", ""]
        if pngs is not None:
            import matplotlib.pyplot as plt

            pngs += fault_report.plots(out / "plots", rows, plt, _save)
        if pngs is None:
            md.append("matplotlib is not installed (`pip install 'mjlander[plots]'`): no plots.")
        else:
            md += [f"![{p.stem}](plots/{p.name})" for p in pngs]
    path = out / "report.md"
    write_atomic(path, "\n".join(escape(line) for line in md))  # user strings: no raw controls
    return path


def _plots(out: Path, rows: list[dict], sc) -> list[Path] | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    folder = out / "plots"
    if folder.is_symlink():  # a campaign folder is data: write in it, not through it
        raise campaign.CampaignError(f"{folder}: a symlink; not written through")
    folder.mkdir(exist_ok=True)
    made = []
    for column, label in PLOTTED:
        xs = _column(rows, column)
        if not xs:
            continue
        fig, ax = plt.subplots(figsize=(5, 3.2))
        ax.hist(xs, bins=max(5, min(30, len(xs) // 3)))
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        fig.tight_layout()
        stem = column.replace("touchdown.", "").replace("com_velocity_surface_mps.", "velocity_")
        p = folder / f"hist_{stem}.png"
        _save(fig, p)
        plt.close(fig)
        made.append(p)
    pts = _landing_points(rows)
    if pts:
        made.append(_landing_map(folder, pts, sc, plt))
    landed = [r for r in rows if _num(r.get("touchdown.latitude_deg"))
              and _num(r.get("touchdown.longitude_deg"))]
    if landed and sc is not None and not pts:
        from mjlander.plant.planets import PLANETS

        radius = PLANETS[sc.environment.planet].radius_m
        lat0 = sum(r["touchdown.latitude_deg"] for r in landed) / len(landed)
        lon0 = sum(r["touchdown.longitude_deg"] for r in landed) / len(landed)
        east = [math.radians(r["touchdown.longitude_deg"] - lon0) * radius *
                math.cos(math.radians(lat0)) for r in landed]
        north = [math.radians(r["touchdown.latitude_deg"] - lat0) * radius for r in landed]
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        ax.scatter(east, north, s=12)
        ax.set_xlabel("east of the mean touchdown point [m]")
        ax.set_ylabel("north [m]")
        ax.set_aspect("equal", adjustable="datalim")
        fig.tight_layout()
        p = folder / "scatter_landing.png"
        _save(fig, p)
        plt.close(fig)
        made.append(p)
    vv = [(r["touchdown.com_velocity_surface_mps.horizontal"],
           r["touchdown.com_velocity_surface_mps.vertical"], r["outcome"]) for r in rows
          if _num(r.get("touchdown.com_velocity_surface_mps.horizontal"))
          and _num(r.get("touchdown.com_velocity_surface_mps.vertical"))]
    if vv:
        fig, ax = plt.subplots(figsize=(5, 3.6))
        for outcome in sorted({o for _, _, o in vv}):
            pts = [(h, v) for h, v, o in vv if o == outcome]
            ax.scatter([h for h, _ in pts], [v for _, v in pts], s=12, label=outcome)
        ax.set_xlabel("horizontal speed at touchdown [m/s]")
        ax.set_ylabel("vertical velocity [m/s]")
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = folder / "scatter_velocity.png"
        _save(fig, p)
        plt.close(fig)
        made.append(p)
    return made


def _landing_map(folder: Path, pts: list[tuple[float, float, float, str]], sc, plt) -> Path:
    """The landing points on a local east-north map centred on the target, by outcome, with the
    circle holding half of them (CEP)."""
    import numpy as np

    fig, ax = plt.subplots(figsize=(5, 5))
    for outcome in sorted({p[3] for p in pts}):
        sel = [p for p in pts if p[3] == outcome]
        ax.scatter([p[0] for p in sel], [p[1] for p in sel], s=12, label=outcome)
    ax.plot([0.0], [0.0], "k+", ms=14, mew=2, label="target")
    cep = float(np.quantile([p[2] for p in pts], 0.5))
    a = np.linspace(0.0, 2.0 * np.pi, 181)
    ax.plot(cep * np.cos(a), cep * np.sin(a), "k:", lw=1, label=f"CEP {cep:.4g} m")
    ax.set_xlabel("east of the target [m]")
    ax.set_ylabel("north of the target [m]")
    ax.set_title(_target_name(sc).replace("`", ""), fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = folder / "scatter_landing.png"
    _save(fig, p)
    plt.close(fig)
    return p


def _save(fig, path: Path) -> None:
    """A figure as PNG, written atomically (a symlink at the path is refused, not followed)."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    write_atomic(path, buf.getvalue())

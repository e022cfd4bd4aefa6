"""The golden ensemble test measured: its false-alarm rate, how many members it needs, and its
power against deliberate changes of the physics and the flight software (reports/golden.md).

    python benchmarks/golden_consistency.py loo               false alarms by leave-one-out
    python benchmarks/golden_consistency.py power [--jobs N] [--raw FILE]
                                                              planted changes, every shipped case

``loo`` uses only the shipped golden files: each member is in turn a run "from another
environment" and is tested against the ensemble without it (the nominal run and the other
members), so member j of every case makes one suite run. It repeats this on random sub-ensembles
of 5, 10 and 15 members to show what the ensemble's size buys.

``power`` re-runs each case with one change planted (in its worker process) and compares it as
`mjlander golden` would in another environment: with the ensemble test.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from mjlander import golden


# ---- false alarms ----------------------------------------------------------------------------------

def _docs() -> list[tuple[golden.Case, dict]]:
    return [(c, golden.load(golden.path_for(c))) for c in golden.all_cases()]


def _member(ensemble: dict, j: int) -> dict:
    return {n: v[j] for n, v in ensemble.items() if v[j] is not None}


def _without(ensemble: dict, keep: list[int]) -> dict:
    return {n: [v[i] for i in keep] for n, v in ensemble.items()}


def wilson_upper(k: int, n: int, z: float = 1.959964) -> float:
    """Upper end of the 95 % Wilson score interval of a rate k / n."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre + half


def loo(sizes=(5, 10, 15, None), repeats: int = 20, seed: int = 0) -> None:
    docs = _docs()
    rng = np.random.default_rng(seed)
    print("| ensemble members | suite runs | suite runs flagged | rate (95 % upper) | case runs flagged | largest score (case) |")
    print("|---:|---:|---:|---|---:|---|")
    for size in sizes:
        suites = flagged_suites = flagged_cases = 0
        worst = (0.0, "")
        for _ in range(1 if size is None else repeats):
            n_all = len(next(iter(docs[0][1]["ensemble"]["quantities"].values())))
            members = list(range(n_all))
            pool = members if size is None else sorted(rng.choice(n_all, size + 1, replace=False))
            for j in pool:  # suite run j: member j of every case against the rest of the pool
                hit = False
                for case, doc in docs:
                    ens = doc["ensemble"]["quantities"]
                    ts = doc["provenance"]["settings"]["timestep_s"]
                    rest = _without(ens, [i for i in pool if i != j])
                    run = _member(ens, j)
                    rows = golden.ensemble_rows(rest, run, ts)
                    worst = max(worst, (_largest(rest, run, ts), case.stem))
                    flagged_cases += bool(rows)
                    hit |= bool(rows)
                suites += 1
                flagged_suites += hit
        n = "all " + str(n_all - 1) if size is None else str(size)
        print(f"| {n} | {suites} | {flagged_suites} | {flagged_suites / suites:.3f} "
              f"(<= {wilson_upper(flagged_suites, suites):.3f}) | {flagged_cases} of {suites * len(docs)} "
              f"| {worst[0]:.1f} ({worst[1]}) |")


def _largest(ensemble: dict, run: dict, timestep_s: float) -> float:
    scores = [golden.score([x for x in v if x is not None], float(run[n]), n, timestep_s)
              for n, v in ensemble.items()
              if n in run and not isinstance(run[n], str) and any(x is not None for x in v)]
    return max(scores, default=0.0)


# ---- power -----------------------------------------------------------------------------------------

@contextlib.contextmanager
def _scenario_change(change):
    from mjlander import scenario as scenario_mod

    load = scenario_mod.load
    scenario_mod.load = lambda source: change(load(source))
    try:
        yield
    finally:
        scenario_mod.load = load


def _thrust(sc):  # main-engine thrust +0.5 %
    me = sc.vehicle.main_engine
    return sc.with_overrides(vehicle=replace(sc.vehicle, main_engine=replace(me, thrust_N=me.thrust_N * 1.005)))


@contextlib.contextmanager
def _j2():  # J2 +1 %: C20 of every spherical-harmonic file read, J2 of every constants file
    from mjlander import gravity

    readers = {n: getattr(gravity, n) for n in ("read_cof", "read_shadr_txt", "read_constants")}

    def harmonics(read):
        def scaled(*args, **kw):
            mu, radius, (c, s) = read(*args, **kw)
            c = c.copy()
            c[2, 0] *= 1.01
            return mu, radius, (c, s)
        return scaled

    def constants(*args, **kw):
        path, gm, r_ref, zonals = readers["read_constants"](*args, **kw)
        return path, gm, r_ref, {n: j * (1.01 if n == 2 else 1.0) for n, j in zonals.items()}

    gravity.load_gravity.cache_clear()
    gravity.read_cof, gravity.read_shadr_txt = (harmonics(readers["read_cof"]),
                                                harmonics(readers["read_shadr_txt"]))
    gravity.read_constants = constants
    try:
        yield
    finally:
        for n, f in readers.items():
            setattr(gravity, n, f)
        gravity.load_gravity.cache_clear()


@contextlib.contextmanager
def _model_change(change):
    """``change(physics)`` applied to every plant once its model is built."""
    from mjlander import physics

    init = physics.Physics.__init__

    def changed(self, *args, **kw):
        init(self, *args, **kw)
        change(self)

    physics.Physics.__init__ = changed
    try:
        yield
    finally:
        physics.Physics.__init__ = init


def _stiffer_struts(ph):  # landing-gear strut stiffness x1.2
    for j in ph.struts:
        ph.model.jnt_stiffness[int(j.id)] *= 1.2


def _less_friction(ph):  # contact friction x0.75 (0.6 -> 0.45): MuJoCo takes the larger of the
    ph.model.geom_friction[:, 0] *= 0.75  # two geoms' coefficients, so every geom's is scaled


class _Late:
    """The flight software one control tick late: each tick applies the previous tick's command."""

    def __init__(self, inner):
        self._inner, self._last = inner, None

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def reset(self, *args, **kw):
        self._last = None
        return self._inner.reset(*args, **kw)

    def step(self, t_s, sensors):
        cmd = self._inner.step(t_s, sensors)
        late, self._last = (self._last if self._last is not None else cmd), cmd
        return late


@contextlib.contextmanager
def _late():
    from mjlander import sim

    make = sim.controller_for
    sim.controller_for = lambda *a, **kw: _Late(make(*a, **kw))
    try:
        yield
    finally:
        sim.controller_for = make


PLANTS = {
    "main-engine thrust +0.5 %": lambda: _scenario_change(_thrust),
    "lunar J2 +1 %": _j2,
    "strut stiffness x1.2": lambda: _model_change(_stiffer_struts),
    "flight software one control tick late": _late,
    "ground friction x0.75": lambda: _model_change(_less_friction),
}


def _planted(job: tuple[str, golden.Case]) -> dict | None:
    name, case = job
    with PLANTS[name]():
        try:
            return golden.quantities(golden.run_case(case))
        except golden.MissingExtra:
            return None


def power(jobs: int, raw: str | None) -> None:
    """Each plant over every shipped case; the quantities of each run are kept in ``raw`` (JSON),
    and read from it instead of run again where it exists."""
    work = [(name, case) for name in PLANTS for case in golden.all_cases()]
    if raw and Path(raw).is_file():
        saved = json.loads(Path(raw).read_text())
        results = [saved[f"{name} | {case.stem}"] for name, case in work]
    else:
        results = list(golden._parallel(_planted, work, jobs))
        if raw:
            Path(raw).write_text(json.dumps({f"{n} | {c.stem}": q for (n, c), q in zip(work, results)}))
    got = {(name, case.stem): q for (name, case), q in zip(work, results)}
    docs = _docs()
    print("| change | cases flagged | cases not flagged | largest score: quantity (case) |")
    print("|---|---:|---|---|")
    for name in PLANTS:
        hit, missed, best = [], [], (0.0, "", "")
        for case, doc in docs:
            q = got[(name, case.stem)]
            if q is None:
                continue
            ens, ts = doc["ensemble"]["quantities"], doc["provenance"]["settings"]["timestep_s"]
            (hit if golden.ensemble_rows(ens, q, ts) else missed).append(case.stem)
            for n, v in ens.items():
                vals = [x for x in v if x is not None]
                if isinstance(q.get(n), (int, float)) and vals and not isinstance(vals[0], str):
                    best = max(best, (golden.score(vals, float(q[n]), n, ts), n, case.stem))
        print(f"| {name} | {len(hit)} of {len(hit) + len(missed)} | {', '.join(missed) or '-'} "
              f"| {best[0]:.3g}: {best[1]} ({best[2]}) |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=("loo", "power"))
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--raw", help="power: keep the planted runs' quantities in this JSON file "
                                 "(and tabulate from it where it exists)")
    args = p.parse_args(argv)
    if args.what == "loo":
        loo()
    else:
        power(args.jobs, args.raw)
    return 0


if __name__ == "__main__":
    sys.exit(main())

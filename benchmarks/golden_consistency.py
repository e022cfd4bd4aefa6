"""The golden ensemble test measured: its false-alarm rate, how many members it needs, and its
power against deliberate changes of the physics and the flight software (reports/golden.md).

    python benchmarks/golden_consistency.py loo               false alarms by leave-one-out
    python benchmarks/golden_consistency.py power [--jobs N] [--raw FILE]
                                                              planted changes, every shipped case

``loo`` uses only the shipped golden files: in each resampled suite run, 5 runs of every case's
ensemble play the runs of another environment (the nominal run and its 4 re-runs) and are tested
against the others, and against random sub-ensembles of 8, 12 and 16 of them, to show what the
ensemble's size buys.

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

from mjlander.analysis import golden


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


def loo(sizes=(8, 12, 16, None), suites: int = 400, seed: int = 0) -> None:
    """False alarms by resampling (as Baker et al. 2015 estimate theirs): a suite run takes, for
    every case, 5 of its ensemble's runs at random as the runs of "another environment" (the
    nominal run and its 4 re-runs, `golden.CONFIRM_MEMBERS`) and tests them against the rest:
    ``size`` of them drawn at random, or all that remain (the file's members + 1 - 5)."""
    docs = _docs()
    rng = np.random.default_rng(seed)
    held_n = 1 + len(golden.CONFIRM_MEMBERS)
    print("| reference runs per case | suite runs | flagged, nominal run alone | flagged, "
          f"{golden.CONFIRM_FAILS} of {held_n} runs (the test) | case runs flagged (the test) | largest score (case) |")
    print("|---:|---:|---|---|---:|---|")
    for size in sizes:
        single = confirmed = cases_flagged = 0
        worst = (0.0, "")
        for _ in range(suites):
            hit_single = hit = False
            for case, doc in docs:
                ens = doc["ensemble"]["quantities"]
                ts = doc["provenance"]["settings"]["timestep_s"]
                n_all = len(ens["sim_time_s"])
                pool = rng.permutation(n_all)[: n_all if size is None else size + held_n]
                held, reference = pool[:held_n], _without(ens, sorted(pool[held_n:]))
                if not golden.ensemble_rows(reference, _member(ens, held[0]), ts):
                    continue
                worst = max(worst, (_largest(reference, _member(ens, held[0]), ts), case.stem))
                fails = 1 + sum(bool(golden.ensemble_rows(reference, _member(ens, j), ts)) for j in held[1:])
                hit_single = True
                flagged = fails >= golden.CONFIRM_FAILS
                cases_flagged += flagged
                hit |= flagged
            single += hit_single
            confirmed += hit
        n = "all but the 5 held out" if size is None else str(size)
        print(f"| {n} | {suites} | {single} = {single / suites:.3f} "
              f"| {confirmed} = {confirmed / suites:.3f} (95 % upper {wilson_upper(confirmed, suites):.3f}) "
              f"| {cases_flagged} of {suites * len(docs)} | {worst[0]:.3g} ({worst[1]}) |")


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
    from mjlander.plant import gravity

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
    from mjlander.plant import physics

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
    for j in ph.index.struts:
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
    from mjlander.sim import simulation as sim

    make = sim.controller_for
    sim.controller_for = lambda *a, **kw: _Late(make(*a, **kw))
    try:
        yield
    finally:
        sim.controller_for = make


PLANTS = {
    "main-engine thrust +0.5 %": lambda: _scenario_change(_thrust),
    "J2 +1 % (the Moon's and Mars' fields)": _j2,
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
    print("| change | cases it changes | flagged (one run) | changed, not flagged | largest score: quantity (case) |")
    print("|---|---:|---:|---|---|")
    for name in PLANTS:
        changed, hit, missed, best = 0, 0, [], (0.0, "", "")
        for case, doc in docs:
            q = got[(name, case.stem)]
            if q is None or not golden._exact_rows(doc["quantities"], q):
                continue  # skipped, or the change does not reach this case (bit for bit the same)
            changed += 1
            ens, ts = doc["ensemble"]["quantities"], doc["provenance"]["settings"]["timestep_s"]
            if golden.ensemble_rows(ens, q, ts):
                hit += 1
            else:
                missed.append(case.stem)
            for n, v in ens.items():
                vals = [x for x in v if x is not None]
                if isinstance(q.get(n), (int, float)) and vals and not isinstance(vals[0], str):
                    best = max(best, (golden.score(vals, float(q[n]), n, ts), n, case.stem))
        print(f"| {name} | {changed} of {len(docs)} | {hit} of {changed} | {', '.join(missed) or '-'} "
              f"| {best[0]:.3g}: {best[1]} ({best[2]}) |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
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

"""Consistency of the reference navigation filter (`controllers/navigation.py`, the error-state EKF
of `navigated`) over seeded runs: its NEES against the truth and its NIS at each fix, against their
chi-square bounds (Bar-Shalom, Li & Kirubarajan 2001, Sec. 5.4: the average NEES of N runs times N
is chi-square with N n degrees of freedom).

The case: by default hover50 flown by ``navigated`` around its own stack (``hover_descent``, its
parameters), on the raw sensor suite of ``pontani2023_suite`` (IMU every tick, star tracker, laser
altimeter, Doppler velocimeter; the state withheld, a navigation fix handed over at the first
tick), the altimeter and velocimeter on the engine's axis; or (``--scenario``) a shipped scenario
that flies ``navigated``, as shipped (its nominal initial state). The runs differ by their seed
(the sensors' noise and biases, the handover's error). At every control tick the filter's
position, velocity and attitude (its time is the tick's: IMU period and latency 0) are compared
with the plant's state at that tick, as the filter's own error state: r = r_hat (+) dr (radius
and arc, `position_minus`), v = v_hat + dv, q = q_hat exp(dtheta). NEES over those nine
components with P's 9 x 9 block, each block of three, the position's radial and horizontal parts,
and the position as the Cartesian difference r_hat - r (which carries the chord's sag
|e_h|^2 / 2|r| of a horizontal error e_h: no radial error); NIS as the filter records it at each
update (``last_nis``).

    python benchmarks/ekf_consistency.py [--scenario NAME] [--runs 50] [--first-seed 0] [--jobs 2] [--duration S]

Prints, over the ticks the filter was running in every run: the share of ticks whose average NEES
lies within its two-sided 95 % bounds (a consistent filter: about 95 %), the average NEES over all
ticks (9 when consistent), and its means over the descent in four quarters; and for each fix
three tests of its NIS:

* pooled: the mean NIS of all updates beside its mean dimension (the velocimeter's: the beams
  that returned, at each update) and the bounds of that mean (the sum of the NIS is chi-square
  with the sum of the dimensions). These bounds hold only if the innovations are independent,
  which an optimal filter's are (white); a consider state's error, never corrected, is carried
  in every innovation of a run, and then they are not;
* by tick (Bar-Shalom et al., Sec. 5.4.2, as for the NEES): at each tick the sum over the runs
  that updated of the NIS against the chi-square bounds of the sum of their dimensions, the share
  of ticks within (ticks where at least half the runs updated);
* by run: each run's NIS per dimension (its NIS sum over its dimensions' sum), their mean over
  the runs and its 95 % t-interval (the runs independent, the updates within one not assumed so);
* whiteness: the lag-one correlation of the whitened innovations (L^-1 y of the filter's
  ``last_innovation`` (y, S), S = L L^T) between consecutive updates of a run with the same
  dimension, pooled over the runs, beside its 95 % bounds for white innovations
  (+-1.96 / sqrt(pairs)).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from scipy.stats import chi2, t as student_t

N_STATE = 9  # position, velocity, attitude
NIS_DIMS = {"star_tracker": 3, "altimeter": 1, "velocimeter": None}  # None: the beams that returned


def case(name: str | None, duration_s: float | None):
    """The scenario flown: ``name`` as shipped (its controller must be ``navigated``), or by
    default hover50 around its own stack on pontani2023_suite's instruments, the altimeter and
    the velocimeter on the engine's axis."""
    from mjlander import scenario

    if name is not None:
        sc = scenario.load(name)
        if sc.controller.name != "navigated":
            raise SystemExit(f"ekf_consistency: scenario '{name}' does not fly navigated")
        return sc.with_duration(duration_s)
    hover, sensors = scenario.load("hover50"), scenario.load("pontani2023_suite").sensors
    down = (-1.0, 0.0, 0.0)  # the engine's axis, nadir in a hover
    sensors = dataclasses.replace(
        sensors, altimeter=dataclasses.replace(sensors.altimeter, boresight_body=down),
        velocimeter=dataclasses.replace(sensors.velocimeter, boresight_body=down))
    controller = dataclasses.replace(hover.controller, name="navigated", params={
        "stack": hover.controller.name, "stack_params": dict(hover.controller.params)})
    return hover.with_overrides(sensors=sensors, controller=controller).with_duration(duration_s)


BLOCKS = {"position": slice(0, 3), "velocity": slice(3, 6), "attitude": slice(6, 9)}
ROWS = [("all nine", 9), ("position", 3), ("velocity", 3), ("attitude", 3),
        ("position: radial", 1), ("position: horizontal", 2), ("position, Cartesian r_hat - r", 3)]


def _nees(e: np.ndarray, P: np.ndarray, u: np.ndarray, e_cartesian: np.ndarray) -> list[float]:
    """The NEES of `ROWS`: the nine components, each block of three, the position's radial
    component (along the estimate's unit u) and its horizontal rest, and the position error as
    the Cartesian difference."""
    Pr = P[:3, :3]
    basis = np.linalg.svd(np.eye(3) - np.outer(u, u))[0][:, :2]  # two horizontal unit vectors
    eh, Ph = basis.T @ e[:3], basis.T @ Pr @ basis
    return ([float(e @ np.linalg.solve(P, e))]
            + [float(e[b] @ np.linalg.solve(P[b, b], e[b])) for b in BLOCKS.values()]
            + [float(e[:3] @ u) ** 2 / float(u @ Pr @ u), float(eh @ np.linalg.solve(Ph, eh)),
               float(e_cartesian @ np.linalg.solve(Pr, e_cartesian))])


def one_run(args: tuple[int, str | None, float | None]) -> tuple[np.ndarray, np.ndarray, dict, str, dict, dict]:
    """(tick times, NEES per tick (the nine, then each block), per fix its updates as (tick, NIS),
    outcome, each NIS's dimension per fix (the velocimeter's the beams that returned), each
    update's whitened innovation per fix) of one seeded run."""
    from mjlander.sim import Simulation
    from mjlander_controllers.frames import quat_mul
    from mjlander_controllers.navigation import _log_quat, _quat_conj, position_minus

    seed, name, duration_s = args
    sim = Simulation(case(name, duration_s), seed=seed)
    packet = sim.reset()
    ctrl = sim.controller
    ctrl.reset(sim.vehicle, sim.scenario.sim.control_period_s, sim.controller_seed)
    times, nees = [], []
    nis, dims, white = ({k: [] for k in NIS_DIMS} for _ in range(3))
    while not sim.done:
        cmd = ctrl.step(sim.t_s, packet)
        f = ctrl.filter
        if f.ready and abs(f.t_s - sim.t_s) < 1e-9:
            truth = sim.physics.state()
            # the filter's own error state: r = r_hat (+) dr, v = v_hat + dv, q = q_hat exp(dtheta)
            e = np.concatenate([position_minus(truth.r_pci_m, f.r), truth.v_pci_mps - f.v,
                                _log_quat(quat_mul(_quat_conj(f.q), truth.q_pci_wxyz))])
            times.append(round(sim.t_s, 9))
            nees.append(_nees(e, f.P[:N_STATE, :N_STATE], f.r / np.linalg.norm(f.r),
                              f.r - truth.r_pci_m))
            for name, value in f.last_nis.items():
                nis[name].append((times[-1], value))
                dims[name].append(NIS_DIMS[name] or int(np.isfinite(packet.velocimeter.velocity_mps).sum()))
                y, S = f.last_innovation[name]
                white[name].append(np.linalg.solve(np.linalg.cholesky(S), y).tolist())
            f.last_nis.clear()
        packet = sim.step(cmd)
    return np.array(times), np.array(nees), nis, sim.report["outcome"], dims, white


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--scenario", help="a shipped scenario flown by navigated (default: hover50 "
                    "around hover_descent on pontani2023_suite's instruments)")
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--first-seed", type=int, default=0, help="the runs' seeds start here")
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    ap.add_argument("--duration", type=float, help="stop each run after S simulated seconds")
    args = ap.parse_args()
    with ProcessPoolExecutor(args.jobs) as pool:
        runs = list(pool.map(one_run, [(args.first_seed + k, args.scenario, args.duration)
                                          for k in range(args.runs)]))
    outcomes = [r[3] for r in runs]
    common = sorted(set.intersection(*(set(r[0].tolist()) for r in runs)))
    by_tick = [dict(zip(r[0].tolist(), r[1].tolist())) for r in runs]
    table = np.array([[ticks[t] for t in common] for ticks in by_tick])
    mean = table.mean(axis=0)  # (ticks, 1 + blocks): the average over the runs
    n = args.runs
    print(f"{n} runs (seeds {args.first_seed}-{args.first_seed + n - 1}) of {args.scenario or 'hover50 on the raw suite through navigated(hover_descent)'}, "
          f"{len(common)} ticks in every run; outcomes "
          + ", ".join(f"{o} {outcomes.count(o)}" for o in sorted(set(outcomes))))
    print("| NEES of | dof | average | 95 % bounds of a tick's average | ticks within | by quarter |")
    print("|---|---:|---:|---|---:|---|")
    for k, (name, dof) in enumerate(ROWS):
        lo, hi = chi2.ppf([0.025, 0.975], dof * n) / n
        col = mean[:, k]
        quarters = ", ".join(f"{q.mean():.2f}" for q in np.array_split(col, 4))
        print(f"| {name} | {dof} | {col.mean():.2f} | [{lo:.2f}, {hi:.2f}] | "
              f"{np.mean((col >= lo) & (col <= hi)):.0%} | {quarters} |")
    print("| fix | updates | pooled: mean NIS / mean dimension, bounds | by tick: ticks within | "
          "by run: mean NIS per dimension, 95 % interval | lag-1 correlation, bounds if white |")
    print("|---|---:|---|---:|---|---|")
    for name in NIS_DIMS:
        print(nis_row(name, [(r[2][name], r[4][name], r[5][name]) for r in runs]))


def nis_row(name: str, runs: list[tuple[list, list, list]]) -> str:
    """One fix's NIS tests (the module's docstring): runs as (updates (tick, NIS), dimensions,
    whitened innovations) per run."""
    values = np.concatenate([np.asarray([v for _, v in u], float) for u, _, _ in runs])
    dims = np.concatenate([np.asarray(d, int) for _, d, _ in runs])
    if len(values) == 0:
        return f"| {name} | 0 | - | - | - | - |"
    b = chi2.ppf([0.025, 0.975], dims.sum()) / len(values)  # the sum is chi-square
    pooled = f"{values.mean():.2f} / {dims.mean():.2f}, [{b[0]:.2f}, {b[1]:.2f}]"
    at: dict[float, list[float]] = {}  # tick -> [NIS sum, dimension sum, runs]
    for u, d, _ in runs:
        for (tick, v), k in zip(u, d):
            acc = at.setdefault(tick, [0.0, 0, 0])
            acc[0], acc[1], acc[2] = acc[0] + v, acc[1] + k, acc[2] + 1
    ticks = [a for a in at.values() if a[2] >= len(runs) / 2]
    within = np.mean([chi2.ppf(0.025, k) <= v <= chi2.ppf(0.975, k) for v, k, _ in ticks])
    per_run = np.array([sum(v for _, v in u) / sum(d) for u, d, _ in runs if d])
    half = student_t.ppf(0.975, len(per_run) - 1) * per_run.std(ddof=1) / np.sqrt(len(per_run))
    pairs = [(a, b) for _, _, w in runs for a, b in zip(w, w[1:]) if len(a) == len(b)]
    x = np.concatenate([a for a, _ in pairs]) if pairs else np.zeros(0)
    y = np.concatenate([b for _, b in pairs]) if pairs else np.zeros(0)
    lag1 = float(np.corrcoef(x, y)[0, 1]) if len(x) > 2 else float("nan")
    return (f"| {name} | {len(values)} | {pooled} | {within:.0%} of {len(ticks)} | "
            f"{per_run.mean():.2f}, [{per_run.mean() - half:.2f}, {per_run.mean() + half:.2f}] | "
            f"{lag1:+.3f}, +-{1.96 / np.sqrt(max(len(x), 1)):.3f} |")


if __name__ == "__main__":
    main()

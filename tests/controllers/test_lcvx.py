"""Lossless convexification (controllers/baselines/lcvx.py) against its own optimality: the 1-D
vertical fuel-optimal landing is bang-bang (Meditch 1964: least thrust, then most thrust), solved
here independently by shooting on the rocket equation; the solution's status, dynamics residuals,
thrust bounds, losslessness (||u|| = sigma) and glide slope are checked on a 3-D case; the
controller lands both vehicles in the plant."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

pytest.importorskip("cvxpy", reason="the lcvx baseline needs the 'baselines' extra (cvxpy, clarabel)")
pytest.importorskip("clarabel", reason="the lcvx baseline needs the 'baselines' extra (cvxpy, clarabel)")

from mjlander import campaign, scenario  # noqa: E402
from mjlander.sim.simulation import Simulation  # noqa: E402
from mjlander_controllers.baselines.lcvx import LcvxProblem  # noqa: E402

pytestmark = pytest.mark.slow  # every test here: over ~1 s (a flight, a campaign or a process)

G, VE, M0, M_DRY = 1.62, 3000.0, 1283.0, 533.0  # Moon; Peregrine's c_M, m0, m0 - 750 kg
RHO1, RHO2 = 0.2 * 4730.0, 0.8 * 4730.0


def _bang_bang(h0: float, v0: float):
    """Least thrust until t_s, most thrust after, landing at rest: (t_s, t_f, propellant)."""
    def fly(t_s):
        def rhs(t, x, thrust):
            return [x[1], thrust / x[2] - G, -thrust / VE]
        first = solve_ivp(rhs, (0.0, t_s), [h0, v0, M0], args=(RHO1,), rtol=1e-12, atol=1e-10)
        stop = lambda t, x, thrust: x[1]  # noqa: E731  (velocity reaches 0)
        stop.terminal = True
        second = solve_ivp(rhs, (t_s, t_s + 500.0), first.y[:, -1], args=(RHO2,), events=stop,
                           rtol=1e-12, atol=1e-10)
        return second.t_events[0][0], second.y_events[0][0]
    t_s = brentq(lambda ts: fly(ts)[1][0], 0.0, 60.0, xtol=1e-10)  # height 0 when v reaches 0
    t_f, x_f = fly(t_s)
    return t_s, t_f, M0 - x_f[2]


@pytest.fixture(scope="module")
def vertical():
    h0, v0 = 1000.0, -20.0
    problem = LcvxProblem(60, RHO1, RHO2, VE, M_DRY, 45.0, 0.0)
    lo, hi = problem.time_bounds([0.0, 0.0, v0], M0)
    best, tried = problem.solve_free_time([0.0, 0.0, h0], [0.0, 0.0, v0], M0, np.zeros(3), np.zeros(3),
                                          G, lo, 200.0, tol_s=0.05)
    return best, _bang_bang(h0, v0)


def test_vertical_solution_is_the_analytic_bang_bang(vertical):
    sol, (t_s, t_f, fuel) = vertical
    assert sol.ok
    dt = sol.t_f_s / (len(sol.t_s) - 1)
    assert sol.t_f_s == pytest.approx(t_f, abs=2 * dt)
    assert M0 - sol.mass_kg[-1] == pytest.approx(fuel, rel=5e-3)
    thrust = sol.thrust_N
    # away from the switch; node 0 excluded: its u enters only the first interval's trapezoid, and
    # the discrete problem leaves slack there (measured: 923.6 N for rho1 = 946 N, see the report)
    before = (sol.t_s < t_s - 2 * dt) & (np.arange(len(sol.t_s)) > 0)
    after = sol.t_s > t_s + 2 * dt
    np.testing.assert_allclose(thrust[before], RHO1, rtol=2e-3)
    np.testing.assert_allclose(thrust[after], RHO2, rtol=2e-3)
    np.testing.assert_allclose(sol.u_mps2[:, :2], 0.0, atol=1e-6)  # no horizontal thrust


@pytest.fixture(scope="module")
def glide():
    """A start low and far (5 deg above the site, glide slope 30 deg): the cone must bind."""
    problem = LcvxProblem(40, RHO1, RHO2, VE, M_DRY, 45.0, 30.0)
    r0, v0 = np.array([-1500.0, 300.0, 1200.0]), np.array([40.0, -5.0, -10.0])
    lo, hi = problem.time_bounds(v0, M0)
    best, _ = problem.solve_free_time(r0, v0, M0, np.zeros(3), np.zeros(3), G, lo, 300.0, tol_s=0.05)
    return problem, best, r0, v0


def test_solution_status_residuals_bounds_and_glide_slope(glide):
    problem, sol, r0, v0 = glide
    assert sol.status == "optimal"
    dt = sol.t_f_s / (len(sol.t_s) - 1)
    r, v, u, m, s = sol.r_m, sol.v_mps, sol.u_mps2, sol.mass_kg, sol.sigma_mps2
    g = np.array([0.0, 0.0, -G])
    scale_v, scale_r = np.abs(v).max(), np.abs(r).max()
    # dynamics, recomputed from the returned values (trapezoidal on u)
    np.testing.assert_allclose(v[1:] - v[:-1] - dt / 2 * (u[:-1] + u[1:]) - g * dt, 0.0, atol=1e-7 * scale_v)
    np.testing.assert_allclose(r[1:] - r[:-1] - dt * v[:-1] - dt ** 2 / 6 * (2 * u[:-1] + u[1:]) - g * dt ** 2 / 2,
                               0.0, atol=1e-7 * scale_r)
    np.testing.assert_allclose(np.log(m[1:]) - np.log(m[:-1]) + dt / (2 * VE) * (s[:-1] + s[1:]), 0.0, atol=1e-8)
    np.testing.assert_allclose(r[0], r0), np.testing.assert_allclose(v[0], v0)
    np.testing.assert_allclose(r[-1], 0.0, atol=1e-5), np.testing.assert_allclose(v[-1], 0.0, atol=1e-6)
    # lossless: the slack is tight, so the true thrust obeys the non-convex bounds. With the glide
    # slope binding the discrete problem keeps a little slack on the least-thrust arc (measured
    # 1.6e-4 of sigma at the optimal final time; the theorem is for the continuous problem)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), s, rtol=5e-4, atol=1e-8)
    assert np.all(sol.thrust_N >= RHO1 * (1 - 5e-4)) and np.all(sol.thrust_N <= RHO2 * (1 + 1e-6))
    # pointing 45 deg and the glide slope; the cone binds somewhere (the test is not vacuous)
    assert np.all(u[:, 2] >= np.cos(np.radians(45.0)) * s - 1e-7)
    margin = r[:, 2] - np.tan(np.radians(30.0)) * np.linalg.norm(r[:, :2], axis=1)
    assert margin.min() > -1e-4 * scale_r
    assert margin[1:-1].min() < 1e-3 * scale_r


@pytest.mark.parametrize("name", ["baseline_peregrine_lcvx", "baseline_canuto4000_lcvx"])
def test_lcvx_lands_the_vehicle(name):
    report = Simulation(scenario.load(name), seed=0).run().report
    assert report["outcome"] == "landed", report["reason"]
    tel = report["gnc"]["telemetry_final"]
    # re-solved at its documented period (2 s) through the descent, after the final-time search
    assert tel["solves"] - tel["solve_failures"] >= report["touchdown"]["t_s"] / 2.0 * 0.5


@pytest.fixture(scope="module")
def canuto_problem():
    """The controller's programme for baseline_canuto4000_lcvx, as `Lcvx.reset` builds it."""
    sim = Simulation(scenario.load("baseline_canuto4000_lcvx"), seed=0)
    ctrl = sim.controller
    ctrl.reset(sim.physics.vehicle_info(), 0.1, 0)
    return ctrl


def _feasible(ctrl, r0, v0, m, t_fs, relaxed_N=None):
    return [t for t in t_fs if ctrl.problem.solve(t, r0, v0, m, ctrl.aim_r, ctrl.aim_v, 3.71, relaxed_N).ok]


def test_vehicle_behind_its_plan_is_feasible_only_with_the_relaxed_bound(canuto_problem):
    """Run 4 of the seed-0 campaign at t = 44 s, 1 s into the most-thrust arc (measured; the
    thrust axis lagged the switch by 50 deg): no final time from 1 to 80 s is feasible at
    rho2 = 0.8 of the engines' most, while the relaxed programme is (the glide slope is met here,
    so the thrust bound alone decides)."""
    ctrl = canuto_problem
    r0, v0, m = np.array([-420.7, -613.2, 1034.7]), np.array([45.47, 65.37, -116.25]), 3693.1
    assert r0[2] - ctrl.aim_r[2] > np.tan(np.radians(5.0)) * np.hypot(r0[0], r0[1])
    t_fs = np.arange(1.0, 80.0, 1.0)
    problem = ctrl.problem
    full_with_cone = LcvxProblem(problem.N, problem.rho1, ctrl.relaxed_N, 1.0 / problem.alpha, problem.m_dry,
                                 45.0, 5.0)
    assert _feasible(ctrl, r0, v0, m, t_fs) == []
    assert sum(full_with_cone.solve(t, r0, v0, m, ctrl.aim_r, ctrl.aim_v, 3.71).ok for t in t_fs) > 40
    assert len(_feasible(ctrl, r0, v0, m, t_fs, ctrl.relaxed_N)) > 40


def test_state_under_the_glide_cone_is_infeasible_at_any_thrust(canuto_problem):
    """Run 4 at t = 62 s (before the relaxed programme dropped the glide slope): 8 cm under the
    5-deg cone near the gate; infeasible at every final time at rho2 and at the engines' most with
    the cone, feasible without it."""
    ctrl = canuto_problem
    r0, v0, m = np.array([-9.8, -22.9, 13.4]), np.array([3.4, 6.21, -0.82]), 3400.0
    assert r0[2] - ctrl.aim_r[2] < np.tan(np.radians(5.0)) * np.hypot(r0[0], r0[1])
    t_fs = np.arange(1.0, 20.0, 1.0)
    problem = ctrl.problem
    full_with_cone = LcvxProblem(problem.N, problem.rho1, ctrl.relaxed_N, 1.0 / problem.alpha, problem.m_dry,
                                 45.0, 5.0)
    assert _feasible(ctrl, r0, v0, m, t_fs) == []
    assert not any(full_with_cone.solve(t, r0, v0, m, ctrl.aim_r, ctrl.aim_v, 3.71).ok for t in t_fs)
    assert len(_feasible(ctrl, r0, v0, m, t_fs, ctrl.relaxed_N)) > 10


@pytest.mark.parametrize("name, k", [("baseline_canuto4000_lcvx", 4), ("baseline_peregrine_lcvx", 6)])
def test_campaign_run_that_lost_its_plan_lands(name, k):
    """Runs that did not land when a lost plan was flown open loop (canuto4000 run 4: crashed at
    37.5 m/s; Peregrine run 6: hard landing, 41 deg tilt) land with the relaxed re-solve, which
    each of them needs (the test is not vacuous)."""
    report, _ = campaign.run_one(scenario.load(name), 0, k)
    assert report["outcome"] == "landed", report["reason"]
    tel = report["gnc"]["telemetry_final"]
    assert tel["solve_failures"] >= 1 and tel["relaxed_plans"] >= 1


def test_divert_from_the_scan_gate_lands_on_the_site_it_chose(tmp_path):
    """Run 12 of the terrain study's ``peregrine_lcvx_rough_high_hda`` (benchmarks/terrain_study.py):
    flown straight to the 10-m gate, the programme passed the 60-m scan gate 35 m short of its aim
    at 6 m/s, chose at 30 m a site 24 m back that its plan could not reach, and touched down 25 m
    from it, tipped over (measured). Through the hold at the scan gate it chooses a site, the
    programme's own check passes it, and it touches down on it (within the 1-m landing margin)."""
    import importlib.util

    from mjlander.paths import project_root

    spec = importlib.util.spec_from_file_location("terrain_study", project_root() / "benchmarks" / "terrain_study.py")
    ts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ts)
    path = tmp_path / "peregrine_lcvx_rough_high_hda.toml"
    path.write_text(ts.scenario_text("peregrine_lcvx_rough_high_hda"))
    report, _ = campaign.run_one(scenario.load(path), 0, 12)
    tel = report["gnc"]["telemetry_final"]
    e = report["touchdown"]["target_error_m"]
    assert report["outcome"] == "landed", report["reason"]
    assert "hda_site_east_m" in tel
    assert np.hypot(e["east"] - tel["hda_site_east_m"], e["north"] - tel["hda_site_north_m"]) < 1.0

"""Lossless convexification of fuel-optimal powered descent (Acikmese & Ploen 2007; Blackmore,
Acikmese & Scharf 2010), solved as a second-order cone programme with cvxpy and Clarabel, re-solved
at a low rate by the `Lcvx` controller and tracked by the vehicle's attitude loop and engines.

Variables per node k = 0..N (Blackmore 2010 problem 4): position r_k, velocity v_k (ENU at the site,
flat planet, constant gravity g), z_k = ln m_k, u_k = T_k / m_k and its slack sigma_k >= ||u_k||
(the convexification: the thrust's non-convex lower bound lives on sigma). Constraints:

- dynamics: trapezoidal on u, exact for piecewise-linear u: v_{k+1} = v_k + dt (u_k + u_{k+1}) / 2 + g dt,
  r_{k+1} = r_k + v_k dt + dt^2 (2 u_k + u_{k+1}) / 6 + g dt^2 / 2, z_{k+1} = z_k - alpha dt (sigma_k + sigma_{k+1}) / 2;
- thrust bounds (Blackmore 2010 Eq. 19-20, about z0_k = ln(m0 - alpha rho2 t_k)):
  rho1 e^-z0 (1 - dz + dz^2 / 2) <= sigma <= rho2 e^-z0 (1 - dz), dz = z - z0;
- pointing (Eq. 13): u_k . up >= sigma_k cos(theta_max);
- glide slope (Eq. 11): r_up - r_t,up >= tan(gamma) || r_hor - r_t,hor ||;
- mass: z_k >= ln(m_dry); boundary: r_0, v_0, z_0 = ln m from navigation, r_N, v_N the aim state.

Cost: maximise z_N (least propellant). The final time is found by a golden-section search on the
propellant (Blackmore 2010 Sec. IV), once, at the first tick; each re-solve keeps that final time
less the time flown (if that is infeasible from the state reached, the final time is searched again
from there, over [t_min, 1.5 t_go + 10 s]). A re-solve with no feasible plan is tried again with a
relaxed programme (thrust up to the engines' most, no glide slope), and without a plan the controller flies ZEM/ZEV (`Lcvx`);
``solve_failures`` counts the re-solves infeasible within the programme's bounds, ``relaxed_plans``
those the relaxed programme made feasible, ``fallback_s`` the time flown without a plan. The problem is
built once with cvxpy Parameters (DPP), so a re-solve costs the solver's time and cvxpy's parameter
update.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .laws import zem_zev_accel, zem_zev_time_to_go
from .terminal import TerminalDescent

UP = np.array([0.0, 0.0, 1.0])


def _cvxpy():
    try:
        import cvxpy
    except ImportError:
        raise ImportError("the lcvx controller needs cvxpy and clarabel: pip install 'mjlander[baselines]'"
                          ) from None
    return cvxpy


@dataclass(frozen=True)
class Solution:
    status: str
    t_f_s: float
    t_s: np.ndarray  # (N+1,) node times from the solve
    r_m: np.ndarray  # (N+1, 3)
    v_mps: np.ndarray  # (N+1, 3)
    mass_kg: np.ndarray  # (N+1,)
    u_mps2: np.ndarray  # (N+1, 3) thrust acceleration T / m
    sigma_mps2: np.ndarray  # (N+1,)
    solve_time_s: float

    @property
    def ok(self) -> bool:
        return self.status in ("optimal", "optimal_inaccurate")

    @property
    def thrust_N(self) -> np.ndarray:
        return np.linalg.norm(self.u_mps2, axis=1) * self.mass_kg

    def accel_at(self, t_s: float) -> np.ndarray:
        """u linearly interpolated between the nodes (held past the last)."""
        return np.array([np.interp(t_s, self.t_s, self.u_mps2[:, i]) for i in range(3)])


class LcvxProblem:
    """The discretised convex problem for one vehicle, built once; `solve` sets the state."""

    def __init__(self, n_nodes: int, thrust_min_N: float, thrust_max_N: float,
                 exhaust_velocity_mps: float, dry_mass_kg: float, pointing_max_deg: float,
                 glide_slope_deg: float):
        cp = _cvxpy()
        self.cp = cp
        self.N = int(n_nodes)
        self.rho1, self.rho2 = float(thrust_min_N), float(thrust_max_N)
        self.alpha = 1.0 / float(exhaust_velocity_mps)
        self.m_dry = float(dry_mass_kg)
        n = self.N + 1
        self.r, self.v = cp.Variable((n, 3)), cp.Variable((n, 3))
        self.z, self.u, self.sigma = cp.Variable(n), cp.Variable((n, 3)), cp.Variable(n)
        dz = cp.Variable(n)  # z - z0_k, a variable so that the problem stays DPP
        p = self.p = {k: cp.Parameter(shape, **kw) for k, shape, kw in [
            ("r0", 3, {}), ("v0", 3, {}), ("z0", (), {}), ("rf", 3, {}), ("vf", 3, {}),
            ("g_dt", 3, {}), ("g_dt2", 3, {}), ("dt", (), {"nonneg": True}),
            ("dt2_6", (), {"nonneg": True}), ("a_dt_2", (), {"nonneg": True}),
            ("zref", n, {}), ("mu1", n, {"nonneg": True}), ("mu2", n, {"nonneg": True}),
            ("tan_gs", (), {"nonneg": True})]}
        r, v, z, u, s = self.r, self.v, self.z, self.u, self.sigma
        cos_p = math.cos(math.radians(pointing_max_deg))
        cons = [dz == z - p["zref"], r[0] == p["r0"], v[0] == p["v0"], z[0] == p["z0"], r[-1] == p["rf"], v[-1] == p["vf"],
                v[1:] == v[:-1] + p["dt"] / 2 * (u[:-1] + u[1:]) + np.ones((self.N, 1)) @ cp.reshape(p["g_dt"], (1, 3), order="C"),
                r[1:] == r[:-1] + p["dt"] * v[:-1] + p["dt2_6"] * (2 * u[:-1] + u[1:])
                + np.ones((self.N, 1)) @ cp.reshape(p["g_dt2"], (1, 3), order="C"),
                z[1:] == z[:-1] - p["a_dt_2"] * (s[:-1] + s[1:]),
                cp.norm(u, axis=1) <= s,                                      # Eq. 17
                cp.multiply(p["mu1"], 1 - dz + cp.square(dz) / 2) <= s,      # Eq. 19
                s <= cp.multiply(p["mu2"], 1 - dz),                           # Eq. 20
                u[:, 2] >= cos_p * s,                                         # Eq. 13
                z >= math.log(self.m_dry)]
        if glide_slope_deg > 0.0:
            d_hor = cp.Variable((n, 2))  # r_hor - r_t,hor, a variable so that tan_gs * ||.|| stays DPP
            cons += [d_hor == r[:, :2] - np.ones((n, 1)) @ cp.reshape(p["rf"][:2], (1, 2), order="C"),
                     p["tan_gs"] * cp.norm(d_hor, axis=1) <= r[:, 2] - p["rf"][2]]  # Eq. 11
        self.problem = cp.Problem(cp.Maximize(z[-1]), cons)
        self.tan_glide = math.tan(math.radians(glide_slope_deg))

    def solve(self, t_f_s: float, r0, v0, mass_kg: float, rf, vf, g: float,
              relaxed_N: float | None = None) -> Solution:
        """The programme over [0, t_f_s] from (r0, v0, mass_kg); with ``relaxed_N`` the relaxed
        programme of `Lcvx`: rho2 = relaxed_N [N] and no glide slope."""
        p, N = self.p, self.N
        rho2 = self.rho2 if relaxed_N is None else float(relaxed_N)
        dt = t_f_s / N
        t = np.linspace(0.0, t_f_s, N + 1)
        g_vec = np.array([0.0, 0.0, -g])
        m_ref = np.maximum(mass_kg - self.alpha * rho2 * t, self.m_dry)  # z0_k of Eq. 19-20
        values = {"r0": r0, "v0": v0, "z0": math.log(mass_kg), "rf": rf, "vf": vf, "g_dt": g_vec * dt,
                  "g_dt2": g_vec * dt * dt / 2, "dt": dt, "dt2_6": dt * dt / 6, "a_dt_2": self.alpha * dt / 2,
                  "zref": np.log(m_ref), "mu1": self.rho1 / m_ref, "mu2": rho2 / m_ref,
                  "tan_gs": self.tan_glide if relaxed_N is None else 0.0}
        for k, val in values.items():
            p[k].value = np.asarray(val, float) if np.ndim(val) else float(val)
        start = time.perf_counter()
        try:
            self.problem.solve(solver=self.cp.CLARABEL)
        except self.cp.SolverError:
            pass
        wall = time.perf_counter() - start
        status = self.problem.status or "solver_error"
        if status not in ("optimal", "optimal_inaccurate"):
            nan = np.full((N + 1, 3), np.nan)
            return Solution(status, t_f_s, t, nan, nan, np.full(N + 1, np.nan), nan, np.full(N + 1, np.nan), wall)
        return Solution(status, t_f_s, t, self.r.value, self.v.value, np.exp(self.z.value), self.u.value,
                        self.sigma.value, wall)

    def time_bounds(self, v0, mass_kg: float, relaxed_N: float | None = None) -> tuple[float, float]:
        """Blackmore 2010 Eq. 31: t_min = m_dry |v0| / rho2, t_max = (m - m_dry) / (alpha rho1)."""
        rho2 = self.rho2 if relaxed_N is None else float(relaxed_N)
        t_max = (mass_kg - self.m_dry) / (self.alpha * max(self.rho1, 1e-9))
        return max(self.m_dry * float(np.linalg.norm(v0)) / rho2, 1.0), t_max

    def solve_free_time(self, r0, v0, mass_kg, rf, vf, g, t_lo: float, t_hi: float,
                        tol_s: float = 0.5, relaxed_N: float | None = None
                        ) -> tuple[Solution, list[Solution]]:
        """Golden-section search of the final time on the propellant used (infeasible: worst)."""
        tried: list[Solution] = []

        def cost(t_f):
            sol = self.solve(t_f, r0, v0, mass_kg, rf, vf, g, relaxed_N)
            tried.append(sol)
            return (mass_kg - sol.mass_kg[-1]) if sol.ok else math.inf

        k = (math.sqrt(5.0) - 1.0) / 2.0
        a, b = t_lo, t_hi
        c, d = b - k * (b - a), a + k * (b - a)
        fc, fd = cost(c), cost(d)
        while b - a > tol_s:
            if fc <= fd:
                b, d, fd = d, c, fc
                c = b - k * (b - a)
                fc = cost(c)
            else:
                a, c, fc = c, d, fd
                d = a + k * (b - a)
                fd = cost(d)
        feasible = [s for s in tried if s.ok]
        best = min(feasible, key=lambda s: mass_kg - s.mass_kg[-1]) if feasible else tried[-1]
        return best, tried


class Lcvx(TerminalDescent):
    """Fuel-optimal LCvx trajectory to the aim point, re-solved every ``resolve_period_s`` over the
    remaining time; between solves the engines follow its thrust acceleration.

    A re-solve that finds no feasible plan within the programme's bounds is tried again with the
    bounds relaxed: rho2 = ``relaxed_thrust_max_fraction`` of the engines' most (the margin kept
    below them for feedback is spent when needed: the re-solve is this law's only feedback) and no
    glide slope. The two ways a plan is lost, measured on the campaigns' failing
    runs (reports/guidance_baselines.md): the vehicle falls behind a plan that rides rho2 on its
    last, most-thrust arc (the thrust axis lags the switch to it), or navigation puts it just under
    the glide-slope cone the plan rides near the gate (node 0 outside the cone: infeasible at any
    thrust). When the relaxed programme too is infeasible there is no plan, and ZEM/ZEV (Guo,
    Hawkins & Wie 2013, `laws.zem_zev_accel`) flies to the aim point until a later re-solve finds
    one. A plan that a re-solve could not renew is no longer flown on.

    With hazard avoidance (`TerminalDescent`, ``hazard``) the programme's first aim is the scan
    gate over the target, where the rate-of-descent hold takes the images (``gate_hold``): the
    fuel-optimal programme brakes at rho2 on its last arc, so flown straight to the 10-m gate it
    passes the scan gate still 20-35 m short of its aim and 6-12 m/s fast (reports/terrain.md),
    committed to that aim, its map lying around itself. From the hold the divert is planned by
    the programme itself (`_site_reach`) and flown on that plan."""

    gate_hold = True

    telemetry_units = {**TerminalDescent.telemetry_units, "solves": "count", "solve_failures": "count",
                       "relaxed_plans": "count", "fallback_s": "s"}

    def __init__(self, *, n_nodes: int = 30, resolve_period_s: float = 2.0,
                 thrust_min_fraction: float = 0.2, thrust_max_fraction: float = 0.8,
                 relaxed_thrust_max_fraction: float = 1.0,
                 pointing_max_deg: float = 45.0, glide_slope_deg: float = 5.0,
                 time_search_tol_s: float = 0.5, divert_checks: int = 3, propellant_kg: float,
                 **params):
        super().__init__(**params)
        if not 0.0 < thrust_min_fraction < thrust_max_fraction <= relaxed_thrust_max_fraction <= 1.0:
            raise ValueError("need 0 < thrust_min_fraction < thrust_max_fraction <= relaxed_thrust_max_fraction <= 1")
        self.n_nodes, self.resolve_period = int(n_nodes), float(resolve_period_s)
        self.fractions = (float(thrust_min_fraction), float(thrust_max_fraction))
        self.relaxed_fraction = float(relaxed_thrust_max_fraction)
        self.pointing, self.glide = float(pointing_max_deg), float(glide_slope_deg)
        self.search_tol = float(time_search_tol_s)
        if int(divert_checks) < 1:
            raise ValueError("need divert_checks >= 1")
        self.divert_checks = int(divert_checks)
        self.propellant = float(propellant_kg)  # not in VehicleInfo: the scenario gives it
        _cvxpy()

    def reset(self, vehicle, control_period_s, seed):
        super().reset(vehicle, control_period_s, seed)
        full = self.tracker.max_accel(vehicle.mass0_kg) * vehicle.mass0_kg  # the engines' most [N]
        lo, hi = self.fractions
        self.problem = LcvxProblem(self.n_nodes, lo * full, hi * full, vehicle.main_exhaust_velocity_mps,
                                   vehicle.mass0_kg - self.propellant, self.pointing, self.glide)
        self.relaxed_N = self.relaxed_fraction * full
        self.solution = None  # the plan flown; None: no feasible plan from the state reached
        self.t_plan = self.t_f_abs = 0.0  # the plan's start and end
        self.t_tried = -math.inf  # the last re-solve
        self.failures = self.relaxed = 0
        self.fallback_s = 0.0  # time flown by ZEM/ZEV for want of a plan [s]
        self.solve_times: list[float] = []  # every solver call's wall time [s]
        self.site_plan = None  # (t, aim point, plan) of the last site the divert's check passed

    def law(self, t_s, r, v, g, mass_kg):
        if t_s - self.t_tried >= self.resolve_period - 1e-9:
            self._resolve(t_s, r, v, g, mass_kg)
        if self.solution is None:  # no plan: ZEM/ZEV to the aim point
            self.fallback_s += self.period
            t_go = zem_zev_time_to_go(r, v, self.aim_r, g)
            if t_go <= self.t_terminal:
                return None, t_go
            return zem_zev_accel(r, v, self.aim_r, self.aim_v, g, t_go), t_go
        t_go = self.t_f_abs - t_s
        if t_go <= self.t_terminal:
            return None, max(t_go, 0.0)
        return self.solution.accel_at(t_s - self.t_plan), t_go

    def retarget(self, east_m, north_m, ground_m):
        """A new aim point: flown on the plan that the divert's check of the site solved
        (`_site_reach`), else re-solved at the next tick (over the plan's remaining time first)."""
        super().retarget(east_m, north_m, ground_m)
        checked, self.site_plan = self.site_plan, None
        if checked is not None and np.array_equal(checked[1], self.aim_r):
            self.t_tried, _, self.solution = checked
            self.t_plan, self.t_f_abs = self.t_tried, self.t_tried + self.solution.t_f_s
        else:
            self.solution = None  # the plan to the old aim is of no use: search afresh
            self.t_tried -= self.resolve_period

    def _after_scan(self, t_s, r, v, g, mass_kg, choice):
        """As `TerminalDescent._after_scan`; the target, when the scan chose no site, is planned
        as a site is checked (`_site_reach`)."""
        if choice is None:
            self._site_reach(t_s, r, v, g, mass_kg)[1](np.zeros(2), self._target_ground(), None)
        super()._after_scan(t_s, r, v, g, mass_kg, choice)

    def _site_reach(self, t_s, r, v, g, mass_kg):
        """The divert's reachability by this law's own model: a site is reachable when the
        programme, within its thrust, pointing and glide-slope bounds (not relaxed), has a plan
        from the state now to the aim point over it, and that plan's propellant is within what the
        divert may use. The final time is searched afresh (a divert may take longer than the plan
        it replaces) over the re-solves' bracket [t_min, 1.5 t_go + 10 s], t_go the energy-optimal
        time to go to that aim point (`laws.zem_zev_time_to_go`). The plan must also be one the law
        re-solves: its first re-solve, ``resolve_period_s`` on, must come before the last
        ``terminal_time_s + resolve_period_s`` that are flown without one (`_resolve`), so its
        final time exceeds terminal_time_s + 2 resolve_period_s. Every safe cell is a candidate;
        the ``divert_checks`` cheapest are tried in order of cost."""
        P = self.problem

        def verify(xy_m, ground_m, left_kg):
            t_lo, _ = P.time_bounds(v, mass_kg)
            aim = np.array([xy_m[0], xy_m[1], float(ground_m) + self.pad_depth + self.gate])
            t_hi = max(1.5 * zem_zev_time_to_go(r, v, aim, g) + 10.0, t_lo + 1.0)
            sol, tried = P.solve_free_time(r, v, mass_kg, aim, self.aim_v, g, t_lo, t_hi, self.search_tol)
            self.solve_times += [s.solve_time_s for s in tried]
            ok = (sol.ok and (left_kg is None or mass_kg - sol.mass_kg[-1] <= left_kg)
                  and sol.t_f_s > self.t_terminal + 2.0 * self.resolve_period)
            self.site_plan = (t_s, aim, sol) if ok else None
            return ok
        return (lambda d, left_kg: np.ones(np.shape(d), bool)), verify, self.divert_checks

    def _resolve(self, t_s, r, v, g, mass_kg):
        first, self.t_tried = self.t_tried == -math.inf, t_s
        t_go = self.t_f_abs - t_s
        if self.solution is not None and t_go <= self.t_terminal + self.resolve_period:
            return  # keep the plan through to the terminal phase
        sol = self._plan(t_s, r, v, g, mass_kg, None, first)
        if not sol.ok:
            self.failures += 1
            sol = self._plan(t_s, r, v, g, mass_kg, self.relaxed_N, first)
            self.relaxed += sol.ok
        self.solution = sol if sol.ok else None
        if sol.ok:
            self.t_plan, self.t_f_abs = t_s, t_s + sol.t_f_s

    def _plan(self, t_s, r, v, g, mass_kg, relaxed_N, first):
        """The remaining time if the last plan still has some, else (or if that is infeasible) a
        search of the final time: over Eq. 31's bounds at the first tick, over [t_min, 1.5 t_go +
        10 s] after (t_go of the last plan, or ZEM/ZEV's when there is none)."""
        P, aim = self.problem, (self.aim_r, self.aim_v, g)
        t_go = self.t_f_abs - t_s if self.solution is not None else zem_zev_time_to_go(r, v, self.aim_r, g)
        if self.solution is not None:
            sol = P.solve(t_go, r, v, mass_kg, *aim, relaxed_N)
            self.solve_times.append(sol.solve_time_s)
            if sol.ok:
                return sol
        t_lo, t_hi = P.time_bounds(v, mass_kg, relaxed_N)
        t_hi = min(t_hi, 600.0) if first else 1.5 * t_go + 10.0
        sol, tried = P.solve_free_time(r, v, mass_kg, *aim, t_lo, t_hi, self.search_tol, relaxed_N)
        self.solve_times += [s.solve_time_s for s in tried]
        return sol

    def step(self, t_s, s):
        cmd = super().step(t_s, s)
        times = self.solve_times
        cmd.telemetry.update(solves=float(len(times)), solve_failures=float(self.failures),
                             relaxed_plans=float(self.relaxed), fallback_s=self.fallback_s,
                             solve_time_mean_s=float(np.mean(times)) if times else 0.0,
                             solve_time_max_s=max(times, default=0.0))
        return cmd

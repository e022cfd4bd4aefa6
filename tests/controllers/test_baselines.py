"""The classic terminal-guidance baselines (controllers/baselines): each law against its own
definition by independent integration, then each law on each vehicle in the plant."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mjlander import scenario
from mjlander.sim.simulation import Simulation
from mjlander_controllers.baselines import laws

G = 1.62  # lunar surface gravity [m/s^2]
R0, V0 = np.array([300.0, -120.0, 1000.0]), np.array([15.0, 4.0, -25.0])
R_T, V_T = np.array([0.0, 0.0, 10.0]), np.array([0.0, 0.0, -0.7])


def _fly(accel, t_f: float):
    """Closed loop of a flat-planet double integrator, law(t, r, v) = engine acceleration."""
    def rhs(t, x):
        return np.concatenate([x[3:6], accel(t, x[:3], x[3:6]) + G * laws.GRAVITY_DIR,
                               [float(np.sum(accel(t, x[:3], x[3:6]) ** 2))]])
    return solve_ivp(rhs, (0.0, t_f * (1 - 1e-6)), np.concatenate([R0, V0, [0.0]]), rtol=1e-11,
                     atol=1e-9, dense_output=True)


@pytest.mark.parametrize("t_f", [40.0, 60.0, 90.0])
def test_zem_zev_at_fixed_time_meets_the_aim_state(t_f):
    sol = _fly(lambda t, r, v: laws.zem_zev_accel(r, v, R_T, V_T, G, t_f - t), t_f)
    np.testing.assert_allclose(sol.y[:3, -1], R_T, atol=1e-3)
    np.testing.assert_allclose(sol.y[3:6, -1], V_T, atol=1e-3)


def test_zem_zev_time_to_go_minimises_the_control_energy():
    """For a rest target the quartic's root is the free final time of least int |a|^2 dt."""
    global R_T, V_T
    saved = R_T, V_T
    R_T, V_T = np.zeros(3), np.zeros(3)
    try:
        t_star = laws.zem_zev_time_to_go(R0, V0, R_T, G)
        cost = {k: _fly(lambda t, r, v, T=t_star * k: laws.zem_zev_accel(r, v, R_T, V_T, G, T - t),
                        t_star * k).y[6, -1] for k in (0.9, 1.0, 1.1)}
    finally:
        R_T, V_T = saved
    assert cost[1.0] < cost[0.9] and cost[1.0] < cost[1.1]


@pytest.mark.parametrize("j_t", [0.0, -0.15])
def test_polynomial_meets_position_velocity_acceleration_and_the_target_jerk(j_t):
    t_f = laws.polynomial_time_to_go(R0[2], V0[2], R_T[2], V_T[2], 0.0, j_t)
    assert 10.0 < t_f < 500.0
    law = lambda t, r, v: laws.polynomial_accel(r, v, R_T, V_T, np.zeros(3), G, t_f - t)  # noqa: E731
    sol = _fly(law, t_f)
    np.testing.assert_allclose(sol.y[:3, -1], R_T, atol=1e-3)
    np.testing.assert_allclose(sol.y[3:6, -1], V_T, atol=1e-3)
    # total acceleration along the flown path: 0 at the gate, its slope there the target jerk
    ts = t_f * np.array([0.97, 0.98, 0.99])
    a_z = [law(t, sol.sol(t)[:3], sol.sol(t)[3:6])[2] - G for t in ts]
    quad = np.polyfit(ts, a_z, 2)
    assert abs(np.polyval(quad, t_f)) < 1e-3
    assert np.polyval(np.polyder(quad), t_f) == pytest.approx(j_t, abs=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["baseline_peregrine_zem_zev", "baseline_peregrine_polynomial",
                                  "baseline_canuto4000_zem_zev", "baseline_canuto4000_polynomial"])
def test_law_lands_the_vehicle_at_the_site(name):
    sc = scenario.load(name)
    report = Simulation(sc, seed=0).run().report
    assert report["outcome"] == "landed", report["reason"]
    td = report["touchdown"]
    params = sc.controller.params
    # within 5 m of the site: the laws aim at it (the start is 300 m to 3.5 km away)
    lat0, lon0 = np.radians([params["target_latitude_deg"], params["target_longitude_deg"]])
    lat, lon = np.radians([td["latitude_deg"], td["longitude_deg"]])
    radius = np.linalg.norm(td["r_pci_m"])
    assert radius * np.hypot(lat - lat0, (lon - lon0) * np.cos(lat0)) < 5.0

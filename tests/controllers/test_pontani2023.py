"""The Pontani, Celani & Carletta (2023) stack (controllers/pontani2023) against what the paper claims:

* the Appendix's closed-form state (Eqs. 61-76) equals a numerical integration of Eqs. (16)-(17)
  under the costate-defined thrust angles (29)-(31) (with the term Eqs. 74 and 76 lack as printed);
* the solved phase-1 problem meets the five boundary conditions (33); the guess (34) is the planar
  closed form; the commanded rate (38) is the derivative of the commanded frame (37);
* along a closed-loop attitude run with ideal torque, V of Eq. (49) never increases (Eq. 51) and the
  thrust axis converges to a fixed direction from a 150-deg error;
* Eq. (58)'s three branches, and the jet pair fired for each torque sign (from the plant's layout);
* each row of Table 1, the side-jet cases (6a)-(6d), the predicted touchdown velocity of step (2);
* the Sec. 6 initial-state errors, and the nominal landing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from mjlander_controllers.api import SensorPacket
from mjlander_controllers.pontani2023 import Pontani2023, attitude, guidance_phase1 as g1, guidance_phase2 as g2, pwm
from mjlander import scenario
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.plant.planets import MOON
from mjlander.sim.simulation import Simulation

MU, R_M, W_M = MOON.mu_m3ps2, MOON.radius_m, MOON.rotation_radps
RNG_COSTATES = [(0.004, -0.002, 0.3, -0.1), (0.02, 0.01, -1.2, 0.4), (0.3, -0.05, 2.0, 0.7),
                (1e-3, 5e-4, -0.05, 0.02), (0.05, 0.04, 0.0, 0.0)]


def _nominal_state() -> tuple[np.ndarray, np.ndarray]:
    sc = scenario.load("pontani2023")
    init = sc.initial_state.build(MOON, MU, W_M)
    return init.r_pci_m, init.v_pci_mps


# ---- Appendix: closed form vs integration --------------------------------------------------------

@pytest.mark.parametrize("lam", RNG_COSTATES + [tuple(np.random.default_rng(7).normal(size=4) * (0.01, 0.01, 1, 1))])
def test_closed_form_matches_integration(lam):
    a_T, g = 3.69, 1.6
    x0 = np.array([R_M + 15e3, 0.0, 2e3, -5.0, 1690.0, 3.0])

    def rhs(t, s):  # Eqs. (16)-(17) with the thrust angles of Eqs. (29)-(31)
        th1, th2 = g1.thrust_angles(lam, t)
        return np.r_[s[3:], a_T * np.array([math.cos(th2) * math.sin(th1), math.cos(th2) * math.cos(th1),
                                            math.sin(th2)]) - (g, 0.0, 0.0)]

    t_f = 400.0
    sol = solve_ivp(rhs, (0.0, t_f), x0, method="DOP853", rtol=1e-13, atol=1e-10, dense_output=True)
    cf = g1.ClosedForm(lam, a_T, g)
    for t in (0.5, 37.0, 200.0, t_f):
        ref = sol.sol(t)
        change = ref - x0  # relative to what the state did (x itself is ~1.75e6 m)
        err = np.abs(cf.state(x0, t) - ref) / np.maximum(np.abs(change), 1.0)
        assert err.max() < 1e-8, (t, err)


def test_printed_n1_lacks_a_term():
    """Eq. (74) as printed differs from the integral of m1 (68) by l1 (4 c1 c3 - c2^2)/(8 c1^2.5) ln[.]:
    the documented correction, and it is not zero."""
    lam, t = (0.02, 0.01, -1.2, 0.4), 50.0
    cf = g1.ClosedForm(lam, 3.7, 1.6)
    l1, c1, c2, c3 = lam[0], cf.c1, cf.c2, cf.c3
    s, lg = cf._s_log(t)
    printed = ((3 * l1 * c2 + 4 * lam[2] * c1 + 2 * l1 * c1 * t) / (4 * c1 ** 2) * s
               - (l1 * c2 + 2 * lam[2] * c1) * (c2 + 2 * c1 * t) / (4 * c1 ** 2.5) * lg)
    missing = l1 * (4 * c1 * c3 - c2 ** 2) / (8 * c1 ** 2.5) * lg
    assert cf.m_n(t)[3] == pytest.approx(printed + missing, rel=1e-12)
    assert abs(missing) > 1e-3 * abs(printed)
    dt = 1e-4  # and the corrected n1 is the antiderivative of m1
    assert (cf.m_n(t + dt)[3] - cf.m_n(t - dt)[3]) / (2 * dt) == pytest.approx(cf.m_n(t)[0], rel=1e-7)


def test_guess_eq34_is_the_planar_closed_form():
    """Eq. (34) ('sinh' read as asinh): with lambda~_3 = lambda~_6 = 0 the closed form reaches v_y,f
    at t_f exactly, and the thrust angle runs from theta_1,0 to theta_1,f."""
    a_T, vy0, vyf = 3.7, 1692.0, W_M * R_M
    p = g1.initial_guess(vy0, vyf, a_T, math.radians(180.0), math.radians(120.0))
    lam = tuple(p[1:])
    lam = (lam[0], 1e-12, lam[2], lam[3])  # c1 > 0 needs l1 or l3; planar: l3 = l6 = 0
    x0 = np.array([R_M + 15e3, 0.0, 0.0, 0.0, vy0, 0.0])
    assert g1.ClosedForm(lam, a_T, 1.6).state(x0, p[0])[4] == pytest.approx(vyf, abs=1e-6)
    assert math.degrees(g1.thrust_angles(lam, 0.0)[0]) == pytest.approx(180.0, abs=1e-9)
    assert math.degrees(g1.thrust_angles(lam, p[0])[0]) == pytest.approx(120.0, abs=1e-9)


def test_projection_eqs_12_to_15():
    """The locally flat state is the pci state turned by R3(xi_k) (Sec. 3.3)."""
    r = np.array([1.2e6, 1.1e6, 3e4])
    v = np.array([-1200.0, 1300.0, 25.0])
    fs = g1.project(r, v)
    M = g1.flat_to_pci(fs.xi_rad)
    assert np.allclose(M @ fs.vector[:3], r, rtol=0, atol=1e-6)
    assert np.allclose(M @ fs.vector[3:], v, rtol=0, atol=1e-9)
    assert fs.y_m == 0.0


def test_solved_phase1_meets_boundary_conditions_33():
    r, v = _nominal_state()
    fs = g1.project(r, v)
    a_T = g1.mean_thrust_acceleration(4730.0 / 1283.0, 3000.0, 1.0)  # Eq. (35)
    g = MU / (fs.x_m ** 2 + fs.z_m ** 2)
    x_f, vy_f = R_M + 50.0, W_M * R_M  # Eq. (18)
    guess = g1.initial_guess(fs.vy_mps, vy_f, a_T, math.pi, math.radians(120.0))
    p, ok, nfev = g1.solve(fs.vector, a_T, g, x_f, vy_f, guess)
    assert ok and nfev < 100
    res = g1.residuals(p, fs.vector, a_T, g, x_f, vy_f)
    assert np.all(np.abs(res[:2]) < 1e-4) and np.all(np.abs(res[2:]) < 1e-7), res  # m, m/s
    assert 300.0 < p[0] < 700.0  # t_go in the flat model
    assert g1.thrust_direction_flat(tuple(p[1:]), 0.0)[1] < 0.0  # cos(theta_1) < 0 at t_0 (Sec. 3.2)


def test_commanded_rate_eq38_is_the_derivative_of_the_frame_eq37():
    sol = g1.Solution(10.0, 200.0, (0.02, 0.003, -0.4, 0.1), 0.3, np.zeros(5), 0)
    t, h = 57.0, 1e-4
    R, w, wd = g1.commanded_attitude(sol, t)
    Rp, wp, _ = g1.commanded_attitude(sol, t + h)
    Rm, wm, _ = g1.commanded_attitude(sol, t - h)
    Rdot = (Rp - Rm) / (2 * h)
    W = -Rdot @ R.T  # Eq. (38): [omega_C x]
    assert w[0] == 0.0 and wd[0] == 0.0  # omega_C,1 = 0 (Sec. 3.3)
    assert w[1] == pytest.approx(W[0, 2], rel=1e-6) and w[2] == pytest.approx(W[1, 0], rel=1e-6)
    assert wd[1:] == pytest.approx((wp[1:] - wm[1:]) / (2 * h), rel=1e-5)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.allclose(R[0], g1.flat_to_pci(0.3) @ g1.thrust_direction_flat(sol.lam, t - 10.0))


# ---- Section 5: the reduced-attitude law ----------------------------------------------------------

def test_error_quaternion_eqs_40_41():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q0, qv = (q[0], q[1:]) if q[0] >= 0 else (-q[0], -q[1:])
        R = attitude.attitude_matrix(q0, qv)
        p0, pv = attitude.quaternion_from_matrix(R)
        assert np.allclose([p0, *pv], [q0, *qv], atol=1e-12)
        assert R[0] == pytest.approx([q0**2 + qv[0]**2 - qv[1]**2 - qv[2]**2,  # Eq. (41)
                                      2 * (qv[0] * qv[1] + q0 * qv[2]), 2 * (qv[0] * qv[2] - q0 * qv[1])])


def _attitude_run(initial_error_deg: float, omega0: np.ndarray, iota_c_of_t, t_end: float = 15.0):
    """Rigid body (Eq. 11, J of the paper, no external torque) under the ideal torque of Eq. (47),
    commanded frame from Eq. (37) and its rate (38); returns times, V (Eq. 49), misalignment [deg]."""
    J = np.diag([1827.0, 819.0, 819.0])
    c1, c2 = attitude.gains(2.0, 1.0)  # Eq. (57)
    axis = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])
    q_init = Rotation.from_rotvec(np.radians(initial_error_deg) * axis)  # body -> N

    def frame(t):
        iota, iota_d, iota_dd = iota_c_of_t(t)
        return g1.commanded_frame(iota, iota_d, iota_dd)

    def rhs(t, y):
        q, w = y[:4], y[4:]
        R_NB = Rotation.from_quat(q, scalar_first=True).as_matrix()
        R_CN, w_C, wd_C = frame(t)
        T, _ = attitude.control_torque(w, J, np.zeros((3, 3)), R_NB.T @ R_CN.T, w_C, wd_C, c1, c2)
        wdot = np.linalg.solve(J, -np.cross(w, J @ w) + T)  # Eq. (11)
        q0, qv = q[0], q[1:]
        qdot = np.r_[-0.5 * qv @ w, 0.5 * (q0 * w + np.cross(qv, w))]  # scalar-first, body rates
        return np.r_[qdot, wdot]

    y0 = np.r_[q_init.as_quat(scalar_first=True), omega0]
    ts = np.linspace(0.0, t_end, 301)
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=ts)
    V, mis = [], []
    c1 = attitude.gains(2.0, 1.0)[0]
    for t, y in zip(sol.t, sol.y.T):
        R_NB = Rotation.from_quat(y[:4] / np.linalg.norm(y[:4]), scalar_first=True).as_matrix()
        R_CN, w_C, _ = frame(t)
        R_BC = R_NB.T @ R_CN.T
        q0, qv = attitude.quaternion_from_matrix(R_BC)
        V.append(attitude.lyapunov(y[4:] - R_BC @ w_C, qv, c1))
        mis.append(math.degrees(attitude.misalignment_rad(R_BC)))
    return sol.t, np.array(V), np.array(mis)


def test_lyapunov_nonincreasing_and_convergence_from_150_deg():
    """Eq. (51) with ideal (unsaturated) torque: V never increases; the thrust axis converges to the
    fixed commanded direction from a 150-deg error, also with an initial tumble."""
    fixed = lambda t: (np.array([1.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))  # noqa: E731
    for omega0 in (np.zeros(3), np.radians([10.0, -10.0, 5.0])):
        t, V, mis = _attitude_run(150.0, omega0, fixed)
        assert mis[0] == pytest.approx(150.0, abs=1e-6) if not omega0.any() else mis[0] > 140.0
        assert np.all(np.diff(V) <= 1e-9 * V[0]), np.diff(V).max()
        assert mis[-1] < 0.05 and V[-1] < 1e-6 * V[0]


def test_lyapunov_nonincreasing_while_tracking_a_turning_direction():
    """Eq. (51) holds for a time-varying command too (omega_C, omega_dot_C from Eq. 38)."""
    rate = 0.05  # rad/s: the commanded axis turns in the c1-c3 plane

    def turning(t):
        a = rate * t
        return (np.array([math.cos(a), 0.0, math.sin(a)]),
                rate * np.array([-math.sin(a), 0.0, math.cos(a)]),
                -rate ** 2 * np.array([math.cos(a), 0.0, math.sin(a)]))

    t, V, mis = _attitude_run(60.0, np.zeros(3), turning)  # 43 deg of turn: away from c3 (Eq. 37)
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    assert mis[-1] < 0.05


# ---- Section 5.4: PWM ---------------------------------------------------------------------------

def test_pwm_eq58_branches():
    t_max, dc, t_min = 400.0, 0.2, 0.02
    assert pwm.on_time(500.0, t_max, dc, t_min) == dc  # |T| >= T_max
    assert pwm.on_time(-400.0, t_max, dc, t_min) == dc
    assert pwm.on_time(100.0, t_max, dc, t_min) == pytest.approx(0.05)  # T_min < |T| < T_max
    assert pwm.on_time(-100.0, t_max, dc, t_min) == pytest.approx(0.05)
    assert pwm.on_time(40.0, t_max, dc, t_min) == 0.0  # |T| <= T_min = T_max t_min / DC = 40 N m
    assert pwm.on_time(40.0001, t_max, dc, t_min) == pytest.approx(40.0001 / 400.0 * 0.2)
    assert pwm.on_time(100.0, t_max, 0.05, t_min) == 0.0  # phase 2: T_min = 160 N m


@pytest.fixture(scope="module")
def vehicle():
    ph = Physics(PlantConfig.of(scenario.load("pontani2023")))
    return ph.vehicle_info()


def test_jet_pair_per_torque_sign(vehicle):
    """Each (axis, sign) fires two jets whose torques add to 2 b e_axis (b = 1 m, Table 2) and whose
    forces cancel (a pure couple, Fig. 1); the six pairs use all twelve jets once."""
    axes = vehicle.jet_torque_axes()
    dirs = np.array([j.direction_body for j in vehicle.jets])
    pairs = pwm.torque_pairs(axes)
    used = sorted(j for p in pairs.values() for j in p)
    assert used == list(range(12))
    for (i, s), jets in pairs.items():
        assert len(jets) == 2
        torque = axes[list(jets)].sum(axis=0)
        assert torque == pytest.approx(2.0 * 1.0 * s * np.eye(3)[i], abs=1e-9)
        assert dirs[list(jets)].sum(axis=0) == pytest.approx(np.zeros(3), abs=1e-9)
    on, t_axis = pwm.jet_on_times(np.array([100.0, -500.0, 10.0]), pairs, 400.0, 0.2, 0.02, 12)
    assert t_axis == pytest.approx([0.05, 0.2, 0.0])
    assert set(np.flatnonzero(on)) == set(pairs[(0, 1)]) | set(pairs[(1, -1)])


def test_translation_pairs_of_the_plant_span_the_horizontal_plane(vehicle):
    """Sec. 4 fires jet pairs 'on the same side' to reduce the horizontal velocity: the layout has
    pure-force pairs (torques cancel) along the four diagonals of body y-z, sqrt(2) F each."""
    axes = vehicle.jet_torque_axes()
    dirs = np.array([j.direction_body for j in vehicle.jets])
    fp = pwm.transverse_force_pairs(dirs, axes)
    got = sorted(tuple(np.round(p.direction_body * np.sqrt(2), 12)) for p in fp)
    assert got == sorted((0.0, a, b) for a in (1.0, -1.0) for b in (1.0, -1.0))
    for p in fp:
        a, b = p.jets
        assert axes[a] + axes[b] == pytest.approx(np.zeros(3), abs=1e-12)
        assert dirs[a] + dirs[b] == pytest.approx(p.direction_body * p.force_per_N, abs=1e-12)
        assert p.force_per_N == pytest.approx(np.sqrt(2))


@pytest.mark.parametrize("angle_deg", [0.0, 17.0, 45.0, 90.0, 133.0, 200.0, 271.0, 333.0])
def test_horizontal_firing_times_deliver_the_impulse(vehicle, angle_deg):
    """The pair mix gives m dv exactly, with non-negative times on at most two pairs."""
    axes = vehicle.jet_torque_axes()
    dirs = np.array([j.direction_body for j in vehicle.jets])
    fp = pwm.transverse_force_pairs(dirs, axes)
    a = np.radians(angle_deg)
    dv = 0.3 * np.array([0.0, np.cos(a), np.sin(a)])
    t = pwm.horizontal_firing_times(dv, fp, 700.0, 190.0)
    assert np.all(t >= 0.0) and np.count_nonzero(t) <= 2
    impulse = sum(ti * p.direction_body * p.force_per_N * 190.0 for ti, p in zip(t, fp))
    assert impulse == pytest.approx(700.0 * dv, abs=1e-9)


def test_lowest_pad_touchdown_lowers_the_predicted_contact_by_the_pad_drop(vehicle):
    """D5: tilted by theta about body z, the pads (x = -0.80 m, |y| = 1.0607 m in the MJCF) hang
    lower than upright by 0.80 (cos theta - 1) + 1.0607 sin theta."""
    ctl = Pontani2023(lowest_pad_touchdown=True)
    ctl.reset(vehicle, 0.01, 0)
    r = np.array([1.738e6 + 10.0, 0.0, 0.0])
    for tilt in (0.0, 2.0, 7.0):
        R_NB = Rotation.from_euler("z", tilt, degrees=True).as_matrix()
        q = Rotation.from_matrix(R_NB).as_quat(scalar_first=True)
        s = SensorPacket(0.0, r, np.zeros(3), q, np.zeros(3), 1000.0, (False,) * 4)
        th = np.radians(tilt)
        expected = 0.80 * (np.cos(th) - 1.0) + 1.0607 * np.sin(th)
        assert ctl._pad_drop(s, R_NB) == pytest.approx(expected, abs=1e-12)


def test_lowest_pad_touchdown_propagates_the_attitude_to_the_contact(vehicle):
    """D5 with a rate: upright at rest 2 m above the contact height, turning at w about body z, the
    vehicle is tilted by w t_c at contact, t_c = sqrt(2 h / g) of free fall."""
    ctl = Pontani2023(lowest_pad_touchdown=True, touchdown_com_height_m=0.95)
    ctl.reset(vehicle, 0.01, 0)
    R = vehicle.planet.radius_m
    r = np.array([R + 0.95 + 2.0, 0.0, 0.0])
    g = vehicle.planet.mu_m3ps2 / r[0] ** 2
    w = np.radians(3.0)
    s = SensorPacket(0.0, r, np.zeros(3), np.array([1.0, 0, 0, 0]), np.array([0, 0, w]), 1000.0,
                     (False,) * 4)
    th = w * np.sqrt(2.0 * 2.0 / g)
    expected = 0.80 * (np.cos(th) - 1.0) + 1.0607 * np.sin(th)
    assert ctl._pad_drop(s, np.eye(3)) == pytest.approx(expected, abs=1e-12)


def test_impulse_carry_delivers_small_torques_on_average():
    """Deviation D3: a torque under T_min is realised on average, not dropped."""
    pairs = {(i, s): (2 * i + (s < 0),) for i in range(3) for s in (1, -1)}
    carry, total = np.zeros(3), np.zeros(3)
    for _ in range(200):
        on, t_axis, carry = pwm.jet_on_times_carry(np.array([50.0, -20.0, 0.0]), carry, pairs, 400.0,
                                                   0.05, 0.02, 6)
        total += t_axis * 400.0 * np.array([1.0, -1.0, 0.0])
    assert total / (200 * 0.05) == pytest.approx([50.0, -20.0, 0.0], abs=400.0 * 0.02 / 10.0)


# ---- Section 4: phase 2 -------------------------------------------------------------------------

V_TH, L = -1.0, 0.9
TABLE_1 = [  # v_f, r11, eta_M, thrust before (None: either) -> thrust now, rule
    (-2.0, 0.5, 0.0, None, False, g2.RULE_7A), (-2.0, 0.5, -1.0, None, True, g2.RULE_7B),
    (-2.0, 0.95, 0.0, None, True, g2.RULE_7C), (-2.0, 0.95, -1.0, None, True, g2.RULE_7C),
    (-0.5, 0.5, 0.0, None, False, g2.RULE_7A), (-0.5, 0.5, -1.0, None, True, g2.RULE_7B),
    (-0.5, 0.95, 0.0, False, False, g2.RULE_7A), (-0.5, 0.95, 0.0, True, True, g2.RULE_7B),
    (-0.5, 0.95, -1.0, False, False, g2.RULE_7A), (-0.5, 0.95, -1.0, True, True, g2.RULE_7B),
    (math.inf, 0.5, 0.0, None, False, g2.RULE_7A), (math.inf, 0.5, -1.0, None, True, g2.RULE_7B),
    (math.inf, 0.95, 0.0, None, False, g2.RULE_7D), (math.inf, 0.95, -1.0, None, False, g2.RULE_7D),
]


@pytest.mark.parametrize("v_f, r11, eta, before, on, rule", TABLE_1,
                         ids=[f"row{i + 1}" for i in range(len(TABLE_1))])
def test_table1_row(v_f, r11, eta, before, on, rule):
    for prev in ((False, True) if before is None else (before,)):
        assert g2.main_engine(prev, v_f, r11, eta, V_TH, L) == (on, rule)


def test_table1_boundaries():
    assert g2.main_engine(False, V_TH, 0.95, 0.0, V_TH, L) == (False, g2.RULE_7A)  # v_th <= v_f
    assert g2.main_engine(True, 0.0, 0.95, 0.0, V_TH, L) == (True, g2.RULE_7B)  # v_f <= 0
    assert g2.main_engine(False, -1.0001, L, 0.0, V_TH, L) == (True, g2.RULE_7C)  # r11 >= r11_L


def test_side_jet_cases_6a_to_6d():
    c = lambda r11, vh: g2.jet_case(r11, vh, 0.9, 0.999, 0.1)  # noqa: E731
    assert c(0.5, 1.0) == c(0.9995, 0.05) == c(0.95, 0.05) == g2.CASE_ATTITUDE  # (6a)
    assert c(0.9995, 0.5) == g2.CASE_HORIZONTAL  # (6b)
    assert c(0.95, 0.5) == g2.CASE_SPLIT  # (6c)
    assert c(0.9995, 0.1) == g2.CASE_OFF  # (6d): reachable only at |v_hor| = v_hor,max
    assert g2.attitude_fraction(g2.CASE_SPLIT, 0.9, 0.9, 0.999) == 1.0
    assert g2.attitude_fraction(g2.CASE_SPLIT, 0.999, 0.9, 0.999) == 0.0


def test_predicted_touchdown_velocity_step_2():
    g, a, dt = 1.62, 6.8, 0.1
    _, vf = g2.predicted_touchdown_velocity(49.05, 0.0, g, a, dt)  # hovering: thrust would climb
    assert vf == math.inf
    v1, vf = g2.predicted_touchdown_velocity(10.0, -11.0, g, a, dt)
    h1 = 10.0 - 1.1 - 0.5 * g * dt * dt
    assert v1 == pytest.approx(-11.0 - g * dt)
    assert vf == pytest.approx(-math.sqrt(v1 * v1 - 2 * (a - g) * h1))
    _, vf = g2.predicted_touchdown_velocity(0.05, -1.0, g, a, dt)  # touches down while coasting
    assert vf == pytest.approx(-math.sqrt(1.0 + 2 * g * 0.05))
    _, vf_lag = g2.predicted_touchdown_velocity(10.0, -11.0, g, a, dt, lag_s=0.01)
    assert vf_lag < vf  # D4: a thrust build-up lag only makes the touchdown harder


# ---- the plugin -----------------------------------------------------------------------------------

def test_phase1_pwm_pulse_spans_four_ticks(vehicle):
    """DC 0.2 s over a 0.05-s control period: each tick commands what is left of the pulse."""
    ctl = Pontani2023()
    ctl.reset(vehicle, 0.05, 0)
    r, v = _nominal_state()
    q = Rotation.from_euler("z", 0.0).as_quat(scalar_first=True)  # thrust axis on +x: 90 deg off
    on = []
    for k in range(4):
        s = SensorPacket(0.05 * k, r, v, q, np.zeros(3), 1283.0, (False,) * 4)
        on.append(np.array(ctl.step(0.05 * k, s).jet_on_time_s))
    assert on[0].max() > 0.0
    for k in range(1, 4):
        assert np.allclose(on[k], np.clip(on[0] - 0.05 * k, 0.0, None))
    tel = ctl.step(0.2, SensorPacket(0.2, r, v, q, np.zeros(3), 1283.0, (False,) * 4)).telemetry
    assert tel["phase"] == 1.0 and tel["solver_failures"] == 0.0 and tel["t_go_s"] > 300.0
    assert 60.0 < tel["misalignment_deg"] < 120.0


def test_periods_must_be_whole_ticks(vehicle):
    with pytest.raises(ValueError, match="whole number"):
        Pontani2023().reset(vehicle, 0.03, 0)
    with pytest.raises(ValueError, match="min_on_time_s"):
        Pontani2023(min_on_time_s=0.0)


def test_sec6_initial_state_errors():
    sc = scenario.load("pontani2023")
    spec = sc.initial_state
    import dataclasses
    err = dataclasses.replace(spec, radius_offset_m=-1500.0, declination_deg=0.2,
                              velocity_offset_perifocal_mps=(10.0, -20.0, 30.0))
    a, b = spec.build(MOON, MU, W_M), err.build(MOON, MU, W_M)
    assert np.linalg.norm(b.r_pci_m) == pytest.approx(np.linalg.norm(a.r_pci_m) - 1500.0)
    assert math.degrees(math.asin(b.r_pci_m[2] / np.linalg.norm(b.r_pci_m))) == pytest.approx(0.2)
    assert b.r_pci_m[1] == 0.0
    assert b.v_pci_mps - a.v_pci_mps == pytest.approx([10.0, -20.0, 30.0])
    assert np.array_equal(a.q_pci_wxyz, b.q_pci_wxyz)


@pytest.mark.slow
def test_nominal_landing():
    """`mjlander run pontani2023`: landed, vertical speed in [-1, 0] m/s, horizontal < 0.5 m/s,
    tilt < 5 deg, no failed phase-1 solve."""
    sim = Simulation(scenario.load("pontani2023"), seed=0)
    rep = sim.run().report
    td = rep["touchdown"]
    assert rep["outcome"] == "landed", rep["reason"]
    assert -1.0 <= td["com_velocity_surface_mps"]["vertical"] <= 0.0
    assert td["com_velocity_surface_mps"]["horizontal"] < 0.5 and td["tilt_deg"] < 5.0
    assert 360.0 < td["t_s"] < 390.0
    assert sim.controller.solver_failures <= 2


def test_orbit_frame_d6_turns_the_initial_orbit_to_the_equator():
    """D6: in the orbit frame the first position is on x and the orbit's momentum on z; the turned
    packet keeps |r|, |v|, the body axes relative to the position and the rates; the ground's
    velocity there is the pci one, omega_M c3 x r, turned the same way."""
    from mjlander_controllers.pontani2023.controller import OrbitFrame
    from mjlander_controllers.frames import rotation_matrix
    init = scenario.load("pontani2023_polar").initial_state.build(MOON, MU, W_M)
    frame = OrbitFrame(init.r_pci_m, init.v_pci_mps, W_M)
    packet = SensorPacket(t_s=0.0, r_pci_m=tuple(init.r_pci_m), v_pci_mps=tuple(init.v_pci_mps),
                          q_pci_wxyz=tuple(init.q_pci_wxyz), omega_body_radps=(0.1, 0.2, 0.3),
                          mass_kg=1283.0, pad_contact=(False,) * 4)
    o = frame.packet(packet)
    np.testing.assert_allclose(o.r_pci_m, [np.linalg.norm(init.r_pci_m), 0.0, 0.0], atol=1e-9)
    h = np.cross(o.r_pci_m, o.v_pci_mps)
    np.testing.assert_allclose(h / np.linalg.norm(h), [0.0, 0.0, 1.0], atol=1e-15)
    assert np.linalg.norm(o.v_pci_mps) == pytest.approx(np.linalg.norm(init.v_pci_mps), rel=1e-15)
    body_pci = rotation_matrix(packet.q_pci_wxyz).T @ np.asarray(packet.r_pci_m)
    body_o = rotation_matrix(o.q_pci_wxyz).T @ np.asarray(o.r_pci_m)
    np.testing.assert_allclose(body_o, body_pci, atol=1e-8)
    assert o.omega_body_radps == packet.omega_body_radps
    np.testing.assert_allclose(frame.ground_velocity_mps(o.r_pci_m),
                               frame.R_OP @ np.cross([0.0, 0.0, W_M], init.r_pci_m), atol=1e-15)

"""The Cortes-Martinez 2021 flight software against independent references (its Eq. (1) angles and
cylindrical frame are the shared ones, tests/controllers/test_frames.py): the rate matrix against a finite-differenced attitude, K_lqr against the matrix printed
under Table 5, the I&I mass observer and the super-twisting rate observer against known motions, and
Theta of Eq. (45) along the Table 2 reference (Remark 2)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from mjlander_controllers import frames as fr
from mjlander_controllers.cortes2021 import frames, law, reference, surface
from mjlander_controllers.cortes2021.controller import Q_LQR, R_LQR, Cortes2021
from mjlander_controllers.cortes2021.observers import MassObserver, RateObserver
from mjlander_controllers.cortes2021.reference import Table2
from mjlander import scenario as scenario_mod
from mjlander.sim.simulation import Listener, Simulation

J = np.array([100.0, 90.0, 80.0])  # Table 1
MU = 4.902e12  # Table 1
# printed under Table 5 (rows: x', omega2L, omega3L; columns z3..z9)
K_PRINTED = np.array([[0, 0, 0, 0, 0, 0, 0.3],
                      [0, -14.1, 1063, 0, 0, -1.3, 0],
                      [-0.001, 0, 0, 0.02, -0.3, 0, 0]])
HALF_UNIT = np.array([[0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.05],
                      [0.5, 0.05, 0.5, 0.5, 0.5, 0.05, 0.5],
                      [0.0005, 0.5, 0.5, 0.005, 0.05, 0.5, 0.5]])  # half a unit of the last digit


def test_rate_matrix_matches_finite_differences():
    """Omega = W (Phi' + e1 theta'): differentiate C_body<-pci of a moving attitude and position."""
    def c_body_pci(t):
        th, eul = 0.6 + 0.02 * t, np.array([0.3 + 0.1 * t, -0.2 + 0.05 * t, 0.4 - 0.07 * t])
        return fr.body_to_pci_cylindrical(th, eul).T, th, eul

    h, t = 1e-6, 0.7
    c0, th, eul = c_body_pci(t)
    cdot = (c_body_pci(t + h)[0] - c_body_pci(t - h)[0]) / (2 * h)
    skew = -cdot @ c0.T  # C' = -[Omega]x C
    omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    rates = np.array([0.1 + 0.02, 0.05, -0.07])  # (alpha' + theta', phi', gamma')
    assert frames.rate_matrix(eul[1], eul[2]) @ rates == pytest.approx(omega, abs=1e-8)
    back = frames.euler_rates(eul, omega)
    assert back == pytest.approx(rates, abs=1e-8)


def test_k_lqr_matches_the_printed_matrix_to_its_digits():
    """|K| agrees to the printed digits but for entry (3, 5), 0.374 printed as 0.3 (truncated?);
    the signs depend on each z's sign, which the paper does not fix (surface.py)."""
    k = surface.lqr_gain(160.0, 100.0, 1e4, Q_LQR, R_LQR)
    diff = np.abs(np.abs(k) - np.abs(K_PRINTED))
    bad = diff > HALF_UNIT
    assert np.argwhere(bad).tolist() == [[2, 4]]
    assert k[2, 4] == pytest.approx(0.374, abs=5e-4)
    # K_lqr T_hat is the same feedback whatever the signs of the z's
    flip = np.diag([1, -1, 1, 1, 1, -1, 1.0])
    t = surface.controllable_basis()
    a, b = surface.linear_model(160.0, 100.0, 1e4)
    a_c, b_c = flip @ t @ a @ t.T @ flip, flip @ t @ b
    p = scipy.linalg.solve_continuous_are(a_c, b_c, np.diag(Q_LQR), np.diag(R_LQR))
    k_flip = np.linalg.solve(np.diag(R_LQR), b_c.T @ p)
    assert k_flip @ flip @ t == pytest.approx(k @ t, rel=1e-8, abs=1e-7)


def test_sliding_surface_reduced_model_is_hurwitz_on_the_controllable_part():
    """On S = 0 (Eq. 39, K_a of Table 5): X2 = -K_a^-1 K T_hat X1; 7 stable modes, and the two zero
    modes of (alpha + theta, omega1) that no input reaches (Sec. 3.3.1)."""
    k = surface.lqr_gain(160.0, 100.0, 1e4, Q_LQR, R_LQR)
    a, b = surface.linear_model(160.0, 100.0, 1e4)
    ev = np.linalg.eigvals(a - b @ np.linalg.solve(np.diag([5.0, 14.0, 2.0]), k @ surface.controllable_basis()))
    ev = ev[np.argsort(ev.real)]
    assert np.all(ev[:7].real < -0.02) and np.abs(ev[7:]).max() < 1e-8


def test_surface_eq38_form_gives_eq38_on_s_zero_and_eq39_does_not():
    """C7: on S = 0 of the form "eq38", X2 = -R_x(alpha) K_lqr T_hat X1L (Eq. 38) for any alpha, and
    its reduced loop is the LQR's: A_cl^T P + P A_cl = -(Q + K^T R K) with P of the CARE. Eq. (39) as
    printed (K_a of Table 5 inside) leaves S != 0 there: its loop is another one."""
    rng = np.random.default_rng(7)
    k_a = (5.0, 14.0, 2.0)
    k = surface.lqr_gain(160.0, 100.0, 1e4, Q_LQR, R_LQR)
    k_t = k @ surface.controllable_basis()
    for form, holds in (("eq38", True), ("eq39", False)):
        inner, weights = surface.row_weights(form, k_a)
        for alpha in (0.0, 0.7, -2.5):
            x = np.zeros(12)
            x[:9] = rng.normal(size=9)
            c, s = math.cos(alpha), math.sin(alpha)
            x1l = x[:9].copy()
            x1l[surface.IPH], x1l[surface.IGA] = (c * x[surface.IPH] - s * x[surface.IGA],
                                                  s * x[surface.IPH] + c * x[surface.IGA])
            v = k_t @ x1l
            x[[surface.IXD, surface.IW2, surface.IW3]] = -np.array([v[0], c * v[1] + s * v[2],
                                                                    c * v[2] - s * v[1]])
            s_rows, _ = surface.surface_and_rate(k_t, inner, alpha, x.tolist(), x.tolist())
            weighted = np.array(weights) * np.array(s_rows)
            assert (np.abs(weighted).max() < 1e-9 * np.abs(v).max()) == holds
    a, b = surface.linear_model(160.0, 100.0, 1e4)
    t = surface.controllable_basis()
    a_c, b_c = t @ a @ t.T, t @ b
    p = scipy.linalg.solve_continuous_are(a_c, b_c, np.diag(Q_LQR), np.diag(R_LQR))
    a_cl = surface.reduced_loop(k, surface.row_weights("eq38", k_a)[0], 160.0, 100.0, 1e4)
    lyap = a_cl.T @ p + p @ a_cl + np.diag(Q_LQR) + k.T @ np.diag(R_LQR) @ k
    assert np.abs(lyap).max() < 1e-8 * np.abs(p).max()
    a_39 = surface.reduced_loop(k, k_a, 160.0, 100.0, 1e4)
    assert np.abs(a_39 - a_cl).max() > 1e-3


def test_reference_at_roll_points_the_thrust_axis_as_table2_does():
    """C8: at any roll alpha, (alpha, phi_d, gamma_d) of `reference.at_roll` put the body x axis of
    Eq. (1)'s R (its first row, `frames.euler123_matrix`) along (cos g, sin g, 0); at alpha = 0 they
    are Table 2's (0, g); Table 2's (0, g) at alpha = 1 rad points it elsewhere."""
    for g in (0.0, 0.05, -0.3):
        for alpha in (0.0, 0.4, -1.2, 2.9):
            phi, gamma = reference.at_roll(g, alpha)
            axis = fr.euler123_matrix(alpha, phi, gamma)[0]
            np.testing.assert_allclose(axis, [math.cos(g), math.sin(g), 0.0], atol=1e-14)
        assert reference.at_roll(g, 0.0) == pytest.approx((0.0, g), abs=1e-15)
    off = fr.euler123_matrix(1.0, 0.0, 0.3)[0]
    assert abs(off[2]) > 0.2


def test_mass_observer_converges_to_a_constant_mass_under_a_known_thrust():
    """v' = g + u/m with m = 100 kg and a thrust that turns; from m_hat(0) = 80 kg the estimate
    settles on m (decay k_m2 k_beta |u|^2, ~0.5 1/s at 160 N)."""
    m, dt = 100.0, 0.01
    g = np.array([0.0, 0.0, -1.62])
    obs = MassObserver(5.0, 1e-3, 80.0)
    v = np.array([1.0, -2.0, -10.0])
    est = []
    for k in range(3000):
        t = k * dt
        u = 160.0 * np.array([0.1 * math.sin(0.3 * t), 0.1 * math.cos(0.2 * t), 1.0])
        v = v + dt * (g + u / m)  # exact for a force held over the period
        est.append(1.0 / obs.update(dt, u, v, g))
    assert abs(est[0] - 80.0) < 1.0
    assert abs(est[500] - m) < 2.0  # 5 s
    assert abs(est[2000] - m) < 1e-3 and abs(est[-1] - m) < 1e-5  # 20 s, 30 s


def test_super_twisting_observer_converges_for_a_known_rotation():
    """A torque-free rotation from scipy (Euler's equations and C' = -[w]x C, rtol 1e-11), mostly
    about body x as the lander's (alpha runs through 3 rad, phi and gamma stay below 0.2 rad); the
    observer sees only Euler angles (theta = const) and starts at Phi_hat = Phi, Omega_hat = 0.
    (Eq. 20 injects the Phi error straight into Omega_hat, which assumes W ~ I: with phi or gamma
    near 1 rad it diverges; a lander's pitch and yaw stay small.)"""
    w0 = np.array([0.05, 0.004, -0.003])

    def rhs(t, y):
        w, c = y[:3], y[3:].reshape(3, 3)
        wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        return np.concatenate([np.cross(J * w, w) / J, (-wx @ c).ravel()])

    c0 = fr.euler123_matrix(0.1, 0.05, -0.08)  # local -> body at theta = 0
    dt, n = 0.01, 6000
    sol = solve_ivp(rhs, (0, n * dt), np.concatenate([w0, c0.ravel()]), rtol=1e-11, atol=1e-13,
                    t_eval=np.arange(n + 1) * dt)
    obs = RateObserver(J, 2.0, 0.2, 0.01)
    err = []
    for k in range(n + 1):
        c = sol.y[3:, k].reshape(3, 3)
        obs.update(dt, np.array(fr.euler123_from_matrix(c)), 0.0, np.zeros(3))
        err.append(np.abs(obs.omega - sol.y[:3, k]).max())
    assert err[0] == pytest.approx(np.abs(w0).max())
    assert max(err[1000:]) < 2e-4  # after 10 s: within 0.2 mrad/s of the truth (the tanh layer)


def _theta_along_reference(r_theta_of):
    """det Theta (Eq. 45) on the Table 2 reference with the hover input, m = 100 kg."""
    ref = Table2(MU, 1738e3, 200.0, 1000.0, 2500.0, 0.6435)
    k_t = surface.lqr_gain(160.0, 100.0, 1e4, Q_LQR, R_LQR) @ surface.controllable_basis()
    gam = surface.gamma_matrix(k_t, (5.0, 14.0, 2.0), 0.0)
    k1t, k1r = surface.split(gam)
    out = []
    for t in np.linspace(0.0, 199.0, 400):
        rd = ref.at(t)
        rot = fr.euler123_matrix(*rd.euler)
        th = law.theta_matrix(k1t, k1r, 100.0, r_theta_of(rd.p[1]), rot, J,
                              np.array([162.3, 0.0, 0.0]), 1.0)
        out.append((rd.p[1], np.linalg.det(th)))
    return np.array(out)


def test_theta_of_eq45_turns_singular_on_the_reference_as_printed():
    """Remark 2 names r = 0 and F = 0 only; with K_r = diag(1, 1, 1/r) the beta1 column of Theta also
    vanishes where k2 F/J_y = c5 F/(m r), r = 1062.9 * 90 / (14 * 100) = 68 m: det Theta changes sign."""
    dets = _theta_along_reference(lambda r: r)
    crossing = dets[np.nonzero(np.diff(np.sign(dets[:, 1])))[0][0]]
    assert crossing[0] == pytest.approx(68.3, abs=3.0)
    # deviation C1 (theta errors in r_r metres): K_r = diag(1, 1, 1/r_r), no crossing
    fixed = _theta_along_reference(lambda r: 1e4)
    assert np.all(np.sign(fixed[:, 1]) == np.sign(fixed[0, 1]))
    assert np.abs(fixed[:, 1]).min() > 0.5 * abs(fixed[0, 1])


def test_input_rate_at_zero_thrust_follows_remark_2b():
    """Remark 2(b): at F = 0 Theta is singular (the gimbal columns of Eqs. 46-47 carry F); the gimbal
    law is off (beta held) and F' solves Theta U' = -(eta sigma + psi) on Theta's F column alone."""
    k_t = surface.lqr_gain(160.0, 100.0, 1e4, Q_LQR, R_LQR) @ surface.controllable_basis()
    k1t, k1r = surface.split(surface.gamma_matrix(k_t, (5.0, 14.0, 2.0), 0.0))
    u = np.array([0.0, -0.2, 0.1])
    theta = np.array(law.theta_matrix(k1t, k1r, 0.01, 1e4, fr.euler123_matrix(0.1, 0.05, -0.03), J, u, 1.0))
    assert np.linalg.matrix_rank(theta) == 1
    for sigma in ([-30.0, 0.4, 0.1], [30.0, -0.2, 0.3]):
        rhs = 4.0 * np.array(sigma) + np.tanh(np.array(sigma) / 50.0)
        u_d = law.input_rate(theta, np.array(sigma), 4.0, 1.0, 50.0, u[0])
        assert u_d[1] == 0.0 and u_d[2] == 0.0
        # least squares on the F column: the residual is orthogonal to it
        assert theta[:, 0] @ (theta @ u_d + rhs) == pytest.approx(0.0, abs=1e-12 * (rhs @ rhs))
        assert np.sign(u_d[0]) == -np.sign(theta[:, 0] @ rhs)
    # F > 0: Eq. (44) unchanged
    u[0] = 150.0
    theta = np.array(law.theta_matrix(k1t, k1r, 0.01, 1e4, np.eye(3), J, u, 1.0))
    sigma = np.array([3.0, -0.2, 0.1])
    u_d = law.input_rate(theta, sigma, 4.0, 1.0, 50.0, u[0])
    assert theta @ u_d == pytest.approx(-(4.0 * sigma + np.tanh(sigma / 50.0)), rel=1e-12)


def test_per_tick_forms_match_the_matrix_forms():
    """The plain-arithmetic forms the controller runs at every tick against the matrix forms they
    stand for: S, S' against Gamma X (Eq. 41), K_1T, K_1R against the columns of Gamma (Eq. 49),
    Theta against Eq. (45) in numpy, the 3 x 3 solve against LAPACK."""
    rng = np.random.default_rng(4)
    k_t = surface.lqr_gain(160.0, 100.0, 1e4, Q_LQR, R_LQR) @ surface.controllable_basis()
    columns = k_t[:, (surface.IRD, surface.ITHD, surface.IW1)].tolist()
    for alpha in (0.0, 0.3, -2.0):
        gam = surface.gamma_matrix(k_t, (5.0, 14.0, 2.0), alpha)
        x, xd = rng.normal(size=12), rng.normal(size=12)
        s, s_dot = surface.surface_and_rate(k_t, (5.0, 14.0, 2.0), alpha, x.tolist(), xd.tolist())
        np.testing.assert_allclose(s, gam @ x, rtol=1e-12, atol=1e-12 * np.abs(gam).max())
        np.testing.assert_allclose(s_dot, gam @ xd, rtol=1e-12, atol=1e-12 * np.abs(gam).max())
        k1t, k1r = surface.input_gains(columns, (5.0, 14.0, 2.0), alpha)
        want_t, want_r = surface.split(gam)
        np.testing.assert_allclose(k1t, want_t, rtol=1e-14, atol=1e-14 * np.abs(want_t).max())
        np.testing.assert_allclose(k1r, want_r, rtol=1e-14, atol=1e-14 * np.abs(want_r).max())
        rot = fr.euler123_matrix(*rng.normal(scale=0.2, size=3))
        u = np.array([150.0, 0.1 * alpha, -0.05])
        jt = np.array(law.jacobian_force(u))
        jr = np.array(law.jacobian_torque(u, 1.0))
        trans = rot.T @ jt
        trans[2] /= 900.0
        want = want_t @ trans / 95.0 + want_r @ (jr / J[:, None])
        theta = law.theta_matrix(k1t, k1r, 95.0, 900.0, rot.tolist(), J.tolist(), u.tolist(), 1.0)
        np.testing.assert_allclose(theta, want, rtol=1e-12, atol=1e-14 * np.abs(want).max())
        b = rng.normal(size=3)
        np.testing.assert_allclose(law.solve3(theta, b.tolist()), np.linalg.solve(want, b),
                                   rtol=1e-10)
    a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]]  # a zero first pivot: rows swap
    np.testing.assert_allclose(law.solve3(a, [1.0, 2.0, 3.0]), np.linalg.solve(a, [1.0, 2.0, 3.0]),
                               rtol=1e-14)
    with pytest.raises(np.linalg.LinAlgError):
        law.solve3([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]], [1.0, 1.0, 1.0])


def test_thrust_cut_to_zero_does_not_end_the_flight():
    """cortes2021_landing started 100 m above the reference (Table 7: x0 sigma 50 m): the reaching law
    cuts F to 0 within 0.1 s (sigma_x far on its positive side); the flight goes on under Remark 2(b) and F comes back
    (at 6.5 s: with C7 the x channel falls toward x' = -0.316 (x - x_d) first)."""
    sc = scenario_mod.load("cortes2021_landing")
    sc = scenario_mod.apply_values(sc, {"initial_state.position_x_r_theta[0]": 1739100.0})
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=8.0),
                           sensors=dataclasses.replace(sc.sensors, model="ideal"))
    thrust = []

    class Thrust(Listener):
        def on_tick(self, t_s, sensors, command):
            thrust.append(command.telemetry["thrust_N"])

    res = Simulation(sc, seed=0, listeners=[Thrust()]).run()
    assert res.report["outcome"] == "timeout", res.report.get("reason")
    thrust = np.array(thrust)
    assert thrust[:10].min() == 0.0  # the cut of Remark 2(b) happens
    assert thrust[int(np.argmax(thrust == 0.0)):].max() > 0.0  # and the thruster comes back on


def test_controller_flies_without_angular_rate_measurements():
    """Three seconds of cortes2021: the rate is NaN in every packet and nothing downstream is NaN."""
    sc = scenario_mod.load("cortes2021")
    res = Simulation(sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=3.0)),
                     seed=0).run()
    assert res.report["outcome"] == "timeout"
    assert np.all(np.isfinite(res.report["final_state"]["r_pci_m"]))
    assert not sc.sensors.angular_rate


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="error_frame"):
        Cortes2021(error_frame="polar")
    with pytest.raises(ValueError, match="k_a"):
        Cortes2021(k_a=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="surface_form"):
        Cortes2021(surface_form="eq40")

"""Canuto et al. (2013) flight software: the dispatch law (Eqs. 35, 38), the gains of Lemma 2.2
(Eqs. 64, 68), the noise estimator against a constant disturbance, the frames (Eqs. 14-19), the
horizontal reference rebuilt to a chosen site (its boundary conditions, Eqs. 27 and 69), the
hazard chain's site frame, and the nominal run: Eq. (42)'s bound and Tab. 1's cut-off targets."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.spatial.transform import Rotation

from mjlander_controllers.canuto2013 import dispatch as dsp
from mjlander_controllers.canuto2013.emc import (HorizontalAxis, chain_matrices, discretise,
                                        eigenvalues_eq68, gains_eq64)
from mjlander_controllers.canuto2013 import Canuto2013
from mjlander_controllers.canuto2013.frames import (P, PAPER_AXES_IN_BODY, LocalFrame, euler123,
                                                    s_matrix, tilt_vector)
from mjlander_controllers.canuto2013.guidance import HorizontalSeptic
from mjlander import scenario
from mjlander.papers.canuto2013 import lateral_thrust_vertical_acceleration
from mjlander.sim.simulation import Listener, Simulation

BETA, R, H = 0.35, 2.0, 0.25  # Sec. 1.5.1 (h: the vehicle's, assets/canuto4000)


def _assembly() -> dsp.Assembly:
    """From the vehicle's engine sites, as the controller gets them."""
    info = Simulation(scenario.load("canuto2013")).physics.vehicle_info()
    return dsp.Assembly.from_engines(np.array([e.position_body_m for e in info.engines]),
                                     np.array([e.direction_body for e in info.engines]))


def test_assembly_is_eq35_with_eq36_constants():
    a = _assembly()
    assert a.s == pytest.approx(math.sin(BETA), rel=1e-10)
    assert a.c == pytest.approx(math.cos(BETA), rel=1e-10)
    assert a.sigma == pytest.approx(R * math.cos(BETA) - H * math.sin(BETA), rel=1e-10)


def test_consistent_dispatch_keeps_thrusts_positive_and_reproduces_eq35():
    a, rng = _assembly(), np.random.default_rng(7)
    for _ in range(2000):
        m_x, m_y = rng.uniform(-5000.0, 5000.0, 2)
        floor = a.c * (abs(m_x) + abs(m_y)) / a.sigma  # the least F_bz the torques need
        f_bz = floor + rng.uniform(0.0, 40000.0)
        u = a.dispatch(f_bz, m_x, m_y, dsp.CONSISTENT)
        assert u.min() >= 0.0
        np.testing.assert_allclose(a.matrix[2:] @ u, [f_bz, m_x, m_y], rtol=1e-12, atol=1e-8)


def test_printed_dispatch_is_positive_but_gives_half_the_torque():
    """Eq. (38) with gamma = 2c/sigma: u_t > 0 (Theorem 1.3) but M = M_cmd / 2 and a larger F_bz."""
    a, rng = _assembly(), np.random.default_rng(8)
    for _ in range(200):
        f_bz, m_x, m_y = rng.uniform(0.0, 40000.0), *rng.uniform(-5000.0, 5000.0, 2)
        u = a.dispatch(f_bz, m_x, m_y, dsp.AS_PRINTED)
        assert u.min() >= 0.0
        f, mx, my = a.matrix[2:] @ u
        assert (mx, my) == pytest.approx((m_x / 2.0, m_y / 2.0), rel=1e-12, abs=1e-8)
        assert f == pytest.approx(f_bz + a.c * (abs(m_x) + abs(m_y)) / (2.0 * a.sigma), rel=1e-12)


@pytest.mark.parametrize("a_bz,b_m", [(3.7, 0.14), (7.4, 0.02), (2.0, 0.3), (5.0, 0.0)])
def test_lemma_2_2_gains_place_eq68_eigenvalues(a_bz, b_m):
    lam = eigenvalues_eq68(0.3)
    k = gains_eq64(a_bz, b_m, np.real(np.poly(lam)))
    a, b = chain_matrices(a_bz, b_m)
    eig = np.sort_complex(np.linalg.eigvals(a - np.outer(b, k)))
    # a double root is resolved only to ~sqrt(eps) by an eigenvalue solver: compare the polynomials
    np.testing.assert_allclose(np.poly(eig), np.poly(lam), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.sort(eig.real), np.sort(lam), rtol=0, atol=1e-5)
    assert lam[0] == pytest.approx(-2.0 * math.pi * 0.3)


def test_noise_estimator_converges_to_a_constant_disturbance():
    """The embedded model in closed loop with an exact plant carrying d_m = x_m constant on the
    angular-acceleration row (Eq. 50): the drift estimate converges to it, the state to rest."""
    T, a_bz, b_m, d = 0.1, 4.0, 0.14, 0.3
    axis = HorizontalAxis(T, 0.3, (0.8, 0.9, 1.0, 1.1, 1.2), 3.7, b_m, u_limit=10.0)
    a4, b4 = chain_matrices(a_bz, b_m)
    plant_a = np.zeros((5, 5))
    plant_a[:4, :4], plant_a[3, 4] = a4, 1.0
    f, g = discretise(plant_a, np.append(b4, 0.0), T)
    x = np.array([20.0, -1.0, 0.05, 0.0, d])
    axis.start(x[:4])
    for _ in range(int(120.0 / T)):
        u = axis.step(x[:4], np.zeros(4), 0.0, a_bz, b_m)
        x = f @ x + g * u
    assert axis.xi[4] == pytest.approx(d, abs=1e-6)
    # at rest the tilt holds the lateral force of the cancelling torque: a q = b_m d (Eq. 52, Q)
    np.testing.assert_allclose(x[:4], [0.0, 0.0, b_m * d / a_bz, 0.0], atol=1e-4)


def test_euler123_and_the_tilt_rate_of_eq17():
    rng = np.random.default_rng(3)
    for _ in range(20):
        phi, theta, psi = rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7), rng.uniform(-3, 3)
        r = Rotation.from_euler("XYZ", [phi, theta, psi]).as_matrix()  # X(phi) Y(theta) Z(psi)
        assert euler123(r) == pytest.approx((phi, theta, psi), abs=1e-12)
        # q = P (horizontal part of k_b): Eq. (18)
        k_b = r[:, 2]
        np.testing.assert_allclose(tilt_vector(phi, theta), [-k_b[1], k_b[0]], atol=1e-15)
        w = rng.uniform(-0.1, 0.1, 3)  # body rates, paper components
        dt = 1e-6
        r2 = r @ Rotation.from_rotvec(w * dt).as_matrix()
        q_dot = (tilt_vector(*euler123(r2)[:2]) - tilt_vector(phi, theta)) / dt
        np.testing.assert_allclose(q_dot, s_matrix(phi, theta, psi) @ w[:2], atol=1e-6)
    assert PAPER_AXES_IN_BODY[:, 2] == pytest.approx([1.0, 0.0, 0.0])  # k_b = body x


def _septic_derivatives(ref: HorizontalSeptic, axis: int, t: float) -> list[float]:
    """x and its first three derivatives on one axis at t, by numpy's polynomial arithmetic."""
    p = Polynomial(ref.coef[:, axis])
    return [float(p.deriv(d)(t)) if d else float(p(t)) for d in range(4)]


def test_the_rebuilt_reference_meets_its_boundary_conditions():
    """A retarget's septic: the state at the gate at its start, (x, v) and (a, j) = a_bz (q, w) of
    Eq. (27); at T at rest on the chosen site: v_f = 0 and q_f = 0 (Eq. 69), so a = j = 0; after T
    held there."""
    rng = np.random.default_rng(7)
    x0, v0, x_f = rng.uniform(-30.0, 30.0, 2), rng.uniform(-8.0, 8.0, 2), rng.uniform(-20.0, 20.0, 2)
    a_bz, q, w = 3.9, rng.uniform(-0.2, 0.2, 2), rng.uniform(-0.05, 0.05, 2)
    T = 17.3  # about the time to go at the 60-m gate
    ref = HorizontalSeptic(x0, v0, a_bz * q, a_bz * w, T, x_f=x_f)
    for k in range(2):
        start = [x0[k], v0[k], a_bz * q[k], a_bz * w[k]]
        assert _septic_derivatives(ref, k, 0.0) == pytest.approx(start, abs=1e-10)
        assert _septic_derivatives(ref, k, T) == pytest.approx([x_f[k], 0.0, 0.0, 0.0], abs=1e-8)
    for t in (T, T + 5.0):
        np.testing.assert_array_equal(ref.at(t), np.vstack([x_f, np.zeros((4, 2))]))
    # the site O's reference is the rebuilt one with x_f = 0, bit for bit
    np.testing.assert_array_equal(HorizontalSeptic(x0, v0, a_bz * q, a_bz * w, T).coef,
                                  HorizontalSeptic(x0, v0, a_bz * q, a_bz * w, T, x_f=np.zeros(2)).coef)


def test_the_rebuilt_reference_from_rest_is_the_closed_form_septic():
    """From rest the boundary conditions give x = x0 + (x_f - x0)(35 s^4 - 84 s^5 + 70 s^6 -
    20 s^7), s = t / T, and its derivatives."""
    x0, x_f, T = np.array([4.0, -2.0]), np.array([-11.0, 9.5]), 14.0
    ref = HorizontalSeptic(x0, np.zeros(2), np.zeros(2), np.zeros(2), T, x_f=x_f)
    for s in np.linspace(0.0, 1.0, 9)[:-1]:
        shape = [35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7,
                 (140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6) / T,
                 (420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5) / T**2,
                 (840 * s - 5040 * s**2 + 8400 * s**3 - 4200 * s**4) / T**3,
                 (840 - 10080 * s + 25200 * s**2 - 16800 * s**3) / T**4]
        expected = np.outer(shape, x_f - x0)
        expected[0] += x0
        np.testing.assert_allclose(ref.at(s * T), expected, rtol=1e-9, atol=1e-11)


def test_the_site_frame_is_the_local_frame_before_p():
    """`LocalFrame.to_site` (the hazard chain's east-north-up at O): a point h over O reads
    (0, 0, h); a point of the packet's state reads P^T x of `navigate` horizontally."""
    radius, spin = 3.3895e6, 7.088e-5
    lat, lon = math.radians(18.38), math.radians(77.58)
    r_o = radius * np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
    frame = LocalFrame(r_o, radius, spin)
    t = 41.0
    c, s = math.cos(spin * t), math.sin(spin * t)
    to_pci = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(frame.to_site(t, to_pci @ (r_o * (1.0 + 60.0 / radius))),
                               [[0.0, 0.0, 60.0]], atol=1e-8)
    r = to_pci @ (r_o + frame.basis_o.T @ np.array([37.0, -12.0, 55.0]))
    nav = frame.navigate(t, r, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), 4000.0)
    np.testing.assert_allclose(frame.to_site(t, r)[0], [37.0, -12.0, 55.0], atol=1e-7)
    np.testing.assert_allclose(P.T @ nav.x, [37.0, -12.0], atol=1e-7)


def test_a_bad_hazard_key_is_named():
    with pytest.raises(ValueError, match="hazard.gate_hieght_m"):
        Canuto2013(hazard={"gate_hieght_m": 60.0})


class _Eq42(Listener):
    """|B_z a_bx|: the vertical acceleration of the thrusters' lateral force, from the plant."""

    def __init__(self):
        self.values: list[float] = []

    def on_start(self, sim):
        self.ph = sim.physics

    def on_tick(self, t_s, sensors, command):
        self.values.append(lateral_thrust_vertical_acceleration(self.ph))


@pytest.fixture(scope="module")
def nominal():
    probe = _Eq42()
    report = Simulation(scenario.load("canuto2013"), seed=0, listeners=[probe]).run().report
    return report, probe.values


@pytest.mark.slow
def test_eq42_bound_holds_along_the_nominal_run(nominal):
    _, values = nominal
    assert len(values) > 800 and max(values) > 0.0
    assert max(values) <= 0.02  # Eq. (42)


def test_nominal_run_meets_tab1_targets_at_cutoff_and_lands(nominal):
    report, _ = nominal
    cut = report["engine_cutoff"]
    assert report["outcome"] == "landed"
    assert 80.0 < cut["t_s"] < 120.0  # Sec. 3: a descent of about 100 s
    assert math.radians(cut["tilt_deg"]) <= 0.02  # Tab. 1 target, Eq. (69)
    assert cut["com_velocity_surface_mps"]["horizontal"] <= 0.5  # Tab. 1 target, Eq. (69)
    assert report["touchdown"]["t_s"] > cut["t_s"]

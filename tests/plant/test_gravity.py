"""Tests of mjlander.plant.gravity against independent evaluations of the same fields.

References used here share no code with the kernels: the analytic J2 field, a
zonal sum built from numpy Legendre polynomials, and a 40-digit mpmath potential
built from the explicit polynomial form of the associated Legendre functions and
differentiated numerically by mpmath.
"""

import csv
import ctypes
import dataclasses
from fractions import Fraction
from math import comb, factorial

import mpmath
import numpy as np
import pytest
from numba import carray, cfunc, types
from numpy.polynomial import legendre

from mjlander.plant.gravity import SphericalHarmonicGravity
from mjlander.plant.gravity_kernels import sh_acceleration_pcpf
from mjlander.paths import asset_path

LP165P_GM = 4.902801056e12  # [m^3/s^2], POTFIELD record of LP165P.cof
LP165P_R = 1.738e6  # [m]
LP165P_C20 = -9.08901807506e-05  # normalized, RECOEF 2 0 of LP165P.cof
MARS_GM = 4.28283758157561e13  # [m^3/s^2], mars_constants.txt (JGMRO_120D header)
MARS_J2 = 1.956608880540579e-03  # mars_constants.txt


def _position(radius, lat_deg, lon_deg):
    """Body-fixed Cartesian position [m] from radius [m], latitude and longitude [deg]."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    return radius * np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])


def _point_mass(mu, r):
    return -mu * r / np.linalg.norm(r) ** 3


def _rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def _lunar_zonals_csv():
    """{l: (C_l0 normalized, J_l)} from assets/gravity/lunar_zonals.csv."""
    with open(asset_path("gravity", "lunar_zonals.csv")) as f:
        rows = csv.DictReader(line for line in f if not line.startswith("#"))
        return {
            int(row["degree"]): (float(row["C_l0_normalized"]), float(row["J_l_unnormalized"]))
            for row in rows
        }


@pytest.fixture(scope="module")
def lp30():
    return SphericalHarmonicGravity.from_cof("LP165P", 30, 30)


# --- readers -------------------------------------------------------------------


def test_cof_reader_reads_potfield_header_and_c20():
    field = SphericalHarmonicGravity.from_cof("LP165P", 2, 0)
    assert field.mu == LP165P_GM
    assert field.r_ref == LP165P_R
    assert field.c_nm[2, 0] == LP165P_C20
    assert (field.degree, field.order, field.source) == (2, 0, "LP165P.cof")


def test_cof_reader_splits_touching_numbers():
    # "RECOEF    2  1   -2.72203236159000e-09-7.57518292083000e-10"
    field = SphericalHarmonicGravity.from_cof("LP165P", 3, 3)
    assert field.c_nm[2, 1] == -2.72203236159000e-09
    assert field.s_nm[2, 1] == -7.57518292083000e-10
    assert field.s_nm[3, 3] == -1.78544808164000e-06


def test_cof_zonals_match_lunar_zonals_csv():
    field = SphericalHarmonicGravity.from_cof("LP165P", 30, 0)
    table = _lunar_zonals_csv()
    assert sorted(table) == list(range(2, 31))
    for l, (c_l0, j_l) in table.items():
        assert field.c_nm[l, 0] == c_l0
        j_derived = -field.c_nm[l, 0] * np.sqrt(2 * l + 1)
        assert abs(j_derived - j_l) <= 1e-15 * abs(j_l), l
    assert table[2][1] == 2.032366226455845e-04


def test_shadr_reader_reads_mars_header_and_j2():
    field = SphericalHarmonicGravity.from_shadr_txt("jgmro_120d", 2, 0)
    assert field.mu == MARS_GM
    assert field.r_ref == 3.396e6
    j2 = -field.c_nm[2, 0] * np.sqrt(5.0)
    assert abs(j2 - MARS_J2) <= 1e-15 * MARS_J2


# --- analytic and independent references ------------------------------------


def _j2_acceleration(mu, r_ref, j2, r):
    """Closed-form point mass + J2 acceleration [m/s^2]."""
    x, y, z = r
    rn = np.linalg.norm(r)
    k = -1.5 * j2 * mu * r_ref**2 / rn**5
    s = 5.0 * z**2 / rn**2
    return _point_mass(mu, r) + k * np.array([x * (1 - s), y * (1 - s), z * (3 - s)])


J2_POINTS = [
    _position(1.75e6, 0.0, 0.0),
    _position(1.80e6, 35.0, 120.0),
    _position(1.85e6, -62.0, -75.0),
    _position(1.76e6, 89.999, 10.0),
    np.array([0.0, 0.0, 1.79e6]),
    np.array([0.0, 0.0, -1.82e6]),
    np.array([3.0e6, -2.0e6, 1.0e5]),
]


@pytest.mark.slow
@pytest.mark.parametrize("r", J2_POINTS)
def test_j2_field_matches_closed_form(r):
    field = SphericalHarmonicGravity.from_cof("LP165P", 2, 0)
    j2 = -field.c_nm[2, 0] * np.sqrt(5.0)
    expected = _j2_acceleration(field.mu, field.r_ref, j2, r)
    got = field.acceleration(r)
    assert _rel(got, expected) <= 1e-14
    # The harmonic part is read back as total - point mass, so besides 1e-12 of
    # itself it carries the float64 rounding of the returned total (a few eps |a|);
    # that floor dominates far out (r6: |a_J2| / |a| = 6e-5).
    pm = _point_mass(field.mu, r)
    floor = 4 * np.finfo(float).eps * np.linalg.norm(expected)
    harmonic_err = np.linalg.norm((got - pm) - (expected - pm))
    assert harmonic_err <= 1e-12 * np.linalg.norm(expected - pm) + floor


def _zonal_acceleration(mu, r_ref, j_by_degree, r):
    """Point mass + zonal acceleration [m/s^2] from U_l = -mu J_l R^l P_l(z/r) / r^(l+1)."""
    rn = np.linalg.norm(r)
    r_hat = r / rn
    u = r_hat[2]
    z_hat = np.array([0.0, 0.0, 1.0])
    acc = _point_mass(mu, r)
    for l, j_l in j_by_degree.items():
        p_l = legendre.Legendre.basis(l)
        bracket = -(l + 1) * p_l(u) * r_hat + p_l.deriv()(u) * (z_hat - u * r_hat)
        acc = acc - mu * j_l * r_ref**l / rn ** (l + 2) * bracket
    return acc


@pytest.mark.parametrize(
    "r",
    [
        _position(1.74e6, 3.0, 40.0),
        _position(1.78e6, 47.0, -100.0),
        _position(1.90e6, -80.0, 200.0),
        _position(1.75e6, 89.99, 0.0),
        np.array([0.0, 0.0, -1.76e6]),
    ],
)
def test_zonal_only_degree30_matches_legendre_sum(lp30, r):
    zonal = lp30.zonal_only()
    j_by_degree = {l: j for l, (_, j) in _lunar_zonals_csv().items()}
    expected = _zonal_acceleration(zonal.mu, zonal.r_ref, j_by_degree, r)
    got = zonal.acceleration(r)
    pm = _point_mass(zonal.mu, r)
    assert _rel(got, expected) <= 1e-14
    assert _rel(got - pm, expected - pm) <= 1e-11


def _legendre_derivative_coefficients(n, m):
    """Exact coefficients {power: c} of d^m P_n / dt^m (explicit sum for P_n)."""
    coeffs = {}
    for k in range(n // 2 + 1):
        p = n - 2 * k
        if p >= m:
            c = Fraction((-1) ** k * comb(n, k) * comb(2 * n - 2 * k, n), 2**n)
            coeffs[p - m] = c * (factorial(p) // factorial(p - m))
    return coeffs


class _MpmathField:
    """40-digit potential mu/r [1 + sum (R/r)^n Pbar_nm(sin phi)(C cos m lam + S sin m lam)].

    Pbar_nm(t) = N_nm (1 - t^2)^(m/2) d^m P_n/dt^m (no Condon-Shortley phase),
    N_nm = sqrt((2 - delta_m0)(2n + 1)(n - m)!/(n + m)!).
    """

    def __init__(self, field):
        self.degree = field.degree
        self.mu = mpmath.mpf(field.mu)
        self.r_ref = mpmath.mpf(field.r_ref)
        self.terms = {}
        for n in range(2, field.degree + 1):
            for m in range(min(n, field.order) + 1):
                norm = mpmath.sqrt(
                    mpmath.mpf((2 if m else 1) * (2 * n + 1) * factorial(n - m)) / factorial(n + m)
                )
                poly = [
                    (p, mpmath.mpf(c.numerator) / c.denominator)
                    for p, c in _legendre_derivative_coefficients(n, m).items()
                ]
                c, s = mpmath.mpf(field.c_nm[n, m]), mpmath.mpf(field.s_nm[n, m])
                self.terms[n, m] = (norm, poly, c, s)

    def potential(self, x, y, z):
        r = mpmath.sqrt(x * x + y * y + z * z)
        t = z / r
        cos_phi = mpmath.sqrt(x * x + y * y) / r
        lam = mpmath.atan2(y, x)
        total = mpmath.mpf(0)
        for (n, m), (norm, poly, c, s) in self.terms.items():
            p_nm = norm * cos_phi**m * mpmath.fsum(a * t**p for p, a in poly)
            trig = c * mpmath.cos(m * lam) + s * mpmath.sin(m * lam)
            total += (self.r_ref / r) ** n * p_nm * trig
        return self.mu / r * (1 + total)

    def acceleration(self, r):
        point = [mpmath.mpf(v) for v in r]
        axes = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
        return np.array([float(mpmath.diff(self.potential, point, axis)) for axis in axes])


MPMATH_POINTS = [
    _position(1.74e6, 12.0, 33.0),
    _position(1.77e6, -41.0, 171.0),
    _position(1.83e6, 66.0, -20.0),
    _position(1.90e6, 84.0, 250.0),
    _position(1.745e6, -88.5, 95.0),
    _position(1.86e6, 0.3, -140.0),
    np.array([0.0, 0.0, 1.8e6]),  # the pole itself
]


@pytest.fixture(scope="module")
def mp_reference(lp30):
    with mpmath.workdps(40):
        ref = _MpmathField(lp30)
        return {
            "acceleration": [ref.acceleration(r) for r in MPMATH_POINTS],
            "potential": [float(ref.potential(*[mpmath.mpf(v) for v in r])) for r in MPMATH_POINTS],
        }


@pytest.mark.slow
def test_degree30_order30_acceleration_matches_mpmath(lp30, mp_reference):
    total_err, harmonic_err = [], []
    for r, expected in zip(MPMATH_POINTS, mp_reference["acceleration"]):
        got = lp30.acceleration(r)
        pm = _point_mass(lp30.mu, r)
        total_err.append(_rel(got, expected))
        harmonic_err.append(_rel(got - pm, expected - pm))
    assert max(total_err) <= 1e-12, total_err
    assert max(harmonic_err) <= 1e-9, harmonic_err


def test_degree30_order30_potential_matches_mpmath(lp30, mp_reference):
    for r, expected in zip(MPMATH_POINTS, mp_reference["potential"]):
        got = lp30.potential(r)
        point_mass = lp30.mu / np.linalg.norm(r)
        assert abs(got - expected) <= 1e-14 * abs(expected)
        harmonic_err = abs((got - point_mass) - (expected - point_mass))
        assert harmonic_err <= 1e-10 * abs(expected - point_mass)


def test_mars_degree120_acceleration_is_gradient_of_potential():
    # Consistency at high degree (shared recursion): 4th-order central differences.
    field = SphericalHarmonicGravity.from_shadr_txt("jgmro_120d", 120, 120)
    h = 2.0  # [m]
    for r in (_position(3.40e6, 18.0, 137.0), _position(3.45e6, -72.0, -5.0)):
        grad = np.empty(3)
        for i, e in enumerate(np.eye(3)):
            u = [field.potential(r + k * h * e) for k in (-2, -1, 1, 2)]
            grad[i] = (u[0] - 8 * u[1] + 8 * u[2] - u[3]) / (12 * h)
        assert _rel(field.acceleration(r), grad) <= 1e-9


# --- API behaviour ---------------------------------------------------------------


def test_vectorized_matches_per_point(lp30):
    rng = np.random.default_rng(7)
    r = rng.normal(size=(25, 3))
    r *= rng.uniform(1.74e6, 1.9e6, size=(25, 1)) / np.linalg.norm(r, axis=1, keepdims=True)
    acc = lp30.acceleration(r)
    pot = lp30.potential(r)
    assert acc.shape == (25, 3) and pot.shape == (25,)
    for i in range(len(r)):
        np.testing.assert_array_equal(acc[i], lp30.acceleration(r[i]))
        assert pot[i] == lp30.potential(r[i])


def test_zonal_only_drops_tesserals_and_matches_order_zero_kernel(lp30):
    zonal = lp30.zonal_only()
    assert (zonal.degree, zonal.order) == (30, 0)
    assert not zonal.c_nm[:, 1:].any() and not zonal.s_nm.any()
    np.testing.assert_array_equal(zonal.c_nm[:, 0], lp30.c_nm[:, 0])
    r = _position(1.8e6, 55.0, 10.0)
    out = np.empty(3)
    sh_acceleration_pcpf(*r, lp30.mu, lp30.r_ref, lp30.c_nm, lp30.s_nm, 30, 0, out)
    np.testing.assert_array_equal(out, zonal.acceleration(r))


def test_zonal_constructor_from_j_matches_file(lp30):
    table = _lunar_zonals_csv()
    j_by_degree = {l: j for l, (_, j) in table.items()}
    field = SphericalHarmonicGravity.zonal(LP165P_GM, LP165P_R, j_by_degree)
    assert (field.degree, field.order) == (30, 0)
    np.testing.assert_allclose(field.c_nm[2:, 0], lp30.c_nm[2:, 0], rtol=1e-15, atol=0.0)
    j_list = [j_by_degree[l] for l in range(2, 31)]
    as_list = SphericalHarmonicGravity.zonal(LP165P_GM, LP165P_R, j_list)
    np.testing.assert_array_equal(as_list.c_nm, field.c_nm)


def test_field_is_immutable(lp30):
    with pytest.raises(dataclasses.FrozenInstanceError):
        lp30.mu = 1.0
    with pytest.raises(ValueError):
        lp30.c_nm[2, 0] = 0.0


@pytest.mark.slow
def test_kernel_is_callable_from_cfunc(lp30):
    mu, r_ref = lp30.mu, lp30.r_ref
    ptr = types.CPointer(types.float64)

    @cfunc(types.void(ptr, ptr, ptr, types.intc, ptr))
    def callback(pos_p, c_p, s_p, degree, out_p):
        pos = carray(pos_p, 3)
        c_nm = carray(c_p, (degree + 1, degree + 1))
        s_nm = carray(s_p, (degree + 1, degree + 1))
        out = carray(out_p, 3)
        sh_acceleration_pcpf(pos[0], pos[1], pos[2], mu, r_ref, c_nm, s_nm, degree, degree, out)

    r = _position(1.8e6, -30.0, 60.0)
    out = np.zeros(3)
    c_double_p = ctypes.POINTER(ctypes.c_double)
    callback.ctypes(
        r.ctypes.data_as(c_double_p),
        lp30.c_nm.ctypes.data_as(c_double_p),
        lp30.s_nm.ctypes.data_as(c_double_p),
        30,
        out.ctypes.data_as(c_double_p),
    )
    np.testing.assert_array_equal(out, lp30.acceleration(r))


# --- bad input -------------------------------------------------------------------


def _lp165p_head(tmp_path, n_lines, edit=None):
    """First n_lines of LP165P.cof (optionally edited by edit(lines)) written to tmp_path."""
    lines = asset_path("gravity", "LP165P.cof").read_text().splitlines()[:n_lines]
    if edit:
        edit(lines)
    path = tmp_path / "head.cof"
    path.write_text("\n".join(lines + ["END"]) + "\n")
    return path


def test_missing_file_names_the_file(tmp_path):
    with pytest.raises(ValueError, match="NOPE.cof"):
        SphericalHarmonicGravity.from_cof("NOPE", 2, 0)
    with pytest.raises(ValueError, match="absent.txt"):
        SphericalHarmonicGravity.from_shadr_txt(tmp_path / "absent.txt", 2, 0)


def test_degree_above_file_maximum_names_the_file():
    with pytest.raises(ValueError, match=r"LP165P\.cof.*degree 166"):
        SphericalHarmonicGravity.from_cof("LP165P", 166, 0)
    with pytest.raises(ValueError, match=r"jgmro_120d\.txt.*degree 121"):
        SphericalHarmonicGravity.from_shadr_txt("jgmro_120d", 121, 0)


def test_order_above_degree_names_the_file():
    with pytest.raises(ValueError, match=r"LP165P\.cof.*order 3"):
        SphericalHarmonicGravity.from_cof("LP165P", 2, 3)


def test_malformed_cof_line_names_file_and_line(tmp_path):
    def corrupt(lines):
        lines[9] = lines[9][:20] + "x" + lines[9][21:]  # RECOEF 2 2

    path = _lp165p_head(tmp_path, 20, corrupt)
    with pytest.raises(ValueError, match=r"head\.cof:10"):
        SphericalHarmonicGravity.from_cof(path, 2, 2)


def test_truncated_cof_reports_missing_coefficient(tmp_path):
    path = _lp165p_head(tmp_path, 14)  # header + degrees 2..3 only
    assert SphericalHarmonicGravity.from_cof(path, 3, 3).c_nm[3, 3] == 1.22860589447000e-05
    with pytest.raises(ValueError, match=r"head\.cof: missing coefficient"):
        SphericalHarmonicGravity.from_cof(path, 4, 0)


def test_malformed_shadr_row_names_file_and_line(tmp_path):
    text = asset_path("gravity", "jgmro_120d.txt").read_text()
    lines = [line for line in text.splitlines() if line.strip()][:12]  # the file has CR CR LF ends
    lines[5] = "2,1,4.02e-10"  # row (2, 1) without S
    path = tmp_path / "bad.txt"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"bad\.txt:6"):
        SphericalHarmonicGravity.from_shadr_txt(path, 2, 2)


@pytest.mark.parametrize("r", [np.zeros(3), np.ones(2), np.ones((2, 4))])
def test_bad_positions_raise(lp30, r):
    with pytest.raises(ValueError, match="LP165P.cof"):
        lp30.acceleration(r)


# ---- the zonal fast path used in the step loop ---------------------------------------------------

def test_zonal_fast_path_matches_the_general_kernel():
    """The general kernel is checked against mpmath above; the fast path must equal it."""
    from mjlander.plant.gravity_kernels import zonal_acceleration_pcpf

    field = SphericalHarmonicGravity.from_cof("LP165P", 30, 0)
    rng = np.random.default_rng(11)
    n_pts = 200
    direction = rng.normal(size=(n_pts, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    direction[:3] = [[0, 0, 1], [0, 0, -1], [1, 0, 0]]  # both poles and the equator
    pos = direction * rng.uniform(1.7385e6, 1.9e6, size=(n_pts, 1))
    j_n = field.j_unnormalized()
    general = field.acceleration(pos)
    out = np.empty(3)
    worst = 0.0
    for p, a in zip(pos, general):
        zonal_acceleration_pcpf(p[0], p[1], p[2], field.mu, field.r_ref, j_n, field.degree, out)
        worst = max(worst, np.linalg.norm(out - a) / np.linalg.norm(a))
    assert worst < 1e-14

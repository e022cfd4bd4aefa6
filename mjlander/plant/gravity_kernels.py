"""The spherical-harmonic gravity kernels (numba), in the planet-fixed frame (pcpf; the ``_pcpf``
suffix): the field's acceleration and potential at a point (`sh_acceleration_pcpf`,
`sh_potential_pcpf`) and the zonal fast path (`zonal_acceleration_pcpf`), called from the compiled
callback at every integrator stage (`mjlander.plant.callbacks.kernels`) and, row-wise, by the field
object (`mjlander.plant.gravity.SphericalHarmonicGravity`). The convention, the normalization and
the recursion are those of `mjlander.plant.gravity`; these functions allocate nothing, so that a
numba ``cfunc`` can call them. A module of their own: importing it imports numba, which a run that
loads the callback's machine code does not need.
"""

from __future__ import annotations

from math import sqrt

import numpy as np
from numba import njit

from mjlander.plant.gravity_files import MAX_DEGREE

__all__ = ["sh_acceleration_pcpf", "sh_potential_pcpf", "zonal_acceleration_pcpf"]

_KERNEL = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}  # pure functions: safe to cache


# sqrt(i) and 1/sqrt(i) for i = 0 .. 2 MAX_DEGREE + 3, frozen into the compiled
# kernels: every recursion factor is a product of these, so the kernels do no
# division or square root per term (1/sqrt(0) is stored as 0 and never used).
# numba's on-disk cache of the kernels watches this file only (its time and size), not
# gravity_files, where MAX_DEGREE lives: the degree the tables are built for is written here too,
# so that changing it there means changing this file (and the cached kernels are rebuilt).
_TABLE_DEGREE = 500
if MAX_DEGREE != _TABLE_DEGREE:
    raise ImportError(f"gravity_files.MAX_DEGREE {MAX_DEGREE} != gravity_kernels._TABLE_DEGREE "
                      f"{_TABLE_DEGREE}: update both (the cached kernels freeze the tables)")
_SQRT = np.sqrt(np.arange(2 * _TABLE_DEGREE + 4, dtype=np.float64))
_INV_SQRT = np.concatenate(([0.0], 1.0 / _SQRT[1:]))
_SQRT_HALF = sqrt(0.5)
_SQRT_2 = sqrt(2.0)
_SQRT_3 = sqrt(3.0)


# ---------------------------------------------------------------------------
# Kernels
#
# Normalized Cunningham functions, with Vbar_nm + i Wbar_nm
#     = (R/r)^(n+1) Pbar_nm(sin phi) exp(i m lam),
# obey (the factors are the unnormalized M&G ones times N_nm / N_n'm'):
#   sectoral:  Vbar_mm + i Wbar_mm = s_m (x + i y) R/r^2 (Vbar + i Wbar)_{m-1,m-1},
#              s_1 = sqrt(3),  s_m = sqrt((2m + 1) / (2m))  for m >= 2;
#   vertical:  Vbar_nm = a_nm z R/r^2 Vbar_{n-1,m} - b_nm R^2/r^2 Vbar_{n-2,m},
#              a_nm = sqrt((2n + 1)(2n - 1) / ((n - m)(n + m))),
#              b_nm = sqrt((2n + 1)(n + m - 1)(n - m - 1) / ((2n - 3)(n + m)(n - m)));
#   start:     Vbar_00 = R/r, Wbar_00 = 0.
# The kernels walk one order-column j at a time with scalar state only, so they
# allocate nothing and can be called from a numba cfunc.
# ---------------------------------------------------------------------------


@njit(**_KERNEL)
def _sectoral_step(j, xq, yq, v, w):
    """(Vbar, Wbar)_{jj} from (Vbar, Wbar)_{j-1,j-1}; xq, yq = x R/r^2, y R/r^2 [-]."""
    s = _SQRT_3 if j == 1 else _SQRT[2 * j + 1] * _INV_SQRT[2 * j]
    return s * (xq * v - yq * w), s * (xq * w + yq * v)


@njit(**_KERNEL)
def _vertical_a(k, j):
    """Recursion factor a_kj of the vertical step to degree k > j, order j."""
    return _SQRT[2 * k + 1] * _SQRT[2 * k - 1] * _INV_SQRT[k - j] * _INV_SQRT[k + j]


@njit(**_KERNEL)
def _vertical_b(k, j):
    """Recursion factor b_kj of the vertical step to degree k >= j + 2, order j."""
    return (
        _SQRT[2 * k + 1] * _SQRT[k + j - 1] * _SQRT[k - j - 1]
        * _INV_SQRT[2 * k - 3] * _INV_SQRT[k + j] * _INV_SQRT[k - j]
    )


# Acceleration (M&G Sect. 3.2.5) in normalized form: the unnormalized factors times
# N_nm / N_{n+1,m'}, with g = sqrt((2n + 1) / (2n + 3)). In units of mu/R^2,
#   a_x = sum -f0 C_n0 Vbar_{n+1,1}
#         + sum_{m>0} -f+ (C Vbar + S Wbar)_{n+1,m+1} + f- (C Vbar + S Wbar)_{n+1,m-1}
#   a_y = sum -f0 C_n0 Wbar_{n+1,1}
#         + sum_{m>0} -f+ (C Wbar - S Vbar)_{n+1,m+1} - f- (C Wbar - S Vbar)_{n+1,m-1}
#   a_z = sum_{m>=0} -fz (C Vbar + S Wbar)_{n+1,m}
# Column j of the degree-(n+1) functions thus feeds the coefficients (n, j - 1),
# (n, j) and (n, j + 1).


@njit(**_KERNEL)
def _g(n):
    """sqrt((2n + 1) / (2n + 3))."""
    return _SQRT[2 * n + 1] * _INV_SQRT[2 * n + 3]


@njit(**_KERNEL)
def _f_raise(n, m):
    """f0 (m = 0) or f+ (m > 0): weight of (Vbar, Wbar)_{n+1,m+1} for coefficient (n, m)."""
    if m == 0:
        return _SQRT_HALF * _g(n) * _SQRT[n + 1] * _SQRT[n + 2]
    return 0.5 * _g(n) * _SQRT[n + m + 1] * _SQRT[n + m + 2]


@njit(**_KERNEL)
def _f_z(n, m):
    """fz: weight of (Vbar, Wbar)_{n+1,m} for coefficient (n, m)."""
    return _g(n) * _SQRT[n + m + 1] * _SQRT[n - m + 1]


@njit(**_KERNEL)
def _f_lower(n, m):
    """f- (m >= 1): weight of (Vbar, Wbar)_{n+1,m-1} for coefficient (n, m)."""
    f = 0.5 * _g(n) * _SQRT[n - m + 1] * _SQRT[n - m + 2]
    return f * _SQRT_2 if m == 1 else f


@njit(**_KERNEL)
def _column_step(k, j, zq, rq, v, v_prev):
    """Vbar_kj from Vbar_{k-1,j} (v) and Vbar_{k-2,j} (v_prev), for k > j; also for Wbar."""
    if k == j + 1:
        return _vertical_a(k, j) * zq * v
    return _vertical_a(k, j) * zq * v - _vertical_b(k, j) * rq * v_prev


@njit(**_KERNEL)
def _column_pair_step(k, j, zq, rq, v, v_prev, w, w_prev):
    """(Vbar_kj, Vbar_{k-1,j}, Wbar_kj, Wbar_{k-1,j}) from the two previous of each, for k > j."""
    return (_column_step(k, j, zq, rq, v, v_prev), v, _column_step(k, j, zq, rq, w, w_prev), w)


@njit(**_KERNEL)
def _scaled_position(x, y, z, r_ref):
    """r^2, r and the recursions' scaled coordinates x R/r^2, y R/r^2, z R/r^2, R^2/r^2."""
    r2 = x * x + y * y + z * z
    q = r_ref / r2
    return r2, sqrt(r2), x * q, y * q, z * q, r_ref * q


@njit(**_KERNEL)
def sh_acceleration_pcpf(x, y, z, mu, r_ref, c_nm, s_nm, degree, order, out):
    """Body-fixed gravitational acceleration of a spherical-harmonic field.

    Point mass plus harmonics of degree 2..``degree`` and order
    0..min(n, ``order``); degree-0/1 coefficients in the arrays are ignored.

    Args:
        x, y, z: planet-fixed (pcpf) position [m]; must not be the origin.
        mu: gravitational parameter [m^3/s^2].
        r_ref: reference radius of the coefficients [m].
        c_nm, s_nm: fully normalized coefficients [-], 2-D float64, indexed
            [n, m], covering at least degree ``degree``.
        degree, order: truncation, 0 <= order <= degree <= MAX_DEGREE
            (degree < 2: point mass only); not checked here.
        out: float64 array of length 3, overwritten with the acceleration [m/s^2].
    """
    r2, r, xq, yq, zq, rq = _scaled_position(x, y, z, r_ref)
    m_max = min(order, degree)
    ax = 0.0
    ay = 0.0
    az = 0.0
    v_jj, w_jj = r_ref / r, 0.0  # Vbar_00, Wbar_00 in units of 1/R
    for j in range(m_max + 2):
        if j > 0:
            v_jj, w_jj = _sectoral_step(j, xq, yq, v_jj, w_jj)
        v, w, v_prev, w_prev = v_jj, w_jj, 0.0, 0.0
        for k in range(j, degree + 2):
            if k > j:
                v, v_prev, w, w_prev = _column_pair_step(k, j, zq, rq, v, v_prev, w, w_prev)
            n = k - 1
            if n < 2:
                continue
            if j >= 1:  # coefficient (n, j - 1)
                f = _f_raise(n, j - 1)
                c = c_nm[n, j - 1]
                s = s_nm[n, j - 1]
                ax -= f * (c * v + s * w)
                ay -= f * (c * w - s * v)
            if j <= n and j <= order:  # coefficient (n, j)
                f = _f_z(n, j)
                az -= f * (c_nm[n, j] * v + s_nm[n, j] * w)
            if j + 1 <= n and j + 1 <= order:  # coefficient (n, j + 1)
                f = _f_lower(n, j + 1)
                c = c_nm[n, j + 1]
                s = s_nm[n, j + 1]
                ax += f * (c * v + s * w)
                ay -= f * (c * w - s * v)
    central = -mu / (r2 * r)
    scale = mu / (r_ref * r_ref)
    out[0] = central * x + scale * ax
    out[1] = central * y + scale * ay
    out[2] = central * z + scale * az


@njit(**_KERNEL)
def zonal_acceleration_pcpf(x, y, z, mu, r_ref, j_n, degree, out):
    """Body-fixed acceleration of a zonal field: point mass plus J_2..J_degree.

    The fast path for order 0 (about a tenth of `sh_acceleration_pcpf`'s cost in the step loop).
    With s = R/r, u = z/r and U = mu/r [1 - sum J_n s^n P_n(u)]:
        a_xy = mu (x, y) / r^3 [-1 + sum J_n s^n ((n + 1) P_n + u P_n')]
        a_z  = -mu z / r^3 + mu / r^2 sum J_n s^n ((n + 1) u P_n - (1 - u^2) P_n')
    Legendre: n P_n = (2n - 1) u P_{n-1} - (n - 1) P_{n-2};  P_n' = P_{n-2}' + (2n - 1) P_{n-1}
    (no division by 1 - u^2: regular at the poles).

    Args:
        j_n: unnormalized J_n [-] indexed by degree (entries 0 and 1 ignored).
        out: float64 array of length 3, overwritten [m/s^2].
    """
    r2 = x * x + y * y + z * z
    r = sqrt(r2)
    u = z / r
    s = r_ref / r
    p_prev, p = 1.0, u  # P_0, P_1
    dp_prev, dp = 0.0, 1.0  # P_0', P_1'
    sn = s
    sum_xy = 0.0
    sum_z = 0.0
    for n in range(2, degree + 1):
        p_prev, p = p, ((2 * n - 1) * u * p - (n - 1) * p_prev) / n
        dp_prev, dp = dp, dp_prev + (2 * n - 1) * p_prev
        sn *= s
        jn = j_n[n] * sn
        sum_xy += jn * ((n + 1) * p + u * dp)
        sum_z += jn * ((n + 1) * u * p - (1.0 - u * u) * dp)
    k = mu / (r2 * r)
    out[0] = k * x * (sum_xy - 1.0)
    out[1] = k * y * (sum_xy - 1.0)
    out[2] = -k * z + mu / r2 * sum_z


@njit(**_KERNEL)
def sh_potential_pcpf(x, y, z, mu, r_ref, c_nm, s_nm, degree, order):
    """Gravitational potential U [m^2/s^2] (acceleration = +grad U) at a planet-fixed (pcpf) point.

    Same field, arguments and truncation as :func:`sh_acceleration_pcpf`.
    """
    r2, r, xq, yq, zq, rq = _scaled_position(x, y, z, r_ref)
    total = 0.0
    v_jj, w_jj = r_ref / r, 0.0  # Vbar_00, Wbar_00 in units of 1/R
    for j in range(min(order, degree) + 1):  # column j from its sectoral term, then up to degree
        v, w, v_prev, w_prev = v_jj, w_jj, 0.0, 0.0
        for k in range(j, degree + 1):
            if k >= 2:
                total += c_nm[k, j] * v + s_nm[k, j] * w
            v, v_prev, w, w_prev = _column_pair_step(k + 1, j, zq, rq, v, v_prev, w, w_prev)
        v_jj, w_jj = _sectoral_step(j + 1, xq, yq, v_jj, w_jj)
    return mu / r + mu / r_ref * total


@njit(**_KERNEL)
def _acceleration_rows(pos, mu, r_ref, c_nm, s_nm, degree, order, out):
    """Row-wise :func:`sh_acceleration_pcpf` for positions pos (N, 3) [m] into out (N, 3)."""
    for i in range(pos.shape[0]):
        sh_acceleration_pcpf(
            pos[i, 0], pos[i, 1], pos[i, 2], mu, r_ref, c_nm, s_nm, degree, order, out[i]
        )

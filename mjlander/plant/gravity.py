"""Spherical-harmonic gravity fields, evaluated in the planet-fixed frame (pcpf:
planet-centred, planet-fixed; the kernels' ``_pcpf`` suffix).

The gravitational potential [m^2/s^2] (positive convention, acceleration = +grad U) is

    U(r, phi, lam) = mu/r * [1 + sum_{n=2}^{N} (R/r)^n sum_{m=0}^{min(n, M)}
                     Pbar_nm(sin phi) (Cbar_nm cos(m lam) + Sbar_nm sin(m lam))]

with ``R`` the reference radius [m], ``phi`` the planet-fixed latitude, ``lam`` the
longitude, and ``Pbar_nm`` the fully normalized associated Legendre functions of
geodesy (4-pi normalization, no Condon-Shortley phase):

    Pbar_nm = sqrt((2 - delta_m0) (2n + 1) (n - m)! / (n + m)!) P_nm.

Degree 1 is absent (the pcpf origin is the centre of mass). The kernels use
the Cartesian Cunningham recursion (Montenbruck & Gill, "Satellite Orbits",
Springer 2000, Sects. 3.2.4-3.2.5), written here for normalized terms, so they are
free of the polar singularity of the spherical-coordinate gradient.

Everything is in SI units: positions [m], mu [m^3/s^2], accelerations [m/s^2].

`load_gravity` gives a field by its asset name (``assets/gravity/``, read by `mjlander.plant.gravity_files`).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from math import sqrt
from pathlib import Path

import numpy as np
from numba import njit


from mjlander.plant.gravity_files import MAX_DEGREE, check_truncation, empty_coefficients, named_format, read_cof, read_constants, read_shadr_txt, resolve
from mjlander.plant.planets import Planet

__all__ = [
    "zonal_acceleration_pcpf",
    "SphericalHarmonicGravity",
    "sh_acceleration_pcpf",
    "sh_potential_pcpf",
]

_KERNEL = {"cache": True, "nogil": True, "fastmath": False}  # pure functions: safe to cache


# sqrt(i) and 1/sqrt(i) for i = 0 .. 2 MAX_DEGREE + 3, frozen into the compiled
# kernels: every recursion factor is a product of these, so the kernels do no
# division or square root per term (1/sqrt(0) is stored as 0 and never used).
# numba's on-disk cache of the kernels watches this file only (its time and size), not
# gravity_files, where MAX_DEGREE lives: the degree the tables are built for is written here too,
# so that changing it there means changing this file (and the cached kernels are rebuilt).
_TABLE_DEGREE = 500
if MAX_DEGREE != _TABLE_DEGREE:
    raise ImportError(f"gravity_files.MAX_DEGREE {MAX_DEGREE} != gravity._TABLE_DEGREE "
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


@njit(**_KERNEL)
def _potential_rows(pos, mu, r_ref, c_nm, s_nm, degree, order, out):
    """Row-wise :func:`sh_potential_pcpf` for positions pos (N, 3) [m] into out (N,)."""
    for i in range(pos.shape[0]):
        out[i] = sh_potential_pcpf(
            pos[i, 0], pos[i, 1], pos[i, 2], mu, r_ref, c_nm, s_nm, degree, order
        )


# ---------------------------------------------------------------------------
# Field object and file readers
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SphericalHarmonicGravity:
    """A truncated spherical-harmonic gravity field (immutable).

    Attributes:
        mu: gravitational parameter [m^3/s^2].
        r_ref: reference radius of the coefficients [m].
        degree: highest degree kept, n <= degree.
        order: highest order kept, m <= min(n, order).
        c_nm, s_nm: fully normalized coefficients [-], read-only float64 arrays
            of shape (degree + 1, degree + 1) indexed [n, m]; terms outside the
            truncation, of degree 1 and S_n0 are zero; c_nm[0, 0] = 1 (the point
            mass, which the kernels compute directly).
        source: where the coefficients came from (file name or "zonal").
    """

    mu: float
    r_ref: float
    degree: int
    order: int
    c_nm: np.ndarray
    s_nm: np.ndarray
    source: str

    def __post_init__(self):
        check_truncation(self.degree, self.order, self.source)
        if not (self.mu >= 0.0 and self.r_ref > 0.0):  # mu = 0: no gravity (free-space cases)
            raise ValueError(f"{self.source}: need mu >= 0 and r_ref > 0")
        for name, kind in (("mu", float), ("r_ref", float), ("degree", int), ("order", int)):
            object.__setattr__(self, name, kind(getattr(self, name)))
        shape = (self.degree + 1, self.degree + 1)
        for name in ("c_nm", "s_nm"):
            arr = np.array(getattr(self, name), dtype=np.float64, order="C")
            if arr.shape != shape:
                raise ValueError(f"{self.source}: {name} has shape {arr.shape}, expected {shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # -- constructors -------------------------------------------------------

    @classmethod
    def _from_file(cls, path_or_name, suffix, reader, degree, order) -> SphericalHarmonicGravity:
        """The field truncated at (degree, order) from a coefficient file read by ``reader``."""
        path = resolve(path_or_name, suffix)
        mu, r_ref, coeffs = reader(path, degree, order)
        return cls(mu, r_ref, degree, order, *coeffs, source=path.name)

    @classmethod
    def from_cof(
        cls, path_or_name: str | Path, degree: int, order: int
    ) -> SphericalHarmonicGravity:
        """Read a GMAT ``.cof`` file (fully normalized, SI header).

        ``path_or_name`` is a path, or a bare name such as ``"LP165P"`` that
        resolves to ``assets/gravity/LP165P.cof``.
        """
        return cls._from_file(path_or_name, ".cof", read_cof, degree, order)

    @classmethod
    def from_shadr_txt(
        cls, path_or_name: str | Path, degree: int, order: int
    ) -> SphericalHarmonicGravity:
        """Read a comma-separated SHADR-style text file as distributed with pykep.

        Header ``R [km], GM [km^3/s^2], nmax, mmax``; then rows ``n, m, C, S``
        (fully normalized). A bare name such as ``"jgmro_120d"`` resolves to
        ``assets/gravity/jgmro_120d.txt``.
        """
        return cls._from_file(path_or_name, ".txt", read_shadr_txt, degree, order)

    @classmethod
    def zonal(
        cls,
        mu: float,
        r_ref: float,
        j_unnormalized: Mapping[int, float] | Sequence[float],
    ) -> SphericalHarmonicGravity:
        """Zonal field from unnormalized J_l [-] (Cbar_l0 = -J_l / sqrt(2l + 1)).

        ``j_unnormalized`` is a mapping {l: J_l} with l >= 2, or a sequence
        (J_2, J_3, ..., J_N).
        """
        if isinstance(j_unnormalized, Mapping):
            terms = {int(l): float(j) for l, j in j_unnormalized.items()}
        else:
            terms = {l: float(j) for l, j in enumerate(j_unnormalized, start=2)}
        if any(l < 2 for l in terms):
            raise ValueError(f"zonal: degrees must be >= 2, got {sorted(terms)}")
        degree = max(terms, default=0)
        c_nm, s_nm = empty_coefficients(degree)
        for l, j in terms.items():
            c_nm[l, 0] = -j / sqrt(2.0 * l + 1.0)
        return cls(float(mu), float(r_ref), degree, 0, c_nm, s_nm, source="zonal")

    def j_unnormalized(self) -> np.ndarray:
        """J_n = -C_n0 sqrt(2n + 1) for n = 0..degree (the input of `zonal_acceleration_pcpf`)."""
        n = np.arange(self.degree + 1)
        return np.ascontiguousarray(-self.c_nm[:, 0] * np.sqrt(2 * n + 1))

    def zonal_only(self) -> SphericalHarmonicGravity:
        """Copy with every m > 0 term removed (same degree, order 0)."""
        c_nm, s_nm = empty_coefficients(self.degree)
        c_nm[:, 0] = self.c_nm[:, 0]
        return SphericalHarmonicGravity(
            self.mu, self.r_ref, self.degree, 0, c_nm, s_nm, source=f"{self.source} (zonal only)"
        )

    # -- evaluation ---------------------------------------------------------

    def acceleration(self, r_m) -> np.ndarray:
        """Acceleration [m/s^2] at planet-fixed (pcpf) positions r_m [m], shape (3,) or (N, 3)."""
        pos = _as_positions(r_m, self.source)
        out = np.empty_like(pos)
        _acceleration_rows(pos, *self._kernel_args(), out)
        return out.reshape(np.shape(r_m))

    def potential(self, r_m) -> np.ndarray | float:
        """Potential U [m^2/s^2] (acceleration = +grad U) at positions r_m [m], (3,) or (N, 3)."""
        pos = _as_positions(r_m, self.source)
        out = np.empty(pos.shape[0])
        _potential_rows(pos, *self._kernel_args(), out)
        return float(out[0]) if np.ndim(r_m) == 1 else out

    def _kernel_args(self):
        return self.mu, self.r_ref, self.c_nm, self.s_nm, self.degree, self.order


def _as_positions(r_m, source) -> np.ndarray:
    """Positions as a C-contiguous (N, 3) float64 array [m], none at the origin."""
    pos = np.asarray(r_m, dtype=np.float64)
    if pos.ndim not in (1, 2) or pos.shape[-1] != 3:
        raise ValueError(f"{source}: positions must have shape (3,) or (N, 3), got {pos.shape}")
    pos = np.ascontiguousarray(pos.reshape(-1, 3))
    if not np.all(np.any(pos != 0.0, axis=1)):
        raise ValueError(f"{source}: the field is singular at the origin")
    return pos


# ---- loading a named field (assets/gravity/) -----------------------------------------------------

@functools.lru_cache(maxsize=8)
def load_gravity(name: str, degree: int, order: int, planet: Planet,
                 mu_m3ps2: float = 0.0) -> SphericalHarmonicGravity:
    """A named field from assets/gravity: LP165P (.cof), jgmro_120d (SHADR text), or a zonal field
    J_2..J_degree from a constants file (``mars_constants``: `zonal_from_constants`); ``none`` is
    no gravity at all (mu = 0: free-space verification cases); ``point_mass`` is the central term
    alone, mu = ``mu_m3ps2`` or, if 0, the planet's (degree and order ignored). Cached: fields are
    immutable, and parsing LP165P takes ~0.1 s, which a campaign of short runs would pay each run."""
    fmt = named_format(name)
    if fmt == "none":
        return SphericalHarmonicGravity.zonal(0.0, planet.radius_m, {})
    if fmt == "point_mass":
        field = SphericalHarmonicGravity.zonal(mu_m3ps2 or planet.mu_m3ps2, planet.radius_m, {})
        return dataclasses.replace(field, source="point_mass")
    if fmt == "constants":
        return zonal_from_constants(name, degree)
    if fmt == "cof":
        return SphericalHarmonicGravity.from_cof(name, degree, order)
    return SphericalHarmonicGravity.from_shadr_txt(name, degree, order)


def zonal_from_constants(name: str, degree: int) -> SphericalHarmonicGravity:
    """Zonal field J_2..J_degree from ``assets/gravity/<name>.txt`` (`gravity_files.read_constants`)."""
    path, gm, r_ref, zonals = read_constants(name, degree)
    field = SphericalHarmonicGravity.zonal(gm, r_ref, zonals)
    return dataclasses.replace(field, source=f"{path.name} J2..J{degree}")

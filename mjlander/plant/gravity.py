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
The kernels that evaluate it, numba code, are `mjlander.plant.gravity_kernels`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from math import sqrt
from pathlib import Path

import numpy as np

from mjlander.plant.gravity_files import (check_truncation, empty_coefficients, named_format,
                                          read_cof, read_constants, read_shadr_txt, resolve)
from mjlander.plant.planets import Planet

__all__ = ["SphericalHarmonicGravity", "load_gravity", "zonal_from_constants"]

_KERNELS = ("sh_acceleration_pcpf", "sh_potential_pcpf", "zonal_acceleration_pcpf")


def __getattr__(name: str):
    """The kernels by their former names here, imported (with numba) on first use."""
    if name in _KERNELS:
        from mjlander.plant import gravity_kernels

        return getattr(gravity_kernels, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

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
        return self.acceleration_into(pos, np.empty_like(pos)).reshape(np.shape(r_m))

    def acceleration_into(self, pos: np.ndarray, out: np.ndarray) -> np.ndarray:
        """`acceleration` at C-contiguous (N, 3) float64 positions [m], none at the origin, into
        out (N, 3), unchecked: for a caller at every control tick (the IMU)."""
        from mjlander.plant.gravity_kernels import _acceleration_rows

        _acceleration_rows(pos, *self._kernel_args(), out)
        return out

    def potential(self, r_m) -> np.ndarray | float:
        """Potential U [m^2/s^2] (acceleration = +grad U) at positions r_m [m], (3,) or (N, 3).
        Evaluated by the plant's compiled function (`mjlander.plant.callbacks.compiled`), which
        a run links without loading numba."""
        from mjlander.plant.callbacks.compiled import potential_function

        pos = _as_positions(r_m, self.source)
        at = potential_function()
        c, s, n = self.c_nm.ctypes.data, self.s_nm.ctypes.data, self.c_nm.shape[0]
        out = np.array([at(x, y, z, self.mu, self.r_ref, c, s, n, self.degree, self.order)
                        for x, y, z in pos.tolist()])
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

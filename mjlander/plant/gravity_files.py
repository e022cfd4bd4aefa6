"""Gravity coefficient files (``assets/gravity/`` or a scenario's own): GMAT ``.cof``, SHADR-style
text, and zonal-constants text, read and checked against the truncation asked for. Pure Python and
numpy (no compiled kernels), so that a scenario's field is checked before the simulator is loaded
(`check_named`); `mjlander.plant.gravity` builds the field from what these readers return."""

from __future__ import annotations

import functools
import io
import re
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from mjlander.fileio import read_regular
from mjlander.paths import asset_path

MAX_DEGREE = 500
"""Highest degree the kernels support (size of `mjlander.plant.gravity`'s square-root tables)."""


def check_named(name: str, degree: int, order: int) -> None:
    """Read the named field's file as `mjlander.plant.gravity.load_gravity` will (cached, so it reads it
    once): a degree or order the file cannot give is a TruncationError, a malformed file a
    ValueError. ``none`` and ``point_mass`` read nothing."""
    fmt = named_format(name)
    if fmt == "constants":
        read_constants(name, degree)
    elif fmt == "cof":
        read_cof(resolve(name, ".cof"), degree, order)
    elif fmt == "shadr":
        read_shadr_txt(resolve(name, ".txt"), degree, order)


def named_format(name: str) -> str:
    """How a named field is read: ``none`` and ``point_mass`` (no file), ``constants`` (a zonal
    constants file), ``cof`` (GMAT) or ``shadr`` (SHADR-style text)."""
    if name in ("none", "point_mass"):
        return name
    if name.endswith("_constants"):
        return "constants"
    if name.endswith(".cof") or asset_path("gravity", f"{name}.cof").is_file():
        return "cof"
    return "shadr"


class TruncationError(ValueError):
    """A degree or order (``parameter``) that the kernels or the coefficient file cannot give."""

    def __init__(self, message: str, parameter: str = "degree"):
        super().__init__(message)
        self.parameter = parameter


def check_truncation(degree, order, source) -> None:
    """Raise TruncationError unless 0 <= order <= degree <= MAX_DEGREE (integers)."""
    if not (isinstance(degree, (int, np.integer)) and isinstance(order, (int, np.integer))):
        raise TruncationError(f"{source}: degree and order must be integers")
    if not 0 <= order <= degree <= MAX_DEGREE:
        raise TruncationError(
            f"{source}: need 0 <= order <= degree <= {MAX_DEGREE},"
            f" got degree {degree}, order {order}", "order" if degree <= MAX_DEGREE else "degree"
        )


def resolve(path_or_name, suffix) -> Path:
    """Path of an existing coefficient file; bare names resolve to assets/gravity/<name><suffix>."""
    path = Path(path_or_name)
    if path.parent == Path(".") and not path.suffix:
        path = asset_path("gravity", path.name + suffix)
    if not path.is_file():
        raise ValueError(f"{path}: gravity file not found")
    return path


def empty_coefficients(degree):
    """Zeroed (C, S) arrays of shape (degree + 1, degree + 1) with C_00 = 1."""
    c_nm = np.zeros((degree + 1, degree + 1))
    s_nm = np.zeros((degree + 1, degree + 1))
    c_nm[0, 0] = 1.0
    return c_nm, s_nm


class _CoefficientTable:
    """Collects (n, m, C, S) records of a file into truncated arrays, checking them."""

    def __init__(self, path, file_degree, file_order, degree, order):
        if degree > file_degree:
            raise TruncationError(f"{path}: degree {degree} exceeds the file's maximum {file_degree}")
        if order > file_order:
            raise TruncationError(f"{path}: order {order} exceeds the file's maximum {file_order}",
                                  "order")
        self.path = path
        self.file_degree = file_degree
        self.file_order = file_order
        self.degree = degree
        self.order = order
        self.c_nm, self.s_nm = empty_coefficients(degree)
        self.seen = np.zeros((degree + 1, degree + 1), dtype=bool)

    def add(self, n, m, c, s, line_no):
        """Store one record (normalized C, S [-]) read from line ``line_no``."""
        if not (0 <= m <= n <= self.file_degree and m <= self.file_order):
            raise ValueError(f"{self.path}:{line_no}: (n, m) = ({n}, {m}) outside the file's range")
        if n == 1 and (c != 0.0 or s != 0.0):
            raise ValueError(
                f"{self.path}:{line_no}: nonzero degree-1 term (origin not the centre of mass)"
            )
        if 2 <= n <= self.degree and m <= self.order:
            self.c_nm[n, m] = c
            self.s_nm[n, m] = s if m > 0 else 0.0
            self.seen[n, m] = True

    def arrays(self):
        """(C, S) arrays, after checking every kept degree-2+ term was present."""
        n_idx, m_idx = np.nonzero(np.tril(~self.seen[:, : self.order + 1]))
        missing = [(n, m) for n, m in zip(n_idx, m_idx) if n >= 2]
        if missing:
            raise ValueError(f"{self.path}: missing coefficient (n, m) = {missing[0]}")
        return self.c_nm, self.s_nm


_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][+-]?\d+)?")


def _to_float(text, where) -> float:
    """Parse one Fortran-style real (D or E exponent)."""
    text = text.strip()
    if not _FLOAT_RE.fullmatch(text):
        raise ValueError(f"{where}: cannot read a number from {text!r}")
    return float(text.replace("D", "E").replace("d", "e"))


def _to_int(text, where) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{where}: cannot read an integer from {text.strip()!r}") from None


@functools.lru_cache(maxsize=8)
def read_cof(path, degree, order):
    """(mu [m^3/s^2], R [m], (C, S)) from a GMAT .cof file.

    Layout (GMAT GravityFileUtil): comment lines start with 'C'; ``POTFIELD``
    with nmax in columns 8-10, mmax in 11-13, then free-format "flag GM R
    normalization"; ``RECOEF`` with n in 8-10, m in 11-13, C in 14-37 and S in
    38-58 (the two reals may touch, hence the fixed columns); ``END``.
    """
    check_truncation(degree, order, path)
    table = None
    mu = r_ref = 0.0
    with io.StringIO(read_regular(path, ValueError).decode("ascii", errors="replace")) as lines:
        for line_no, line in enumerate(lines, start=1):
            line = line.rstrip("\r\n")
            where = f"{path}:{line_no}"
            key = line[:8].strip()
            if line.startswith("C") or not line.strip():
                continue
            if key == "END":
                break
            if key == "POTFIELD":
                if table is not None:
                    raise ValueError(f"{where}: second POTFIELD record")
                mu, r_ref, nmax, mmax = _cof_header(line, where)
                table = _CoefficientTable(path, nmax, mmax, degree, order)
            elif key == "RECOEF":
                if table is None:
                    raise ValueError(f"{where}: RECOEF before the POTFIELD record")
                n, m = _to_int(line[8:11], where), _to_int(line[11:14], where)
                s_text = line[38:59]
                s = _to_float(s_text, where) if s_text.strip() else 0.0
                table.add(n, m, _to_float(line[14:38], where), s, line_no)
            else:
                raise ValueError(f"{where}: unknown record {key!r}")
    if table is None:
        raise ValueError(f"{path}: no POTFIELD record")
    return mu, r_ref, table.arrays()


def _cof_header(line, where):
    """(mu [m^3/s^2], R [m], nmax, mmax) from a POTFIELD line."""
    fields = line[14:].split()
    if len(fields) < 3:
        raise ValueError(f"{where}: POTFIELD needs 'flag GM R'")
    mu, r_ref = _to_float(fields[1], where), _to_float(fields[2], where)
    if not (mu > 0.0 and r_ref > 0.0):
        raise ValueError(f"{where}: GM and R must be positive")
    return mu, r_ref, _to_int(line[8:11], where), _to_int(line[11:14], where)


def _km_power(text, power, where) -> float:
    """Decimal text in km^power converted exactly to SI, rounded once to float."""
    try:
        return float(Decimal(text.strip()).scaleb(3 * power))
    except InvalidOperation:
        raise ValueError(f"{where}: cannot read a number from {text.strip()!r}") from None


@functools.lru_cache(maxsize=8)
def read_shadr_txt(path, degree, order):
    """(mu [m^3/s^2], R [m], (C, S)) from a comma-separated SHADR-style text file."""
    check_truncation(degree, order, path)
    with io.StringIO(read_regular(path, ValueError).decode("ascii", errors="replace")) as lines:
        header = next(lines, "").split(",")
        where = f"{path}:1"
        if len(header) != 4:
            raise ValueError(f"{where}: header must be 'R_km,GM_km3s2,nmax,mmax'")
        r_ref, mu = _km_power(header[0], 1, where), _km_power(header[1], 3, where)
        nmax, mmax = _to_int(header[2], where), _to_int(header[3], where)
        table = _CoefficientTable(path, nmax, mmax, degree, order)
        for line_no, line in enumerate(lines, start=2):
            if not line.strip():
                continue
            where = f"{path}:{line_no}"
            fields = line.split(",")
            if len(fields) != 4:
                raise ValueError(f"{where}: expected 'n,m,C,S', got {line.strip()!r}")
            n, m = _to_int(fields[0], where), _to_int(fields[1], where)
            table.add(n, m, _to_float(fields[2], where), _to_float(fields[3], where), line_no)
    if not (mu > 0.0 and r_ref > 0.0):
        raise ValueError(f"{path}:1: GM and R must be positive")
    return mu, r_ref, table.arrays()


_CONSTANT_LINE = re.compile(r"^\s*(GM|R_ref|J(\d+))_\w+\s*=\s*([-+0-9.eE]+)")


@functools.lru_cache(maxsize=8)
def read_constants(name: str, degree: int) -> tuple[Path, float, float, dict[int, float]]:
    """(path, GM [m^3/s^2], R [m], {n: J_n} for n = 2..degree) from ``assets/gravity/<name>.txt``,
    lines ``GM_<body> = ...``, ``R_ref_<body> = ...``, ``J<n>_<body> = ...`` (unnormalized)."""
    path = asset_path("gravity", f"{name}.txt")
    values: dict[str, float] = {}
    zonals: dict[int, float] = {}
    for line in path.read_text().splitlines():
        m = _CONSTANT_LINE.match(line)
        if m:
            if m[2]:
                zonals[int(m[2])] = float(m[3])
            else:
                values[m[1]] = float(m[3])
    for key in ("GM", "R_ref"):
        if key not in values:
            raise ValueError(f"{path}: no {key}")
    missing = [f"J{n}" for n in range(2, degree + 1) if n not in zonals]
    if missing:
        raise TruncationError(f"{path}: no {', '.join(missing[:3])}{' ...' * (len(missing) > 3)}"
                              f" (degree {degree} asked)")
    return path, values["GM"], values["R_ref"], {n: zonals[n] for n in range(2, degree + 1)}

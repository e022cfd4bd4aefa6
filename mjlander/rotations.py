"""A single rotation as scipy's `scipy.spatial.transform.Rotation` computes it, bit for bit, for the
operations a run needs (its initial state, the plant's state, the sensors' and faults' errors),
without importing scipy.spatial: that takes a third of a second, and a run's whole command is
measured against MuJoCo's own floor (docs/accuracy.md, "Whole commands").

`Rotation` has scipy's names and signatures for one rotation, quaternions scalar first (the
project's convention: ``scalar_first=True`` is required). Each method does the arithmetic of
scipy's compiled backend in the same order, in Python floats, and stores the quaternion as scipy
stores it (normalized where scipy normalizes, as is where it does not), so that a trajectory
started from them is the one scipy's would be; tests/test_rotations.py compares each method with
scipy's on random inputs, bit for bit. A matrix scipy would orthogonalize (one further than 1e-12
from orthogonal) or refuse is handed to scipy itself. Interpolation (``Slerp``) stays scipy's.

The arithmetic is also there as functions of quaternion lists (x, y, z, w) (`normalized`,
`compose`, `rotvec_quat`, `quat_rotvec`, `quat_matrix`), for the instruments, which turn a few
quaternions at every tick and so skip the objects.
"""

from __future__ import annotations

import math

import numpy as np


def normalized(q: list[float]) -> list[float]:
    """q / |q| (x y z w), as scipy normalizes."""
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if norm == 0.0:
        raise ValueError("Found zero norm quaternions in `quat`.")
    return [q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm]


def _scalar_first(flag: bool) -> None:
    if not flag:
        raise ValueError("quaternions here are scalar first (wxyz): pass scalar_first=True")


class Rotation:
    """One rotation; its quaternion ``q`` in scipy's order (x, y, z, w)."""

    __slots__ = ("q",)

    def __init__(self, q_xyzw: list[float]):
        self.q = q_xyzw

    @classmethod
    def identity(cls) -> Rotation:
        return cls([0.0, 0.0, 0.0, 1.0])

    @classmethod
    def from_quat(cls, q_wxyz, *, scalar_first: bool = False) -> Rotation:
        _scalar_first(scalar_first)
        w, x, y, z = np.asarray(q_wxyz, dtype=float).tolist()  # the floats float(c) gives
        return cls(normalized([x, y, z, w]))

    @classmethod
    def from_matrix(cls, matrix) -> Rotation:
        m = np.array(matrix, dtype=float)
        if np.linalg.det(m) <= 0 or not np.all(np.isclose(m @ m.T, np.eye(3), atol=1e-12)):
            from scipy.spatial.transform import Rotation as Scipy  # it orthogonalizes or refuses

            return cls.from_quat(Scipy.from_matrix(m).as_quat(scalar_first=True),
                                 scalar_first=True)
        r = m.tolist()
        decision = [r[0][0], r[1][1], r[2][2], r[0][0] + r[1][1] + r[2][2]]
        choice = 0
        for k in range(1, 4):  # the first largest
            if decision[k] > decision[choice]:
                choice = k
        if choice != 3:
            i = choice
            j = (i + 1) % 3
            k = (j + 1) % 3
            q = [0.0] * 4
            q[i] = 1 - decision[3] + 2 * r[i][i]
            q[j] = r[j][i] + r[i][j]
            q[k] = r[k][i] + r[i][k]
            q[3] = r[k][j] - r[j][k]
        else:
            q = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1], 1 + decision[3]]
        return cls(normalized(q))

    @classmethod
    def from_euler(cls, seq: str, angles) -> Rotation:
        """Intrinsic sequences only (upper case, e.g. ``"ZYX"``); angles in radians."""
        if len(seq) != 3 or not set(seq) <= set("XYZ") or seq[0] == seq[1] or seq[1] == seq[2]:
            raise ValueError(f"an intrinsic sequence of three axes (e.g. 'ZYX'), got {seq!r}")
        quat = None
        for axis, angle in zip(seq, (float(a) for a in np.asarray(angles, dtype=float))):
            elementary = [0.0, 0.0, 0.0, math.cos(angle / 2)]
            elementary["XYZ".index(axis)] = math.sin(angle / 2)
            quat = elementary if quat is None else compose(quat, elementary)
        return cls(quat)

    @classmethod
    def from_rotvec(cls, rotvec) -> Rotation:
        return cls(rotvec_quat(np.asarray(rotvec, dtype=float).tolist()))

    def __mul__(self, other: Rotation) -> Rotation:
        if not isinstance(other, Rotation):
            return NotImplemented
        return Rotation(normalized(compose(self.q, other.q)))

    def inv(self) -> Rotation:
        x, y, z, w = self.q
        return Rotation([-x, -y, -z, w])

    def as_quat(self, *, scalar_first: bool = False) -> np.ndarray:
        _scalar_first(scalar_first)
        x, y, z, w = self.q
        return np.array([w, x, y, z])

    def as_matrix(self) -> np.ndarray:
        return quat_matrix(self.q)

    def as_rotvec(self) -> np.ndarray:
        return np.array(quat_rotvec(self.q))

    def apply(self, vectors, inverse: bool = False) -> np.ndarray:
        """``vectors`` (3,) or (N, 3) rotated (by the inverse with ``inverse``): scipy's matrix
        product with the same matrix."""
        m = self.as_matrix()
        return np.asarray(vectors, dtype=float) @ (m if inverse else m.T)


def rotvec_quat(v: list[float]) -> list[float]:
    """The quaternion (x y z w) of rotation vector v, as scipy's from_rotvec."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if angle <= 1e-3:  # scipy's small-angle series
        angle2 = angle * angle
        scale = 0.5 - angle2 / 48 + angle2 * angle2 / 3840
    else:
        scale = math.sin(angle / 2) / angle
    return [scale * v[0], scale * v[1], scale * v[2], math.cos(angle / 2)]


def quat_rotvec(q: list[float]) -> list[float]:
    """The rotation vector of quaternion q (x y z w), as scipy's as_rotvec."""
    if q[3] < 0 or (q[3] == 0 and (q[0], q[1], q[2]) < (0.0, 0.0, 0.0)):
        q = [-c for c in q]  # scipy's canonical cover: w > 0, so 0 <= angle <= pi
    angle = 2 * math.atan2(math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]), q[3])
    if angle <= 1e-3:  # scipy's small-angle series
        angle2 = angle * angle
        scale = 2 + angle2 / 12 + 7 * angle2 * angle2 / 2880
    else:
        scale = angle / math.sin(angle / 2)
    return [scale * q[0], scale * q[1], scale * q[2]]


def quat_matrix(q: list[float]) -> np.ndarray:
    """The rotation matrix of quaternion q (x y z w), as scipy's as_matrix."""
    x, y, z, w = q
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]])


def compose(p: list[float], q: list[float]) -> list[float]:
    """p * q, x y z w (the vector parts' cross product first, as scipy's backend), not
    normalized."""
    cx = p[1] * q[2] - p[2] * q[1]
    cy = p[2] * q[0] - p[0] * q[2]
    cz = p[0] * q[1] - p[1] * q[0]
    return [p[3] * q[0] + q[3] * p[0] + cx,
            p[3] * q[1] + q[3] * p[1] + cy,
            p[3] * q[2] + q[3] * p[2] + cz,
            p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2]]

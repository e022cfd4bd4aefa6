"""`mjlander.rotations.Rotation` against scipy's `Rotation`, bit for bit, on random inputs: every
method a run uses, and their compositions as the plant and the initial states chain them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as Scipy

from mjlander.rotations import Rotation

N = 3000


def _same(ours, theirs) -> bool:
    return np.asarray(ours).tobytes() == np.asarray(theirs).tobytes()  # -0.0 and nan included


@pytest.fixture
def rng():
    return np.random.default_rng(2026)


def _quats(rng, n=N):
    q = rng.normal(size=(n, 4))
    q[: n // 10] *= 1e-3  # short ones, normalized up
    q[n // 10: n // 5, 1:] *= 1e-5  # near the identity: small angles
    return q


def test_from_quat_as_quat_inv_and_matrix(rng):
    for q in _quats(rng):
        ours, theirs = Rotation.from_quat(q, scalar_first=True), Scipy.from_quat(q, scalar_first=True)
        assert _same(ours.as_quat(scalar_first=True), theirs.as_quat(scalar_first=True))
        assert _same(ours.inv().as_quat(scalar_first=True), theirs.inv().as_quat(scalar_first=True))
        assert _same(ours.as_matrix(), theirs.as_matrix())
        assert _same(ours.as_rotvec(), theirs.as_rotvec())


def test_compose_and_apply(rng):
    qs, vs = _quats(rng), rng.normal(size=(N, 3)) * 1e3
    for p, q, v in zip(qs, qs[::-1], vs):
        ours = Rotation.from_quat(p, scalar_first=True) * Rotation.from_quat(q, scalar_first=True)
        theirs = Scipy.from_quat(p, scalar_first=True) * Scipy.from_quat(q, scalar_first=True)
        assert _same(ours.as_quat(scalar_first=True), theirs.as_quat(scalar_first=True))
        assert _same(ours.apply(v), theirs.apply(v))
        assert _same(ours.inv().apply(v), theirs.inv().apply(v))
        assert _same(ours.apply(v, inverse=True), theirs.apply(v, inverse=True))
    ours, theirs = Rotation.from_quat(qs[0], scalar_first=True), Scipy.from_quat(qs[0], scalar_first=True)
    assert _same(ours.apply(vs[:7]), theirs.apply(vs[:7]))  # one rotation, several vectors


def test_from_matrix(rng):
    for q in _quats(rng):
        m = Scipy.from_quat(q).as_matrix()
        assert _same(Rotation.from_matrix(m).as_quat(scalar_first=True),
                     Scipy.from_matrix(m).as_quat(scalar_first=True))
    for angle in rng.uniform(-4.0, 4.0, 200):  # the plant's pcpf -> pci turn about z
        c, s = np.cos(angle), np.sin(angle)
        m = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T
        assert _same(Rotation.from_matrix(m).as_quat(scalar_first=True),
                     Scipy.from_matrix(m).as_quat(scalar_first=True))
    skewed = np.eye(3) + 1e-6 * rng.normal(size=(3, 3))  # scipy orthogonalizes it: so do we
    assert _same(Rotation.from_matrix(skewed).as_quat(scalar_first=True),
                 Scipy.from_matrix(skewed).as_quat(scalar_first=True))
    with pytest.raises(ValueError, match="determinant"):
        Rotation.from_matrix(-np.eye(3))


def test_from_euler_and_rotvec(rng):
    for seq in ("ZYX", "ZXZ", "XYZ"):
        for angles in rng.uniform(-7.0, 7.0, size=(N // 3, 3)):
            assert _same(Rotation.from_euler(seq, angles).as_quat(scalar_first=True),
                         Scipy.from_euler(seq, angles).as_quat(scalar_first=True))
    for v in rng.normal(size=(N, 3)) * np.geomspace(1e-7, 3.0, N)[:, None]:
        assert _same(Rotation.from_rotvec(v).as_quat(scalar_first=True),
                     Scipy.from_rotvec(v).as_quat(scalar_first=True))
        assert _same(Rotation.from_rotvec(v).as_rotvec(), Scipy.from_rotvec(v).as_rotvec())
    with pytest.raises(ValueError, match="intrinsic"):
        Rotation.from_euler("zyx", [0.1, 0.2, 0.3])


def test_quaternions_are_scalar_first_only():
    with pytest.raises(ValueError, match="scalar first"):
        Rotation.from_quat([1.0, 0.0, 0.0, 0.0])


def test_the_midpoint_of_two_attitudes_is_scipy_s_slerp(rng):
    """The IMU's mid-interval attitude (`mjlander.plant.instruments`): Slerp at 1/2 as scipy
    computes it, r0 * exp(log(r0^-1 r1) / 2)."""
    from scipy.spatial.transform import Slerp

    for p, q in zip(_quats(rng, 500), _quats(rng, 500)[::-1]):
        r0, r1 = Rotation.from_quat(p, scalar_first=True), Rotation.from_quat(q, scalar_first=True)
        ours = r0 * Rotation.from_rotvec((r0.inv() * r1).as_rotvec() * 0.5)
        theirs = Slerp([0.0, 1.0], Scipy.from_quat([p, q], scalar_first=True))(0.5)
        assert _same(ours.as_quat(scalar_first=True), theirs.as_quat(scalar_first=True))

"""The shared frame maths (`mjlander_controllers.frames`) against independent references: scipy's
rotations, MuJoCo's quaternion functions, and the geometry each frame is defined by."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjlander_controllers import frames

QUATS = Rotation.random(20, random_state=3).as_quat(scalar_first=True)


def test_enu_basis_is_east_north_up():
    rng = np.random.default_rng(0)
    for r in rng.normal(size=(20, 3)) * 1.7e6:
        east, north, up = frames.enu_basis(r)
        np.testing.assert_allclose(np.array([east, north, up]) @ np.array([east, north, up]).T,
                                   np.eye(3), atol=1e-15)
        np.testing.assert_allclose(np.cross(east, north), up, atol=1e-15)  # right-handed
        np.testing.assert_allclose(up, r / np.linalg.norm(r), atol=1e-15)
        assert east[2] == 0.0 and north[2] > 0.0  # east horizontal to the spin axis, north toward it
    lat, lon = 0.4, -1.1  # against the closed form at a latitude and longitude
    r = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
    np.testing.assert_allclose(frames.enu_basis(3.0 * r), [
        [-math.sin(lon), math.cos(lon), 0.0],
        [-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat)], r],
        atol=1e-15)
    assert frames.enu_basis(np.array([0.0, 0.0, 5.0]))[0].tolist() == [0.0, 1.0, 0.0]  # the pole


def test_quaternions_match_scipy_and_mujoco():
    v = np.array([0.3, -1.0, 2.0])
    for q, p in zip(QUATS, QUATS[::-1]):
        rot = Rotation.from_quat(q, scalar_first=True)
        np.testing.assert_allclose(frames.rotation_matrix(q), rot.as_matrix(), atol=1e-14)
        np.testing.assert_allclose(frames.quat_rotate(q, v), rot.apply(v), atol=1e-14)
        out = np.zeros(3)
        mujoco.mju_rotVecQuat(out, v, q)
        np.testing.assert_allclose(frames.quat_rotate(q, v), out, atol=1e-14)
        prod = np.zeros(4)
        mujoco.mju_mulQuat(prod, q, p)
        np.testing.assert_allclose(frames.quat_mul(q, p), prod, atol=1e-15)
    # broadcast over leading axes: row by row the same as one at a time
    np.testing.assert_array_equal(frames.quat_rotate(QUATS, v),
                                  [frames.quat_rotate(q, v) for q in QUATS])
    np.testing.assert_array_equal(frames.quat_mul(QUATS, QUATS[::-1]),
                                  [frames.quat_mul(q, p) for q, p in zip(QUATS, QUATS[::-1])])


def test_cross_is_numpy_s_bit_for_bit():
    rng = np.random.default_rng(5)
    for a, b in rng.normal(size=(2000, 2, 3)) * np.geomspace(1e-8, 1e8, 2000)[:, None, None]:
        assert frames.cross(a, b).tobytes() == np.cross(a, b).tobytes()


def test_tilt_is_the_angle_from_the_vertical():
    up = np.array([0.0, 0.0, 1.0])
    for deg in (0.0, 2.0, 45.0, 90.0, 135.0, 180.0):
        axis = np.array([math.sin(math.radians(deg)), 0.0, math.cos(math.radians(deg))])
        assert frames.tilt_deg(axis, up) == pytest.approx(deg, abs=1e-6)  # arccos near 0: ~1e-8 rad
    axes = frames.quat_rotate(QUATS, np.array([1.0, 0.0, 0.0]))
    ups = np.tile(up, (len(QUATS), 1))
    np.testing.assert_allclose(frames.tilt_deg(axes, ups),
                               np.degrees(np.arccos(np.clip(axes[:, 2], -1.0, 1.0))), atol=1e-12)


def test_cylindrical_round_trip_and_axes():
    p, pd = np.array([1.7385e6, 1234.0, -2.5]), np.array([-3.0, 4.0, 0.002])
    r, v = frames.pci_from_cylindrical(p, pd)
    assert r[2] == p[0] and math.hypot(r[0], r[1]) == pytest.approx(p[1])
    assert math.atan2(r[1], r[0]) == pytest.approx(p[2])
    back = frames.cylindrical_from_pci(r, v)
    assert back[0] == pytest.approx(p) and back[1] == pytest.approx(pd)
    # x_hat along pci z, r_hat radial from the axis, theta_hat = x_hat x r_hat
    axes = frames.cylindrical_axes_pci(p[2])
    np.testing.assert_allclose(axes[:, 0], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(axes[:, 1], [r[0], r[1], 0.0] / np.hypot(r[0], r[1]), atol=1e-15)
    np.testing.assert_allclose(np.cross(axes[:, 0], axes[:, 1]), axes[:, 2], atol=1e-15)


def test_cylindrical_euler123_quaternion_forms_match_the_matrix_forms():
    """The per-tick quaternion forms against the matrix ones and scipy: q of
    `body_to_pci_cylindrical` (scalar part >= 0), and the angles read back from it."""
    rng = np.random.default_rng(2)
    for _ in range(200):
        theta, a = rng.uniform(-3.0, 3.0), rng.uniform(-1.2, 1.2, size=3)
        rot = frames.body_to_pci_cylindrical(theta, a)
        q = np.array(frames.quat_cylindrical_euler123(theta, a))
        want = Rotation.from_matrix(rot).as_quat(scalar_first=True)
        np.testing.assert_allclose(q, want if want[0] >= 0.0 else -want, atol=1e-15)
        assert q[0] >= 0.0
        np.testing.assert_allclose(frames.euler123_cylindrical_quat(theta, q), a, atol=1e-14)
        np.testing.assert_allclose(frames.euler123_cylindrical_quat(theta, q),
                                   frames.euler123_cylindrical(theta, rot), atol=1e-14)


def test_euler123_is_x_then_y_then_z_and_inverts():
    rng = np.random.default_rng(1)
    for a in rng.uniform(-1.2, 1.2, size=(20, 3)):
        c = frames.euler123_matrix(*a)
        # frame -> body: the transpose of the active intrinsic X, then Y', then Z''
        np.testing.assert_allclose(c, Rotation.from_euler("XYZ", a).as_matrix().T, atol=1e-14)
        assert frames.euler123_from_matrix(c) == pytest.approx(a, abs=1e-12)
        theta = a[0] + 0.5
        rot = frames.body_to_pci_cylindrical(theta, a)
        np.testing.assert_allclose(rot, frames.cylindrical_axes_pci(theta) @ c.T, atol=1e-15)
        np.testing.assert_allclose(frames.euler123_cylindrical(theta, rot), a, atol=1e-12)

"""Frame maths shared by the plant and flight software, written once: pure numpy, no MuJoCo.

Frames (as in `mjlander_controllers.api`): ``pci`` planet-centred inertial, ``pcpf`` planet-fixed
(both with z along the spin axis, equal at t = 0), ``body`` (x along the thrust axis), ``enu`` local
east-north-up at a point, and the cylindrical frame about pci z: coordinates (x, r, theta) with x
along pci z, r the distance from the axis, theta from pci x toward pci y, local unit vectors
(x_hat, r_hat, theta_hat). Quaternions are scalar-first (w, x, y, z) and rotate body components into
the frame they are given in.

The plant uses these for initial states, sensor models, readouts and recordings; flight software
for its navigation. Functions that run at every control tick are plain float arithmetic.
"""

from __future__ import annotations

import math

import numpy as np


# ---- east-north-up ------------------------------------------------------------------------------

def enu_basis(r_m: np.ndarray) -> np.ndarray:
    """Rows east, north, up at position r (same frame as r); on the spin axis east is taken along
    +y."""
    up = r_m / np.linalg.norm(r_m)
    east = np.cross([0.0, 0.0, 1.0], up)
    if np.linalg.norm(east) < 1e-9:
        east = np.array([0.0, 1.0, 0.0])
    east /= np.linalg.norm(east)
    return np.array([east, np.cross(up, east), up])


# ---- quaternions --------------------------------------------------------------------------------

def rotation_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """Matrix of a scalar-first unit quaternion: with a packet's ``q_pci_wxyz``, R_pci<-body (its
    columns are the body axes in pci components). Plain arithmetic: it runs at every tick."""
    w, x, y, z = np.asarray(q_wxyz, float).tolist()
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])


def quat_rotate(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v rotated by the unit quaternion(s) q, broadcast over leading axes:
    v + 2 u x (u x v + w v), u the vector part. One quaternion and one vector (every control
    tick) in plain floats, the same operations in the same order as the broadcast form."""
    q, v = np.asarray(q_wxyz, float), np.asarray(v, float)
    if q.shape == (4,) and v.shape == (3,):
        w, ux, uy, uz = q.tolist()
        vx, vy, vz = v.tolist()
        tx, ty, tz = uy * vz - uz * vy + w * vx, uz * vx - ux * vz + w * vy, ux * vy - uy * vx + w * vz
        return np.array([vx + 2.0 * (uy * tz - uz * ty), vy + 2.0 * (uz * tx - ux * tz),
                         vz + 2.0 * (ux * ty - uy * tx)])
    u, w = q[..., 1:], q[..., :1]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors in plain floats: np.cross's operations in its order, at a twentieth
    of its cost on one pair (it runs at every tick)."""
    ax, ay, az = np.asarray(a, float).tolist()
    bx, by, bz = np.asarray(b, float).tolist()
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a b of quaternions, broadcast over leading axes."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw],
                    axis=-1)


def tilt_deg(thrust_axis: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Angle between the thrust axis (body x) and the local vertical [deg], both unit vectors in
    one frame; (3,) or (n, 3) each."""
    cos = (np.asarray(thrust_axis)[..., None, :] @ np.asarray(up)[..., :, None])[..., 0, 0]
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


# ---- the cylindrical frame ----------------------------------------------------------------------

def cylindrical_axes_pci(theta: float) -> np.ndarray:
    """Columns x_hat, r_hat, theta_hat of the local cylindrical frame at theta, pci components."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[0.0, c, -s], [0.0, s, c], [1.0, 0.0, 0.0]])


def cylindrical_from_pci(r_pci_m, v_pci_mps) -> tuple[np.ndarray, np.ndarray]:
    """(x, r, theta) [m, m, rad] and (x', r', theta') [m/s, m/s, rad/s] of a pci state."""
    p, pd = cylindrical_from_pci_floats([float(a) for a in r_pci_m], [float(a) for a in v_pci_mps])
    return np.array(p), np.array(pd)


def cylindrical_from_pci_floats(r_pci_m, v_pci_mps) -> tuple[tuple, tuple]:
    """`cylindrical_from_pci` of three floats each, as tuples (it runs at every tick)."""
    px, py, pz = r_pci_m
    vx, vy, vz = v_pci_mps
    rho2 = px * px + py * py
    rho = math.sqrt(rho2)
    return (pz, rho, math.atan2(py, px)), (vz, (px * vx + py * vy) / rho, (px * vy - py * vx) / rho2)


def pci_from_cylindrical(p, p_dot) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of `cylindrical_from_pci`: r = x x_hat + r r_hat, v = x' x_hat + r' r_hat +
    r theta' theta_hat."""
    x, r, theta = (float(a) for a in p)
    xd, rd, thd = (float(a) for a in p_dot)
    c, s = math.cos(theta), math.sin(theta)
    vt = r * thd
    return np.array([r * c, r * s, x]), np.array([rd * c - vt * s, rd * s + vt * c, xd])


# ---- the 1-2-3 Euler sequence -------------------------------------------------------------------

def euler123_matrix(a1: float, a2: float, a3: float) -> np.ndarray:
    """C = R_z(a3) R_y(a2) R_x(a1), the elementary frame-to-body matrices: rotations taken in turn
    about axes 1, 2, 3. C takes the reference frame's components to body components (C^T, body to
    reference, is X(a1) Y(a2) Z(a3) of active rotations)."""
    return np.array(euler123_rows(a1, a2, a3))


def euler123_rows(a1: float, a2: float, a3: float) -> list:
    """`euler123_matrix` as a list of rows of floats (plain arithmetic: it runs at every tick)."""
    c1, s1 = math.cos(a1), math.sin(a1)
    c2, s2 = math.cos(a2), math.sin(a2)
    c3, s3 = math.cos(a3), math.sin(a3)
    return [[c3 * c2, c3 * s2 * s1 + s3 * c1, -c3 * s2 * c1 + s3 * s1],
            [-s3 * c2, -s3 * s2 * s1 + c3 * c1, s3 * s2 * c1 + c3 * s1],
            [s2, -c2 * s1, c2 * c1]]


def euler123_from_matrix(c: np.ndarray) -> tuple[float, float, float]:
    """(a1, a2, a3) [rad] of `euler123_matrix` from C (reference -> body); singular at
    a2 = +-90 deg."""
    return (math.atan2(-c[2, 1], c[2, 2]), math.asin(max(-1.0, min(1.0, c[2, 0]))),
            math.atan2(-c[1, 0], c[0, 0]))


def body_to_pci_cylindrical(theta: float, euler123) -> np.ndarray:
    """Body -> pci rotation of an attitude given by 1-2-3 angles from the cylindrical frame at
    theta (its axes x_hat, r_hat, theta_hat as 1, 2, 3)."""
    return cylindrical_axes_pci(theta) @ euler123_matrix(*euler123).T


def euler123_cylindrical(theta: float, rot_body_to_pci: np.ndarray) -> np.ndarray:
    """The 1-2-3 angles of a body -> pci rotation seen from the cylindrical frame at theta."""
    r = np.asarray(rot_body_to_pci, float).tolist()
    return np.array(_euler123_cylindrical(theta, r[0][2], r[1][2], r[2][2], r[2][1], r[2][0]))


def euler123_cylindrical_quat(theta: float, q_wxyz) -> tuple[float, float, float]:
    """`euler123_cylindrical` of the body -> pci rotation of a scalar-first unit quaternion, from the
    five matrix entries it needs (plain arithmetic: it runs at every tick)."""
    w, x, y, z = q_wxyz.tolist() if isinstance(q_wxyz, np.ndarray) else q_wxyz
    return _euler123_cylindrical(theta, 2.0 * (x * z + w * y), 2.0 * (y * z - w * x),
                                 1.0 - 2.0 * (x * x + y * y), 2.0 * (y * z + w * x),
                                 2.0 * (x * z - w * y))


def _euler123_cylindrical(theta, r02, r12, r22, r21, r20):
    """`euler123_from_matrix` of C = R^T A(theta) from the entries of R (body -> pci) it reads:
    A's columns are (0, 0, 1), (c, s, 0), (-s, c, 0), so C[i, 0] = R[2, i],
    C[2, 1] = c R[0, 2] + s R[1, 2] and C[2, 2] = -s R[0, 2] + c R[1, 2]."""
    c, s = math.cos(theta), math.sin(theta)
    return (math.atan2(-(c * r02 + s * r12), c * r12 - s * r02), math.asin(max(-1.0, min(1.0, r22))),
            math.atan2(-r21, r20))


def quat_cylindrical_euler123(theta: float, euler123) -> tuple[float, float, float, float]:
    """The scalar-first quaternion (w >= 0) of `body_to_pci_cylindrical`: q_z(theta) q_A q_x(a1)
    q_y(a2) q_z(a3), q_A = (1, -1, -1, -1)/2 the cylindrical axes at theta = 0 (x -> z, y -> x,
    z -> y: -120 deg about (1, 1, 1)), each q_n(a) the active rotation by a about axis n (C^T = X(a1) Y(a2)
    Z(a3), `euler123_matrix`). Plain arithmetic: it runs at every tick."""
    a1, a2, a3 = (0.5 * float(a) for a in euler123)
    h = 0.5 * float(theta)
    cz, sz = math.cos(h), math.sin(h)
    w, x, y, z = 0.5 * (cz + sz), 0.5 * (sz - cz), -0.5 * (cz + sz), 0.5 * (sz - cz)  # q_z q_A
    c, s = math.cos(a1), math.sin(a1)
    w, x, y, z = w * c - x * s, x * c + w * s, y * c + z * s, z * c - y * s  # * q_x(a1)
    c, s = math.cos(a2), math.sin(a2)
    w, x, y, z = w * c - y * s, x * c - z * s, y * c + w * s, z * c + x * s  # * q_y(a2)
    c, s = math.cos(a3), math.sin(a3)
    w, x, y, z = w * c - z * s, x * c + y * s, y * c - x * s, z * c + w * s  # * q_z(a3)
    return (w, x, y, z) if w >= 0.0 else (-w, -x, -y, -z)


# ---- the landing site ---------------------------------------------------------------------------

def aim_site_rad(vehicle, latitude_deg: float | None, longitude_deg: float | None
                 ) -> tuple[float, float]:
    """(latitude, longitude) [rad] of the site a controller aims at: the ones it was given (its
    parameters), else the scenario's ``[target]`` (``VehicleInfo.target``)."""
    if latitude_deg is not None and longitude_deg is not None:
        return math.radians(latitude_deg), math.radians(longitude_deg)
    if latitude_deg is not None or longitude_deg is not None:
        raise ValueError("give both target_latitude_deg and target_longitude_deg, or neither")
    if vehicle.target is None:
        raise ValueError("no landing site: give target_latitude_deg and target_longitude_deg, "
                         "or a [target] in the scenario")
    return vehicle.target.latitude_rad, vehicle.target.longitude_rad


def sensor_axes(boresight_body) -> np.ndarray:
    """(3, 3) columns x, y, z of an instrument's frame in body axes: z the unit boresight, x the
    part of body z across it (body y when the boresight lies within 8 deg of body z), y = z x x."""
    z = np.asarray(boresight_body, float)
    z = z / np.linalg.norm(z)
    ref = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.99 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])

"""The nadir camera against the geometry: the corners of a checkerboard on the ground, found in the
rendered frame, lie at their pinhole projection K [R | t] X; its bright squares are where the
albedo puts them; the range of each pixel is MuJoCo's own ray cast (`mj_ray`, on the plant's
model) along that pixel's ray, over fixed patches and the planet's terrain as its patch is loaded
under the vehicle (its rocks within their drawn facets); a seed gives the same frame; the frame
reaches flight software in `SensorPacket.camera` at the camera's period; without a camera neither
its module nor a GL backend is imported. Skipped, naming why, where no OpenGL backend works."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial.transform import Rotation

from mjlander import scenario as scenario_mod
from mjlander.plant import camera
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.plant.terrain import GROUND_GROUP
from mjlander.scenario import Camera, Sensors, Terrain
from mjlander.sim.simulation import Simulation

SQUARE_M = 2.0
SPEC = Camera(enabled=True, width=320, height=240, fov_rad=0.7)
TERRAIN = Terrain(kind="slope", size_m=40.0, albedo_checker_m=SQUARE_M)


def test_without_a_camera_neither_its_module_nor_the_renderer_is_imported():
    code = ("import sys; from mjlander import scenario; from mjlander.sim.simulation import Simulation; "
            "from mjlander.scenario import Sensors, Imu; import dataclasses; "
            "sc = scenario.load('hover50'); sc = sc.with_overrides(sensors=Sensors(imu=Imu(enabled=True)), "
            "sim=dataclasses.replace(sc.sim, duration_s=0.2)); Simulation(sc, seed=0).run(); "
            "print(sorted(m for m in sys.modules if m == 'mjlander.plant.camera' or m.startswith(('mujoco.egl', 'mujoco.osmesa', 'OpenGL'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "MUJOCO_GL": "disable"})
    assert out.stdout.strip() == "[]", out.stdout


def _gl_or_skip():
    try:
        frames = camera.Frames(8, 8)
        frames.load(mujoco.MjModel.from_xml_string("<mujoco/>"))
        frames.close()
    except RuntimeError as exc:
        pytest.skip(f"no OpenGL backend: {exc}")


@pytest.fixture(scope="module")
def gl():
    _gl_or_skip()


def _physics(terrain=TERRAIN) -> Physics:
    sc = scenario_mod.load("droptest").with_overrides(terrain=terrain, sensors=Sensors(camera=SPEC))
    return Physics(PlantConfig.of(sc))


def _place(ph: Physics, centre_patch_m, tilt_rad: float, azimuth_rad: float, roll_rad: float):
    """The vehicle's centre of mass at centre_patch_m in the patch frame, body x (the camera's
    boresight is -x) tilted from the patch normal by tilt_rad toward azimuth_rad, rolled about it."""
    m, d = ph.model, ph.data
    mujoco.mj_kinematics(m, d)
    g = m.geom("terrain").id
    origin, rot = d.geom_xpos[g].copy(), d.geom_xmat[g].reshape(3, 3).copy()
    tilt = Rotation.from_rotvec(tilt_rad * np.array([-math.sin(azimuth_rad), math.cos(azimuth_rad), 0]))
    # body x along the patch's +z, tilted, then rolled about body x
    body_in_patch = tilt * Rotation.from_matrix([[0, 0, 1], [0, 1, 0], [-1, 0, 0]]).inv() \
        * Rotation.from_rotvec([roll_rad, 0.0, 0.0])
    rot_body = rot @ body_in_patch.as_matrix()
    r = origin + rot @ np.asarray(centre_patch_m, float)
    ph.set_state(r, np.zeros(3), Rotation.from_matrix(rot_body).as_quat(scalar_first=True), np.zeros(3))
    return origin, rot, rot_body


def _project(points_pcpf: np.ndarray, eye_pcpf: np.ndarray, rot_body: np.ndarray,
             axes_body: np.ndarray, k: np.ndarray) -> np.ndarray:
    """K [R | t] X: (n, 2) pixel coordinates (u along the columns, v the rows) and depth z."""
    cam = (points_pcpf - eye_pcpf) @ rot_body @ axes_body  # camera-frame components
    uvw = cam @ k.T
    return uvw[:, :2] / uvw[:, 2:], cam[:, 2]


def _saddles(grey: np.ndarray, margin: int = 6) -> np.ndarray:
    """(n, 2) (u, v) of the image's saddle points (a checkerboard's corners), each refined to a
    fraction of a pixel: the extrema of minus the Hessian's determinant of the smoothed image,
    then the stationary point of a quadratic fitted to the smoothed image over 5 x 5 pixels."""
    g = ndimage.gaussian_filter(grey.astype(float), 1.5)
    gxx = ndimage.gaussian_filter(grey.astype(float), 1.5, order=(0, 2))
    gyy = ndimage.gaussian_filter(grey.astype(float), 1.5, order=(2, 0))
    gxy = ndimage.gaussian_filter(grey.astype(float), 1.5, order=(1, 1))
    response = gxy ** 2 - gxx * gyy
    peaks = (response == ndimage.maximum_filter(response, size=7)) & (response > 0.2 * response.max())
    out = []
    dy, dx = np.mgrid[-2:3, -2:3]
    a = np.column_stack([dx.ravel() ** 2, dx.ravel() * dy.ravel(), dy.ravel() ** 2, dx.ravel(),
                         dy.ravel(), np.ones(25)])
    for i, j in zip(*np.nonzero(peaks)):
        if not (margin <= i < grey.shape[0] - margin and margin <= j < grey.shape[1] - margin):
            continue
        c = np.linalg.lstsq(a, g[i - 2:i + 3, j - 2:j + 3].ravel(), rcond=None)[0]
        h = np.array([[2 * c[0], c[1]], [c[1], 2 * c[2]]])
        step = np.linalg.solve(h, -c[3:5])  # (dx, dy) of the stationary point
        if np.all(np.abs(step) <= 1.5):
            out.append((j + 0.5 + step[0], i + 0.5 + step[1]))  # pixel centres at +1/2
    return np.array(out)


POSES = [((0.3, -0.2, 20.0), 0.0, 0.0, 0.4), ((1.1, 0.7, 25.0), math.radians(12.0), 0.8, -0.3),
         ((-0.6, 1.4, 18.0), math.radians(25.0), 2.5, 1.2)]


@pytest.mark.parametrize("pose", POSES)
def test_checkerboard_corners_lie_at_their_pinhole_projection(gl, pose):
    ph = _physics()
    origin, rot, rot_body = _place(ph, *pose)
    cam = camera.Camera(SPEC, np.random.default_rng(0))
    frame = cam.sample(ph, 0.0, 0.0)
    top = ph.model.geom_size[ph.model.geom("terrain").id][2]
    n = np.arange(-9, 10) * SQUARE_M
    gx, gy = np.meshgrid(n, n)
    corners = origin + np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, top)]) @ rot.T
    eye = ph.data.qpos[:3] + rot_body @ cam.position_body
    uv, z = _project(corners, eye, rot_body, frame.axes_body, frame.intrinsics_px)
    inside = (z > 0) & (uv[:, 0] > 10) & (uv[:, 0] < SPEC.width - 10) & (uv[:, 1] > 10) & (
        uv[:, 1] < SPEC.height - 10)
    found = _saddles(frame.rgb[..., 0])
    assert inside.sum() >= 12 and len(found) >= inside.sum()
    offset = np.array([found[np.argmin(np.hypot(*(found - p).T))] - p for p in uv[inside]])
    # the albedo's texels (camera.TEXELS over the 40-m patch: 0.039 m) bound what the frame can
    # say: an edge is where the texel centres change colour, within half a texel of the board's,
    # and the corner detector's own scatter on a blurred edge. A texel spans f texel / z pixels.
    texel_px = frame.intrinsics_px[0, 0] * (TERRAIN.size_m / camera.TEXELS) / z[inside]
    assert np.all(np.hypot(*offset.T) < texel_px), np.hypot(*offset.T).max()
    assert np.sqrt(np.mean(offset ** 2)) < 0.5 * texel_px.mean()
    # no systematic offset: a half-pixel convention or a principal point astray would show here
    assert np.all(np.abs(offset.mean(axis=0)) < 0.05), offset.mean(axis=0)


def test_bright_squares_are_where_the_albedo_puts_them(gl):
    ph = _physics()
    origin, rot, rot_body = _place(ph, (0.0, 0.0, 20.0), math.radians(8.0), 0.5, 0.9)
    cam = camera.Camera(SPEC, np.random.default_rng(0))
    frame = cam.sample(ph, 0.0, 0.0)
    top = ph.model.geom_size[ph.model.geom("terrain").id][2]
    centres = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * 0.5 * SQUARE_M
    pts = origin + np.column_stack([centres, np.full(4, top)]) @ rot.T
    uv, _ = _project(pts, ph.data.qpos[:3], rot_body, frame.axes_body, frame.intrinsics_px)
    grey = frame.rgb[..., 0].astype(float)
    values = [grey[int(v), int(u)] for u, v in uv]
    expect = camera.albedo(TERRAIN, centres[:, 0], centres[:, 1])
    assert expect[0] > expect[1] and expect[2] > expect[3]  # +x+y and -x-y bright
    assert values[0] > values[1] + 50 and values[2] > values[3] + 50, values


def test_each_pixels_range_is_the_ray_cast_along_its_ray(gl):
    cratered = Terrain(kind="heightfield", size_m=40.0, resolution=101, crater_count=3,
                       crater_max_radius_m=6.0, rock_count=0)
    for ground in (TERRAIN, cratered):
        ph = _physics(ground)
        _place(ph, (2.0, -1.0, 22.0), math.radians(14.0), 1.0, 0.3)
        cam = camera.Camera(SPEC, np.random.default_rng(0))
        frame = cam.sample(ph, 0.0, 0.0)
        x, rot_body = ph.data.qpos[:3].copy(), np.empty(9)
        mujoco.mju_quat2Mat(rot_body, ph.data.qpos[3:7])
        rays = camera.pixel_rays(SPEC)[::8, ::8].reshape(-1, 3)
        dirs = (rays / np.linalg.norm(rays, axis=1, keepdims=True)) @ (
            rot_body.reshape(3, 3) @ frame.axes_body).T
        groups = np.zeros(6, np.uint8)
        groups[GROUND_GROUP] = 1
        geomid = np.zeros(1, np.int32)
        cast = np.array([mujoco.mj_ray(ph.model, ph.data, x, dv, groups, 1, -1, geomid)
                         for dv in dirs])
        assert np.all(cast > 0.0)
        # single precision: the depth buffer near d = near / z ~ 2e-3 resolves 1.2e-7 of z
        # (3.6e-6 m at 30 m), the mesh's vertices (|v| < 30 m) 2e-6 m
        np.testing.assert_allclose(frame.range_m[::8, ::8].ravel(), cast, atol=2e-5, rtol=0)


def test_a_seed_gives_the_same_frame_and_it_reaches_the_packet_at_its_period(gl):
    base = scenario_mod.load("droptest")
    spec = dataclasses.replace(SPEC, period_s=0.1, width=64, height=48)
    sc = base.with_overrides(terrain=TERRAIN, sensors=Sensors(camera=spec),
                             sim=dataclasses.replace(base.sim, duration_s=0.3))
    runs = []
    for _ in range(2):
        got = []

        class Rec:
            def reset(self, vehicle, control_period_s, seed):
                self.vehicle = vehicle

            def step(self, t_s, sensors):
                got.append(sensors)
                from mjlander_controllers.api import ActuatorCommand
                return ActuatorCommand()

        Simulation(sc, seed=3, controller=Rec()).run()
        runs.append(got)
    a, b = runs
    frames = [p.camera for p in a if p.camera is not None]
    assert len(frames) >= 2 and all(p.camera is None for p in a if round(p.t_s / 0.05) % 2)
    for p, q in zip(a, b):
        assert (p.camera is None) == (q.camera is None)
        if p.camera is not None:
            assert p.camera.t_s == p.t_s
            np.testing.assert_array_equal(p.camera.rgb, q.camera.rgb)
            np.testing.assert_array_equal(p.camera.range_m, q.camera.range_m)


def _planet_cast(ph: Physics, frame, step: int = 4):
    """(rendered range, mj_ray's range, hit geom, cosine of the incidence on a rock's sphere (1 on
    the heightfield)) for every step-th pixel."""
    x, rot_body = ph.data.qpos[:3].copy(), np.empty(9)
    mujoco.mju_quat2Mat(rot_body, ph.data.qpos[3:7])
    rays = camera.pixel_rays(SPEC)[::step, ::step].reshape(-1, 3)
    dirs = (rays / np.linalg.norm(rays, axis=1, keepdims=True)) @ (
        rot_body.reshape(3, 3) @ frame.axes_body).T
    groups = np.zeros(6, np.uint8)
    groups[GROUND_GROUP] = 1
    geomid = np.zeros(1, np.int32)
    cast, hit, cos = [], [], []
    for dv in dirs:
        cast.append(mujoco.mj_ray(ph.model, ph.data, x, dv, groups, 1, -1, geomid))
        hit.append(int(geomid[0]))
        normal = x + cast[-1] * dv - ph.data.geom_xpos[hit[-1]]
        sphere = ph.model.geom_type[hit[-1]] == mujoco.mjtGeom.mjGEOM_SPHERE
        cos.append(-normal @ dv / np.linalg.norm(normal) if sphere else 1.0)
    return frame.range_m[::step, ::step].ravel(), np.array(cast), np.array(hit), np.array(cos)


def test_over_the_planets_terrain_the_range_follows_the_loaded_patch_and_its_rocks(gl):
    sc = scenario_mod.load("droptest_planet").with_overrides(sensors=Sensors(camera=SPEC))
    ph = Physics(PlantConfig.of(sc))
    east, north, up = ph.site_enu_basis()
    cam = camera.Camera(SPEC, np.random.default_rng(0))
    terrain = ph.model.geom("terrain").id
    for offset_m in (0.0, 60.0):  # the second patch is loaded 60 m east: the scene is rebuilt
        r = (ph.planet.radius_m + 15.0) * up + offset_m * east
        q = Rotation.from_matrix(np.column_stack([up, east, north])).as_quat(scalar_first=True)
        ph.set_state(r, np.cross([0.0, 0.0, ph.rotation_radps], r), q, np.zeros(3))
        assert ph.patch.load(r)
        mujoco.mj_forward(ph.model, ph.data)
        rendered, cast, hit, cos = _planet_cast(ph, cam.sample(ph, 0.0, 0.0))
        on_ground, on_rock = hit == terrain, (hit != terrain) & (cos > 0.5)
        assert np.all(cast > 0.0) and on_ground.sum() > 1000 and on_rock.sum() > 10
        np.testing.assert_allclose(rendered[on_ground], cast[on_ground], atol=2e-5, rtol=0)
        # a rock is drawn as MuJoCo's sphere of numstacks x numslices flat facets, each inside
        # the sphere by up to r (1 - cos(pi / (2 numstacks)) cos(pi / numslices)) along its
        # normal, so by that over the cosine of the incidence along the ray
        q_ = cam.model.vis.quality
        sag = 1.0 - math.cos(math.pi / (2 * q_.numstacks)) * math.cos(math.pi / q_.numslices)
        bound = sag * ph.model.geom_size[hit[on_rock], 0] / cos[on_rock]
        assert np.all(np.abs(rendered[on_rock] - cast[on_rock]) <= bound)

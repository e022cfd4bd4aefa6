"""The nadir camera (``[sensors.camera]``): an RGB frame and the range along each pixel's ray,
rendered by MuJoCo's offscreen renderer (``mjr_render`` into an OpenGL context: ``egl`` or
``osmesa`` without a display, `gl_context`). This module, and with it the renderer, is imported
only when a scenario puts a camera on board (`mjlander.plant.sensors`).

The camera renders a scene of its own, not the plant's model: the plant's world is planet-fixed, a
planet radius from its origin, where OpenGL's single-precision vertices would be ~0.1 m apart, and
its ground beyond a patch is a sphere MuJoCo draws as a coarse polygon. The scene holds the ground
patch (the ``slope`` box's top face, or the heightfield's samples of ``heightfield`` and
``planet``) as a mesh in the patch's own frame, textured with the terrain's albedo (`albedo`), the
``planet`` kind's rocks as spheres, and the camera in a mocap body, posed each frame from the
plant's state relative to the patch. The scene is built again when the ``planet`` kind's patch is
loaded elsewhere (`mjlander.plant.terrain.Patch`). The lander itself is not drawn; nor is the
sphere beyond a patch (the altimeter's rays do not meet it either).

The frame is a pinhole's: pixel (i, j) (row i, column j, each covering [j, j + 1] x [i, i + 1])
looks along ((j + 1/2 - cx) / f, (i + 1/2 - cy) / f, 1) in the camera frame (x along the columns,
y along the rows, z the boresight; `mjlander_controllers.frames.sensor_axes`), f = (height / 2) /
tan(fov / 2), (cx, cy) = (width / 2, height / 2): OpenGL's perspective frustum, MuJoCo's camera
looking along its -z with its y up (so its axes are x, -y, -z of the camera frame). Its depth
buffer gives the distance along the optical axis, z; the range along the pixel's ray is
z |(x_n, y_n, 1)|.

Light: MuJoCo's headlight (a directional light along the optical axis: ambient 0.2, diffuse 0.8;
an assumption, the sun's direction is not modelled) on a Lambertian ground, no specular. Exposure:
the terrain's mean albedo reads half of full scale (an assumption: an auto-exposure). No noise.
"""

from __future__ import annotations

import importlib
import math
import os

import mujoco
import numpy as np

from mjlander_controllers.api import CameraReading
from mjlander_controllers.frames import sensor_axes

from mjlander.plant.instruments import Now, _Instrument

TEXELS = 1024  # albedo texture texels per side of the patch
HEADLIGHT_AMBIENT, HEADLIGHT_DIFFUSE = 0.2, 0.8  # assumption (module docstring)


def albedo(cfg, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """The ground's albedo at patch coordinates (x, y) [m] (the patch's own axes, origin at its
    centre): ``cfg.albedo``, or with ``albedo_checker_m`` a checkerboard of squares of that side
    with a corner at the centre, alternately ``albedo (1 + contrast)`` and ``albedo (1 - contrast)``
    (the square at +x, +y the bright one; ``slope`` and ``heightfield`` only: the ``planet``
    kind's patch moves with the vehicle)."""
    if cfg.albedo_checker_m <= 0.0 or cfg.kind == "planet":
        return np.full(np.broadcast(x_m, y_m).shape, cfg.albedo)
    parity = (np.floor(x_m / cfg.albedo_checker_m) + np.floor(y_m / cfg.albedo_checker_m)) % 2
    return cfg.albedo * (1.0 + cfg.albedo_contrast * (1.0 - 2.0 * parity))


def intrinsics(spec) -> np.ndarray:
    """K [px] of a camera table: f = (height / 2) / tan(fov / 2), the centre at the image's."""
    f = 0.5 * spec.height / math.tan(0.5 * spec.fov_rad)
    return np.array([[f, 0.0, 0.5 * spec.width], [0.0, f, 0.5 * spec.height], [0.0, 0.0, 1.0]])


def pixel_rays(spec) -> np.ndarray:
    """(height, width, 3) each pixel centre's ray (x_n, y_n, 1) in the camera frame, not
    normalised (its norm turns the depth buffer's z into the range along the ray)."""
    k = intrinsics(spec)
    x = (np.arange(spec.width) + 0.5 - k[0, 2]) / k[0, 0]
    y = (np.arange(spec.height) + 0.5 - k[1, 2]) / k[1, 1]
    xn, yn = np.meshgrid(x, y)
    return np.stack([xn, yn, np.ones_like(xn)], axis=-1)


def _geom_pose(m: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray]:
    """(position pcpf, R pcpf<-geom) of a ground geom: of the world body, or of a mocap body (the
    ``planet`` kind's, placed by `mjlander.plant.terrain.Patch` in the model itself)."""
    b = m.geom_bodyid[g]
    rb, rg = np.empty(9), np.empty(9)
    mujoco.mju_quat2Mat(rb, m.body_quat[b])
    mujoco.mju_quat2Mat(rg, m.geom_quat[g])
    rb = rb.reshape(3, 3)
    return m.body_pos[b] + rb @ m.geom_pos[g], rb @ rg.reshape(3, 3)


def ground_grid(physics) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(origin pcpf [m], R pcpf<-patch, (rows, cols, 3) vertices in the patch frame [m], half
    sides [m]) of the ground patch's surface: the ``slope`` box's top face (2 x 2 corners) or the
    heightfield's samples (``heightfield``, ``planet``; MuJoCo's: column c at x = -sx + 2 sx c /
    (ncol - 1), row r at y = -sy + 2 sy r / (nrow - 1), height data[r, c] sz over the geom's
    origin)."""
    m = physics.model
    g = m.geom("terrain").id
    origin, rot = _geom_pose(m, g)
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
        sx, sy, sz = m.geom_size[g]
        x, y = np.meshgrid([-sx, sx], [-sy, sy])
        z = np.full_like(x, sz)
    else:
        h = m.geom_dataid[g]
        nrow, ncol, adr = int(m.hfield_nrow[h]), int(m.hfield_ncol[h]), int(m.hfield_adr[h])
        sx, sy, sz, _ = m.hfield_size[h]
        x, y = np.meshgrid(np.linspace(-sx, sx, ncol), np.linspace(-sy, sy, nrow))
        z = m.hfield_data[adr:adr + nrow * ncol].reshape(nrow, ncol) * sz
    return origin, rot, np.stack([x, y, z], axis=-1), np.array([sx, sy])


def ground_rocks(physics, origin: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """(n, 4) centre in the patch frame [m] and radius [m] of each rock sphere of the ground
    (the ``planet`` kind's pool; the unused ones lie 1 mm across below the ground)."""
    m = physics.model
    out = []
    for name in physics.ground.geoms[1:]:
        g = m.geom(name).id
        centre, _ = _geom_pose(m, g)
        out.append([*(rot.T @ (centre - origin)), m.geom_size[g, 0]])
    return np.array(out).reshape(-1, 4)


def scene_spec(grid: np.ndarray, half_m: np.ndarray, texture: np.ndarray, rocks: np.ndarray,
               spec) -> mujoco.MjSpec:
    """The camera's scene: the patch's surface as a textured mesh (two triangles a cell, the
    texture spanning the patch), the rocks as spheres of the mean albedo, and the camera in the
    mocap body ``mount``."""
    s = mujoco.MjSpec()
    s.stat.extent = 1.0  # the clipping planes below in metres
    s.visual.map.znear, s.visual.map.zfar = spec.near_m, spec.max_range_m
    s.visual.global_.offwidth, s.visual.global_.offheight = spec.width, spec.height
    s.visual.quality.offsamples = 0  # no multisampling: each pixel is its centre's ray
    s.visual.headlight.ambient = [HEADLIGHT_AMBIENT] * 3
    s.visual.headlight.diffuse = [HEADLIGHT_DIFFUSE] * 3
    s.visual.headlight.specular = [0.0] * 3
    tex = s.add_texture(name="albedo", type=mujoco.mjtTexture.mjTEXTURE_2D,
                        width=texture.shape[1], height=texture.shape[0], nchannel=3)
    tex.data = texture.tobytes()
    mat = s.add_material(name="albedo", specular=0.0, shininess=0.0, reflectance=0.0)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "albedo"
    rows, cols, _ = grid.shape
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a, b = (r * cols + c).ravel(), (r * cols + c + 1).ravel()
    e, f = ((r + 1) * cols + c).ravel(), ((r + 1) * cols + c + 1).ravel()
    faces = np.concatenate([np.column_stack([a, b, f]), np.column_stack([a, f, e])])
    uv = np.column_stack([(grid[..., 0].ravel() + half_m[0]) / (2.0 * half_m[0]),
                          (grid[..., 1].ravel() + half_m[1]) / (2.0 * half_m[1])])
    mesh = s.add_mesh(name="ground", uservert=grid.reshape(-1).tolist(),
                      userface=faces.ravel().tolist(), usertexcoord=uv.ravel().tolist(),
                      userfacetexcoord=faces.ravel().tolist())
    mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    mesh.needhull = False  # drawn, never collided: no convex hull
    s.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="ground",
                         material="albedo", contype=0, conaffinity=0)
    for k, (x, y, z, radius) in enumerate(rocks):
        s.worldbody.add_geom(name=f"rock_{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0],
                             pos=[x, y, z], rgba=[0.5, 0.5, 0.5, 1.0], contype=0, conaffinity=0)
    mount = s.worldbody.add_body(name="mount", mocap=True)
    mount.add_camera(name="nadir", fovy=math.degrees(spec.fov_rad))
    return s


def albedo_texture(cfg, half_m: np.ndarray) -> np.ndarray:
    """(TEXELS, TEXELS, 3) uint8 grey texture of the albedo over the patch, row r at
    v = (r + 1/2) / TEXELS (the patch's y), column c at u (its x); the mean albedo at half scale."""
    u = (np.arange(TEXELS) + 0.5) / TEXELS
    x, y = np.meshgrid((2.0 * u - 1.0) * half_m[0], (2.0 * u - 1.0) * half_m[1])
    grey = np.clip(albedo(cfg, x, y) / (2.0 * cfg.albedo), 0.0, 1.0) if cfg.albedo > 0 else 0.0 * x
    return np.repeat(np.round(255.0 * grey).astype(np.uint8)[..., None], 3, axis=-1)


def gl_context(width: int, height: int):
    """An OpenGL context, current: ``MUJOCO_GL``'s backend (``egl``, ``osmesa``, ``glfw``), or,
    unset, glfw with a display and EGL without (MuJoCo picks its own backend when it is first
    imported; the camera picks when it is built)."""
    name = gl_backend()
    try:
        context = importlib.import_module(f"mujoco.{name}").GLContext(width, height)
        context.make_current()
    except Exception as exc:  # no such backend, or no device behind it
        raise _no_gl(name, exc) from exc
    return context


def gl_backend() -> str:
    name = os.environ.get("MUJOCO_GL", "").lower().strip()
    if not name:
        name = "glfw" if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") else "egl"
    return name


def _no_gl(name: str, exc: BaseException) -> RuntimeError:
    return RuntimeError(f"sensors.camera: no OpenGL context through '{name}' ({exc}); set "
                        "MUJOCO_GL to egl, osmesa or glfw")


class Frames:
    """MuJoCo's offscreen rendering of a scene's camera 0 into one OpenGL context, the scene
    loaded (`load`) when it changes."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.context = gl_context(width, height)
        self.mjr = None
        self.option, self.camera = mujoco.MjvOption(), mujoco.MjvCamera()
        self.camera.type, self.camera.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, 0
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.rgb = np.empty((height, width, 3), np.uint8)
        self.depth = np.empty((height, width), np.float32)

    def load(self, model: mujoco.MjModel) -> None:
        """The model to draw (its meshes and textures uploaded), in place of the last one."""
        self.context.make_current()
        if self.mjr is not None:
            self.mjr.free()
        try:  # a context that was made but draws nowhere (glfw without a display) fails here
            self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        except mujoco.FatalError as exc:
            raise _no_gl(gl_backend(), exc) from exc
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
        self.mjr.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # reversed z, as mujoco.Renderer
        self.model, self.scene = model, mujoco.MjvScene(model, maxgeom=model.ngeom + 8)

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(rgb (height, width, 3) uint8, z (height, width) [m] along the optical axis), row 0
        at the top: the colour of a lit pass, the depth of a segmentation pass (the lit pass
        offsets its polygons' depth, by ~6e-7 of the buffer here; as mujoco.Renderer does)."""
        self.context.make_current()
        mujoco.mjv_updateScene(self.model, data, self.option, None, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        mujoco.mjr_render(self.rect, self.scene, self.mjr)
        mujoco.mjr_readPixels(self.rgb, None, self.rect, self.mjr)
        flags = self.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        mujoco.mjr_render(self.rect, self.scene, self.mjr)
        mujoco.mjr_readPixels(None, self.depth, self.rect, self.mjr)
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
        # reversed z: OpenGL's perspective depth (z_ndc + 1) / 2 taken from 1, 1 at the near
        # plane and 0 at the far; inverted as mujoco.Renderer does, with the projection's
        # coefficients in single precision as the GPU has them (the double-precision inversion
        # n f / (d (f - n) + n) reads 1.4e-5 of the range long here)
        extent = self.model.stat.extent
        near = np.float32(self.model.vis.map.znear * extent)
        far = np.float32(self.model.vis.map.zfar * extent)
        c = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
        z = float(d) / (np.flipud(self.depth).astype(np.float64) + float(c))
        return np.flipud(self.rgb).copy(), z

    def close(self) -> None:
        if self.mjr is not None:
            self.mjr.free()
        self.context.free()


class Camera(_Instrument):
    field = "camera"

    def __init__(self, spec, rng):
        super().__init__(spec, rng)
        self.axes = sensor_axes(spec.boresight_body)
        # MuJoCo's camera frame: x the columns, y up the rows, looking along -z
        self.gl_axes = self.axes * np.array([1.0, -1.0, -1.0])
        self.k = intrinsics(spec)
        self.ray_norm = np.linalg.norm(pixel_rays(spec), axis=-1)
        self.frames: Frames | None = None  # built at the first frame
        self.patch_centre: np.ndarray | None = None  # the planet patch the scene was built on

    def _build(self, physics) -> None:
        """The scene from the plant's ground as it is now."""
        self.origin, self.patch_rot, grid, half = ground_grid(physics)
        texture = albedo_texture(physics.config.terrain, half)
        rocks = ground_rocks(physics, self.origin, self.patch_rot)
        self.model = scene_spec(grid, half, texture, rocks, self.spec).compile()
        self.data = mujoco.MjData(self.model)
        if self.frames is None:
            self.frames = Frames(self.spec.width, self.spec.height)
        self.frames.load(self.model)
        if physics.patch is not None:
            self.patch_centre = physics.patch.centre

    def _stale(self, physics) -> bool:
        """No scene yet, or the planet's patch has been loaded elsewhere since it was built."""
        if self.frames is None:
            return True
        return physics.patch is not None and physics.patch.centre is not self.patch_centre

    def sample(self, physics, t_s, dt_s, now=None):
        if self._stale(physics):
            self._build(physics)
        x, rot, _, _ = (now or Now(physics)).pose()
        to_patch = self.patch_rot.T  # the scene is the patch's frame
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, (to_patch @ rot @ self.gl_axes).ravel())
        self.data.mocap_pos[0] = to_patch @ (x + rot @ self.position_body - self.origin)
        self.data.mocap_quat[0] = quat
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        rgb, z = self.frames.render(self.data)
        range_m = np.where(z < self.spec.max_range_m * (1.0 - 1e-6), z * self.ray_norm, np.nan)
        return CameraReading(t_s, rgb, range_m, self.position_body.copy(), self.axes.copy(),
                             self.k.copy())

"""Surfaces for a recording (`mjlander.viz.recording`), as numbers: the compiled model's geoms as
triangle meshes built with trimesh from their own types, sizes and meshes; the checkered patch of
the reference sphere at the landing site (`site_patch`, `patch_edges`); the planet's baked
shading and the part of its sphere an eye sees; and `to_rerun_quat`, the one place where
MuJoCo's and Rerun's quaternion conventions meet."""

from __future__ import annotations

import functools
import math
from typing import Any

import mujoco
import numpy as np
import rerun as rr
from scipy.optimize import brentq

PATCH_HALF_M = 1000.0  # the ground patch at the site reaches this far east, west, north and south
PATCH_CELLS = 60  # cells across the patch, growing from PATCH_CELL_M at the centre to its edge
PATCH_CELL_M = 2.0
CONJ = np.array([1.0, -1.0, -1.0, -1.0])  # conjugate


def to_rerun_quat(q_wxyz: Any) -> np.ndarray:
    """MuJoCo's scalar-first (w, x, y, z) quaternion(s), shape (..., 4) -> Rerun's (x, y, z, w).
    The one place where the two conventions meet."""
    q = np.asarray(q_wxyz, dtype=float)
    return q[..., [1, 2, 3, 0]]


# ---- meshes from the compiled model ---------------------------------------------------------------
Mesh = tuple  # (vertices (n, 3), triangles (m, 3), vertex normals (n, 3)), in the geom's frame


def geom_mesh(model: mujoco.MjModel, g: int, detail: int = 2) -> Mesh | None:
    """Geom g as a triangle mesh in its own frame, built with trimesh from the compiled model's
    type and size (None for planes and other types without a surface to draw)."""
    t, size = int(model.geom_type[g]), model.geom_size[g]
    G = mujoco.mjtGeom
    if t in (G.mjGEOM_SPHERE, G.mjGEOM_CAPSULE, G.mjGEOM_CYLINDER, G.mjGEOM_BOX, G.mjGEOM_ELLIPSOID):
        return primitive(t, tuple(float(x) for x in size), detail)
    if t == G.mjGEOM_MESH:
        import trimesh

        k = int(model.geom_dataid[g])
        v0, nv = int(model.mesh_vertadr[k]), int(model.mesh_vertnum[k])
        f0, nf = int(model.mesh_faceadr[k]), int(model.mesh_facenum[k])
        return _flat(trimesh.Trimesh(model.mesh_vert[v0:v0 + nv].copy(),
                                     model.mesh_face[f0:f0 + nf].copy(), process=False))
    if t == G.mjGEOM_HFIELD:
        return _hfield_mesh(model, int(model.geom_dataid[g]))
    return None


@functools.lru_cache(maxsize=256)
def primitive(t: int, size: tuple, detail: int) -> Mesh:
    import trimesh

    G = mujoco.mjtGeom
    if t in (G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID):
        v, f, n = unit_sphere(detail)
        scale = np.array(size[:3] if t == G.mjGEOM_ELLIPSOID else (size[0],) * 3)
        normals = n / scale
        return v * scale, f, normals / np.linalg.norm(normals, axis=1, keepdims=True)
    if t == G.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=[16, 16])
        v = np.asarray(mesh.vertices)
        axis = v.copy()  # normal: from the nearest point of the axis segment
        axis[:, :2] = 0.0
        axis[:, 2] = np.clip(v[:, 2], -size[1], size[1])
        normals = v - axis
        return v, np.asarray(mesh.faces), normals / np.linalg.norm(normals, axis=1, keepdims=True)
    if t == G.mjGEOM_CYLINDER:
        return _flat(trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=48))
    return _flat(trimesh.creation.box(extents=2.0 * np.array(size[:3])))


def _flat(mesh) -> Mesh:
    """Unshared vertices, one normal per face, so that edges render sharp."""
    faces = np.asarray(mesh.faces)
    verts = np.asarray(mesh.vertices)[faces].reshape(-1, 3)
    normals = np.repeat(np.asarray(mesh.face_normals), 3, axis=0)
    return verts, np.arange(len(verts)).reshape(-1, 3), normals


def _hfield_mesh(model: mujoco.MjModel, k: int) -> Mesh:
    nrow, ncol = int(model.hfield_nrow[k]), int(model.hfield_ncol[k])
    rx, ry, top, _ = model.hfield_size[k]
    adr = int(model.hfield_adr[k])
    z = model.hfield_data[adr:adr + nrow * ncol].reshape(nrow, ncol) * top  # rows along y
    xs, ys = np.linspace(-rx, rx, ncol), np.linspace(-ry, ry, nrow)
    x, y = np.meshgrid(xs, ys)
    verts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    dz_dy, dz_dx = np.gradient(z, ys, xs)
    normals = np.column_stack([-dz_dx.ravel(), -dz_dy.ravel(), np.ones(z.size)])
    i = np.arange(nrow * ncol).reshape(nrow, ncol)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return verts, faces, normals / np.linalg.norm(normals, axis=1, keepdims=True)


@functools.lru_cache(maxsize=4)
def unit_sphere(subdivisions: int) -> Mesh:
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(mesh.vertices)
    return v, np.asarray(mesh.faces), v / np.linalg.norm(v, axis=1, keepdims=True)


def mesh3d(mesh, rgba) -> rr.Mesh3D:
    verts, faces, normals = mesh
    return rr.Mesh3D(vertex_positions=verts, triangle_indices=faces, vertex_normals=normals,
                     albedo_factor=_rgba8(rgba))


def _rgba8(rgba) -> list[int]:
    return [int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgba]


def patch_edges(half_m: float = PATCH_HALF_M, cells: int = PATCH_CELLS,
                centre_m: float = PATCH_CELL_M) -> np.ndarray:
    """Cell edges along one axis of the site patch [m]: a sinh spacing, ``centre_m`` wide at the
    centre, ``half_m`` at either end, so one mesh shows the scale of the lander and the land
    around it."""
    k = cells // 2
    b = brentq(lambda b: centre_m * math.sinh(b * k) / math.sinh(b) - half_m, 1e-6, 10.0)
    a = centre_m / math.sinh(b)
    return a * np.sinh(b * np.arange(-k, k + 1))


def site_patch(radius_m: float, rgba=(0.55, 0.55, 0.55, 1.0)) -> rr.Mesh3D:
    """A checkered square of the reference sphere centred on the site, in the site frame (z up,
    the origin on the sphere): vertices on the sphere, normals radial; the planet's colour, every
    other cell darker."""
    edges = patch_edges()
    n = len(edges) - 1
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    quads = np.stack([np.stack([edges[i + a], edges[j + b]], axis=-1) for a, b in corners],
                     axis=2).reshape(-1, 2)  # (cells * 4, east/north)
    tangent = np.column_stack([quads, np.full(len(quads), radius_m)])  # from the planet centre
    normals = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
    verts = normals * radius_m - [0.0, 0.0, radius_m]
    cells = np.arange(n * n)
    faces = np.concatenate([np.column_stack([4 * cells, 4 * cells + 1, 4 * cells + 2]),
                            np.column_stack([4 * cells, 4 * cells + 2, 4 * cells + 3])])
    shade = np.where(((i + j) % 2).ravel() == 0, 1.0, 0.8)[:, None]
    colors = np.column_stack([np.asarray(_rgba8(rgba[:3]), float) * shade, np.full(n * n, 255.0)])
    return rr.Mesh3D(vertex_positions=verts, triangle_indices=faces, vertex_normals=normals,
                     vertex_colors=np.repeat(colors.round().astype(np.uint8), 4, axis=0))


def unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, float) / np.linalg.norm(v)


def shaded(normals: np.ndarray, rgba, sun: np.ndarray, ambient: float = 0.3) -> np.ndarray:
    """Vertex colours (uint8 RGBA) of a surface lit by a sun in direction ``sun`` (Lambert's
    cosine law over an ambient share): the viewer lights from the eye, so a sphere seen from afar
    is one flat disc without this."""
    light = ambient + (1.0 - ambient) * np.clip(normals @ unit(sun), 0.0, 1.0)
    rgb = np.asarray(_rgba8(rgba[:3]), float)[None, :] * light[:, None]
    return np.column_stack([rgb.round(), np.full(len(normals), 255.0)]).astype(np.uint8)


def seen_faces(verts: np.ndarray, faces: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """Which faces of a unit sphere's mesh reach into the cap seen from ``eye`` (in sphere radii
    from the centre; the cap's angular radius is acos(1/|eye|)). The planet is drawn this part
    only: a face behind it would show through in the viewer's depth buffer."""
    cap = math.acos(min(1.0, 1.0 / float(np.linalg.norm(eye))))
    centres = verts[faces].mean(axis=1)
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    reach = np.arccos(np.clip(np.einsum("fj,fkj->fk", centres, verts[faces]), -1.0, 1.0)).max(axis=1)
    away = np.arccos(np.clip(centres @ (eye / np.linalg.norm(eye)), -1.0, 1.0))
    return away - reach < cap

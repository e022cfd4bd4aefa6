"""The static scene of a recording (`mjlander.viz.recording`), logged once: the lander's bodies,
geoms, jets and engines from the compiled model (`log_lander`), with the styles its time series
share; and, once the site frame is fixed (`Site`), the planet and the ground (`log_ground`), the
site's east-north-up axes, the touchdown point and the target (`log_markers`), and the markers
where faults began (`log_fault_marks`)."""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import rerun as rr

from mjlander_controllers.frames import enu_basis, quat_mul, quat_rotate

from mjlander.viz import rerun_layout as layout
from mjlander.viz.rerun_layout import TIMELINE
from mjlander.viz.rerun_meshes import (CONJ, geom_mesh, mesh3d, primitive, seen_faces, shaded,
                                       site_patch, to_rerun_quat, unit, unit_sphere)

if TYPE_CHECKING:
    from mjlander.plant.physics import Physics

PLANET_SUBDIVISIONS = 5  # icosphere of the planet: 20480 faces
PLANET_BELOW_M = 20.0  # the planet's mesh is drawn this far inside the reference sphere, so that
# the patch at the site is the only surface there (the icosphere has a vertex on the equator at
# longitude 0, where hover50 lands)
AGGREGATION = "MinMax"  # every series: many samples in a pixel are drawn as their range
_COLORS = {"main": (255, 210, 90), "jet": (255, 120, 0), "contact": (0, 200, 255),
           "trajectory": (90, 170, 255), "nozzle": (255, 140, 0), "plumb": (60, 60, 60),
           "fault": (230, 40, 40), "axes": [(230, 60, 60), (60, 180, 60), (70, 110, 240)],
           "touchdown": (255, 255, 255), "target": (40, 220, 120), "touchdown_line": (140, 140, 140)}
SITE_AXES_RADII = 3.0  # the site's east-north-up arrows: this many lander radii long
SUN_FROM_EYE = 0.5  # the planet's baked shading: the sun at the site's zenith, tilted this much
# towards the overview's eye (the site brightest, the limb dark: a depth cue at planet scale)


def _mat2quat(mat: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat, dtype=float).ravel())
    return q


@dataclasses.dataclass(frozen=True)
class Site:
    """The site frame: east-north-up, its origin on the reference sphere (radius ``radius_m``)
    under a planet-fixed position (`under`)."""

    R: np.ndarray  # planet-fixed -> site components
    origin: np.ndarray  # planet-fixed [m]
    q_site: np.ndarray  # wxyz, planet-fixed -> site
    radius_m: float

    @classmethod
    def under(cls, r_pcpf_m: np.ndarray, radius_m: float) -> "Site":
        R = enu_basis(r_pcpf_m)
        return cls(R=R, origin=radius_m * R[2], q_site=_mat2quat(R), radius_m=radius_m)


@dataclasses.dataclass(frozen=True)
class Lander:
    """The lander's entities, as `log_lander` logged them."""

    body_path: dict[int, str]  # MuJoCo body -> entity path
    moving: list[int]  # the jointed bodies, whose poses are sampled
    pose_rows: np.ndarray  # rows of xpos/xquat sampled: the jointed bodies, then their parents
    radius_m: float  # how far the drawn geoms reach from the root body's origin
    jet_paths: list[str]
    engine_paths: list[str]


# ---- the lander: nothing here depends on the site -------------------------------------------------
def log_lander(rec: rr.RecordingStream, ph: "Physics", collision_geoms: bool) -> Lander:
    """The lander's bodies, geoms, jets and engines (poses in their parents), the series'
    names and styles: nothing here depends on the site."""
    m = ph.model
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/follow", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    body_path = {}
    root = ph.index.root
    moving = []
    for b in ph.index.lander_bodies:  # parents come before children in MuJoCo's body order
        name = m.body(b).name or f"body_{b}"
        path = "world/lander" if b == root else f"{body_path[int(m.body_parentid[b])]}/{name}"
        body_path[b] = path
        if b == root:
            continue
        if m.body_jntnum[b] > 0:
            moving.append(b)
        else:
            rec.log(path, rr.Transform3D(translation=m.body_pos[b],
                                         quaternion=to_rerun_quat(m.body_quat[b])), static=True)
    pose_rows = np.array(moving + [int(m.body_parentid[b]) for b in moving], int)
    pads = set(ph.index.pad_geoms)
    reach = []  # how far each drawn geom reaches from the root body's origin [m]
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        if b not in body_path:
            continue
        visual = (m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0) or g in pads
        if not (visual or collision_geoms):
            continue
        mesh = geom_mesh(m, g, detail=2 if visual else 1)
        if mesh is None:
            continue
        reach.append(np.linalg.norm(ph.data.geom_xpos[g] - ph.data.xpos[root]) + m.geom_rbound[g])
        path = f"{body_path[b]}/{'geoms' if visual else 'collision'}/{m.geom(g).name or f'geom_{g}'}"
        rec.log(path, rr.Transform3D(translation=m.geom_pos[g],
                                     quaternion=to_rerun_quat(m.geom_quat[g])), static=True)
        rec.log(path, mesh3d(mesh, m.geom_rgba[g]), static=True)
    jet_paths, engine_paths = _log_thrusters(rec, ph, body_path)
    lander = Lander(body_path=body_path, moving=moving, pose_rows=pose_rows,
                    radius_m=float(max(reach, default=1.0)), jet_paths=jet_paths,
                    engine_paths=engine_paths)
    _log_styles(rec, ph, lander)
    return lander


def _log_thrusters(rec: rr.RecordingStream, ph: "Physics",
                   body_path: dict[int, str]) -> tuple[list[str], list[str]]:
    """The engines: a frame per thrust site (z axis: the force on the vehicle), a nozzle on each
    jet; their entity paths (jets, engines)."""
    m = ph.model
    jet_paths = []
    for name, s in zip(ph.index.jet_names, ph.index.jet_sites):
        path = f"{body_path[int(m.site_bodyid[s])]}/jets/{name}"
        jet_paths.append(path)
        rec.log(path, rr.Transform3D(translation=m.site_pos[s],
                                     quaternion=to_rerun_quat(m.site_quat[s])), static=True)
        radius, half = m.site_size[s, 0], m.site_size[s, 1]
        nozzle = primitive(int(mujoco.mjtGeom.mjGEOM_CYLINDER), (float(radius), float(half), 0.0), 2)
        rec.log(f"{path}/nozzle", mesh3d(nozzle, np.array(_COLORS["nozzle"] + (255,)) / 255.0),
                static=True)
    engine_paths = []
    for name, act in zip(ph.index.engine_names, ph.index.act_engines):
        s = int(m.actuator_trnid[act, 0])
        path = f"{body_path[int(m.site_bodyid[s])]}/{name}"
        engine_paths.append(path)
        rec.log(path, rr.Transform3D(translation=m.site_pos[s],
                                     quaternion=to_rerun_quat(m.site_quat[s])), static=True)
    return jet_paths, engine_paths


def _log_styles(rec: rr.RecordingStream, ph: "Physics", lander: Lander) -> None:
    """Static components shared by every row of the time-varying entities: arrows' colours
    and radii, series' names, min/max aggregation on every series."""
    rec.log("world/trajectory", rr.LineStrips3D.from_fields(
        radii=rr.Radius.ui_points(2.0), colors=_COLORS["trajectory"]), static=True)
    rec.log("world/follow/plumb", rr.LineStrips3D.from_fields(
        radii=rr.Radius.ui_points(1.0), colors=_COLORS["plumb"]), static=True)
    for path, kind, radius in [(p, "main", 0.06) for p in lander.engine_paths] + [
            (p, "jet", 0.025) for p in lander.jet_paths]:
        rec.log(path, rr.Arrows3D.from_fields(origins=[0.0, 0.0, 0.0], radii=radius,
                                              colors=_COLORS[kind]), static=True)
    rec.log("world/contacts/forces", rr.Arrows3D.from_fields(radii=0.03, colors=_COLORS["contact"]),
            static=True)
    rec.log("world/contacts/points", rr.Points3D.from_fields(radii=0.05, colors=_COLORS["contact"]),
            static=True)
    rec.log(lander.engine_paths[0], rr.Arrows3D.from_fields(labels=["exhaust"], show_labels=True),
            static=True)  # which way the arrows point (the start event says the scales)
    ix = ph.index
    engines = ["main"] if ix.engine_names == ["main_engine"] else list(ix.engine_names)
    names = {"altitude_m": ["root body altitude"], "pad_clearance_m": ["pad clearance"],
             "speed_mps": ["vertical", "horizontal"], "tilt_deg": ["tilt"],
             "rate_degps": ["x", "y", "z"], "thrust_N": engines + (["jets (sum)"] if ix.jet_names else []),
             "throttle": engines, "mass_kg": ["mass"], "pad_force_N": list(ix.pad_names),
             **{entity: jets for entity, jets in layout.jet_groups(ix.jet_names)}}
    if ix.struts:
        names["strut_stroke_m"] = [j.name for j in ix.struts]
    for name, series in names.items():
        rec.log(f"plots/{name}", rr.SeriesLines(names=series, aggregation_policy=AGGREGATION),
                static=True)
    for p in layout.FLIGHT_PLOTS:
        if p.touchdown_line:
            rec.log(f"plots/{p.entities[0]}/{layout.TOUCHDOWN_LINE}", rr.SeriesLines(
                names=["touchdown"], colors=_COLORS["touchdown_line"], widths=1.0,
                aggregation_policy=AGGREGATION), static=True)


# ---- in the site frame ----------------------------------------------------------------------------
def log_ground(rec: rr.RecordingStream, ph: "Physics", site: Site, eye_site_m: np.ndarray) -> None:
    """The planet and the ground in the site frame (static): the part of the planet sphere
    the overview's eye (site frame) sees, the ground geoms of the model, and a patch of the
    reference sphere at the site."""
    m = ph.model
    rec.log("world/planet", rr.Transform3D(translation=-(site.R @ site.origin),
                                           quaternion=to_rerun_quat(site.q_site)), static=True)
    patch = getattr(ph, "patch", None)
    ground = set(ph.index.ground_geoms) - set(patch.unused_rocks() if patch else ())
    sphere_ground = None  # the planet's colour, when the sphere is the ground
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != 0 and g not in ground:
            continue
        name = m.geom(g).name or f"geom_{g}"
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE and m.geom_size[g, 0] > 1e5:
            _log_planet(rec, m, g, site, eye_site_m, f"world/planet/{name}")
            if g in ground or not ground:
                sphere_ground = m.geom_rgba[g]
            continue
        mesh = geom_mesh(m, g)
        if mesh is None:
            continue
        # a ground patch near the site: its pose in the site frame, in float64 here (a patch
        # in a body of its own, the planet terrain's: where the data has it now)
        world_pos, world_quat = m.geom_pos[g], m.geom_quat[g]
        if m.geom_bodyid[g] != 0:
            world_pos, world_quat = ph.data.geom_xpos[g], np.empty(4)
            mujoco.mju_mat2Quat(world_quat, ph.data.geom_xmat[g])
        pos = site.R @ (world_pos - site.origin)
        quat = quat_mul(site.q_site, world_quat)
        rec.log(f"world/ground/{name}", rr.Transform3D(translation=pos,
                                                      quaternion=to_rerun_quat(quat)), static=True)
        rec.log(f"world/ground/{name}", mesh3d(mesh, m.geom_rgba[g]), static=True)
    if sphere_ground is not None:
        rec.log("world/ground/site_patch", site_patch(site.radius_m, sphere_ground), static=True)


def _log_planet(rec: rr.RecordingStream, m: mujoco.MjModel, g: int, site: Site,
                eye_site_m: np.ndarray, path: str) -> None:
    """The planet's sphere, geom g, `PLANET_BELOW_M` inside the reference sphere: the part the
    overview's eye sees, shaded by a sun above the site."""
    verts, faces, normals = unit_sphere(PLANET_SUBDIVISIONS)  # the planet itself
    faces = faces[seen_faces(verts, faces, quat_rotate(
        m.geom_quat[g] * CONJ, site.R.T @ (eye_site_m + [0.0, 0.0, site.radius_m])
        - m.geom_pos[g]) / m.geom_size[g, 0])]
    rec.log(path, rr.Transform3D(
        translation=m.geom_pos[g], quaternion=to_rerun_quat(m.geom_quat[g])), static=True)
    sun = quat_rotate(m.geom_quat[g] * CONJ, site.R.T @ unit(
        np.array([0.0, 0.0, 1.0]) + SUN_FROM_EYE * unit(eye_site_m)))
    rec.log(path, rr.Mesh3D(
        vertex_positions=verts * (m.geom_size[g, 0] - PLANET_BELOW_M), triangle_indices=faces,
        vertex_normals=normals, vertex_colors=shaded(normals, m.geom_rgba[g], sun)), static=True)


def log_markers(rec: rr.RecordingStream, site: Site, lander_radius_m: float,
                t_touchdown: float | None, target) -> None:
    """Static, in the site frame: its east-north-up axes at the origin, the touchdown point
    (the origin: the reference sphere under the root body at touchdown) and the scenario's
    target, labelled with its distance from there."""
    axis_m = SITE_AXES_RADII * lander_radius_m
    rec.log("world/site_axes", rr.Arrows3D(vectors=np.eye(3) * axis_m, colors=_COLORS["axes"],
                                           labels=["east", "north", "up"], radii=0.02 * axis_m),
            static=True)
    if t_touchdown is not None:
        rec.log("world/touchdown", rr.Points3D([[0.0, 0.0, 0.0]], radii=rr.Radius.ui_points(7.0),
                                               colors=_COLORS["touchdown"],
                                               labels=[f"touchdown {t_touchdown:.2f} s"]), static=True)
    if target is not None:
        p = (target.aim_point_pcpf_m(site.radius_m) - site.origin) @ site.R.T
        rec.log("world/target", rr.Points3D([p], radii=rr.Radius.ui_points(7.0), colors=_COLORS["target"],
                                            labels=[f"target {math.hypot(p[0], p[1]):.2f} m away"]),
                static=True)


def log_fault_marks(rec: rr.RecordingStream, site: Site, marks: list) -> None:
    """A marker where the lander was at each fault's onset (``world/faults/<k>``), from then on;
    ``marks``: (t, planet-fixed position, text)."""
    for t, r, text in marks:
        rec.set_time(TIMELINE, duration=t)
        name = rr.escape_entity_path_part(text.split(" ", 1)[0])
        rec.log(f"world/faults/{name}", rr.Points3D([(r - site.origin) @ site.R.T], radii=0.5,
                                                    colors=_COLORS["fault"], labels=[text]))

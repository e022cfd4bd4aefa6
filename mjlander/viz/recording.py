"""Runs recorded to Rerun: a `Listener` sink that writes an ``.rrd`` file or streams to a viewer.

What a recording holds (one timeline, ``sim_time``, the simulated time; Rerun's own ``log_time``
is switched off):

* Static, logged once: the lander's meshes, built with trimesh from the compiled MuJoCo model's
  own geom types, sizes and poses (so they follow any change to the MJCF), each MuJoCo body an
  entity whose transform is its pose in its parent body; the planet at planet scale, the part
  of it the overview's eye sees, drawn `PLANET_BELOW_M` inside the reference sphere; and the ground at the landing site: the
  model's terrain, or one checkered patch of the reference sphere 2 km across (`site_patch`).
* At the logging rate (``rate_hz`` of simulated time, default 20 Hz; in flight a sample can only
  fall on a control tick, so the effective rate is at most the control rate): the lander's pose
  and the poses of its jointed bodies (struts, gimbal); the trajectory, one segment per sample,
  which the blueprint shows from the start up to the time cursor; the main engine's thrust and
  each jet's force as arrows along the exhaust; scalars (the root body's altitude, vertical and
  horizontal speed relative to the surface, tilt, mass, thrust, throttle, jet duty cycles in
  groups of `rerun_layout.JETS_PER_PLOT`) and every numeric
  ``ActuatorCommand.telemetry`` value under ``telemetry/``, named with its unit
  (`rerun_layout.telemetry_unit`).
* Pad forces, strut strokes, body rates and the pad clearance (`Physics.pad_clearance_m`: the
  lowest pad above the ground): at the logging rate, and at every physics step from the first pad
  contact on, so their recorded peaks are the report's.
* Static markers in the site frame: its east-north-up axes (``world/site_axes``), the touchdown
  point (``world/touchdown``, the origin) and the scenario's target (``world/target``); on each
  flight plot a line at touchdown (``plots/<entity>/touchdown``: two rows at the touchdown time
  spanning the plot's values up to then).
* While the lander touches the ground (``contact_rate_hz``, default 100 Hz): contact points and
  normal forces as arrows.
* Text events: the start (and what the arrows show), changes of any telemetry value whose key
  names a phase, the engine cut-off (the report's ``engine_cutoff``, with the pad clearance then;
  with several engines, also each one's last shutdown), touchdown,
  each pad's first contact, each fault's onset (`mjlander.sim.faults`; also a marker where the lander
  was then, ``world/faults/faults[k]``), the verdict.

Frames: ``world`` is the site frame, east-north-up with its origin on the reference sphere under
the lander at touchdown (or at the end of a run without one), so what is near the lander near
the ground is near the origin, in small numbers for the viewer's 32-bit floats; ``world/planet``
is the planet-fixed frame (MuJoCo's world); ``world/lander`` the root body and
``world/lander/<body>/...`` its children; ``world/follow`` the root body's position without its
rotation (the origin of the lander view, so its eye follows the vehicle), and
``world/follow/plumb`` a line from there down to the reference sphere; ``.../geoms/<geom>``
and ``.../jets/<site>`` the geoms' and sites' frames (collision geoms, hidden in the blueprint,
only with ``collision_geoms=True``, under ``.../collision/``). The site is known at touchdown, so
until then the samples are kept (a few MB for a long flight) and nothing but the events is sent;
then the scene, the blueprint (`mjlander.viz.rerun_layout`) and the samples follow, and from there on
series are sent with ``send_columns`` every ``flush_every`` samples, every ``flush_wall_s`` of
wall time, and at the end. Streamed to a viewer (``connect``), the run ends with that viewer paused
at touchdown (`put_viewer_cursor`: a blueprint cannot place the time cursor). The poses of jointed bodies and the engine arrows are sent only when
they change (0.1 mm, 1 N): the viewer shows the latest value at the cursor, so a held value needs
no rows.

Arrows show force along the exhaust (opposite to the force on the vehicle): main engine 1 m per
1000 N, jets 1 m per 200 N, contacts 1 m per 2000 N (see `ARROW_M_PER_N`). A jet's arrow is its
mean force over the control period that starts at the sample (open-valve thrust x commanded
on-time fraction): sampling the instantaneous valve state at the tick would miss every pulse.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from scipy.optimize import brentq

from mjlander_controllers.frames import enu_basis, quat_mul, quat_rotate, tilt_deg

from mjlander.viz import rerun_layout as layout
from mjlander.viz.rerun_layout import TIMELINE
from mjlander.sim.simulation import Listener

if TYPE_CHECKING:
    from mjlander_controllers.api import ActuatorCommand, SensorPacket

    from mjlander.sim.simulation import Simulation

APPLICATION_ID = "mjlander"
DEFAULT_RATE_HZ = 20.0
DEFAULT_CONTACT_RATE_HZ = 100.0
FLUSH_TIMEOUT_S = 5.0  # the longest the end of a run waits for a viewer to take the data
ARROW_M_PER_N = {"main": 1.0 / 1000.0, "jet": 1.0 / 200.0, "contact": 1.0 / 2000.0}
ARROW_MIN_N = 1.0  # engine arrows below this force are not drawn
PATCH_HALF_M = 1000.0  # the ground patch at the site reaches this far east, west, north and south
PATCH_CELLS = 60  # cells across the patch, growing from PATCH_CELL_M at the centre to its edge
PATCH_CELL_M = 2.0
PLANET_SUBDIVISIONS = 5  # icosphere of the planet: 20480 faces
PLANET_BELOW_M = 20.0  # the planet's mesh is drawn this far inside the reference sphere, so that
# the patch at the site is the only surface there (the icosphere has a vertex on the equator at
# longitude 0, where hover50 lands)
AGGREGATION = "MinMax"  # every series: many samples in a pixel are drawn as their range

_CONJ = np.array([1.0, -1.0, -1.0, -1.0])  # conjugate
_COLORS = {"main": (255, 210, 90), "jet": (255, 120, 0), "contact": (0, 200, 255),
           "trajectory": (90, 170, 255), "nozzle": (255, 140, 0), "plumb": (60, 60, 60),
           "fault": (230, 40, 40), "axes": [(230, 60, 60), (60, 180, 60), (70, 110, 240)],
           "touchdown": (255, 255, 255), "target": (40, 220, 120), "touchdown_line": (140, 140, 140)}
SITE_AXES_RADII = 3.0  # the site's east-north-up arrows: this many lander radii long
SUN_FROM_EYE = 0.5  # the planet's baked shading: the sun at the site's zenith, tilted this much
# towards the overview's eye (the site brightest, the limb dark: a depth cue at planet scale)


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
        return _primitive(t, tuple(float(x) for x in size), detail)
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
def _primitive(t: int, size: tuple, detail: int) -> Mesh:
    import trimesh

    G = mujoco.mjtGeom
    if t in (G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID):
        v, f, n = _unit_sphere(detail)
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
def _unit_sphere(subdivisions: int) -> Mesh:
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(mesh.vertices)
    return v, np.asarray(mesh.faces), v / np.linalg.norm(v, axis=1, keepdims=True)


def _mesh3d(mesh, rgba) -> rr.Mesh3D:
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


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, float) / np.linalg.norm(v)


def shaded(normals: np.ndarray, rgba, sun: np.ndarray, ambient: float = 0.3) -> np.ndarray:
    """Vertex colours (uint8 RGBA) of a surface lit by a sun in direction ``sun`` (Lambert's
    cosine law over an ambient share): the viewer lights from the eye, so a sphere seen from afar
    is one flat disc without this."""
    light = ambient + (1.0 - ambient) * np.clip(normals @ _unit(sun), 0.0, 1.0)
    rgb = np.asarray(_rgba8(rgba[:3]), float)[None, :] * light[:, None]
    return np.column_stack([rgb.round(), np.full(len(normals), 255.0)]).astype(np.uint8)


def _seen_faces(verts: np.ndarray, faces: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """Which faces of a unit sphere's mesh reach into the cap seen from ``eye`` (in sphere radii
    from the centre; the cap's angular radius is acos(1/|eye|)). The planet is drawn this part
    only: a face behind it would show through in the viewer's depth buffer."""
    cap = math.acos(min(1.0, 1.0 / float(np.linalg.norm(eye))))
    centres = verts[faces].mean(axis=1)
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    reach = np.arccos(np.clip(np.einsum("fj,fkj->fk", centres, verts[faces]), -1.0, 1.0)).max(axis=1)
    away = np.arccos(np.clip(centres @ (eye / np.linalg.norm(eye)), -1.0, 1.0))
    return away - reach < cap


def _mat2quat(mat: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat, dtype=float).ravel())
    return q


class Schedule:
    """Samples on the grid k / rate_hz of simulated time: `due` is true at the first time at or
    past each grid point (within ``tolerance_s``), once per grid interval."""

    def __init__(self, rate_hz: float, tolerance_s: float):
        self.rate_hz, self.tolerance_s = rate_hz, tolerance_s
        self.next_s = -math.inf

    def due(self, t_s: float) -> bool:
        if t_s < self.next_s - self.tolerance_s:
            return False
        self.next_s = (math.floor((t_s + self.tolerance_s) * self.rate_hz) + 1) / self.rate_hz
        return True


class RerunRecorder(Listener):
    """A run's recording. Give it a file (``path``), a viewer to stream to (``connect``: a
    ``rerun+http://host:port/proxy`` URL), both, or a ready ``stream``; pass it to
    ``Simulation(listeners=[...])``. One recorder records one run.

    Long on purpose: the listener's hooks share one recording's state (the static scene, the
    sampling schedules, the column buffers and what was last sent), which splitting would pass
    around instead."""

    def __init__(self, path: str | Path | None = None, *, connect: str | None = None,
                 stream: rr.RecordingStream | None = None, application_id: str = APPLICATION_ID,
                 recording_id: str | None = None, recording_name: str | None = None,
                 rate_hz: float = DEFAULT_RATE_HZ, contact_rate_hz: float = DEFAULT_CONTACT_RATE_HZ,
                 flush_every: int = 1000, flush_wall_s: float = 2.0, collision_geoms: bool = False):
        for name, value in (("rate_hz", rate_hz), ("contact_rate_hz", contact_rate_hz)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive number, got {value}")
        self.rate_hz, self.contact_rate_hz = float(rate_hz), float(contact_rate_hz)
        self.flush_every = max(1, int(flush_every))
        self.flush_wall_s = float(flush_wall_s)
        self.collision_geoms = bool(collision_geoms)
        self._flush_wall = time.perf_counter()
        self.path = Path(path) if path is not None else None
        self.recording_name = recording_name
        self._owned = stream is None
        if stream is None:
            stream = rr.RecordingStream(application_id, recording_id=recording_id)
            stream.set_log_time_enabled(False)  # one timeline: simulated time
            sinks = ([rr.FileSink(str(self.path))] if self.path is not None else []) + (
                [rr.GrpcSink(connect)] if connect is not None else [])
            if not sinks:
                raise ValueError("RerunRecorder needs a path, a viewer to connect to, or a stream")
            stream.set_sinks(*sinks)  # the blueprint follows once the site is known
        self.rec = stream
        self.connect = connect
        self.cursor_put: bool | None = None  # the connected viewer's cursor at touchdown (see close)
        self._closed = False
        self.samples = 0  # pose samples logged
        self.R = None  # planet-fixed -> site components, once the site is known

    # ---- the Listener hooks ----------------------------------------------------------------------
    def on_start(self, sim: "Simulation") -> None:
        self.sim, self.ph = sim, sim.physics
        ph = self.ph
        self.radius_m = float(ph.planet.radius_m)
        # half a physics step: the clock, a sum of steps, drifts from the exact grid
        tolerance = 0.5 * float(ph.model.opt.timestep)
        self._poses = Schedule(self.rate_hz, tolerance)
        self._contacts = Schedule(self.contact_rate_hz, tolerance)
        self._telemetry_due = Schedule(self.rate_hz, tolerance)
        self._in_contact = self._touching = self._engines_cut = False
        self.t_touchdown: float | None = None
        self._last_t = self._last_impact_t = self._last_contact_t = -math.inf
        self._last_p = None
        self._last_key: dict[str, np.ndarray] = {}
        self._on_fraction = self._no_jets = np.zeros(len(ph.act_jets))
        self._throttle = np.zeros(len(ph.act_engines))
        self._engine_off_t: list[float | None] = [None] * len(ph.act_engines)  # last on -> off
        self._lines_pending = True  # the touchdown lines: with the first flush after touchdown
        self._line_values: dict[str, list[np.ndarray]] = {}
        self._phases: dict = {}
        self._fault_marks: list = []  # (t, planet-fixed position, text), sent once the site is known
        self._tele_keys: dict[str, str] = {}  # key -> entity path, in first-seen order
        self._tele_named: set[str] = set()
        units = getattr(sim.controller, "telemetry_units", None)
        self.telemetry_units = {str(k): str(v) for k, v in dict(units or {}).items()}
        name = self.recording_name or f"{sim.scenario.name} seed {sim.seed}"
        self.rec.send_recording_name(name)
        self._log_lander()
        self._reset_buffers()
        self._event(0.0, "start", f"{sim.scenario.name} | controller {sim.controller_name} | "
                    f"seed {sim.seed} | logging {self.rate_hz:g} Hz", "INFO")
        # short enough for the event log beside a 6-minute run's times at 1600 px (its end was cut)
        self._event(0.0, "arrows", f"along the exhaust: 1 m = {1.0 / ARROW_M_PER_N['main']:g} N "
                    f"engines, {1.0 / ARROW_M_PER_N['jet']:g} N jets, "
                    f"{1.0 / ARROW_M_PER_N['contact']:g} N pads", "INFO")
        self._poses.due(float(ph.data.time))
        self._sample(float(ph.data.time))

    def on_tick(self, t_s: float, sensors: "SensorPacket", command: "ActuatorCommand") -> None:
        on = command.jet_on_time_s
        if len(on):
            self._on_fraction = np.minimum(np.asarray(on, dtype=float) / self.sim.tick_period_s, 1.0)
        else:
            self._on_fraction = self._no_jets
        was_on = self._throttle > 0.0
        if len(command.engine_throttle):
            self._throttle = np.asarray(command.engine_throttle, dtype=float)
        else:  # main_throttle drives the first engine, the others are off
            self._throttle = np.zeros(len(self.ph.act_engines))
            self._throttle[0] = float(command.main_throttle)
        for e, (before, now) in enumerate(zip(was_on, self._throttle > 0.0)):
            if now:
                self._engine_off_t[e] = None
            elif before:
                self._engine_off_t[e] = t_s
        for key, value in command.telemetry.items():
            if "phase" in key.lower() and self._phases.get(key) != value:
                old = self._phases.get(key)
                self._phases[key] = value
                text = f"{key} = {value}" if old is None else f"{key}: {old} -> {value}"
                self._event(t_s, "phase", text, "INFO")
        if self._telemetry_due.due(t_s):  # its own schedule: near the ground a physics step
            self._telemetry_row(t_s, command.telemetry)  # can take the tick's pose sample
        if self._poses.due(t_s):
            self._sample(t_s)

    def on_step(self, t_s: float) -> None:
        if self._poses.due(t_s):
            self._sample(t_s)
        forces = self.ph.pad_touch_forces_N()
        if self._touching or forces.any():  # from the first contact on: every physics step
            self._touching = True
            self._impact_row(t_s, forces)
        if self._contacts.due(t_s):
            self._sample_contacts(t_s)

    def on_event(self, t_s: float, name: str, text: str) -> None:
        if name == "touchdown":
            self._engines_cut = True  # the loop cuts every engine at touchdown
            self.t_touchdown = t_s
            self._sample(t_s)
            self._sample_contacts(t_s)
            self._fix_site()
            self._event(t_s, name, text, "WARN")
        elif name == "fault":
            self._fault_marks.append((t_s, self.ph.pose_pcpf()[0], text))
            self._event(t_s, name, text, "WARN")
            if self.R is not None:
                self._log_fault_marks()
        elif name == "verdict":
            outcome = text.split(":", 1)[0]
            level = {"landed": "INFO", "timeout": "WARN", "hard_landing": "WARN"}.get(outcome, "ERROR")
            self._event(t_s, name, text, level)
        else:
            self._event(t_s, name, text, "INFO")

    def on_finish(self, report: dict) -> None:
        t = float(report.get("sim_time_s", self.ph.data.time))
        self._sample(t)
        self._cutoff_events(report.get("engine_cutoff"))
        td = report.get("touchdown") or {}
        for pad in td.get("pads", []) or []:
            t_pad = pad.get("first_contact_t_s")
            if t_pad is not None:
                v = (pad.get("velocity_surface_mps") or {}).get("vertical", float("nan"))
                peak = pad.get("peak_normal_force_N", float("nan"))
                self._event(t_pad, "pad_contact", f"{pad.get('name')}: first contact, vertical "
                            f"{v:+.3f} m/s, peak {peak:.0f} N", "INFO")
        self.close()

    def _cutoff_events(self, cutoff: dict | None) -> None:
        """The engine cut-off: the report's (every engine and jet commanded off, the last time),
        with the pads' clearance then; and, with several engines, each one's last shutdown."""
        if len(self._engine_off_t) > 1:  # one line per shutdown time
            off: dict[float, list[str]] = {}
            for name, t_off in zip(self.ph.engine_names, self._engine_off_t):
                if t_off is not None:
                    off.setdefault(t_off, []).append(name)
            for t_off, names in off.items():
                self._event(t_off, "engine_cutoff", f"{', '.join(names)} off", "INFO")
        if cutoff:
            v = cutoff["com_velocity_surface_mps"]
            self._event(cutoff["t_s"], "engine_cutoff", f"all off: pad clearance "
                        f"{cutoff['pad_clearance_m']:.2f} m, vertical {v['vertical']:+.2f} m/s", "INFO")

    def close(self) -> None:
        """Send what is buffered and finish the recording (the file gets its footer)."""
        if self._closed:
            return
        self._closed = True
        if hasattr(self, "ph"):
            self._fix_site()
            self._flush()
        try:  # a viewer that is not there must not hang the program (a file sink never fails)
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as exc:
            warnings.warn(f"Rerun recording not delivered: {exc}", RuntimeWarning, stacklevel=2)
        if self.connect is not None and getattr(self, "t_touchdown", None) is not None:
            self.cursor_put = put_viewer_cursor(self.connect, self.t_touchdown)
        if self._owned:
            self.rec.disconnect()

    def __enter__(self) -> "RerunRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- the site frame -----------------------------------------------------------------------
    def _fix_site(self) -> None:
        """Put the origin on the reference sphere under the lander, at touchdown (or at the end of
        a run without one): the scene near the ground stays small numbers in the viewer's 32-bit
        floats. Log what depends on it, then the blueprint; the buffered samples follow."""
        if self.R is not None:
            return
        r, _ = self.ph.pose_pcpf()
        self.R = enu_basis(r)  # planet-fixed -> site components
        self.origin = self.radius_m * self.R[2]
        self.q_site = _mat2quat(self.R)  # wxyz, planet-fixed -> site
        t = np.array([row[0] for row in self._rows])  # every sample so far: none is sent yet
        points = (np.array([row[1] for row in self._rows]) - self.origin) @ self.R.T
        t_end = float(t[-1]) if self.t_touchdown is None else (
            self.t_touchdown + self.sim.scenario.sim.settle_time_s)
        self._tabs = {
            "t_start_s": float(t[0]), "t_end_s": t_end, "t_touchdown_s": self.t_touchdown,
            "plots": self.plot_entities, "jet_names": list(self.ph.jet_names),
            "telemetry": layout.telemetry_groups(self._tele_keys, self.telemetry_units),
            "telemetry_spans": {k: (min(ts), max(ts)) for k, (ts, _) in self._b_tele.items()}}
        self._layout = {"lander_radius_m": self.lander_radius_m, "overview": layout.overview_eye(points),
                        **self._tabs}
        self._log_scene(self._layout["overview"][0])
        self._log_markers()
        self._log_fault_marks()
        if self._owned:
            self.rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)

    def _log_fault_marks(self) -> None:
        """A marker where the lander was at each fault's onset (``world/faults/<k>``), from then on."""
        for t, r, text in self._fault_marks:
            self.rec.set_time(TIMELINE, duration=t)
            name = rr.escape_entity_path_part(text.split(" ", 1)[0])
            self.rec.log(f"world/faults/{name}", rr.Points3D([(r - self.origin) @ self.R.T], radii=0.5,
                                                             colors=_COLORS["fault"], labels=[text]))
        self._fault_marks.clear()

    def _log_markers(self) -> None:
        """Static, in the site frame: its east-north-up axes at the origin, the touchdown point
        (the origin: the reference sphere under the root body at touchdown) and the scenario's
        target, labelled with its distance from there."""
        rec, axis_m = self.rec, SITE_AXES_RADII * self.lander_radius_m
        rec.log("world/site_axes", rr.Arrows3D(vectors=np.eye(3) * axis_m, colors=_COLORS["axes"],
                                               labels=["east", "north", "up"], radii=0.02 * axis_m),
                static=True)
        if self.t_touchdown is not None:
            rec.log("world/touchdown", rr.Points3D([[0.0, 0.0, 0.0]], radii=rr.Radius.ui_points(7.0),
                                                   colors=_COLORS["touchdown"],
                                                   labels=[f"touchdown {self.t_touchdown:.2f} s"]), static=True)
        target = self.sim.scenario.target
        if target is not None:
            p = (target.aim_point_pcpf_m(self.radius_m) - self.origin) @ self.R.T
            rec.log("world/target", rr.Points3D([p], radii=rr.Radius.ui_points(7.0), colors=_COLORS["target"],
                                                labels=[f"target {math.hypot(p[0], p[1]):.2f} m away"]),
                    static=True)

    @property
    def plot_entities(self) -> list[str]:
        """The ``plots/`` entities this recording has (`rerun_layout.plot_tabs`)."""
        struts = bool(getattr(self.ph, "struts", None))
        names = ["altitude_m", "pad_clearance_m", "speed_mps", "tilt_deg", "rate_degps", "thrust_N",
                 "throttle", "mass_kg", "pad_force_N"] + (["strut_stroke_m"] if struts else [])
        return names + [entity for entity, _ in layout.jet_groups(self.ph.jet_names)]

    def tab_names(self) -> list[str]:
        """The plot tabs of the layout, in order (once the site is known)."""
        self._need_site()
        return [name for name, _ in layout.plot_tabs(**self._tabs)]

    def blueprint(self, active_tab: str = "flight") -> rrb.Blueprint:
        """The layout this recording opens with (`mjlander.viz.rerun_layout`), once the site is
        known (at touchdown, or at the end); ``active_tab``: one of `tab_names`."""
        self._need_site()
        return layout.blueprint(**self._layout, active_tab=active_tab)

    def _need_site(self) -> None:
        if self.R is None:
            raise RuntimeError("the layout is known once the site is: at touchdown or at the end of the run")

    # ---- static geometry ------------------------------------------------------------------------
    def _log_lander(self) -> None:
        """The lander's bodies, geoms, jets and engines (poses in their parents), the series'
        names and styles: nothing here depends on the site."""
        ph, m, rec = self.ph, self.ph.model, self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("world/follow", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.body_path = {}
        root = ph.root
        self.moving = []
        for b in ph.lander_bodies:  # parents come before children in MuJoCo's body order
            name = m.body(b).name or f"body_{b}"
            path = "world/lander" if b == root else f"{self.body_path[int(m.body_parentid[b])]}/{name}"
            self.body_path[b] = path
            if b == root:
                continue
            if m.body_jntnum[b] > 0:
                self.moving.append(b)
            else:
                rec.log(path, rr.Transform3D(translation=m.body_pos[b],
                                             quaternion=to_rerun_quat(m.body_quat[b])), static=True)
        # rows of xpos/xquat sampled: the jointed bodies, then their parents
        self._pose_rows = np.array(self.moving + [int(m.body_parentid[b]) for b in self.moving], int)
        pads = set(ph.pad_geoms)
        reach = []  # how far each drawn geom reaches from the root body's origin [m]
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            if b not in self.body_path:
                continue
            visual = (m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0) or g in pads
            if not (visual or self.collision_geoms):
                continue
            mesh = geom_mesh(m, g, detail=2 if visual else 1)
            if mesh is None:
                continue
            reach.append(np.linalg.norm(ph.data.geom_xpos[g] - ph.data.xpos[root]) + m.geom_rbound[g])
            path = f"{self.body_path[b]}/{'geoms' if visual else 'collision'}/{m.geom(g).name or f'geom_{g}'}"
            rec.log(path, rr.Transform3D(translation=m.geom_pos[g],
                                         quaternion=to_rerun_quat(m.geom_quat[g])), static=True)
            rec.log(path, _mesh3d(mesh, m.geom_rgba[g]), static=True)
        self.lander_radius_m = float(max(reach, default=1.0))
        # engines: a frame per thrust site (z axis: the force on the vehicle)
        self.jet_paths = []
        for name, s in zip(ph.jet_names, ph.jet_sites):
            path = f"{self.body_path[int(m.site_bodyid[s])]}/jets/{name}"
            self.jet_paths.append(path)
            rec.log(path, rr.Transform3D(translation=m.site_pos[s],
                                         quaternion=to_rerun_quat(m.site_quat[s])), static=True)
            radius, half = m.site_size[s, 0], m.site_size[s, 1]
            nozzle = _primitive(int(mujoco.mjtGeom.mjGEOM_CYLINDER), (float(radius), float(half), 0.0), 2)
            rec.log(f"{path}/nozzle", _mesh3d(nozzle, np.array(_COLORS["nozzle"] + (255,)) / 255.0),
                    static=True)
        self.engine_paths = []
        for name, act in zip(ph.engine_names, ph.act_engines):
            s = int(m.actuator_trnid[act, 0])
            path = f"{self.body_path[int(m.site_bodyid[s])]}/{name}"
            self.engine_paths.append(path)
            rec.log(path, rr.Transform3D(translation=m.site_pos[s],
                                         quaternion=to_rerun_quat(m.site_quat[s])), static=True)
        self._style()

    def _style(self) -> None:
        """Static components shared by every row of the time-varying entities: arrows' colours
        and radii, series' names, min/max aggregation on every series."""
        rec, ph = self.rec, self.ph
        rec.log("world/trajectory", rr.LineStrips3D.from_fields(
            radii=rr.Radius.ui_points(2.0), colors=_COLORS["trajectory"]), static=True)
        rec.log("world/follow/plumb", rr.LineStrips3D.from_fields(
            radii=rr.Radius.ui_points(1.0), colors=_COLORS["plumb"]), static=True)
        for path, kind, radius in [(p, "main", 0.06) for p in self.engine_paths] + [
                (p, "jet", 0.025) for p in self.jet_paths]:
            rec.log(path, rr.Arrows3D.from_fields(origins=[0.0, 0.0, 0.0], radii=radius,
                                                  colors=_COLORS[kind]), static=True)
        rec.log("world/contacts/forces", rr.Arrows3D.from_fields(radii=0.03, colors=_COLORS["contact"]),
                static=True)
        rec.log("world/contacts/points", rr.Points3D.from_fields(radii=0.05, colors=_COLORS["contact"]),
                static=True)
        rec.log(self.engine_paths[0], rr.Arrows3D.from_fields(labels=["exhaust"], show_labels=True),
                static=True)  # which way the arrows point (the start event says the scales)
        engines = ["main"] if ph.engine_names == ["main_engine"] else list(ph.engine_names)
        names = {"altitude_m": ["root body altitude"], "pad_clearance_m": ["pad clearance"],
                 "speed_mps": ["vertical", "horizontal"], "tilt_deg": ["tilt"],
                 "rate_degps": ["x", "y", "z"], "thrust_N": engines + (["jets (sum)"] if ph.jet_names else []),
                 "throttle": engines, "mass_kg": ["mass"], "pad_force_N": list(ph.pad_names),
                 **{entity: jets for entity, jets in layout.jet_groups(ph.jet_names)}}
        if getattr(ph, "struts", None):
            names["strut_stroke_m"] = [j.name for j in ph.struts]
        for name, series in names.items():
            rec.log(f"plots/{name}", rr.SeriesLines(names=series, aggregation_policy=AGGREGATION),
                    static=True)
        for p in layout.FLIGHT_PLOTS:
            if p.touchdown_line:
                rec.log(f"plots/{p.entities[0]}/{layout.TOUCHDOWN_LINE}", rr.SeriesLines(
                    names=["touchdown"], colors=_COLORS["touchdown_line"], widths=1.0,
                    aggregation_policy=AGGREGATION), static=True)

    def _log_scene(self, eye_site_m: np.ndarray) -> None:
        """The planet and the ground in the site frame (static): the part of the planet sphere
        the overview's eye (site frame) sees, the ground geoms of the model, and a patch of the
        reference sphere at the site."""
        ph, m, rec = self.ph, self.ph.model, self.rec
        rec.log("world/planet", rr.Transform3D(translation=-(self.R @ self.origin),
                                               quaternion=to_rerun_quat(self.q_site)), static=True)
        patch = getattr(ph, "patch", None)
        ground = set(getattr(ph, "ground_geoms", ())) - set(patch.unused_rocks() if patch else ())
        sphere_ground = None  # the planet's colour, when the sphere is the ground
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != 0 and g not in ground:
                continue
            name = m.geom(g).name or f"geom_{g}"
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE and m.geom_size[g, 0] > 1e5:
                verts, faces, normals = _unit_sphere(PLANET_SUBDIVISIONS)  # the planet itself
                faces = faces[_seen_faces(verts, faces, quat_rotate(
                    m.geom_quat[g] * _CONJ, self.R.T @ (eye_site_m + [0.0, 0.0, self.radius_m])
                    - m.geom_pos[g]) / m.geom_size[g, 0])]
                rec.log(f"world/planet/{name}", rr.Transform3D(
                    translation=m.geom_pos[g], quaternion=to_rerun_quat(m.geom_quat[g])), static=True)
                sun = quat_rotate(m.geom_quat[g] * _CONJ, self.R.T @ _unit(
                    np.array([0.0, 0.0, 1.0]) + SUN_FROM_EYE * _unit(eye_site_m)))
                rec.log(f"world/planet/{name}", rr.Mesh3D(
                    vertex_positions=verts * (m.geom_size[g, 0] - PLANET_BELOW_M), triangle_indices=faces,
                    vertex_normals=normals, vertex_colors=shaded(normals, m.geom_rgba[g], sun)), static=True)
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
            pos = self.R @ (world_pos - self.origin)
            quat = quat_mul(self.q_site, world_quat)
            rec.log(f"world/ground/{name}", rr.Transform3D(translation=pos,
                                                          quaternion=to_rerun_quat(quat)), static=True)
            rec.log(f"world/ground/{name}", _mesh3d(mesh, m.geom_rgba[g]), static=True)
        if sphere_ground is not None:
            rec.log("world/ground/site_patch", site_patch(self.radius_m, sphere_ground), static=True)

    # ---- samples (raw readouts here; frames and conversions in bulk at flush) -------------------
    def _reset_buffers(self) -> None:
        self._rows: list[tuple] = []  # one tuple of raw readouts per pose sample, see _sample
        self._b_impact: dict[str, list] = {"t": [], "force": [], "stroke": [], "rate": [], "clear": []}
        self._b_contact: dict[str, list] = {"t": [], "n": [], "pos": [], "vec": []}
        self._b_tele: dict[str, tuple[list, list]] = {}

    def _sample(self, t: float) -> None:
        if t <= self._last_t:
            return
        self._last_t = t
        ph, d = self.ph, self.ph.data
        r, q = ph.pose_pcpf()
        cut = self._engines_cut
        self._rows.append((
            t, r, q, d.xpos[self._pose_rows], d.xquat[self._pose_rows], ph.engine_forces_N()[0],
            ph.jet_open_thrusts_N(), self._no_jets if cut else self._on_fraction,
            np.zeros_like(self._throttle) if cut else self._throttle, ph.velocity_pcpf_mps(),
            ph.mass_kg()))
        self._impact_row(t)
        self.samples += 1
        if len(self._rows) >= self.flush_every or (
                time.perf_counter() - self._flush_wall > self.flush_wall_s):
            self._flush()

    def _telemetry_row(self, t: float, telemetry) -> None:
        """A command's numeric telemetry (text and flags are not series)."""
        for key, value in telemetry.items():
            if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
                ts, vs = self._b_tele.setdefault(key, ([], []))
                ts.append(t)
                vs.append(float(value))
                self._tele_keys.setdefault(key, f"telemetry/{rr.escape_entity_path_part(key)}")

    def _impact_row(self, t: float, forces: np.ndarray | None = None) -> None:
        """Pad forces, strut strokes and body rates: at each pose sample, and at every physics
        step from the first contact on (their peaks are between the pose samples)."""
        if t <= self._last_impact_t:  # once per time, across flushes
            return
        self._last_impact_t = t
        b = self._b_impact
        b["t"].append(t)
        b["force"].append(self.ph.pad_touch_forces_N() if forces is None else forces)
        b["rate"].append(self.ph.state().omega_body_radps)
        b["clear"].append(self.ph.pad_clearance_m())
        if getattr(self.ph, "struts", None):
            b["stroke"].append(self.ph.strut_strokes_m())

    def _sample_contacts(self, t: float) -> None:
        contacts = self.ph.ground_contacts()
        if not contacts and not self._in_contact:
            return
        self._in_contact = bool(contacts)
        if t <= self._last_contact_t:
            return
        self._last_contact_t = t
        c = self._b_contact
        c["t"].append(t)
        c["n"].append(len(contacts))
        for _, pos, normal, force in contacts:
            c["pos"].append(pos)
            c["vec"].append(normal * force)

    # ---- sending --------------------------------------------------------------------------------
    def _flush(self) -> None:
        if self.R is None:  # the site frame is not fixed yet: keep the samples
            return
        self._flush_wall = time.perf_counter()
        if self._rows:
            self._send_poses()
        self._send_series()
        c = self._b_contact
        if c["t"]:
            idx = [rr.TimeColumn(TIMELINE, duration=np.asarray(c["t"]))]
            lengths = np.asarray(c["n"])
            pos = (np.asarray(c["pos"]).reshape(-1, 3) - self.origin) @ self.R.T
            vec = np.asarray(c["vec"]).reshape(-1, 3) @ self.R.T * ARROW_M_PER_N["contact"]
            self.rec.send_columns("world/contacts/points", idx,
                                  rr.Points3D.columns(positions=pos).partition(lengths))
            self.rec.send_columns("world/contacts/forces", idx,
                                  rr.Arrows3D.columns(origins=pos, vectors=vec).partition(lengths))
        if self._lines_pending and self.t_touchdown is not None:
            self._send_touchdown_lines()
        self._reset_buffers()

    def _send_poses(self) -> None:
        """The pose samples: the lander's and its jointed bodies' poses, the trajectory, the
        engine arrows and the flight plots."""
        rec = self.rec
        (t, r, q, xpos, xquat, main, jet_open, duty, throttle, v, mass) = (
            np.asarray(col) for col in zip(*self._rows))
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        p = (r - self.origin) @ self.R.T  # site frame
        rec.send_columns("world/follow", idx, rr.Transform3D.columns(translation=p))
        rec.send_columns("world/lander", idx, rr.Transform3D.columns(
            translation=p, quaternion=to_rerun_quat(quat_mul(self.q_site, q))))
        if self.moving:  # (n, 2k, .): the jointed bodies, then their parents
            k = len(self.moving)
            inv_parent = xquat[:, k:] * _CONJ
            rel_q = quat_mul(inv_parent, xquat[:, :k])
            rel_p = quat_rotate(inv_parent, xpos[:, :k] - xpos[:, k:])
            for i, body in enumerate(self.moving):
                path = self.body_path[body]
                keep = self._changed(path, np.column_stack([rel_p[:, i] / 1e-4, rel_q[:, i] / 1e-5]))
                if not keep.any():
                    continue
                rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=t[keep])],
                                 rr.Transform3D.columns(translation=rel_p[keep, i],
                                                        quaternion=to_rerun_quat(rel_q[keep, i])))
        radius = np.linalg.norm(r, axis=1)
        up = r / radius[:, None]
        drop = -(up @ self.R.T) * (radius - self.radius_m)[:, None]  # to the point beneath, site axes
        rec.send_columns("world/follow/plumb", idx, rr.LineStrips3D.columns(
            strips=np.stack([np.zeros_like(drop), drop], axis=1)))
        prev = p[:1] if self._last_p is None else self._last_p[None]
        rec.send_columns("world/trajectory", idx, rr.LineStrips3D.columns(
            strips=np.stack([np.concatenate([prev, p[:-1]]), p], axis=1)))
        self._last_p = p[-1]
        jets = jet_open * duty  # mean force over the control period
        for e, path in enumerate(self.engine_paths):
            self._send_arrows(path, t, main[:, e], "main")
        for j, path in enumerate(self.jet_paths):
            self._send_arrows(path, t, jets[:, j], "jet")
        v_up = np.einsum("ij,ij->i", v, up)
        v_hor = np.linalg.norm(v - v_up[:, None] * up, axis=1)
        scalars = {
            "altitude_m": radius - self.radius_m, "speed_mps": np.column_stack([v_up, v_hor]),
            "tilt_deg": tilt_deg(quat_rotate(q, np.array([1.0, 0.0, 0.0])), up),
            "thrust_N": np.column_stack([main] + ([jets.sum(axis=1)] if self.jet_paths else [])),
            "mass_kg": mass, "throttle": throttle}
        for k, (entity, _) in enumerate(layout.jet_groups(self.ph.jet_names)):
            scalars[entity] = duty[:, k * layout.JETS_PER_PLOT:(k + 1) * layout.JETS_PER_PLOT]
        for name, values in scalars.items():
            self._send_scalars(name, t, values)

    def _send_scalars(self, name: str, t: np.ndarray, values: np.ndarray) -> None:
        """Series ``plots/<name>``; until the touchdown lines are drawn, their values up to
        touchdown are kept for their height."""
        self.rec.send_columns(f"plots/{name}", [rr.TimeColumn(TIMELINE, duration=t)],
                              rr.Scalars.columns(scalars=values))
        if self._lines_pending and self.t_touchdown is not None:
            self._line_values.setdefault(name, []).append(np.asarray(values)[t <= self.t_touchdown + 1e-9])

    def _send_touchdown_lines(self) -> None:
        """A vertical line at touchdown on each flight plot (`rerun_layout.FLIGHT_PLOTS`): two
        rows at the touchdown time, the lowest and the highest value the plot shows up to then."""
        self._lines_pending = False
        for p in layout.FLIGHT_PLOTS:
            values = [v.ravel() for e in p.entities for v in self._line_values.get(e, [])]
            values = np.concatenate(values) if values else np.empty(0)
            values = values[np.isfinite(values)]
            if p.touchdown_line and len(values):
                self.rec.send_columns(f"plots/{p.entities[0]}/{layout.TOUCHDOWN_LINE}",
                                      [rr.TimeColumn(TIMELINE, duration=np.full(2, self.t_touchdown))],
                                      rr.Scalars.columns(scalars=[values.min(), values.max()]))
        self._line_values.clear()

    def _send_series(self) -> None:
        """Telemetry (each key's name and unit, static, the first time) and the impact rows."""
        rec = self.rec
        for key, (ts, vs) in self._b_tele.items():
            path = self._tele_keys[key]
            if key not in self._tele_named:
                self._tele_named.add(key)
                unit = layout.telemetry_unit(key, self.telemetry_units)
                label = key if unit is None else f"{key} [{unit or '1'}]"
                rec.log(path, rr.SeriesLines(names=[label], aggregation_policy=AGGREGATION), static=True)
            rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=np.asarray(ts))],
                             rr.Scalars.columns(scalars=np.asarray(vs)))
        b = self._b_impact
        if b["t"]:
            t = np.asarray(b["t"])
            self._send_scalars("pad_force_N", t, np.asarray(b["force"]))
            self._send_scalars("rate_degps", t, np.degrees(np.asarray(b["rate"])))
            self._send_scalars("pad_clearance_m", t, np.asarray(b["clear"]))
            if b["stroke"]:
                self._send_scalars("strut_stroke_m", t, np.asarray(b["stroke"]))

    def _changed(self, path: str, scaled: np.ndarray) -> np.ndarray:
        """Rows whose value, rounded to the unit of ``scaled``, differs from the row before (the
        last one sent for the first): a value held between rows stays as the latest-at value."""
        key = np.rint(scaled).astype(np.int64).reshape(len(scaled), -1)
        prev = self._last_key.get(path)
        before = np.concatenate([key[:1] + 1 if prev is None else prev[None], key[:-1]])
        self._last_key[path] = key[-1]
        return np.any(key != before, axis=1)

    def _send_arrows(self, path: str, t: np.ndarray, force_N: np.ndarray, kind: str) -> None:
        """An arrow along the site's -z (the exhaust) when the force changes by 1 N, none while
        it is below ARROW_MIN_N (off, or dying away); origin, colour, radius: static (`_style`)."""
        on = force_N > ARROW_MIN_N
        keep = self._changed(path, np.where(on, force_N, -1.0))
        if not keep.any():
            return
        on, force_N = on[keep], force_N[keep]
        vectors = np.zeros((int(on.sum()), 3))
        vectors[:, 2] = -force_N[on] * ARROW_M_PER_N[kind]
        self.rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=t[keep])],
                              rr.Arrows3D.columns(vectors=vectors).partition(on.astype(np.int32)))

    def _event(self, t_s: float, name: str, text: str, level: str) -> None:
        self.rec.set_time(TIMELINE, duration=t_s)
        self.rec.log("events", rr.TextLog(f"[{name}] {text}", level=level))


def put_viewer_cursor(url: str, t_s: float) -> bool:
    """Pause the viewer at ``url`` with its time cursor at ``t_s`` on `TIMELINE`, through Rerun's
    viewer control (``rr.Viewer.set_time``): a blueprint has no field for the cursor (rerun-sdk
    0.47), so a streamed run opens at touchdown this way, a file does not. False where the viewer
    does not take it: a ``rerun --serve-web`` or ``--save`` server answers that it does not
    implement the control, and rerun-sdk before 0.47 has no ``rr.Viewer``."""
    viewer = getattr(rr, "Viewer", None)
    if viewer is None:
        return False
    try:
        viewer.connect(url).set_time(TIMELINE, duration=float(t_s), play_state="paused")
    except (ConnectionError, RuntimeError, ValueError, TimeoutError):
        return False
    return True


def for_run(path_or_dir: str | Path, run_index: int, application_id: str = APPLICATION_ID,
            **options: Any) -> RerunRecorder:
    """The recorder of run ``run_index`` of a campaign: ``DIR/run_00042.rrd`` (or the ``.rrd``
    path itself), under the campaign's shared application id, one recording per run, named
    ``run 00042``. ``options`` go to `RerunRecorder` (rate_hz, contact_rate_hz, ...)."""
    target = Path(path_or_dir)
    if target.suffix != ".rrd":
        target.mkdir(parents=True, exist_ok=True)
        target = target / f"run_{int(run_index):05d}.rrd"
    else:
        target.parent.mkdir(parents=True, exist_ok=True)
    options.setdefault("recording_name", f"run {int(run_index):05d}")
    return RerunRecorder(target, application_id=application_id, **options)

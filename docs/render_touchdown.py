"""Render docs/touchdown.png: the hover50 lander at touchdown, from its Rerun recording.

    MUJOCO_GL=egl python docs/render_touchdown.py [--out docs/touchdown.png] [--size 1280x720]

Flies hover50 with a `RerunRecorder` writing a temporary .rrd, and a listener that keeps the state
at the instant after touchdown when the pads carry the most load. The descent path is read back
from the recording with Rerun's Python API; the scene is drawn by MuJoCo's offscreen renderer in
the recording's site frame (east-north-up at the landing site): the model's own geometry, MuJoCo's
contact points and contact-force arrows (as mj_forward finds them at that state), and the
recorded trajectory of the centre of mass. The
planet sphere is drawn as a plane tangent at the site (flat to 0.1 mm over the picture).
Needs an OpenGL context: EGL here (MUJOCO_GL=egl), or osmesa. Development tool, not a runtime
dependency; the PNG is written with the standard library.
"""

from __future__ import annotations

import argparse
import copy
import os
import struct
import tempfile
import zlib
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
import rerun as rr  # noqa: E402

from mjlander.viz import recording
from mjlander import scenario
from mjlander_controllers import frames  # noqa: E402
from mjlander.sim.simulation import Listener, Simulation  # noqa: E402

NEWTON_PER_M = 2000.0


class PeakLoad(Listener):
    """Keeps qpos/qvel/act at the step of the highest total pad force within 0.5 s of touchdown."""

    def __init__(self):
        self.t_touchdown, self.best = None, None

    def on_start(self, sim):
        self.ph = sim.physics

    def on_event(self, t_s, name, text):
        if name == "touchdown":
            self.t_touchdown = t_s
            self.r_touchdown = self.ph.pose_pcpf()[0]  # the recording's site is beneath it

    def on_step(self, t_s):
        if self.t_touchdown is None or t_s > self.t_touchdown + 0.5:
            return
        load = float(self.ph.pad_touch_forces_N().sum())
        if self.best is None or load > self.best[0]:
            d = self.ph.data
            self.best = (load, t_s, d.qpos.copy(), d.qvel.copy(), d.act.copy())


def recorded_path(path: Path, t_end: float) -> np.ndarray:
    """The lander's positions in the site frame up to t_end, read back from the recording."""
    times, points = [], []
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        if chunk.entity_path != "/world/lander" or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        times.extend(batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9)
        points.extend(x[0] for x in batch.column("Transform3D:translation").to_pylist())
    order = np.argsort(times)
    t, p = np.asarray(times)[order], np.asarray(points)[order]
    return p[t <= t_end]


def render(out: Path, width: int, height: int) -> None:
    sc = scenario.load("hover50")
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "hover50.rrd"
        peak = PeakLoad()
        rec = recording.RerunRecorder(rrd)
        sim = Simulation(sc, listeners=[rec, peak])
        report = sim.run().report
        load, t_peak, qpos, qvel, act = peak.best
        path = recorded_path(rrd, t_peak)
    ph = sim.physics
    m = copy.deepcopy(ph.model)
    # the site frame of the recording (frames.enu_basis under the lander at touchdown)
    basis = frames.enu_basis(peak.r_touchdown)
    origin = ph.planet.radius_m * basis[2]
    a = ph.index.root_qpos
    q_site = np.empty(4)
    mujoco.mju_mat2Quat(q_site, basis.ravel())
    qpos = qpos.copy()
    qpos[a:a + 3] = basis @ (qpos[a:a + 3] - origin)
    qpos[a + 3:a + 7] = frames.quat_mul(q_site, qpos[a + 3:a + 7])
    qvel = qvel.copy()
    qvel[ph.index.root_dof:ph.index.root_dof + 3] = basis @ qvel[ph.index.root_dof:ph.index.root_dof + 3]
    # the ground: a plane tangent at the site; collision geoms other than the pads hidden
    g = m.geom("surface").id
    m.geom_type[g] = mujoco.mjtGeom.mjGEOM_PLANE
    m.geom_size[g] = [40.0, 40.0, 1.0]
    m.geom_pos[g], m.geom_quat[g] = 0.0, [1.0, 0.0, 0.0, 0.0]
    m.geom_rbound[g] = 0.0
    m.geom_rgba[g] = [0.42, 0.42, 0.40, 1.0]
    pads = set(ph.index.pad_geoms)
    for k in range(m.ngeom):
        if m.geom_bodyid[k] != 0 and m.geom_contype[k] and k not in pads:
            m.geom_rgba[k, 3] = 0.0
    for s in ph.index.pad_sites:
        m.site_rgba[s, 3] = 0.0
    m.opt.gravity = [0.0, 0.0, -ph.gravity.mu / ph.planet.radius_m**2]
    m.stat.extent, m.stat.meanmass = 6.0, 1.0
    m.vis.map.znear, m.vis.map.zfar = 0.005, 200.0
    m.vis.map.force = 1.0 / NEWTON_PER_M
    m.vis.scale.forcewidth, m.vis.scale.contactwidth, m.vis.scale.contactheight = 0.04, 0.05, 0.01
    m.vis.rgba.contactforce = [0.0, 0.85, 1.0, 1.0]
    m.vis.global_.offwidth, m.vis.global_.offheight = width, height
    m.vis.headlight.ambient = [0.25, 0.25, 0.25]
    m.vis.headlight.diffuse = [0.5, 0.5, 0.5]
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.act[:] = qpos, qvel, act
    mujoco.mj_forward(m, d)  # contacts and their forces at the captured state

    opt = mujoco.MjvOption()
    opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] = True
    opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = True
    opt.geomgroup[:] = 1
    opt.sitegroup[:] = 0
    opt.sitegroup[4] = 1  # the jet nozzles
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = d.xpos[ph.index.root] + [0.0, 0.0, -0.2]
    cam.distance, cam.azimuth, cam.elevation = 7.0, 125.0, -20.0
    with mujoco.Renderer(m, height, width) as renderer:
        renderer.update_scene(d, camera=cam, scene_option=opt)
        scn = renderer.scene
        segments = [(p0, p1, 0.025, (0.35, 0.65, 1.0, 1.0)) for p0, p1 in zip(path[:-1], path[1:])]
        for x in np.arange(-20.0, 20.5, 1.0):  # a 1-m grid on the ground, east and north
            for a0, a1 in (([x, -20.0, 0.002], [x, 20.0, 0.002]), ([-20.0, x, 0.002], [20.0, x, 0.002])):
                segments.append((np.array(a0), np.array(a1), 0.006, (0.3, 0.3, 0.3, 1.0)))
        for p0, p1, width, rgba in segments:
            if scn.ngeom >= scn.maxgeom:
                break
            geom = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                np.zeros(9), np.array(rgba, np.float32))
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, p0, p1)
            scn.ngeom += 1
        image = renderer.render()
    write_png(out, image)
    print(f"{out}: t = {t_peak:.3f} s ({t_peak - report['touchdown']['t_s']:.3f} s after first "
          f"contact), pads {load:.0f} N in all, {report['outcome']}")


def write_png(path: Path, rgb: np.ndarray) -> None:
    """An 8-bit RGB PNG from an (h, w, 3) uint8 array."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[i].tobytes() for i in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("touchdown.png"))
    ap.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT")
    args = ap.parse_args()
    width, height = (int(x) for x in args.size.split("x"))
    render(args.out, width, height)


if __name__ == "__main__":
    main()

"""The time series of a recording (`mjlander.viz.recording`): when a sample is due
(`SampleClock`), and what it holds (`SeriesLog`): raw readouts of the physics at each sample,
kept until the site frame is fixed, then sent in columns (``send_columns``) in the site frame:
poses, the trajectory, the engine and contact arrows, the flight plots, the telemetry, and the
line at touchdown on each flight plot."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from mjlander_controllers.frames import quat_mul, quat_rotate, tilt_deg

from mjlander.viz import rerun_layout as layout
from mjlander.viz.rerun_layout import TIMELINE
from mjlander.viz.rerun_meshes import CONJ, to_rerun_quat
from mjlander.viz.rerun_scene import AGGREGATION, Lander, Site

if TYPE_CHECKING:
    from mjlander.plant.physics import Physics

ARROW_M_PER_N = {"main": 1.0 / 1000.0, "jet": 1.0 / 200.0, "contact": 1.0 / 2000.0}
ARROW_MIN_M = 0.01  # force arrows shorter than this are not drawn (a dying thrust: canuto2013's
# 3 N, 3 mm, at touchdown, 0.34 s after cut-off, drew its "exhaust" label over the site's "north")


class SampleClock:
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


class SeriesLog:
    """One recording's time series: `sample`, `impact_row`, `sample_contacts` and
    `telemetry_row` keep raw readouts; `flush` sends them, once `fix_site` has given the site
    frame (until then it keeps them), every ``flush_every`` samples or ``flush_wall_s`` of wall
    time. Values held between rows are sent only when they change (see `_changed`)."""

    def __init__(self, rec: rr.RecordingStream, ph: "Physics", lander: Lander,
                 telemetry_units: dict[str, str], flush_every: int, flush_wall_s: float):
        self.rec, self.ph, self.lander = rec, ph, lander
        self.telemetry_units = telemetry_units
        self.flush_every, self.flush_wall_s = flush_every, flush_wall_s
        self._flush_wall = time.perf_counter()
        self.site: Site | None = None
        self.t_touchdown: float | None = None
        self.samples = 0  # pose samples logged
        self._in_contact = False
        self._last_t = self._last_impact_t = self._last_contact_t = -math.inf
        self._last_p = None
        self._last_key: dict[str, np.ndarray] = {}
        self._lines_pending = True  # the touchdown lines: with the first flush after touchdown
        self._line_values: dict[str, list[np.ndarray]] = {}
        self.telemetry_paths: dict[str, str] = {}  # key -> entity path, in first-seen order
        self._tele_named: set[str] = set()
        self._extents: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
        self._reset_buffers()

    def fix_site(self, site: Site, t_touchdown: float | None) -> None:
        """From here on `flush` sends, in the frame of ``site``."""
        self.site, self.t_touchdown = site, t_touchdown

    def pending_track(self) -> tuple[np.ndarray, np.ndarray]:
        """The times [s] and planet-fixed positions [m] of the pose samples not sent yet."""
        return (np.array([row[0] for row in self._rows]),
                np.array([row[1] for row in self._rows]))

    def extent(self, paths, window: tuple[float, float]) -> tuple[float, float] | None:
        """The lowest and highest finite value [unit of the series] the series at ``paths``
        (``plots/...``, ``telemetry/...``) sent within ``window`` [s], and at the samples just
        before and after it (the lines to them cross the plot's edges); None without one."""
        lo, hi = math.inf, -math.inf
        for path in paths:
            rows = self._extents.get(path)
            if not rows:
                continue
            t, row_lo, row_hi = (np.concatenate(c) for c in zip(*rows))
            order = np.argsort(t, kind="stable")
            t, row_lo, row_hi = t[order], row_lo[order], row_hi[order]
            a = max(int(np.searchsorted(t, window[0], side="left")) - 1, 0)
            b = int(np.searchsorted(t, window[1], side="right")) + 1
            if b > a:
                lo, hi = min(lo, float(row_lo[a:b].min())), max(hi, float(row_hi[a:b].max()))
        return (lo, hi) if lo <= hi else None

    def _keep_extent(self, path: str, t: np.ndarray, values: np.ndarray) -> None:
        """Each sent row's lowest and highest finite value, for `extent`."""
        v = np.asarray(values, dtype=float).reshape(len(t), -1)
        finite = np.isfinite(v)
        rows = finite.any(axis=1)
        if rows.any():
            self._extents.setdefault(path, []).append((
                np.asarray(t, dtype=float)[rows], np.where(finite, v, np.inf).min(axis=1)[rows],
                np.where(finite, v, -np.inf).max(axis=1)[rows]))

    def telemetry_spans(self) -> dict[str, tuple[float, float]]:
        """Each telemetry key's first and last time not sent yet."""
        return {k: (min(ts), max(ts)) for k, (ts, _) in self._b_tele.items()}

    # ---- samples (raw readouts here; frames and conversions in bulk at flush) -------------------
    def _reset_buffers(self) -> None:
        self._rows: list[tuple] = []  # one tuple of raw readouts per pose sample, see sample
        self._b_impact: dict[str, list] = {"t": [], "force": [], "stroke": [], "rate": [], "clear": []}
        self._b_contact: dict[str, list] = {"t": [], "n": [], "pos": [], "vec": []}
        self._b_tele: dict[str, tuple[list, list]] = {}

    def sample(self, t: float, duty: np.ndarray, throttle: np.ndarray) -> None:
        """A pose sample at ``t`` (once per time), with the jets' duty cycles and the engines'
        throttles of the command in force."""
        if t <= self._last_t:
            return
        self._last_t = t
        ph, d = self.ph, self.ph.data
        r, q = ph.pose_pcpf()
        rows = self.lander.pose_rows
        self._rows.append((
            t, r, q, d.xpos[rows], d.xquat[rows], ph.engine_forces_N()[0],
            ph.jet_open_thrusts_N(), duty, throttle, ph.velocity_pcpf_mps(), ph.mass_kg()))
        self.impact_row(t)
        self.samples += 1
        if len(self._rows) >= self.flush_every or (
                time.perf_counter() - self._flush_wall > self.flush_wall_s):
            self.flush()

    def telemetry_row(self, t: float, telemetry) -> None:
        """A command's numeric telemetry (text and flags are not series)."""
        for key, value in telemetry.items():
            if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
                ts, vs = self._b_tele.setdefault(key, ([], []))
                ts.append(t)
                vs.append(float(value))
                self.telemetry_paths.setdefault(key, f"telemetry/{rr.escape_entity_path_part(key)}")

    def impact_row(self, t: float, forces: np.ndarray | None = None) -> None:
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
        if self.ph.index.struts:
            b["stroke"].append(self.ph.strut_strokes_m())

    def sample_contacts(self, t: float) -> None:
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
    def flush(self) -> None:
        if self.site is None:  # the site frame is not fixed yet: keep the samples
            return
        self._flush_wall = time.perf_counter()
        if self._rows:
            self._send_poses()
        self._send_series()
        c, site = self._b_contact, self.site
        if c["t"]:
            idx = [rr.TimeColumn(TIMELINE, duration=np.asarray(c["t"]))]
            lengths = np.asarray(c["n"])
            pos = (np.asarray(c["pos"]).reshape(-1, 3) - site.origin) @ site.R.T
            vec = np.asarray(c["vec"]).reshape(-1, 3) @ site.R.T * ARROW_M_PER_N["contact"]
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
        rec, site, lander = self.rec, self.site, self.lander
        (t, r, q, xpos, xquat, main, jet_open, duty, throttle, v, mass) = (
            np.asarray(col) for col in zip(*self._rows))
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        p = (r - site.origin) @ site.R.T  # site frame
        rec.send_columns("world/follow", idx, rr.Transform3D.columns(translation=p))
        rec.send_columns("world/lander", idx, rr.Transform3D.columns(
            translation=p, quaternion=to_rerun_quat(quat_mul(site.q_site, q))))
        if lander.moving:  # (n, 2k, .): the jointed bodies, then their parents
            self._send_jointed(t, xpos, xquat)
        radius = np.linalg.norm(r, axis=1)
        up = r / radius[:, None]
        drop = -(up @ site.R.T) * (radius - site.radius_m)[:, None]  # to the point beneath, site axes
        rec.send_columns("world/follow/plumb", idx, rr.LineStrips3D.columns(
            strips=np.stack([np.zeros_like(drop), drop], axis=1)))
        prev = p[:1] if self._last_p is None else self._last_p[None]
        rec.send_columns("world/trajectory", idx, rr.LineStrips3D.columns(
            strips=np.stack([np.concatenate([prev, p[:-1]]), p], axis=1)))
        self._last_p = p[-1]
        jets = jet_open * duty  # mean force over the control period
        for e, path in enumerate(lander.engine_paths):
            self._send_arrows(path, t, main[:, e], "main")
        for j, path in enumerate(lander.jet_paths):
            self._send_arrows(path, t, jets[:, j], "jet")
        v_up = np.einsum("ij,ij->i", v, up)
        v_hor = np.linalg.norm(v - v_up[:, None] * up, axis=1)
        scalars = {
            "altitude_m": radius - site.radius_m, "speed_mps": np.column_stack([v_up, v_hor]),
            "tilt_deg": tilt_deg(quat_rotate(q, np.array([1.0, 0.0, 0.0])), up),
            "thrust_N": np.column_stack([main] + ([jets.sum(axis=1)] if lander.jet_paths else [])),
            "mass_kg": mass, "throttle": throttle}
        for k, (entity, _) in enumerate(layout.jet_groups(self.ph.index.jet_names)):
            scalars[entity] = duty[:, k * layout.JETS_PER_PLOT:(k + 1) * layout.JETS_PER_PLOT]
        for name, values in scalars.items():
            self._send_scalars(name, t, values)

    def _send_jointed(self, t: np.ndarray, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """The jointed bodies' poses in their parents, each when it moves (0.1 mm, 1e-5)."""
        moving = self.lander.moving
        k = len(moving)
        inv_parent = xquat[:, k:] * CONJ
        rel_q = quat_mul(inv_parent, xquat[:, :k])
        rel_p = quat_rotate(inv_parent, xpos[:, :k] - xpos[:, k:])
        for i, body in enumerate(moving):
            path = self.lander.body_path[body]
            keep = self._changed(path, np.column_stack([rel_p[:, i] / 1e-4, rel_q[:, i] / 1e-5]))
            if not keep.any():
                continue
            self.rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=t[keep])],
                                  rr.Transform3D.columns(translation=rel_p[keep, i],
                                                         quaternion=to_rerun_quat(rel_q[keep, i])))

    def _send_scalars(self, name: str, t: np.ndarray, values: np.ndarray) -> None:
        """Series ``plots/<name>``; until the touchdown lines are drawn, their values up to
        touchdown are kept for their height."""
        self.rec.send_columns(f"plots/{name}", [rr.TimeColumn(TIMELINE, duration=t)],
                              rr.Scalars.columns(scalars=values))
        self._keep_extent(f"plots/{name}", t, values)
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
            path = self.telemetry_paths[key]
            if key not in self._tele_named:
                self._tele_named.add(key)
                unit = layout.telemetry_unit(key, self.telemetry_units)
                label = key if unit is None else f"{key} [{unit or '1'}]"
                rec.log(path, rr.SeriesLines(names=[label], aggregation_policy=AGGREGATION), static=True)
            rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=np.asarray(ts))],
                             rr.Scalars.columns(scalars=np.asarray(vs)))
            self._keep_extent(path, np.asarray(ts), np.asarray(vs))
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
        its arrow is shorter than ARROW_MIN_M (off, or dying away); origin, colour, radius: static
        (`rerun_scene`'s styles)."""
        on = force_N * ARROW_M_PER_N[kind] > ARROW_MIN_M
        keep = self._changed(path, np.where(on, force_N, -1.0))
        if not keep.any():
            return
        on, force_N = on[keep], force_N[keep]
        vectors = np.zeros((int(on.sum()), 3))
        vectors[:, 2] = -force_N[on] * ARROW_M_PER_N[kind]
        self.rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=t[keep])],
                              rr.Arrows3D.columns(vectors=vectors).partition(on.astype(np.int32)))

"""Runs recorded to Rerun: a `Listener` sink that writes an ``.rrd`` file or streams to a viewer.

What a recording holds (one timeline, ``sim_time``, the simulated time; Rerun's own ``log_time``
is switched off):

* Static, logged once: the lander's meshes, built with trimesh from the compiled MuJoCo model's
  own geom types, sizes and poses (so they follow any change to the MJCF), each MuJoCo body an
  entity whose transform is its pose in its parent body; the planet at planet scale, the part
  of it the overview's eye sees, drawn `rerun_scene.PLANET_BELOW_M` inside the reference sphere;
  and the ground at the landing site: the model's terrain, or one checkered patch of the
  reference sphere 2 km across (`rerun_meshes.site_patch`).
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
then the scene (and, to a live viewer, the layout) and the samples follow, and from there on
series are sent with ``send_columns`` every ``flush_every`` samples, every ``flush_wall_s`` of
wall time, and at the end; then the layout (`mjlander.viz.rerun_layout`), its value axes over the
values sent (`rerun_series.SeriesLog.extent`), its time cursor held at touchdown. Streamed to a
viewer (``connect``), the run ends with that viewer paused at touchdown (`put_viewer_cursor`). The poses of jointed bodies and the engine arrows are sent only when
they change (0.1 mm, 1 N): the viewer shows the latest value at the cursor, so a held value needs
no rows.

Arrows show force along the exhaust (opposite to the force on the vehicle): main engine 1 m per
1000 N, jets 1 m per 200 N, contacts 1 m per 2000 N (see `rerun_series.ARROW_M_PER_N`). A jet's
arrow is its mean force over the control period that starts at the sample (open-valve thrust x
commanded on-time fraction): sampling the instantaneous valve state at the tick would miss every
pulse.

Here: `RerunRecorder` (the listener: when to sample, the events, the site frame, the layout),
`for_run` (a campaign's run) and `put_viewer_cursor`. The meshes are built in
`mjlander.viz.rerun_meshes`, the static scene is logged by `mjlander.viz.rerun_scene`, the time
series are buffered and sent by `mjlander.viz.rerun_series`, the layout is
`mjlander.viz.rerun_layout`'s.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from mjlander.sim.simulation import Listener
from mjlander.viz import rerun_layout as layout
from mjlander.viz.rerun_layout import TIMELINE
from mjlander.viz.rerun_scene import Site, log_fault_marks, log_ground, log_lander, log_markers
from mjlander.viz.rerun_series import ARROW_M_PER_N, SampleClock, SeriesLog

if TYPE_CHECKING:
    from mjlander_controllers.api import ActuatorCommand, SensorPacket

    from mjlander.sim.simulation import Simulation

APPLICATION_ID = "mjlander"
DEFAULT_RATE_HZ = 20.0
DEFAULT_CONTACT_RATE_HZ = 100.0
FLUSH_TIMEOUT_S = 5.0  # the longest the end of a run waits for a viewer to take the data


class RerunRecorder(Listener):
    """A run's recording. Give it a file (``path``), a viewer to stream to (``connect``: a
    ``rerun+http://host:port/proxy`` URL), both, or a ready ``stream``; pass it to
    ``Simulation(listeners=[...])``. One recorder records one run.

    Its hooks say when a sample is due (`rerun_series.SampleClock`), what happened (the events),
    and where the site is (at touchdown, or at the end); the scene is `rerun_scene`'s and the time
    series are a `rerun_series.SeriesLog`'s."""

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
        self.t_touchdown: float | None = None
        self.series: SeriesLog | None = None  # from the start of the run
        self.site: Site | None = None  # once the site is known

    @property
    def samples(self) -> int:
        """Pose samples logged."""
        return 0 if self.series is None else self.series.samples

    # ---- the Listener hooks ----------------------------------------------------------------------
    def on_start(self, sim: "Simulation") -> None:
        self.sim, self.ph = sim, sim.physics
        ph = self.ph
        self.radius_m = float(ph.planet.radius_m)
        # what the layout and the markers need of the scenario
        self._settle_time_s, self._target = sim.scenario.sim.settle_time_s, sim.scenario.target
        # half a physics step: the clock, a sum of steps, drifts from the exact grid
        tolerance = 0.5 * float(ph.model.opt.timestep)
        self._poses = SampleClock(self.rate_hz, tolerance)
        self._contacts = SampleClock(self.contact_rate_hz, tolerance)
        self._telemetry_due = SampleClock(self.rate_hz, tolerance)
        self._touching = self._engines_cut = False
        self._on_fraction = self._no_jets = np.zeros(len(ph.index.act_jets))
        self._throttle = np.zeros(len(ph.index.act_engines))
        self._engine_off_t: list[float | None] = [None] * len(ph.index.act_engines)  # last on -> off
        self._phases: dict = {}
        self._fault_marks: list = []  # (t, planet-fixed position, text), sent once the site is known
        units = getattr(sim.controller, "telemetry_units", None)
        self.telemetry_units = {str(k): str(v) for k, v in dict(units or {}).items()}
        name = self.recording_name or f"{sim.scenario.name} seed {sim.seed}"
        self.rec.send_recording_name(name)
        self.lander = log_lander(self.rec, ph, self.collision_geoms)
        self.series = SeriesLog(self.rec, ph, self.lander, self.telemetry_units, self.flush_every,
                                self.flush_wall_s)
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
            self._throttle = np.zeros(len(self.ph.index.act_engines))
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
            self.series.telemetry_row(t_s, command.telemetry)  # can take the tick's pose sample
        if self._poses.due(t_s):
            self._sample(t_s)

    def on_step(self, t_s: float) -> None:
        if self._poses.due(t_s):
            self._sample(t_s)
        forces = self.ph.pad_touch_forces_N()
        if self._touching or forces.any():  # from the first contact on: every physics step
            self._touching = True
            self.series.impact_row(t_s, forces)
        if self._contacts.due(t_s):
            self.series.sample_contacts(t_s)

    def on_event(self, t_s: float, name: str, text: str) -> None:
        if name == "touchdown":
            self._engines_cut = True  # the loop cuts every engine at touchdown
            self.t_touchdown = t_s
            self._sample(t_s)
            self.series.sample_contacts(t_s)
            self._fix_site()
            self._event(t_s, name, text, "WARN")
        elif name == "fault":
            self._fault_marks.append((t_s, self.ph.pose_pcpf()[0], text))
            self._event(t_s, name, text, "WARN")
            if self.site is not None:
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
            for name, t_off in zip(self.ph.index.engine_names, self._engine_off_t):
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
        if self.series is not None:
            self._fix_site()
            self.series.flush()
            if self._owned:  # the layout with every value known: value axes clear of their labels
                self.rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)
        try:  # a viewer that is not there must not hang the program (a file sink never fails)
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as exc:
            warnings.warn(f"Rerun recording not delivered: {exc}", RuntimeWarning, stacklevel=2)
        if self.connect is not None and self.t_touchdown is not None:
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
        if self.site is not None:
            return
        r, _ = self.ph.pose_pcpf()
        self.site = site = Site.under(r, self.radius_m)
        self.series.fix_site(site, self.t_touchdown)
        t, r_samples = self.series.pending_track()  # every sample so far: none is sent yet
        points = (r_samples - site.origin) @ site.R.T
        t_end = float(t[-1]) if self.t_touchdown is None else self.t_touchdown + self._settle_time_s
        self._tabs = {
            "t_start_s": float(t[0]), "t_end_s": t_end, "t_touchdown_s": self.t_touchdown,
            "plots": self.plot_entities, "jet_names": list(self.ph.index.jet_names),
            "telemetry": layout.telemetry_groups(self.series.telemetry_paths, self.telemetry_units),
            "telemetry_spans": self.series.telemetry_spans()}
        self._layout = {"lander_radius_m": self.lander.radius_m, "overview": layout.overview_eye(points),
                        **self._tabs}
        log_ground(self.rec, self.ph, site, self._layout["overview"][0])
        log_markers(self.rec, site, self.lander.radius_m, self.t_touchdown, self._target)
        self._log_fault_marks()
        if self._owned and self.connect is not None:  # a live viewer: the layout now, the
            # value axes its own fit (the values after touchdown are not known yet)
            self.rec.send_blueprint(self.blueprint(extents=False), make_active=True, make_default=True)

    def _log_fault_marks(self) -> None:
        """The faults' markers not sent yet (`rerun_scene.log_fault_marks`)."""
        log_fault_marks(self.rec, self.site, self._fault_marks)
        self._fault_marks.clear()

    @property
    def plot_entities(self) -> list[str]:
        """The ``plots/`` entities this recording has (`rerun_layout.plot_tabs`)."""
        struts = bool(self.ph.index.struts)
        names = ["altitude_m", "pad_clearance_m", "speed_mps", "tilt_deg", "rate_degps", "thrust_N",
                 "throttle", "mass_kg", "pad_force_N"] + (["strut_stroke_m"] if struts else [])
        return names + [entity for entity, _ in layout.jet_groups(self.ph.index.jet_names)]

    def tab_names(self) -> list[str]:
        """The plot tabs of the layout, in order (once the site is known)."""
        self._need_site()
        return [name for name, _ in layout.plot_tabs(**self._tabs)]

    def blueprint(self, active_tab: str = "flight", extents: bool = True) -> rrb.Blueprint:
        """The layout this recording opens with (`mjlander.viz.rerun_layout`), once the site is
        known (at touchdown, or at the end); ``active_tab``: one of `tab_names`; ``extents``: the
        value axes over the values sent so far (`rerun_layout.value_range`; else the viewer's)."""
        self._need_site()
        return layout.blueprint(**self._layout, active_tab=active_tab,
                                extent=self.series.extent if extents else None)

    def _need_site(self) -> None:
        if self.site is None:
            raise RuntimeError("the layout is known once the site is: at touchdown or at the end of the run")

    # ---- samples and events ---------------------------------------------------------------------
    def _sample(self, t: float) -> None:
        """A pose sample, with the last command's jet duty cycles and throttles (none from the
        cut-off at touchdown on)."""
        cut = self._engines_cut
        self.series.sample(t, self._no_jets if cut else self._on_fraction,
                           np.zeros_like(self._throttle) if cut else self._throttle)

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

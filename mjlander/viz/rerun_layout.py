"""The layout a recording opens with (its Rerun blueprint), and the units of telemetry.

What a person sees first, left to right, at the default window size (1600 x 900 px; checked in a
real browser by ``docs/screenshots.py``): the 3-D views and the event log on the left, the plots on
the right (`COLUMN_SHARES`), in tabs of at most `MAX_PLOTS_PER_TAB` plots, two plots a row (each
about 470 x 250 px, so that its time and value labels, its title and its legend stay whole).

The blueprint has no field for the time cursor (rerun-sdk 0.47), yet a file opens with its cursor
at touchdown: the viewer plays a file it opens, and the time panel (`time_panel`) loops a time
selection [touchdown, touchdown + 1 ms] at a speed whose every frame's step passes its end, so
the cursor wraps to touchdown each frame (checked in the web viewer by ``docs/screenshots.py``);
pausing (space) frees it. A run streamed to a viewer (``--rerun-connect``) also has the recorder
pause that viewer at touchdown through Rerun's viewer control (`recording.put_viewer_cursor`).

Value axes (`value_range`) span the data a plot opens on, each end half-way between grid lines
and clear of every labelled tick, so no value label is cut by a plot's top or bottom edge; time
axes (`shown_range`) end clear of their labels and start where the first is whole.

* **lander**: a 3-D view whose origin is ``world/follow``, the lander's position with the site's
  east-north-up axes; its eye sits a few vehicle sizes away in that frame, so the camera follows
  the vehicle through the whole flight, level with the ground, and zooms towards it.
* **overview**: beside it, the trajectory over the planet in the site frame, the eye framing the
  whole path. Below both, the event log.
* Plot tabs (`plot_tabs`): **flight** (height of the root body and the pads' clearance, speeds,
  tilt, body rates over the whole flight, a grey line at touchdown), **propulsion** (thrust,
  throttle, mass, jet duty cycles, at most `JETS_PER_PLOT` jets a plot), **touchdown** (pad
  forces, strut strokes, speeds, rates, tilt, height from about `TOUCHDOWN_BEFORE_S` before first
  contact to the end), **telemetry** (a controller's values: a panel per kind of value and unit,
  `telemetry_groups`, each panel opened on the span of its data; the panels whose data cover
  part of the flight, a guidance phase, in tabs of their own named by that span; no tab without
  telemetry).

Every series is drawn with min/max aggregation (`rerun_scene.AGGREGATION`, set on each series):
where a pixel holds many samples the line spans their range, so a peak stays a peak at any zoom.
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"  # the one timeline: simulated time
LANDER_EYE = np.array([-3.0, -4.0, 1.6])  # lander view eye, in vehicle radii from its origin
LANDER_LOOK = np.array([0.0, 0.0, -0.3])  # and the point it looks at (a little below: the legs)
TOUCHDOWN_BEFORE_S = 0.6  # the touchdown tab starts about this long before first contact: a window of
# ~4 s puts its 1-s labels ~100 px apart, room for the first whole and the one before out of sight
MAX_PLOTS_PER_TAB = 6  # three rows of two: ~470 x 250 px a plot in a 1600 x 900 window
GRID_COLUMNS = 2
COLUMN_SHARES = (2, 3)  # 3-D views and events | plots: two plots of ~470 px a row, so that a
# 6-minute flight's time axis still gets a label a minute (Rerun's labels need ~70 px apart)
JETS_PER_PLOT = 4  # a legend of four lines fits a 250-px plot beside its traces
FULL_SPAN = 0.9  # telemetry whose data span this share of the flight is drawn on the flight's axis
OVERVIEW_FOV_Y_DEG = 55.0  # assumption: the viewer's default vertical field of view
OVERVIEW_FILL = 0.7  # the path's height fills this share of the overview's height
# the overview's width / height at 1600 x 900: 2/5 of the 3-D column's 640 px by 3/5 of ~830 px
OVERVIEW_ASPECT = 0.5
PLOT_PX = 440  # a plot's canvas at 1600 x 900: half of the plot column's 960 px less its value labels
# The viewer's time-axis labels (rerun-sdk 0.47, read off screenshots at 1600 x 900): a label at
# each multiple of the first of these steps that puts labels MIN_LABEL_PX or more apart; a label is
# centred on its tick and cut by the plot's edges (`shown_range` keeps the ends clear)
LABEL_STEPS_S = (0.001, 0.01, 0.1, 1.0, 10.0, 60.0, 600.0, 3600.0)
MIN_LABEL_PX = 60
HALF_LABEL_PX = 30  # half the widest label, "+6m 12s"
SWEEP_S = 2.0  # the opening playback reaches touchdown in about this much wall time at 60 fps [s]
HOLD_S = 1e-3  # the loop at touchdown [s]: shorter than a frame's step (1/240 s x a speed >= 1)
OUTSIDE_PX = 65  # a tick this far before a plot's start: its label (half 28 px) beyond the value labels
VALUE_LABELS_PX = 52  # the widest value labels left of a plot ("20 000", 44 px, and its gap): a label centred
# less than this + HALF_LABEL_PX before a plot's start shows in part over them ("6s" of "+1m 26s")
# Value axes (egui_plot, which Rerun's plots use): grid lines at powers of ten, a label at each
# multiple of the smallest power whose lines are more than Y_LABEL_MIN_PX apart (fainter up to 30 px)
Y_LABEL_MIN_PX = 20.0
HALF_LABEL_Y_PX = 9.0  # half a value label's height: one centred closer to the plot's edge is cut
Y_MARGIN = 0.05  # the share of the data's range added above and below (as the viewer's own fit)
# a plot's canvas height [px] at 1600 x 900, by the rows of its tab (read off screenshots)
PLOT_HEIGHT_PX = {1: 760.0, 2: 357.0, 3: 233.0}


@dataclasses.dataclass(frozen=True)
class Plot:
    """A time-series panel: its title, the ``plots/`` entities it shows, where its legend goes
    (None: hidden, the title names its one series) and whether it gets the touchdown line."""

    title: str
    entities: tuple[str, ...]
    legend: str | None = "RightTop"
    touchdown_line: bool = False


HEIGHT = ("altitude_m", "pad_clearance_m")
FLIGHT_PLOTS = (Plot("height [m]", HEIGHT, "RightTop", True),
                Plot("speed [m/s]", ("speed_mps",), "RightTop", True),
                Plot("tilt [deg]", ("tilt_deg",), None, True),
                Plot("body rates [deg/s]", ("rate_degps",), "LeftTop", True))
PROPULSION_PLOTS = (Plot("thrust [N]", ("thrust_N",), "LeftBottom"),
                    Plot("throttle", ("throttle",), "LeftBottom"),
                    Plot("mass [kg]", ("mass_kg",), None))
TOUCHDOWN_PLOTS = (Plot("pad force [N]", ("pad_force_N",), "RightTop"),
                   Plot("strut stroke [m]", ("strut_stroke_m",), "RightBottom"),
                   Plot("speed [m/s]", ("speed_mps",), "RightBottom"),
                   Plot("body rates [deg/s]", ("rate_degps",), "RightTop"),
                   Plot("tilt [deg]", ("tilt_deg",), None),
                   Plot("height [m]", HEIGHT, "RightTop"))
TOUCHDOWN_LINE = "touchdown"  # the line's entity under a plot's first entity: plots/tilt_deg/touchdown

# unit of a telemetry key from its suffix (the project's naming: tilt_deg, t_go_s, ...); longest
# first, so that _mps2 is not read as _s
UNIT_SUFFIXES = (("_radps", "rad/s"), ("_degps", "deg/s"), ("_mps2", "m/s^2"), ("_mps", "m/s"),
                 ("_Nms", "N m s"), ("_Nm", "N m"), ("_Ns", "N s"), ("_kg", "kg"), ("_deg", "deg"),
                 ("_rad", "rad"), ("_Hz", "Hz"), ("_N", "N"), ("_m", "m"), ("_s", "s"))


def jet_groups(jet_names: Sequence[str]) -> list[tuple[str, list[str]]]:
    """(entity name under ``plots/``, jets) for the jet-duty plots, `JETS_PER_PLOT` jets each:
    ``jet_duty/jet_01-jet_04`` ..."""
    out = []
    for k in range(0, len(jet_names), JETS_PER_PLOT):
        names = list(jet_names[k:k + JETS_PER_PLOT])
        label = names[0] if len(names) == 1 else f"{names[0]}-{names[-1]}"
        out.append((f"jet_duty/{rr.escape_entity_path_part(label)}", names))
    return out


def telemetry_unit(key: str, declared: Mapping[str, str]) -> str | None:
    """The unit of telemetry value ``key``: the controller's declaration
    (`mjlander_controllers.api.Controller`'s ``telemetry_units``), else the unit its name ends in;
    None when neither says."""
    if key in declared:
        return str(declared[key])
    for suffix, unit in UNIT_SUFFIXES:
        if key.endswith(suffix):
            return unit
    return None


def telemetry_kind(key: str, unit: str | None) -> str:
    """What a value is, its components merged: ``torque_x_Nm`` and ``torque_y_Nm`` are
    ``torque_*`` (a vector's axes), ``u_x0`` and ``u_x1`` are ``u_x*`` (its indices)."""
    base = key
    for suffix, u in UNIT_SUFFIXES:
        if u == unit and key.endswith(suffix):
            base = key[:-len(suffix)]
            break
    return re.sub(r"\d+$", "*", re.sub(r"_[xyz]$", "_*", base))


def telemetry_groups(keys: Iterable[str], declared: Mapping[str, str]) -> list[tuple[str | None, list[str]]]:
    """(unit, keys) panels in first-seen order, one per kind of value and unit
    (`telemetry_kind`): the components of a vector share a panel; a lone value has its own, so
    that its scale is its own (a GNC time of microseconds beside a time-to-go of minutes)."""
    groups: dict[tuple, tuple[str | None, list[str]]] = {}
    for key in keys:
        unit = telemetry_unit(key, declared)
        groups.setdefault((telemetry_kind(key, unit), unit), (unit, []))[1].append(key)
    return list(groups.values())


def overview_eye(points_m: np.ndarray, min_extent_m: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """(eye position, look target) framing a path, site frame (z up): from the side of the
    ground track, raised 25 degrees, a little farther than the path is long, and far enough that
    the path's height fills at most `OVERVIEW_FILL` of the view's (a vertical descent is all
    height)."""
    lo, hi = points_m.min(axis=0), points_m.max(axis=0)
    centre = 0.5 * (lo + hi)
    extent = max(float(np.linalg.norm(hi - lo)), min_extent_m)
    track = points_m[-1, :2] - points_m[0, :2]
    along = track / np.linalg.norm(track) if np.linalg.norm(track) > 1e-3 * extent else np.array([1.0, 0.0])
    side = np.array([along[1], -along[0], 0.0])  # to the right of the direction of travel
    elevation = np.radians(25.0)
    direction = np.cos(elevation) * side + np.array([0.0, 0.0, np.sin(elevation)])
    # the path's height as the eye sees it: its vertical extent and its depth along the track
    seen_height = (hi[2] - lo[2]) * np.cos(elevation) + float(np.ptp(points_m[:, :2] @ along)) * np.sin(elevation)
    tan_half = np.tan(np.radians(0.5 * OVERVIEW_FOV_Y_DEG))
    fit = 0.5 * seen_height / (OVERVIEW_FILL * tan_half)
    # and its length along the track the view's narrower width (a long arc left the view)
    seen_width = float(np.ptp(points_m[:, :2] @ along))
    fit_width = 0.5 * seen_width / (OVERVIEW_FILL * OVERVIEW_ASPECT * tan_half)
    return centre + max(1.1 * extent, fit, fit_width) * direction, centre


def data_span(spans: Iterable[tuple[float, float]]) -> tuple[float, float]:
    """The union [s] of (first, last) sample times."""
    spans = list(spans)
    return min(a for a, _ in spans), max(b for _, b in spans)


def label_step(width_s: float, plot_px: float = PLOT_PX) -> float:
    """The step [s] of the viewer's time labels on an axis ``width_s`` long (`LABEL_STEPS_S`)."""
    for step in LABEL_STEPS_S:
        if step * plot_px / max(width_s, 1e-9) >= MIN_LABEL_PX:
            return step
    return LABEL_STEPS_S[-1]


def shown_range(span: tuple[float, float], min_width_s: float = 0.1, *,
                later_start: bool = False) -> tuple[float, float]:
    """A time axis [s] for data over ``span``, at least ``min_width_s`` wide (a handful of samples
    still gets an axis with labels), whose ends keep `HALF_LABEL_PX` from every labelled tick
    (`label_step`), so that no label is cut at the right edge: an end that would cut one moves
    out to that distance past the tick (a 378-s flight's axis ends at 386 s, 26 s past its "+6m").
    It starts on a labelled tick (`_start_on_tick`: the flight's "+0s", its label over the value
    labels' margin); ``later_start`` (an axis whose start is a choice, as the touchdown tab's,
    its 1-s labels ~100 px apart): at, before or a little after the span's start where its first
    label is whole and the one before it hidden left of the value labels (`_start_inside`: a
    label "+1m 27s" long is wider than narrow value labels), else on a tick."""
    a, b = span
    if b - a < min_width_s:
        a, b = a - 0.5 * (min_width_s - (b - a)), b + 0.5 * (min_width_s - (b - a))
    step = label_step(b - a)  # the data's: the axis grows by a step and 2 x HALF_LABEL_PX at most,
    # and the labels stay (rerun 0.47 drew labels 70 px apart and none 48 px apart)
    for start in ("before", "after", "tick") if later_start else ("tick",):
        lo, hi = a, b
        for _ in range(20):  # the widened axis has a label width of its own [s]: to a fixed point
            before = (lo, hi)
            u = PLOT_PX / (hi - lo)  # [px/s]
            half = HALF_LABEL_PX / u  # [s]
            k = math.floor(b / step)  # ticks k * step <= b < (k + 1) * step
            hi = max(b, k * step + half) if (k + 1) * step - b >= half else (k + 1) * step + half
            lo = _start_on_tick(a, b, step) if start == "tick" else _start_inside(a, step, u, start == "after")
            if np.allclose(before, (lo, hi), rtol=0.0, atol=1e-9 * max(hi - lo, 1.0)):
                break
        u = PLOT_PX / (hi - lo)
        first_px = (math.ceil(lo / step - 1e-9) * step - lo) * u
        if start == "tick" or (first_px >= HALF_LABEL_PX - 1e-6
                               and step * u - first_px >= VALUE_LABELS_PX + HALF_LABEL_PX - 1e-6):
            return lo, hi
    raise AssertionError("unreachable: the last start is on a tick")


def _start_inside(a: float, step: float, px_per_s: float, after: bool = False) -> float:
    """The start [s] of a time axis for data from ``a``: `HALF_LABEL_PX` or more before a
    labelled tick (its label whole), the tick before it `VALUE_LABELS_PX` + `HALF_LABEL_PX` or
    more before the start (its label hidden left of the value labels): at ``a`` where that
    holds, else just before the tick before ``a`` or, ``after``, just that far after it."""
    inside = HALF_LABEL_PX / px_per_s
    beyond = (VALUE_LABELS_PX + HALF_LABEL_PX) / px_per_s
    first = math.ceil(a / step - 1e-9) * step  # the first tick at or after the data's start
    if a >= first - step + beyond:
        return min(a, first - inside)
    return first - step + beyond if after else first - step - inside


def _start_on_tick(a: float, b: float, step: float) -> float:
    """The start [s] on the labelled tick at or before ``a``, as "+0s" is (its label over the
    value labels' margin, the tick before it a step away); at ``a`` where that tick is
    `OUTSIDE_PX` or more before it (a label a minute on a 10-s span)."""
    tick = math.floor(a / step + 1e-9) * step
    return a if (a - tick) * PLOT_PX / (b - a) >= OUTSIDE_PX else min(tick, a)  # on the data's scale


def value_range(lo: float, hi: float, height_px: float) -> tuple[float, float]:
    """A value axis for data over [``lo``, ``hi``] on a canvas ``height_px`` high: `Y_MARGIN`
    wider each way, and each end on the grid of a tenth of the labelled step (`Y_LABEL_MIN_PX`),
    half-way between its lines and `HALF_LABEL_Y_PX` or more from a labelled tick, so that no
    label is cut by the plot's top or bottom edge, nor one of the finer grid's, were its lines
    far enough apart to be labelled."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"value_range: the data's range [{lo}, {hi}] is not finite")
    pad = Y_MARGIN * (hi - lo) if hi > lo else max(0.1 * abs(hi), 1e-3)
    a, b = lo - pad, hi + pad
    bottom, top = a, b
    for _ in range(20):  # the widened axis has a scale of its own: to a fixed point
        before = (bottom, top)
        px = height_px / (top - bottom)  # [px per unit]
        step = 10.0 ** math.floor(math.log10(Y_LABEL_MIN_PX / px)) * 10.0  # the labelled step
        while step * px <= Y_LABEL_MIN_PX:
            step *= 10.0
        fine, clear = step / 10.0, HALF_LABEL_Y_PX / px
        top = (math.floor(b / fine - 0.5) + 1.5) * fine  # the first half-way point above b
        while min(top % step, step - top % step) < clear:
            top += fine
        bottom = (math.ceil(a / fine + 0.5) - 1.5) * fine
        while min(bottom % step, step - bottom % step) < clear:
            bottom -= fine
        if np.allclose(before, (bottom, top), rtol=0.0, atol=1e-9 * (top - bottom)):
            break
    return bottom, top


def _span_label(span: tuple[float, float]) -> str:
    a, b = span
    digits = 0 if b - a >= 10.0 else 1 if b - a >= 1.0 else 2
    return f"{a:.{digits}f}-{b:.{digits}f} s"


def telemetry_tabs(telemetry: Sequence[tuple[str | None, list[str]]],
                   spans: Mapping[str, tuple[float, float]], flight: tuple[float, float]
                   ) -> list[tuple[str, list[tuple[str, list[str], tuple[float, float]]]]]:
    """(tab name, [(title, keys, span)]) for the telemetry panels: the panels over most of the
    flight (`FULL_SPAN`) in ``telemetry``, ``telemetry 2`` ...; the others grouped by their span
    (to 0.1 s), each group in tabs named by it (``telemetry 365-375 s``); at most
    `MAX_PLOTS_PER_TAB` panels a tab."""
    full, partial = [], {}
    length = max(flight[1] - flight[0], 1e-9)
    for unit, keys in telemetry:
        span = data_span(spans[k] for k in keys)
        panel = (_telemetry_title(unit, keys), keys, span)
        if span[1] - span[0] >= FULL_SPAN * length:
            full.append(panel)
        else:
            partial.setdefault((round(span[0], 1), round(span[1], 1)), []).append(panel)
    tabs = []
    for name, panels in [("telemetry", full)] + [(f"telemetry {_span_label(s)}", p) for s, p in partial.items()]:
        chunks = [panels[k:k + MAX_PLOTS_PER_TAB] for k in range(0, len(panels), MAX_PLOTS_PER_TAB)]
        tabs += [(name if i == 0 else f"{name} ({i + 1})", chunk) for i, chunk in enumerate(chunks)]
    return tabs


Extent = Callable[[Sequence[str], tuple[float, float]], "tuple[float, float] | None"]
"""The lowest and highest value of the series at some entity paths within a time window
(`rerun_series.SeriesLog.extent`), or None without data there."""


def plot_tabs(*, t_start_s: float, t_end_s: float, t_touchdown_s: float | None, plots: Sequence[str],
              telemetry: Sequence[tuple[str | None, list[str]]] = (),
              telemetry_spans: Mapping[str, tuple[float, float]] | None = None,
              jet_names: Sequence[str] = (), extent: Extent | None = None
              ) -> list[tuple[str, list[rrb.TimeSeriesView]]]:
    """(name, plots) of each plot tab, in order (see the module text). ``plots``: the ``plots/``
    entities the recording has; ``telemetry``: `telemetry_groups`; ``telemetry_spans``: each
    key's first and last sample time [s]; ``extent``: the data's values, for value axes clear of
    their labels (`value_range`; without it the viewer fits them)."""
    have = set(plots)
    flight = (t_start_s, t_end_s)
    t_zoom = max((t_touchdown_s if t_touchdown_s is not None else t_end_s) - TOUCHDOWN_BEFORE_S, t_start_s)
    line = t_touchdown_s is not None
    jets = [Plot(f"jet duty {names[0]}" + (f"-{names[-1]}" if len(names) > 1 else ""), (entity,), "LeftBottom")
            for entity, names in jet_groups(jet_names)]
    whole, zoom = shown_range(flight), shown_range((t_zoom, t_end_s), later_start=True)
    tabs = [("flight", [_plot(p, whole, line) for p in FLIGHT_PLOTS if p.entities[0] in have]),
            ("propulsion", [_plot(p, whole) for p in PROPULSION_PLOTS + tuple(jets) if p.entities[0] in have]),
            ("touchdown", [_plot(p, zoom) for p in TOUCHDOWN_PLOTS if p.entities[0] in have])]
    spans = telemetry_spans or {}
    for name, panels in telemetry_tabs(telemetry, {k: spans.get(k, flight) for _, keys in telemetry
                                                   for k in keys}, flight):
        tabs.append((name, [_telemetry_plot(title, keys, span, flight) for title, keys, span in panels]))
    height = {name: PLOT_HEIGHT_PX[min(math.ceil(len(specs) / GRID_COLUMNS), max(PLOT_HEIGHT_PX))]
              for name, specs in tabs if specs}
    return [(name, [_view(*spec, extent, height[name]) for spec in specs]) for name, specs in tabs if specs]


def blueprint(*, lander_radius_m: float, overview: tuple[np.ndarray, np.ndarray], t_start_s: float,
              t_end_s: float, t_touchdown_s: float | None, plots: Sequence[str],
              telemetry: Sequence[tuple[str | None, list[str]]],
              telemetry_spans: Mapping[str, tuple[float, float]] | None = None,
              jet_names: Sequence[str] = (), active_tab: str = "flight",
              extent: Extent | None = None) -> rrb.Blueprint:
    """The recording's layout (see the module text); ``active_tab``: the name of a `plot_tabs`
    tab; ``extent``: see `plot_tabs`."""
    grow = rrb.VisibleTimeRanges(rrb.VisibleTimeRange(
        TIMELINE, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()))
    scene = {"contents": ["+ /world/**", "- /world/**/collision/**"],
             "overrides": {"/world/trajectory": grow}}
    lander = rrb.Spatial3DView(name="lander", origin="/world/follow", **scene,
                               eye_controls=rrb.EyeControls3D(position=LANDER_EYE * lander_radius_m,
                                                              look_target=LANDER_LOOK * lander_radius_m,
                                                              eye_up=[0.0, 0.0, 1.0]))
    eye, target = overview
    wide = rrb.Spatial3DView(name="overview", origin="/world", contents=scene["contents"],
                             overrides={**scene["overrides"],  # at planet scale the axes are a dot,
                                        # and the markers' labels run out of a 256-px view
                                        "/world/site_axes": rr.Arrows3D.from_fields(show_labels=False),
                                        "/world/touchdown": rr.Points3D.from_fields(show_labels=False),
                                        "/world/target": rr.Points3D.from_fields(show_labels=False)},
                             eye_controls=rrb.EyeControls3D(position=eye, look_target=target,
                                                            eye_up=[0.0, 0.0, 1.0]))
    events = rrb.TextLogView(name="events", origin="/events", columns=rrb.archetypes.TextLogColumns(
        text_log_columns=[rrb.components.TextLogColumn("EntityPath", visible=False),
                          rrb.components.TextLogColumn("LogLevel"), rrb.components.TextLogColumn("Body")]))
    tabs = plot_tabs(t_start_s=t_start_s, t_end_s=t_end_s, t_touchdown_s=t_touchdown_s, plots=plots,
                     telemetry=telemetry, telemetry_spans=telemetry_spans, jet_names=jet_names,
                     extent=extent)
    names = [name for name, _ in tabs]
    if active_tab not in names:
        raise ValueError(f"active_tab: {active_tab!r} is not one of this recording's tabs {names}")
    grids = rrb.Tabs(*(rrb.Grid(*views, name=name, grid_columns=GRID_COLUMNS) for name, views in tabs),
                     active_tab=names.index(active_tab))
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(rrb.Horizontal(lander, wide, column_shares=[3, 2]), events,
                                    row_shares=[3, 2]),
                       grids, column_shares=list(COLUMN_SHARES)),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        time_panel(t_start_s, t_touchdown_s if t_touchdown_s is not None else t_end_s))


def time_panel(t_start_s: float, t_hold_s: float) -> rrb.TimePanel:
    """The time panel, collapsed, on `TIMELINE`, the time cursor held at ``t_hold_s``: touchdown,
    or the end of a run without one.
    The blueprint has no field for the cursor (rerun-sdk 0.47), but the viewer plays a file it
    opens, and a playing viewer loops over a time selection where the blueprint asks it to: the
    loop [t_hold_s, t_hold_s + `HOLD_S`], played at a speed that reaches it in `SWEEP_S`
    (60 frames a second), steps past its end every frame and wraps to its start (checked in the
    web viewer by ``docs/screenshots.py``). Pausing (space) frees the cursor."""
    start = rr.encodings.TimeInt(seconds=t_hold_s)
    hold = rrb.components.AbsoluteTimeRange(start, rr.encodings.TimeInt(nanos=start.value + round(HOLD_S * 1e9)))
    speed = max((t_hold_s - t_start_s) / SWEEP_S, 1.0)
    return rrb.TimePanel(state="collapsed", timeline=TIMELINE, playback_speed=speed, loop_mode="selection",
                         time_selection=hold)


_Spec = tuple  # a plot to be made: (title, entity paths, shown time range [s], legend corner or None)


def _view(title: str, contents: list[str], shown: tuple[float, float], legend: str | None,
          extent: Extent | None, height_px: float) -> rrb.TimeSeriesView:
    """A plot of everything logged, opened on ``shown`` [s], its value axis over the data's
    values there (`value_range`, for a canvas ``height_px`` high) where ``extent`` knows them."""
    everything = rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                      end=rrb.TimeRangeBoundary.infinite())
    axis = rr.encodings.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=shown[0]),
                                  end=rrb.TimeRangeBoundary.absolute(seconds=shown[1]))
    values = None if extent is None else extent([c.lstrip("/") for c in contents], shown)
    return rrb.TimeSeriesView(name=title, origin="/", contents=contents, time_ranges=everything,
                              axis_x=rrb.TimeAxis(view_range=axis),
                              axis_y=None if values is None else rrb.ScalarAxis(
                                  range=value_range(*values, height_px)),
                              plot_legend=rrb.PlotLegend(visible=False) if legend is None
                              else rrb.PlotLegend(corner=legend, visible=True))


def _plot(p: Plot, shown: tuple[float, float], line: bool = False) -> _Spec:
    contents = [f"/plots/{e}" for e in p.entities]
    if line and p.touchdown_line:
        contents.append(f"/plots/{p.entities[0]}/{TOUCHDOWN_LINE}")
    return p.title, contents, shown, p.legend


def _telemetry_plot(title: str, keys: list[str], span: tuple[float, float],
                    flight: tuple[float, float]) -> _Spec:
    """A telemetry panel: on the flight's axis, or on its data's span when that is part of it."""
    length = flight[1] - flight[0]
    shown = shown_range(flight if span[1] - span[0] >= FULL_SPAN * length else span)
    return (title, [f"/telemetry/{rr.escape_entity_path_part(k)}" for k in keys], shown,
            "RightTop" if len(keys) > 1 else None)


def _telemetry_title(unit: str | None, keys: list[str]) -> str:
    label = keys[0] if len(keys) == 1 else telemetry_kind(keys[0], unit)
    return label if unit is None else f"{label} [{unit or '1'}]"

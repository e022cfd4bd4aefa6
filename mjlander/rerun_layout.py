"""The layout a recording opens with (its Rerun blueprint), and the units of telemetry.

What a person sees first, left to right:

* **lander**: a 3-D view whose origin is ``world/follow``, the lander's position with the site's
  east-north-up axes; its eye sits a few vehicle sizes away in that frame, so the camera follows
  the vehicle through the whole flight, level with the ground, and zooms towards it.
* **overview**: the trajectory over the planet in the site frame, the eye framing the whole path;
  beside it the event log.
* Plot tabs: **flight** (altitude, speeds, tilt, body rates, thrust, throttle, jet duty, mass over
  the whole flight), **touchdown** (pad forces, strut strokes, speeds, rates, tilt, altitude over
  the last seconds), **telemetry** (a controller's values: a panel per kind of value and unit,
  `telemetry_groups`; no tab without telemetry).

Every series is drawn with min/max aggregation (`recording.RerunRecorder` sets it on each series):
where a pixel holds many samples the line spans their range, so a peak stays a peak at any zoom.
"""

from __future__ import annotations

import inspect
import re
from typing import Iterable, Mapping, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"  # the one timeline: simulated time
LANDER_EYE = np.array([-3.0, -4.0, 1.6])  # lander view eye, in vehicle radii from its origin
LANDER_LOOK = np.array([0.0, 0.0, -0.3])  # and the point it looks at (a little below: the legs)
TOUCHDOWN_BEFORE_S = 3.0  # the touchdown tab starts this long before first contact
FLIGHT_PLOTS = (("altitude [m]", "altitude_m"), ("speed [m/s]", "speed_mps"), ("tilt [deg]", "tilt_deg"),
                ("body rates [deg/s]", "rate_degps"), ("thrust [N]", "thrust_N"),
                ("throttle", "throttle"), ("jet duty", "jet_duty"), ("mass [kg]", "mass_kg"))
TOUCHDOWN_PLOTS = (("pad force [N]", "pad_force_N"), ("strut stroke [m]", "strut_stroke_m"),
                   ("speed [m/s]", "speed_mps"), ("body rates [deg/s]", "rate_degps"),
                   ("tilt [deg]", "tilt_deg"), ("altitude [m]", "altitude_m"))
TABS = ("flight", "touchdown", "telemetry")

# unit of a telemetry key from its suffix (the project's naming: tilt_deg, t_go_s, ...); longest
# first, so that _mps2 is not read as _s
UNIT_SUFFIXES = (("_radps", "rad/s"), ("_degps", "deg/s"), ("_mps2", "m/s^2"), ("_mps", "m/s"),
                 ("_Nms", "N m s"), ("_Nm", "N m"), ("_Ns", "N s"), ("_kg", "kg"), ("_deg", "deg"),
                 ("_rad", "rad"), ("_Hz", "Hz"), ("_N", "N"), ("_m", "m"), ("_s", "s"))



# The time panel opens following the newest data (the cursor at the end of the run); rerun-sdk
# 0.46 dropped TimePanel's play_state (there the viewer's own default play state applies).
_FOLLOWING = ({"play_state": "following"}
              if "play_state" in inspect.signature(rrb.TimePanel.__init__).parameters else {})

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
    ground track, raised 25 degrees, a little farther than the path is long."""
    lo, hi = points_m.min(axis=0), points_m.max(axis=0)
    centre = 0.5 * (lo + hi)
    extent = max(float(np.linalg.norm(hi - lo)), min_extent_m)
    track = points_m[-1, :2] - points_m[0, :2]
    along = track / np.linalg.norm(track) if np.linalg.norm(track) > 1e-3 * extent else np.array([1.0, 0.0])
    side = np.array([along[1], -along[0], 0.0])  # to the right of the direction of travel
    direction = np.cos(np.radians(25.0)) * side + np.array([0.0, 0.0, np.sin(np.radians(25.0))])
    return centre + 1.1 * extent * direction, centre


def blueprint(*, lander_radius_m: float, overview: tuple[np.ndarray, np.ndarray], t_start_s: float,
              t_end_s: float, t_touchdown_s: float | None, plots: Sequence[str],
              telemetry: Sequence[tuple[str | None, list[str]]], active_tab: str = "flight") -> rrb.Blueprint:
    """The recording's layout (see the module text). ``plots``: the ``plots/`` entities the
    recording has; ``telemetry``: `telemetry_groups`."""
    grow = rrb.VisibleTimeRanges(rrb.VisibleTimeRange(
        TIMELINE, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()))
    scene = {"contents": ["+ /world/**", "- /world/**/collision/**"],
             "overrides": {"/world/trajectory": grow}}
    lander = rrb.Spatial3DView(name="lander", origin="/world/follow", **scene,
                               eye_controls=rrb.EyeControls3D(position=LANDER_EYE * lander_radius_m,
                                                              look_target=LANDER_LOOK * lander_radius_m,
                                                              eye_up=[0.0, 0.0, 1.0]))
    eye, target = overview
    wide = rrb.Spatial3DView(name="overview", origin="/world", **scene,
                             eye_controls=rrb.EyeControls3D(position=eye, look_target=target,
                                                            eye_up=[0.0, 0.0, 1.0]))
    t_zoom = (t_touchdown_s if t_touchdown_s is not None else t_end_s) - TOUCHDOWN_BEFORE_S
    flight = [_plot(title, f"/plots/{name}", t_start_s, t_end_s) for title, name in FLIGHT_PLOTS
              if name in plots]
    landing = [_plot(title, f"/plots/{name}", max(t_zoom, t_start_s), t_end_s)
               for title, name in TOUCHDOWN_PLOTS if name in plots]
    tele = [_plot(_telemetry_title(unit, keys), [f"/telemetry/{rr.escape_entity_path_part(k)}" for k in keys],
                  t_start_s, t_end_s) for unit, keys in telemetry]
    grids = {"flight": flight, "touchdown": landing, "telemetry": tele}
    names = [name for name in TABS if grids[name]]
    if active_tab not in names:
        raise ValueError(f"active_tab: {active_tab!r} is not one of this recording's tabs {names}")
    tabs = rrb.Tabs(*(rrb.Grid(*grids[name], name=name) for name in names),
                    active_tab=names.index(active_tab))
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(lander, rrb.Horizontal(wide, rrb.TextLogView(name="events", origin="/events")),
                                    row_shares=[3, 2]),
                       tabs, column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE, **_FOLLOWING))


def _plot(title: str, contents: str | list[str], t0_s: float, t1_s: float) -> rrb.TimeSeriesView:
    """A plot of everything logged, opened on [t0_s, t1_s]."""
    everything = rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                      end=rrb.TimeRangeBoundary.infinite())
    shown = rr.encodings.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=t0_s),
                                   end=rrb.TimeRangeBoundary.absolute(seconds=t1_s))
    origin = contents if isinstance(contents, str) else "/telemetry"
    return rrb.TimeSeriesView(name=title, origin=origin, contents=contents if isinstance(contents, list)
                              else "$origin/**", time_ranges=everything,
                              axis_x=rrb.TimeAxis(view_range=shown))


def _telemetry_title(unit: str | None, keys: list[str]) -> str:
    if unit is None:
        return keys[0] if len(keys) == 1 else telemetry_kind(keys[0], unit)
    label = keys[0] if len(keys) == 1 else telemetry_kind(keys[0], unit)
    return f"{label} [{unit or '1'}]"

"""Rerun recordings (`mjlander.viz.recording`, `mjlander.viz.rerun_layout`): a sink, read back with
Rerun's own Python API.

The hover50 landing is recorded once through the CLI (``mjlander run hover50 --rerun FILE``),
pontani2023 (378 s, 323 km downrange) and canuto2013 (four throttled engines, Mars) once each, and
the ``.rrd`` files are read back with ``rerun.chunk.RrdReader``: entity paths against the model's
bodies, geoms and sites, static geometry, the pose samples against the logging rate, the
touchdown and verdict events, contact forces against the vehicle's weight; the origin at the
landing site, the peaks against the report's, the layout (views, eyes, time ranges, telemetry
panels by unit) from the recording's blueprint.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from scipy.spatial.transform import Rotation

from helpers import shortened
from mjlander_controllers.api import ActuatorCommand
from mjlander import cli, scenario
from mjlander.viz import recording, rerun_layout, rerun_meshes, rerun_scene, rerun_series
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.viz.recording import RerunRecorder
from mjlander.viz.rerun_meshes import to_rerun_quat
from mjlander.sim.simulation import Simulation


def read_rrd(path: Path) -> dict[str, list[tuple[bool, list[str], dict]]]:
    """entity path -> [(static, timelines, {column: values})] for every chunk of the recording;
    time columns as float seconds."""
    out = collections.defaultdict(list)
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        cols = {}
        for name in batch.schema.names:
            col = batch.column(name)
            if pa.types.is_duration(col.type):
                cols[name] = col.cast(pa.int64()).to_numpy() * 1e-9
            elif name != "rerun.controls.RowId":
                cols[name] = col.to_pylist()
        out[chunk.entity_path].append((chunk.is_static, chunk.timeline_names, cols))
    return out


def temporal(rrd, entity: str, column: str) -> tuple[np.ndarray, list]:
    """(times, values) of a component over all temporal chunks of an entity, in time order."""
    times, values = [], []
    for static, _, cols in rrd[entity]:
        if not static and column in cols:
            times.extend(cols["sim_time"])
            values.extend(cols[column])
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def static(rrd, entity: str, column: str):
    rows = [cols[column] for s, _, cols in rrd[entity] if s and column in cols]
    assert len(rows) == 1, f"{entity} {column}: {len(rows)} static rows"
    return rows[0][0]


def read_views(path: Path) -> list[dict]:
    """The views of a recording's one blueprint: class, name, origin, contents, time axis range
    [s], value axis range, eye: {component: value}, from the blueprint store's chunks."""
    reader = rr.chunk.RrdReader(path)
    assert len(reader.blueprints()) == 1
    parts = collections.defaultdict(dict)
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        path_parts = chunk.entity_path.strip("/").split("/")
        if path_parts[0] != "view":
            continue
        for name in batch.schema.names:
            if ":" in name and not pa.types.is_timestamp(batch.column(name).type):
                parts[path_parts[1]][name] = batch.column(name).to_pylist()[-1]
    views = []
    for p in parts.values():
        if "ViewBlueprint:class_identifier" not in p:
            continue
        span = p.get("TimeAxis:view_range", [None])[0]
        views.append({"class": p["ViewBlueprint:class_identifier"][0],
                      "name": p["ViewBlueprint:display_name"][0],
                      "origin": p["ViewBlueprint:space_origin"][0],
                      "contents": p.get("ViewContents:query", []),
                      "x_range_s": None if span is None else (span["start"] * 1e-9, span["end"] * 1e-9),
                      "y_range": p.get("ScalarAxis:range", [None])[0],
                      "eye": p.get("EyeControls3D:position", [None])[0],
                      "look": p.get("EyeControls3D:look_target", [None])[0]})
    return views


def shown_entities(view: dict, entities) -> list[str]:
    """The entities a time-series view shows: its contents, ``$origin`` expanded."""
    out = []
    for query in view["contents"]:
        q = query.lstrip("+ ").replace("$origin", view["origin"])
        out += [e for e in entities if e == q or (q.endswith("/**") and e.startswith(q[:-3]))]
    return out


@pytest.fixture(scope="module")
def hover(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    rrd, js = out / "hover50.rrd", out / "hover50.json"
    t0 = time.perf_counter()
    assert cli.main(["run", "hover50", "--rerun", str(rrd), "--json", str(js)]) == 0
    wall = time.perf_counter() - t0
    return {"rrd": read_rrd(rrd), "report": json.loads(js.read_text()), "path": rrd, "wall": wall,
            "physics": Physics(PlantConfig.of(scenario.load("hover50")))}


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    """pontani2023 and canuto2013, each recorded once (on first use), with their reports."""
    out, done = tmp_path_factory.mktemp("flights"), {}

    def get(name: str) -> dict:
        if name not in done:
            rrd = out / f"{name}.rrd"
            with RerunRecorder(rrd) as rec:
                report = Simulation(scenario.load(name), listeners=[rec]).run().report
            done[name] = {"rrd": read_rrd(rrd), "report": report, "path": rrd}
        return done[name]
    return get


# ---- conventions ------------------------------------------------------------------------------------
def test_quaternion_conversion_is_the_one_reordering():
    assert to_rerun_quat([1.0, 2.0, 3.0, 4.0]).tolist() == [2.0, 3.0, 4.0, 1.0]
    rng = np.random.default_rng(0)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    assert to_rerun_quat(q).shape == (20, 4)
    for qi, xyzw in zip(q, to_rerun_quat(q)):
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, qi)  # MuJoCo's reading of wxyz
        np.testing.assert_allclose(Rotation.from_quat(xyzw).as_matrix(), mat.reshape(3, 3),
                                   atol=1e-12)  # scipy's (Rerun's) reading of xyzw
    source = Path(rerun_meshes.__file__).read_text()
    assert source.count("[1, 2, 3, 0]") == 1 and "[3, 0, 1, 2]" not in source


# ---- a sink -----------------------------------------------------------------------------------------
def _without_wall_times(report):
    """A report less its wall-clock figures (the GNC's timing), which no two runs share."""
    if isinstance(report, dict):
        return {k: _without_wall_times(v) for k, v in report.items() if "wall" not in k}
    if isinstance(report, list):
        return [_without_wall_times(x) for x in report]
    return report


@pytest.mark.slow
def test_recording_does_not_change_the_run(hover):
    plain = Simulation(scenario.load("hover50"), seed=0).run().report
    rec = hover["report"]
    assert plain["final_state"] == rec["final_state"]  # bit for bit (JSON floats round-trip)
    assert _without_wall_times(json.loads(json.dumps(plain))) == _without_wall_times(rec)  # all of it
    assert plain["outcome"] == rec["outcome"] == "landed"
    assert plain["touchdown"]["t_s"] == rec["touchdown"]["t_s"]


# ---- what the file holds --------------------------------------------------------------------------
def test_entity_paths_follow_the_model_frames(hover):
    rrd, ph = hover["rrd"], hover["physics"]
    m = ph.model
    paths = set(rrd)
    for p in ["/world", "/world/planet", "/world/planet/surface", "/world/lander", "/world/follow",
              "/world/lander/geoms/hull", "/world/lander/geoms/nozzle", "/world/lander/main_engine",
              "/world/trajectory", "/world/contacts/forces", "/world/contacts/points",
              "/world/ground/site_patch", "/events", "/plots/altitude_m", "/plots/pad_clearance_m",
              "/plots/jet_duty/jet_01-jet_04", "/plots/jet_duty/jet_09-jet_12", "/world/site_axes",
              "/world/touchdown"]:
        assert p in paths, p
    for name in ph.index.jet_names:
        assert f"/world/lander/jets/{name}" in paths
    # each child body of the lander is an entity under its parent, each geom under its body
    for b in ph.index.lander_bodies:
        if b != ph.index.root:
            assert f"/world/lander/{m.body(b).name}" in paths
    for pad, g in zip(ph.index.pad_names, ph.index.pad_geoms):
        body = m.body(int(m.geom_bodyid[g])).name
        assert f"/world/lander/{body}/geoms/{pad}" in paths
    # a jet's frame is its site's pose in the body, from the compiled model
    s = m.site("jet_07").id
    path = "/world/lander/jets/jet_07"
    np.testing.assert_allclose(static(rrd, path, "Transform3D:translation"), [m.site_pos[s]], atol=1e-6)
    np.testing.assert_allclose(static(rrd, path, "Transform3D:quaternion"),
                               [to_rerun_quat(m.site_quat[s])], atol=1e-6)
    # a strut's foot moves in its parent (logged when it moves by 0.1 mm): extended at t = 0,
    # at the end the strut's stroke along body x
    b = m.body("foot_1").id
    t, tr = temporal(rrd, "/world/lander/foot_1", "Transform3D:translation")
    np.testing.assert_allclose(tr[0][0], m.body_pos[b], atol=1e-6)
    assert 2 < len(t) < len(temporal(rrd, "/world/lander", "Transform3D:translation")[0])
    _, stroke = temporal(rrd, "/plots/strut_stroke_m", "Scalars:scalars")
    np.testing.assert_allclose(tr[-1][0] - m.body_pos[b], [stroke[-1][0], 0.0, 0.0], atol=2e-4)


def test_fixed_geometry_logged_once_as_static_from_the_model(hover):
    rrd, ph = hover["rrd"], hover["physics"]
    m = ph.model
    meshes = {e: [c for c in chunks if "Mesh3D:vertex_positions" in c[2]] for e, chunks in rrd.items()}
    meshes = {e: c for e, c in meshes.items() if c}
    assert len(meshes) > 20
    for entity, chunks in meshes.items():
        assert len(chunks) == 1 and chunks[0][0], entity  # one static row
        assert len(chunks[0][2]["Mesh3D:vertex_positions"]) == 1
    hull = np.asarray(static(rrd, "/world/lander/geoms/hull", "Mesh3D:vertex_positions"))
    g = m.geom("hull").id
    radius, half = m.geom_size[g, :2]  # cylinder along the geom's z
    np.testing.assert_allclose(np.abs(hull[:, 2]).max(), half, rtol=1e-6)
    np.testing.assert_allclose(np.hypot(hull[:, 0], hull[:, 1]).max(), radius, rtol=1e-6)
    pad = np.asarray(static(rrd, "/world/lander/foot_1/geoms/pad_1", "Mesh3D:vertex_positions"))
    np.testing.assert_allclose(np.linalg.norm(pad, axis=1), m.geom_size[m.geom("pad_1").id, 0], rtol=1e-6)
    planet = np.asarray(static(rrd, "/world/planet/surface", "Mesh3D:vertex_positions"))
    np.testing.assert_allclose(np.linalg.norm(planet, axis=1), ph.planet.radius_m - rerun_scene.PLANET_BELOW_M,
                               atol=0.25)  # 32-bit floats at 1738 km: 0.125 m apart
    assert len(planet) > 10000  # planet scale, at planet resolution


def test_one_timeline_and_pose_samples_at_the_logging_rate(hover):
    rrd, report = hover["rrd"], hover["report"]
    for entity, chunks in rrd.items():
        for is_static, timelines, _ in chunks:
            assert timelines == ([] if is_static else ["sim_time"]), entity
    t, q = temporal(rrd, "/world/lander", "Transform3D:quaternion")
    t_end, t_td = report["sim_time_s"], report["touchdown"]["t_s"]
    grid = np.arange(math.floor(t_end * 20.0 + 1e-6) + 1) / 20.0
    extra = [x for x in (t_td, t_end) if np.min(np.abs(grid - x)) > 1e-6]  # touchdown, the end
    assert len(t) == len(grid) + len(extra)
    np.testing.assert_allclose(np.sort(np.concatenate([grid, extra])), t, atol=1e-6)
    # bulk columns (send_columns every 1000 samples or 2 s of wall time), not a message a sample
    chunks = [c for c in rrd["/world/lander"] if not c[0]]
    assert len(t) / len(chunks) >= 200


def test_sampling_schedule_tolerates_the_drift_of_the_clock():
    sched = rerun_series.SampleClock(20.0, tolerance_s=0.5e-3)
    ticks = np.arange(9001) * 0.05 + np.linspace(0.0, -4e-9, 9001)  # a clock that is a sum of steps
    assert all(sched.due(t) for t in ticks)
    sched = rerun_series.SampleClock(4.0, tolerance_s=0.5e-3)  # slower than the ticks: every 5th
    assert [k for k, t in enumerate(ticks[:41]) if sched.due(t)] == [0, 5, 10, 15, 20, 25, 30, 35, 40]
    sched = rerun_series.SampleClock(20.0, tolerance_s=0.5e-3)  # steps of 1 ms: one per grid interval
    steps = np.arange(1000) * 1e-3
    assert np.flatnonzero([sched.due(t) for t in steps]).tolist() == list(range(0, 1000, 50))


def test_logging_rate_is_configurable(tmp_path):
    path = tmp_path / "slow.rrd"
    with RerunRecorder(path, rate_hz=4.0) as rec:
        Simulation(shortened("pontani2023", 10.0), controller_name="none", listeners=[rec]).run()
    t, p = temporal(read_rrd(path), "/world/lander", "Transform3D:translation")
    np.testing.assert_allclose(t, np.arange(41) / 4.0, atol=1e-9)  # 0, 0.25, ..., 10 s
    assert rec.samples == 41
    # no touchdown: the origin is beneath the lander at the end (17 km downrange of the start)
    np.testing.assert_allclose(p[-1][0][:2], [0.0, 0.0], atol=1e-6)
    assert np.hypot(*p[0][0][:2]) > 10e3
    with pytest.raises(ValueError):
        RerunRecorder(tmp_path / "x.rrd", rate_hz=0.0)


def _site_frame_is_consistent(rrd, radius_m: float, atol_m: float) -> None:
    """The planet's centre is at (0, 0, -R) in the site frame: every logged position's distance
    from it, minus R, is the recorded altitude; the body x axis against the local vertical there
    is the recorded tilt (the logged quaternions, xyzw, read by scipy)."""
    tr = np.asarray(static(rrd, "/world/planet", "Transform3D:translation"))
    np.testing.assert_allclose(tr[0], [0.0, 0.0, -radius_m], atol=1e-6)
    t, p = temporal(rrd, "/world/lander", "Transform3D:translation")
    _, q = temporal(rrd, "/world/lander", "Transform3D:quaternion")
    ta, alt = temporal(rrd, "/plots/altitude_m", "Scalars:scalars")
    _, tilt = temporal(rrd, "/plots/tilt_deg", "Scalars:scalars")
    np.testing.assert_array_equal(t, ta)
    from_centre = np.asarray([x[0] for x in p], float) + [0.0, 0.0, radius_m]
    np.testing.assert_allclose(np.linalg.norm(from_centre, axis=1) - radius_m, [a[0] for a in alt], atol=atol_m)
    up = from_centre / np.linalg.norm(from_centre, axis=1, keepdims=True)
    body_x = Rotation.from_quat([x[0] for x in q]).apply([1.0, 0.0, 0.0])
    angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", body_x, up), -1.0, 1.0)))
    np.testing.assert_allclose(angle, [x[0] for x in tilt], atol=0.05)


def test_pose_in_the_site_frame_matches_the_plant(hover):
    rrd, report, ph = hover["rrd"], hover["report"], hover["physics"]
    _site_frame_is_consistent(rrd, ph.planet.radius_m, atol_m=1e-4)
    _, tilt = temporal(rrd, "/plots/tilt_deg", "Scalars:scalars")
    assert tilt[0][0] == pytest.approx(2.0, abs=1e-6)  # the scenario's initial tilt
    t, tr = temporal(rrd, "/world/lander", "Transform3D:translation")
    # the origin is under the lander at touchdown; at rest on the pads the CoM is about 0.95 m
    # above the site, upright
    td = int(np.flatnonzero(np.isclose(t, report["touchdown"]["t_s"], atol=1e-9))[0])
    np.testing.assert_allclose(tr[td][0][:2], [0.0, 0.0], atol=1e-6)
    assert 0.7 < tr[-1][0][2] < 1.0 and tilt[-1][0] < 5.0
    # the lander view's origin: the lander's position, no rotation
    tf, follow = temporal(rrd, "/world/follow", "Transform3D:translation")
    np.testing.assert_array_equal(tf, t)
    np.testing.assert_array_equal(np.asarray(follow), np.asarray(tr))
    assert not [c for s, _, c in rrd["/world/follow"] if not s and "Transform3D:quaternion" in c]


@pytest.mark.slow
def test_origin_is_at_the_landing_site_far_from_the_start(flights):
    """pontani2023 lands 323 km downrange of its initial position: the logged origin is the landing
    site, so near touchdown the logged positions are small numbers (the viewer works in 32-bit
    floats: 0.03 m resolution at 323 km, 0.2 mm within 2 km)."""
    flight = flights("pontani2023")
    rrd, report = flight["rrd"], flight["report"]
    t, p = temporal(rrd, "/world/lander", "Transform3D:translation")
    p = np.asarray([x[0] for x in p], float)
    horizontal = np.hypot(p[:, 0], p[:, 1])
    t_td = report["touchdown"]["t_s"]
    assert horizontal[0] > 300e3  # the start
    assert horizontal[np.isclose(t, t_td, rtol=0.0, atol=1e-9)][0] < 1e-6  # touchdown: on the origin
    assert np.all(horizontal[t > t_td - 30.0] < 5e3)  # the last 30 s of the descent: within 5 km
    assert np.all(np.abs(p[t >= t_td, 2]) < 5.0)
    _site_frame_is_consistent(rrd, 1738000.0, atol_m=0.1)


def test_touchdown_verdict_and_contact_forces(hover):
    rrd, report = hover["rrd"], hover["report"]
    t, text = temporal(rrd, "/events", "TextLog:text")
    text = [x[0] for x in text]
    td = [ti for ti, x in zip(t, text) if x.startswith("[touchdown]")]
    assert td == [pytest.approx(report["touchdown"]["t_s"], abs=1e-9)]
    assert any(x.startswith("[verdict] landed") for x in text)
    pads = [ti for ti, x in zip(t, text) if x.startswith("[pad_contact]")]
    assert sorted(pads) == pytest.approx(sorted(p["first_contact_t_s"] for p in report["touchdown"]["pads"]))
    # contact arrows start at touchdown; at the end the pads carry the vehicle's weight
    tc, vec = temporal(rrd, "/world/contacts/forces", "Arrows3D:vectors")
    assert tc[0] == pytest.approx(report["touchdown"]["t_s"])
    last = np.asarray(vec[-1])
    assert len(last) == 4 and np.all(last[:, 2] > 0.0)
    weight = report["final_state"]["mass_kg"] * 1.62
    assert last[:, 2].sum() / recording.ARROW_M_PER_N["contact"] == pytest.approx(weight, rel=0.05)
    # the engines: arrows while firing, none after touchdown
    tj, jets = temporal(rrd, "/world/lander/main_engine", "Arrows3D:vectors")
    assert any(len(v) for v, ti in zip(jets, tj) if ti < report["touchdown"]["t_s"])
    assert not any(len(v) for v, ti in zip(jets, tj) if ti > report["touchdown"]["t_s"] + 0.1)
    fired = sum(any(len(v) for v in temporal(rrd, f"/world/lander/jets/jet_{i:02d}",
                                             "Arrows3D:vectors")[1]) for i in range(1, 13))
    assert fired >= 4


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hover50", "canuto2013"])
def test_recorded_peaks_are_the_reports(name, hover, flights):
    """Pad forces and strut strokes are logged at every physics step from the first contact on,
    so the recorded maxima are the report's (read from the same sensors at the same steps), and
    the recorded body rates at touchdown are the report's."""
    flight = hover if name == "hover50" else flights(name)
    rrd, td = flight["rrd"], flight["report"]["touchdown"]
    t, force = temporal(rrd, "/plots/pad_force_N", "Scalars:scalars")
    force = np.asarray(force)
    for i, pad in enumerate(td["pads"]):
        assert force[:, i].max() == pytest.approx(pad["peak_normal_force_N"], rel=1e-9), pad["name"]
    _, stroke = temporal(rrd, "/plots/strut_stroke_m", "Scalars:scalars")
    np.testing.assert_allclose(np.asarray(stroke).max(axis=0), [p["max_stroke_m"] for p in td["pads"]],
                               rtol=1e-9)
    steps = np.diff(t[t >= td["t_s"] - 1e-9])
    np.testing.assert_allclose(steps, 1e-3, rtol=1e-6)  # every 1 ms step after touchdown
    tr, rate = temporal(rrd, "/plots/rate_degps", "Scalars:scalars")
    at = np.flatnonzero(np.isclose(tr, td["t_s"], atol=1e-9))
    assert len(at) == 1
    np.testing.assert_allclose(rate[at[0]], td["omega_body_degps"], rtol=1e-9, atol=1e-12)


def test_every_series_aggregates_by_min_and_max(hover, flights):
    """A pixel with many samples draws their range: a peak survives any zoom."""
    minmax = rr.components.AggregationPolicy.MinMax.value
    for rrd in (hover["rrd"], flights("pontani2023")["rrd"]):
        series = [e for e in rrd if e.startswith(("/plots/", "/telemetry/"))]
        assert len(series) >= 10
        for entity in series:
            assert static(rrd, entity, "SeriesLines:aggregation_policy") == [minmax], entity


def _view(views, name):
    found = [v for v in views if v["name"] == name]
    assert len(found) == 1, name
    return found[0]


def test_blueprint_frames_the_lander_and_the_whole_flight(hover):
    """Two 3-D views: the lander view, its origin the lander's position (so the eye follows it), the
    eye a few vehicle sizes away; the overview framing the trajectory. Plots open on the whole
    flight, the touchdown tab on the last second before first contact and the seconds after."""
    views, report = read_views(hover["path"]), hover["report"]
    kinds = collections.Counter(v["class"] for v in views)
    assert kinds["3D"] == 2 and kinds["TextLog"] == 1 and kinds["TimeSeries"] >= 14
    lander = _view(views, "lander")
    assert lander["origin"] == "/world/follow"
    assert "+ /world/**" in lander["contents"]
    distance = np.linalg.norm(np.subtract(lander["eye"], lander["look"]))
    assert 5.0 < distance < 20.0  # the hover50 lander reaches ~1.9 m from its origin
    wide = _view(views, "overview")
    assert wide["origin"] == "/world"
    _, p = temporal(hover["rrd"], "/world/lander", "Transform3D:translation")
    path = np.asarray([x[0] for x in p])
    assert np.linalg.norm(np.subtract(wide["look"], 0.5 * (path.min(axis=0) + path.max(axis=0)))) < 1.0
    t_end, t_td = report["sim_time_s"], report["touchdown"]["t_s"]
    plots = [v for v in views if v["class"] == "TimeSeries"]
    ranges = collections.Counter(v["x_range_s"] for v in plots)
    flight = tuple(pytest.approx(x) for x in rerun_layout.shown_range((0.0, t_end)))
    zoom = rerun_layout.shown_range((t_td - rerun_layout.TOUCHDOWN_BEFORE_S, t_end), later_start=True)
    assert t_td - 1.0 <= zoom[0] <= t_td - 0.08  # up to a second before first contact
    zoom = tuple(pytest.approx(x) for x in zoom)
    # height ... rates, thrust, throttle, mass, three plots of four jets' duty
    assert sum(n for r, n in ranges.items() if r == flight) == 10
    assert sum(n for r, n in ranges.items() if r == zoom) == 6  # pad force ... height


def test_every_telemetry_series_is_in_a_view_of_its_own_unit(flights):
    """pontani2023's telemetry (phase, solver counts, V, misalignment in deg, GNC time in s, ...):
    the values of one unit share a panel, a value of unknown unit has a panel of its own."""
    for name in ("pontani2023", "canuto2013"):
        flight = flights(name)
        rrd, views = flight["rrd"], read_views(flight["path"])
        tele = sorted(e for e in rrd if e.startswith("/telemetry/"))
        assert len(tele) >= 10
        # to the last control tick before touchdown (near the ground too, where a physics step
        # comes at the tick's time before the tick)
        last = max(temporal(rrd, e, "Scalars:scalars")[0].max() for e in tele)
        period = scenario.load(name).sim.control_period_s
        assert last >= flight["report"]["touchdown"]["t_s"] - period - 1e-9, name
        placed = collections.Counter()
        for view in views:
            shown = shown_entities(view, tele) if view["class"] == "TimeSeries" else []
            if not shown:
                continue
            placed.update(shown)
            keys = [e.rsplit("/", 1)[1] for e in shown]
            units = {rerun_layout.telemetry_unit(k, {}) for k in keys}
            assert len(units) == 1, (view["name"], shown)
            unit = units.pop()
            assert len({rerun_layout.telemetry_kind(k, unit) for k in keys}) == 1, view["name"]
            for e, key in zip(shown, keys):  # the unit is in the series' name too
                label = static(rrd, e, "SeriesLines:names")[0]
                assert label == key + ("" if unit is None else f" [{unit}]")
        assert placed == collections.Counter(tele), name  # each in exactly one view
        if name == "pontani2023":  # seconds to go, degrees and counts each in a view of its own
            for key in ("t_go_s", "misalignment_deg", "phase", "solver_calls"):
                view = [v for v in views if f"/telemetry/{key}" in shown_entities(v, tele)]
                assert len(shown_entities(view[0], tele)) == 1, key
            torque = [v for v in views if "/telemetry/torque_x_Nm" in shown_entities(v, tele)][0]
            assert len(shown_entities(torque, tele)) == 3  # a vector's axes share one
    units = {rerun_layout.telemetry_unit(k, {}) for k in ("misalignment_deg", "gnc_time_s", "t_go_s",
                                                          "eta_M_mps", "torque_x_Nm", "bz_abx_mps2")}
    assert units == {"deg", "s", "m/s", "N m", "m/s^2"}
    assert rerun_layout.telemetry_unit("solver_calls", {}) is None


def test_one_ground_patch_and_the_planet_below_it(hover):
    """One patch of the reference sphere at the site (no second patch fighting it for depth), and
    the planet's mesh (chords of a sphere PLANET_BELOW_M inside the reference sphere) below it."""
    rrd = hover["rrd"]
    assert [e for e in rrd if e.startswith("/world/ground/")] == ["/world/ground/site_patch"]
    patch = np.asarray(static(rrd, "/world/ground/site_patch", "Mesh3D:vertex_positions"), float)
    radius = 1738000.0
    from_centre = np.linalg.norm(patch + [0.0, 0.0, radius], axis=1)
    np.testing.assert_allclose(from_centre, radius, atol=0.02)  # on the sphere (32-bit floats)
    assert patch[:, 0].min() == pytest.approx(-rerun_meshes.PATCH_HALF_M, rel=1e-6)
    edges = rerun_meshes.patch_edges()
    assert np.diff(edges)[len(edges) // 2] == pytest.approx(rerun_meshes.PATCH_CELL_M)
    planet = np.asarray(static(rrd, "/world/planet/surface", "Mesh3D:vertex_positions"), float)
    assert np.linalg.norm(planet, axis=1).max() <= radius - rerun_scene.PLANET_BELOW_M + 0.25
    # the part of the planet the overview's eye sees (a face behind it would show through in the
    # viewer's depth buffer): each face drawn reaches into the cap seen from the eye, and the
    # point beneath the eye is inside a drawn face
    faces = np.asarray(static(rrd, "/world/planet/surface", "Mesh3D:triangle_indices"))
    q = static(rrd, "/world/planet", "Transform3D:quaternion")[0]
    eye = np.asarray(_view(read_views(hover["path"]), "overview")["eye"], float) + [0.0, 0.0, radius]
    eye = Rotation.from_quat(q).inv().apply(eye) / radius
    unit = planet / np.linalg.norm(planet, axis=1, keepdims=True)
    cap = np.arccos(1.0 / np.linalg.norm(eye))
    nearest = np.arccos(np.clip(unit @ (eye / np.linalg.norm(eye)), -1.0, 1.0))[faces].min(axis=1)
    centre_to_vertex = 0.024  # [rad] at most, on this icosphere
    assert np.all(nearest < cap + centre_to_vertex)
    assert 0 < len(faces) < 20 * 4 ** rerun_scene.PLANET_SUBDIVISIONS
    below = eye / np.linalg.norm(eye)
    a, b, c = (unit[faces[:, k]] for k in range(3))
    sides = np.stack([np.einsum("ij,j->i", np.cross(p, q), below) for p, q in ((a, b), (b, c), (c, a))])
    assert np.any(np.all(sides >= 0, axis=0) | np.all(sides <= 0, axis=0))  # a face holds it


class PhasedController:
    """Engines off; telemetry with a guidance phase that changes at t = 1 s, and units declared
    for two values whose names do not say them."""

    telemetry_units = {"gain_1": "1", "gain_2": "1", "phase": ""}

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        return ActuatorCommand(telemetry={"phase": 1 if t_s < 1.0 else 2, "attitude_error_deg": 0.5 * t_s,
                                          "note": "text is not a series", "gain_1": 2.0, "gain_2": 3.0,
                                          "count": 7})


def test_telemetry_series_and_phase_events(tmp_path):
    path = tmp_path / "phased.rrd"
    with RerunRecorder(path) as rec:
        Simulation(shortened("pontani2023", 2.0), controller=PhasedController(), listeners=[rec]).run()
    rrd = read_rrd(path)
    t, err = temporal(rrd, "/telemetry/attitude_error_deg", "Scalars:scalars")
    np.testing.assert_allclose([e[0] for e in err], 0.5 * t, atol=1e-12)
    assert "/telemetry/note" not in rrd
    te, text = temporal(rrd, "/events", "TextLog:text")
    phases = [(ti, x[0]) for ti, x in zip(te, text) if x[0].startswith("[phase]")]
    assert phases == [(0.0, "[phase] phase = 1"), (pytest.approx(1.0), "[phase] phase: 1 -> 2")]
    # units: declared by the controller (telemetry_units), else read from the name, else none
    labels = {e: static(rrd, e, "SeriesLines:names")[0] for e in rrd if e.startswith("/telemetry/")}
    assert labels == {"/telemetry/phase": "phase [1]", "/telemetry/attitude_error_deg": "attitude_error_deg [deg]",
                      "/telemetry/gain_1": "gain_1 [1]", "/telemetry/gain_2": "gain_2 [1]",
                      "/telemetry/count": "count"}
    panels = sorted(sorted(shown_entities(v, list(labels))) for v in read_views(path) if v["class"] == "TimeSeries"
                    and shown_entities(v, list(labels)))
    assert panels == [["/telemetry/attitude_error_deg"], ["/telemetry/count"],
                      ["/telemetry/gain_1", "/telemetry/gain_2"], ["/telemetry/phase"]]


def test_campaign_runs_share_the_application_id(tmp_path):
    recs = [recording.for_run(tmp_path / "mc", k, application_id="mjlander_mc_test") for k in (0, 7)]
    for k, rec in zip((0, 7), recs):
        Simulation(shortened("pontani2023", 0.5), seed=k, controller_name="none", listeners=[rec]).run()
    files = sorted((tmp_path / "mc").glob("*.rrd"))
    assert [f.name for f in files] == ["run_00000.rrd", "run_00007.rrd"]
    stores = [rr.chunk.RrdReader(f).recordings()[0] for f in files]
    assert {s.application_id for s in stores} == {"mjlander_mc_test"}
    assert len({s.recording_id for s in stores}) == 2
    assert recording.for_run(tmp_path / "one.rrd", 3).path == tmp_path / "one.rrd"


def test_ground_patch_follows_the_terrain(tmp_path):
    path = tmp_path / "rough.rrd"
    with RerunRecorder(path) as rec:
        Simulation(shortened("droptest_rough", 0.2), listeners=[rec]).run()
    rrd = read_rrd(path)
    assert "/world/ground/terrain" in rrd and "/world/ground/site_patch" not in rrd
    verts = np.asarray(static(rrd, "/world/ground/terrain", "Mesh3D:vertex_positions"))
    tr = np.asarray(static(rrd, "/world/ground/terrain", "Transform3D:translation"))
    q = static(rrd, "/world/ground/terrain", "Transform3D:quaternion")
    site = Rotation.from_quat(q[0]).apply(verts) + tr  # the heightfield in the site frame
    centre = site[np.argmin(np.hypot(site[:, 0], site[:, 1]))]
    assert abs(centre[2]) < 0.02  # the patch's centre is at the site's reference level


def test_cli_rejects_bad_rerun_options(tmp_path, capsys):
    assert cli.main(["run", "hover50", "--rerun", str(tmp_path / "x.rrd"), "--rerun-rate", "0"]) == 2
    assert cli.main(["run", "hover50", "--rerun-rate", "5"]) == 2
    assert "--rerun-rate" in capsys.readouterr().err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rerun_exe() -> str | None:
    beside = Path(sys.executable).with_name("rerun")  # the venv's, from rerun-sdk
    return str(beside) if beside.exists() else shutil.which("rerun")


@pytest.mark.timing
@pytest.mark.skipif(_rerun_exe() is None, reason="no rerun executable")
@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_streams_to_a_running_viewer(tmp_path):
    """--rerun-connect: a headless `rerun --save` server stands in for the viewer."""
    exe = _rerun_exe()
    port, saved = _free_port(), tmp_path / "streamed.rrd"
    server = subprocess.Popen([exe, "--port", str(port), "--save", str(saved)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert _until(lambda: _listening(port), server), "the server never listened"
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        assert cli.main(["run", "hover50", "--duration", "2", "--rerun-connect", url]) == 0
    finally:
        server.send_signal(signal.SIGINT)  # the server writes what it was sent, then exits
        server.wait(timeout=60)
    t, _ = temporal(read_rrd(saved), "/world/lander", "Transform3D:translation")
    assert len(t) == 41


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def _until(condition, proc: subprocess.Popen, timeout: float = 60.0) -> bool:
    """Poll ``condition`` until it holds (True) or ``proc`` ends or the time is up (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if condition():
            return True
        time.sleep(0.02)
    return False


@pytest.mark.slow
def test_a_streamed_run_puts_the_viewers_cursor_at_touchdown(monkeypatch):
    """A blueprint cannot place the time cursor (rerun-sdk 0.47), so the recorder asks the viewer
    it streams to, once the run is sent: paused, at touchdown, on sim_time. A server without the
    viewer control (``rerun --serve-web``, ``--save``) says so and the run goes on."""
    calls = []

    class Viewer:
        @classmethod
        def connect(cls, url):
            calls.append(("connect", url))
            return cls()

        def set_time(self, timeline, **kw):
            calls.append(("set_time", timeline, kw))

    monkeypatch.setattr(rr, "Viewer", Viewer, raising=False)
    stream = rr.RecordingStream(recording.APPLICATION_ID)
    stream.memory_recording()
    url = "rerun+http://127.0.0.1:9876/proxy"
    rec = RerunRecorder(stream=stream, connect=url)
    report = Simulation(scenario.load("hover50"), listeners=[rec]).run().report
    assert rec.cursor_put is True
    assert calls == [("connect", url), ("set_time", "sim_time",
                                        {"duration": report["touchdown"]["t_s"], "play_state": "paused"})]

    class Refusing:
        @classmethod
        def connect(cls, url):
            raise ConnectionError("gRPC error (Unimplemented)")

    monkeypatch.setattr(rr, "Viewer", Refusing)
    assert recording.put_viewer_cursor(url, 1.0) is False
    monkeypatch.delattr(rr, "Viewer")
    assert recording.put_viewer_cursor(url, 1.0) is False


def test_every_throttled_engine_gets_its_arrow_and_thrust_series(tmp_path):
    """canuto2013's four braking thrusters: one arrow entity each, drawn while it fires, and one
    thrust and one throttle series per engine."""
    sc = scenario.load("canuto2013")
    sc = sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=2.0))
    path = tmp_path / "canuto.rrd"
    Simulation(sc, listeners=[RerunRecorder(path)]).run()
    rrd = read_rrd(path)
    for i in range(1, 5):
        t, vectors = temporal(rrd, f"/world/lander/engine_{i}", "Arrows3D:vectors")
        assert any(len(v) for v in vectors), f"engine_{i} never drawn"
    _, thrust = temporal(rrd, "/plots/thrust_N", "Scalars:scalars")
    _, throttle = temporal(rrd, "/plots/throttle", "Scalars:scalars")
    assert len(thrust[-1]) == 4 and len(throttle[-1]) == 4  # four engines (no jets: no jets' sum)


# ---- what an engineer looks for (issue 33) ----------------------------------------------------------
def _events(rrd) -> list[tuple[float, str]]:
    t, text = temporal(rrd, "/events", "TextLog:text")
    return [(ti, x[0]) for ti, x in zip(t, text)]


@pytest.mark.parametrize("name", ["pontani2023", "canuto2013"])
def test_engine_cutoff_is_an_event_with_the_pads_clearance(name, flights):
    """The report's engine cut-off (every engine and jet commanded off, the last time) is in the
    event log at its time, with the pad clearance then; canuto2013's four engines each have
    their shutdown (one line for those that stop at the same tick)."""
    flight = flights(name)
    cut = flight["report"]["engine_cutoff"]
    assert cut["t_s"] < flight["report"]["touchdown"]["t_s"]
    events = _events(flight["rrd"])
    found = [(t, x) for t, x in events if x.startswith("[engine_cutoff] all off")]
    assert len(found) == 1
    t, text = found[0]
    assert t == pytest.approx(cut["t_s"], abs=1e-9)
    assert f"pad clearance {cut['pad_clearance_m']:.2f} m" in text
    assert f"vertical {cut['com_velocity_surface_mps']['vertical']:+.2f} m/s" in text
    engines = [x for _, x in events if x.startswith("[engine_cutoff]") and x.endswith(" off")]
    if name == "canuto2013":
        named = [e for x in engines for e in x.removeprefix("[engine_cutoff] ").removesuffix(" off").split(", ")]
        assert sorted(named) == [f"engine_{i}" for i in range(1, 5)]
    else:
        assert engines == []  # one engine: the report's line says it


def test_no_cutoff_event_where_the_loop_cuts_the_engine_at_touchdown(hover):
    """hover50 flies on its engine down to the pads (no engine_cutoff in the report)."""
    assert hover["report"]["engine_cutoff"] is None
    assert not [x for _, x in _events(hover["rrd"]) if x.startswith("[engine_cutoff]")]


def test_target_and_touchdown_markers_and_site_axes(hover, flights):
    """canuto2013's target: a marker in the site frame whose offset from the touchdown point
    (the origin) is minus the report's target error (east, north) and whose label gives its
    distance; the touchdown marker at the origin; east-north-up arrows there. hover50 has no
    target, so no marker."""
    flight = flights("canuto2013")
    rrd, err = flight["rrd"], flight["report"]["touchdown"]["target_error_m"]
    p = np.asarray(static(rrd, "/world/target", "Points3D:positions")[0], float)
    np.testing.assert_allclose(p[:2], [-err["east"], -err["north"]], atol=1e-3)
    assert abs(p[2]) < 1e-3  # on the reference sphere (the aim point's height is 0)
    assert static(rrd, "/world/target", "Points3D:labels") == [f"target {err['surface']:.2f} m away"]
    np.testing.assert_allclose(static(rrd, "/world/touchdown", "Points3D:positions"), [[0.0, 0.0, 0.0]])
    axes = np.asarray(static(rrd, "/world/site_axes", "Arrows3D:vectors"), float)
    np.testing.assert_allclose(axes / np.linalg.norm(axes, axis=1, keepdims=True), np.eye(3), atol=1e-6)
    assert static(rrd, "/world/site_axes", "Arrows3D:labels") == ["east", "north", "up"]
    assert "/world/target" not in hover["rrd"] and "/world/touchdown" in hover["rrd"]


@pytest.mark.parametrize("name", ["hover50", "canuto2013"])
def test_pad_clearance_reaches_zero_at_first_contact(name, hover, flights):
    """The pad-clearance series (the lowest pad's height above the ground) is positive until
    the first pad touches and within a step's travel of zero then (contact begins at zero
    clearance), while the root body's altitude stays ~1 m up; it equals the report's clearance
    at the engine cut-off where there is one."""
    flight = hover if name == "hover50" else flights(name)
    rrd, report = flight["rrd"], flight["report"]
    t_td = report["touchdown"]["t_s"]
    t, clear = temporal(rrd, "/plots/pad_clearance_m", "Scalars:scalars")
    clear = np.asarray([c[0] for c in clear])
    before, at = clear[t < t_td - 1e-9], clear[np.isclose(t, t_td, atol=1e-9)]
    assert np.all(before > 0.0) and len(at) == 1
    v = abs(report["touchdown"]["pads"][0]["velocity_surface_mps"]["vertical"])
    assert -v * 1e-3 - 1e-4 <= at[0] <= 1e-4  # within one 1-ms step's travel
    ta, alt = temporal(rrd, "/plots/altitude_m", "Scalars:scalars")
    assert 0.5 < alt[int(np.flatnonzero(np.isclose(ta, t_td, atol=1e-9))[0])][0] < 2.5
    cut = report["engine_cutoff"]
    if cut:  # the cut-off tick is not a sample: between the samples around it
        i = np.searchsorted(t, cut["t_s"])
        assert min(clear[i - 1], clear[i]) - 1e-9 <= cut["pad_clearance_m"] <= max(clear[i - 1], clear[i]) + 1e-9
    views = read_views(flight["path"])
    height = [v for v in views if v["name"] == "height [m]"]
    assert len(height) == 2  # the flight tab and the touchdown tab
    for view in height:
        assert shown_entities(view, list(rrd)) == ["/plots/altitude_m", "/plots/pad_clearance_m"] + (
            ["/plots/altitude_m/touchdown"] if view["x_range_s"][0] == 0.0 else [])


def test_touchdown_line_on_the_flight_plots(hover):
    """Each flight plot has a vertical line at touchdown: two rows at the touchdown time, from
    the lowest to the highest value the plot shows before it."""
    rrd, t_td = hover["rrd"], hover["report"]["touchdown"]["t_s"]
    for entity in ("altitude_m", "speed_mps", "tilt_deg", "rate_degps"):
        t, line = temporal(rrd, f"/plots/{entity}/touchdown", "Scalars:scalars")
        np.testing.assert_allclose(t, [t_td, t_td], atol=1e-12)
        shown = [f"/plots/{entity}"] + (["/plots/pad_clearance_m"] if entity == "altitude_m" else [])
        values = np.concatenate([np.asarray(v, float).ravel() for e in shown
                                 for ts, v in [temporal(rrd, e, "Scalars:scalars")]
                                 for v in [np.asarray(v, float)[ts <= t_td + 1e-9]]])
        assert [line[0][0], line[1][0]] == pytest.approx([values.min(), values.max()], rel=1e-6, abs=1e-9)


def test_tabs_hold_at_most_six_plots_with_whole_legends():
    """The default layout at 1600 x 900: plots on 3/5 of the window, two a row, at most six a tab;
    a legend is shown where a plot has several series and has room for them (jets in fours)."""
    lay = rerun_layout
    jets = [f"jet_{i:02d}" for i in range(1, 13)]
    tabs = lay.plot_tabs(t_start_s=0.0, t_end_s=100.0, t_touchdown_s=97.0, jet_names=jets,
                         plots=["altitude_m", "pad_clearance_m", "speed_mps", "tilt_deg", "rate_degps",
                                "thrust_N", "throttle", "mass_kg", "pad_force_N", "strut_stroke_m"]
                         + [e for e, _ in lay.jet_groups(jets)],
                         telemetry=[(None, [f"k{i}"]) for i in range(9)] + [("s", ["late_s"])],
                         telemetry_spans={**{f"k{i}": (0.0, 96.9) for i in range(9)}, "late_s": (90.0, 96.9)})
    assert [name for name, _ in tabs] == ["flight", "propulsion", "touchdown", "telemetry",
                                          "telemetry (2)", "telemetry 90.0-96.9 s"]
    assert all(1 <= len(plots) <= lay.MAX_PLOTS_PER_TAB for _, plots in tabs)
    assert [str(v.name) for v in dict(tabs)["propulsion"]] == [
        "thrust [N]", "throttle", "mass [kg]", "jet duty jet_01-jet_04", "jet duty jet_05-jet_08",
        "jet duty jet_09-jet_12"]  # twelve jets, four a legend
    bp = lay.blueprint(lander_radius_m=2.0, overview=(np.ones(3), np.zeros(3)), t_start_s=0.0,
                       t_end_s=100.0, t_touchdown_s=97.0, plots=["altitude_m"], telemetry=[])
    root = bp.root_container
    assert root.column_shares == [2, 3] and root.contents[1].contents[0].grid_columns == lay.GRID_COLUMNS


@pytest.mark.parametrize("span", [(0.0, 378.251), (372.251, 378.251), (0.0, 92.94), (86.94, 92.94),
                                  (365.05, 375.0), (89.6, 89.9), (0.0, 53.2), (10.0, 10.01), (1.3, 5.9)])
def test_time_axes_end_clear_of_their_labels(span):
    """A plot's time axis holds its data and ends `HALF_LABEL_PX` or more from every labelled tick
    (`label_step`), so no label is cut at the right edge (pontani2023's touchdown tab cut
    "+6m 18s"), and starts on a labelled tick, whose label sits over the value labels' margin (a
    tick just before the start showed "6s" there); an axis from 0 starts there; it grows by a
    step and two half-labels at most (the touchdown tab's start: the test below)."""
    lay = rerun_layout
    a, b = lay.shown_range(span)
    width = max(span[1] - span[0], 0.1)
    step = lay.label_step(width)
    assert a <= span[0] and b >= span[1]
    assert b - a <= (width + step) / (1.0 - 2 * lay.HALF_LABEL_PX / lay.PLOT_PX) + 1e-9
    assert (a == 0.0) == (span[0] == 0.0)
    half = lay.HALF_LABEL_PX * (b - a) / lay.PLOT_PX * (1.0 - 1e-6)
    ticks = step * np.arange(math.floor(a / step) - 1, math.ceil(b / step) + 2)
    near = ticks[np.abs(ticks - b) < half]
    assert len(near) == 0, (span, b, near)
    before = math.floor(a / step + 1e-6) * step  # a labelled tick at the start, or one far before
    start = span[0] - 0.5 * max(0.1 - (span[1] - span[0]), 0.0)  # a span under 0.1 s: widened
    assert a - before < 1e-6 * step or (a == start and (a - before) * lay.PLOT_PX / width >= lay.OUTSIDE_PX)
    assert (b - a) * 52.0 / lay.PLOT_PX <= step  # labels the viewer draws (70 px apart, not 48)
    assert len(ticks[(ticks >= a) & (ticks <= b)]) >= 1  # at least one label


def test_partial_telemetry_opens_on_the_span_of_its_data(flights):
    """A telemetry panel whose data cover part of the flight (pontani2023's phase 2, 365-375 s;
    canuto2013's `cutoff`, 89.6-89.9 s) opens on that span, in a tab of its own; the others on
    the whole flight."""
    for name in ("pontani2023", "canuto2013"):
        flight = flights(name)
        rrd, report = flight["rrd"], flight["report"]
        tele = [e for e in rrd if e.startswith("/telemetry/")]
        partial = 0
        for view in read_views(flight["path"]):
            shown = shown_entities(view, tele) if view["class"] == "TimeSeries" else []
            if not shown:
                continue
            t = np.concatenate([temporal(rrd, e, "Scalars:scalars")[0] for e in shown])
            a, b = view["x_range_s"]
            assert a <= t.min() + 1e-6 and t.max() - 1e-6 <= b, view["name"]  # all its data
            if t.max() - t.min() < 0.9 * report["sim_time_s"]:
                partial += 1
                # and no more than the room its edge labels need (`shown_range`)
                assert b - a < 1.5 * max(t.max() - t.min(), 0.1), view["name"]
            else:
                assert (a, b) == pytest.approx(rerun_layout.shown_range((0.0, report["sim_time_s"])))
        assert partial >= {"pontani2023": 6, "canuto2013": 1}[name], name


def test_planet_is_shaded_towards_its_limb(hover):
    """The planet's vertex colours: brightest near the site, darker away from it (a depth cue
    the viewer's light from the eye does not give a sphere seen from afar)."""
    rrd = hover["rrd"]
    colors = np.asarray(static(rrd, "/world/planet/surface", "Mesh3D:vertex_colors"), dtype=np.uint32)
    rgba = np.stack([(colors >> s) & 0xFF for s in (24, 16, 8, 0)], axis=1).astype(float)
    assert rgba[:, 3].min() == 255
    verts = np.asarray(static(rrd, "/world/planet/surface", "Mesh3D:vertex_positions"), float)
    q = static(rrd, "/world/planet", "Transform3D:quaternion")[0]
    up_site = Rotation.from_quat(q).inv().apply([0.0, 0.0, 1.0])  # the site's vertical, planet-fixed
    near = verts @ up_site / np.linalg.norm(verts, axis=1)
    brightness = rgba[:, :3].sum(axis=1)
    assert np.corrcoef(near, brightness)[0, 1] > 0.5
    assert brightness.max() > 2.0 * brightness.min()


def test_touchdown_axes_show_their_first_time_label_whole():
    """The touchdown tab's time axis, wherever first contact falls between the labelled seconds:
    its first label `HALF_LABEL_PX` or more inside the plot (pontani2023's "+6m 12s" and
    canuto2013's "+1m 27s" lost their "+" at the left edge) and the one before it beyond the
    widest value labels (canuto2013's pad force showed "6s" of "+1m 26s" there); the axis
    starts 0.08-1 s before first contact and holds the 3 s after it."""
    lay = rerun_layout
    for t_td in np.arange(5.0, 400.0, 0.0371):
        a, b = lay.shown_range((t_td - lay.TOUCHDOWN_BEFORE_S, t_td + 3.0), later_start=True)
        step = lay.label_step(b - a)
        px = lay.PLOT_PX / (b - a)
        first = math.ceil(a / step - 1e-9) * step
        assert (first - a) * px >= lay.HALF_LABEL_PX - 1e-6, t_td
        assert (a - (first - step)) * px >= lay.VALUE_LABELS_PX + lay.HALF_LABEL_PX - 1e-6, t_td
        assert t_td - 1.0 <= a <= t_td - 0.08 and b >= t_td + 3.0, t_td
        assert step == 1.0 and step * px >= 60.0  # a label a second, as the viewer draws them


@pytest.mark.parametrize("lo, hi, height", [
    (-1.5, 0.05, 357.0), (0.0, 0.48, 233.0), (0.0, 0.2, 233.0),  # hover50's speed, throttle; a tilt
    (0.0, 22211.0, 233.0), (1255.0, 1283.0, 233.0), (-3e-5, 2e-5, 760.0), (2.0, 2.0, 357.0),
    (-0.9, 0.91, 233.0), (0.0, 1.0, 200.0), (-7.3e4, 1e3, 357.0)])
def test_value_axes_end_clear_of_their_labels(lo, hi, height):
    """A value axis holds its data with a margin, and each end keeps `HALF_LABEL_Y_PX` from
    every tick the viewer labels (powers of ten whose lines are more than `Y_LABEL_MIN_PX`
    apart: egui_plot's rule), so no label is cut by the plot's top or bottom edge (hover50's
    speed "0.2", throttle "0.5", canuto2013's tilt_rad "0.2" were); and half a finer line's
    spacing from the finer grid's, which a slightly taller plot would label."""
    lay = rerun_layout
    bottom, top = lay.value_range(lo, hi, height)
    assert bottom < lo and top > hi
    px = height / (top - bottom)
    labelled = [10.0 ** k for k in range(-12, 12) if 10.0 ** k * px > lay.Y_LABEL_MIN_PX]
    step = min(labelled)
    for end in (bottom, top):
        for s in labelled:
            assert min(end % s, s - end % s) * px >= lay.HALF_LABEL_Y_PX - 1e-6, (end, s)
        fine = step / 10.0
        assert min(end % fine, fine - end % fine) == pytest.approx(0.5 * fine, rel=1e-6)
    pad = lay.Y_MARGIN * (hi - lo) if hi > lo else max(0.1 * abs(hi), 1e-3)
    assert top - (hi + pad) <= 0.5 * step + 1e-9 and (lo - pad) - bottom <= 0.5 * step + 1e-9


def blueprint_parts(path: Path) -> dict[str, dict]:
    """{entity path: {component: its last value}} of a recording's one blueprint."""
    reader = rr.chunk.RrdReader(path)
    parts = collections.defaultdict(dict)
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if ":" in name:
                parts[chunk.entity_path][name] = batch.column(name).to_pylist()[-1]
    return parts


def test_value_axes_hold_the_data_they_open_on(hover, flights):
    """Every plot's value axis (the blueprint's ``ScalarAxis:range``) holds every value its
    series have within the time range it opens on and at the samples just outside it (the lines
    to them crossed pontani2023's touchdown speed plot's bottom edge), read back from the
    recording."""
    for flight in (hover, flights("canuto2013"), flights("pontani2023")):
        rrd = flight["rrd"]
        checked = 0
        for view in read_views(flight["path"]):
            if view["class"] != "TimeSeries":
                continue
            bottom, top = view["y_range"]
            a, b = view["x_range_s"]
            for e in shown_entities(view, list(rrd)):
                t, v = temporal(rrd, e, "Scalars:scalars")
                first, last = np.searchsorted(t, a) - 1, np.searchsorted(t, b, side="right")
                # the samples shown and the ones just outside, whose lines cross the edges
                values = np.asarray([x for row in v[max(first, 0):last + 1] for x in row])
                values = values[np.isfinite(values)]
                assert not len(values) or bottom < values.min() and values.max() < top, (view["name"], e)
            checked += 1
        assert checked >= 14


def test_time_cursor_is_held_at_touchdown(hover):
    """The time panel loops its selection, [touchdown, touchdown + HOLD_S], from the touchdown
    time (to the nanosecond the recording logs it at), played fast enough that a frame's step
    (1/240 s at least) passes the selection's end and wraps to touchdown every frame."""
    panel = blueprint_parts(hover["path"])["/time_panel"]
    t_td = hover["report"]["touchdown"]["t_s"]
    (sel,) = panel["TimePanelBlueprint:time_selection"]
    assert panel["TimePanelBlueprint:loop_mode"] == [2]  # LoopMode.Selection
    assert panel["TimePanelBlueprint:timeline"] == [rerun_layout.TIMELINE]
    events = [t for t, x in _events(hover["rrd"]) if x.startswith("[touchdown]")]
    assert sel["min"] == round(t_td * 1e9) == round(events[0] * 1e9)
    (speed,) = panel["TimePanelBlueprint:playback_speed"]
    assert 0 < (sel["max"] - sel["min"]) * 1e-9 < speed / 240.0
    assert speed * rerun_layout.SWEEP_S == pytest.approx(t_td)  # from 0 to touchdown in SWEEP_S
    bp = rerun_layout.blueprint(lander_radius_m=2.0, overview=(np.ones(3), np.zeros(3)), t_start_s=0.0,
                                t_end_s=300.0, t_touchdown_s=None, plots=["altitude_m"], telemetry=[])
    held = bp.time_panel.time_selection  # a run without a touchdown: held at its end
    assert (held.min.value, held.max.value - held.min.value) == (300_000_000_000, 1_000_000)

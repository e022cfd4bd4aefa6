"""Rerun recordings (`mjlander.recording`): a sink, read back with Rerun's own Python API.

The hover50 landing is recorded once through the CLI (``mjlander run hover50 --rerun FILE``) and
the ``.rrd`` is read back with ``rerun.chunk.RrdReader``: entity paths against the model's bodies,
geoms and sites, static geometry, the pose samples against the logging rate, the touchdown and
verdict events, contact forces against the vehicle's weight.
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

from mjlander_controllers import frames
from mjlander_controllers.api import ActuatorCommand
from mjlander import cli, recording, scenario
from mjlander.physics import Physics
from mjlander.recording import RerunRecorder, to_rerun_quat
from mjlander.sim import Simulation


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


@pytest.fixture(scope="module")
def hover(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    rrd, js = out / "hover50.rrd", out / "hover50.json"
    t0 = time.perf_counter()
    assert cli.main(["run", "hover50", "--rerun", str(rrd), "--json", str(js)]) == 0
    wall = time.perf_counter() - t0
    return {"rrd": read_rrd(rrd), "report": json.loads(js.read_text()), "path": rrd, "wall": wall,
            "physics": Physics(scenario.load("hover50"))}


def short(name: str, duration_s: float) -> scenario.Scenario:
    sc = scenario.load(name)
    return sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=duration_s))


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
    source = Path(recording.__file__).read_text()
    assert source.count("[1, 2, 3, 0]") == 1 and "[3, 0, 1, 2]" not in source


# ---- a sink -----------------------------------------------------------------------------------------
def test_recording_does_not_change_the_run(hover):
    plain = Simulation(scenario.load("hover50"), seed=0).run().report
    rec = hover["report"]
    assert plain["final_state"] == rec["final_state"]  # bit for bit (JSON floats round-trip)
    assert plain["outcome"] == rec["outcome"] == "landed"
    assert plain["touchdown"]["t_s"] == rec["touchdown"]["t_s"]


# ---- what the file holds --------------------------------------------------------------------------
def test_entity_paths_follow_the_model_frames(hover):
    rrd, ph = hover["rrd"], hover["physics"]
    m = ph.model
    paths = set(rrd)
    for p in ["/world", "/world/planet", "/world/planet/surface", "/world/lander",
              "/world/lander/geoms/hull", "/world/lander/geoms/nozzle", "/world/lander/main_engine",
              "/world/trajectory", "/world/contacts/forces", "/world/contacts/points",
              "/world/ground/site_patch", "/events", "/plots/altitude_m", "/plots/jet_duty"]:
        assert p in paths, p
    for name in ph.jet_names:
        assert f"/world/lander/jets/{name}" in paths
    # each child body of the lander is an entity under its parent, each geom under its body
    for b in ph.lander_bodies:
        if b != ph.root:
            assert f"/world/lander/{m.body(b).name}" in paths
    for pad, g in zip(ph.pad_names, ph.pad_geoms):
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
    np.testing.assert_allclose(np.linalg.norm(planet, axis=1), ph.planet.radius_m, rtol=1e-6)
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
    sched = recording.Schedule(20.0, tolerance_s=0.5e-3)
    ticks = np.arange(9001) * 0.05 + np.linspace(0.0, -4e-9, 9001)  # a clock that is a sum of steps
    assert all(sched.due(t) for t in ticks)
    sched = recording.Schedule(4.0, tolerance_s=0.5e-3)  # slower than the ticks: every 5th
    assert [k for k, t in enumerate(ticks[:41]) if sched.due(t)] == [0, 5, 10, 15, 20, 25, 30, 35, 40]
    sched = recording.Schedule(20.0, tolerance_s=0.5e-3)  # steps of 1 ms: one per grid interval
    steps = np.arange(1000) * 1e-3
    assert np.flatnonzero([sched.due(t) for t in steps]).tolist() == list(range(0, 1000, 50))


def test_logging_rate_is_configurable(tmp_path):
    path = tmp_path / "slow.rrd"
    with RerunRecorder(path, rate_hz=4.0) as rec:
        Simulation(short("pontani2023", 10.0), controller_name="none", listeners=[rec]).run()
    t, _ = temporal(read_rrd(path), "/world/lander", "Transform3D:translation")
    np.testing.assert_allclose(t, np.arange(41) / 4.0, atol=1e-9)  # 0, 0.25, ..., 10 s
    assert rec.samples == 41
    with pytest.raises(ValueError):
        RerunRecorder(tmp_path / "x.rrd", rate_hz=0.0)


def test_pose_in_the_site_frame_matches_the_plant(hover):
    rrd, report, ph = hover["rrd"], hover["report"], hover["physics"]
    init = report["initial_state"]  # at t = 0 pci and planet-fixed axes coincide
    r0, q0 = np.array(init["r_pci_m"]), np.array(init["q_pci_wxyz"])
    basis = frames.enu_basis(r0)
    _, tr = temporal(rrd, "/world/lander", "Transform3D:translation")
    _, q = temporal(rrd, "/world/lander", "Transform3D:quaternion")
    np.testing.assert_allclose(tr[0][0], [0.0, 0.0, np.linalg.norm(r0) - ph.planet.radius_m], atol=1e-3)
    body_x = Rotation.from_quat(q[0][0]).apply([1.0, 0.0, 0.0])  # Rerun's xyzw, read by scipy
    expected = basis @ Rotation.from_quat(q0, scalar_first=True).apply([1.0, 0.0, 0.0])
    np.testing.assert_allclose(body_x, expected, atol=1e-6)
    _, tilt = temporal(rrd, "/plots/tilt_deg", "Scalars:scalars")
    assert tilt[0][0] == pytest.approx(2.0, abs=1e-6)  # the scenario's initial tilt
    # at rest on the pads: the CoM about 0.95 m above the site, upright
    assert 0.7 < tr[-1][0][2] < 1.0 and tilt[-1][0] < 5.0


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


def test_blueprint_opens_a_3d_view_plots_and_the_event_log(hover):
    reader = rr.chunk.RrdReader(hover["path"])
    assert len(reader.blueprints()) == 1
    kinds = collections.Counter()
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            kinds.update(x[0] for x in batch.column("ViewBlueprint:class_identifier").to_pylist())
    assert kinds["3D"] == 1 and kinds["TextLog"] == 1 and kinds["TimeSeries"] >= 8


class PhasedController:
    """Engines off; telemetry with a guidance phase that changes at t = 1 s."""

    def reset(self, vehicle, control_period_s, seed):
        pass

    def step(self, t_s, sensors):
        return ActuatorCommand(telemetry={"phase": 1 if t_s < 1.0 else 2, "attitude_error_deg": 0.5 * t_s,
                                          "note": "text is not a series"})


def test_telemetry_series_and_phase_events(tmp_path):
    path = tmp_path / "phased.rrd"
    with RerunRecorder(path) as rec:
        Simulation(short("pontani2023", 2.0), controller=PhasedController(), listeners=[rec]).run()
    rrd = read_rrd(path)
    t, err = temporal(rrd, "/telemetry/attitude_error_deg", "Scalars:scalars")
    np.testing.assert_allclose([e[0] for e in err], 0.5 * t, atol=1e-12)
    assert "/telemetry/note" not in rrd
    te, text = temporal(rrd, "/events", "TextLog:text")
    phases = [(ti, x[0]) for ti, x in zip(te, text) if x[0].startswith("[phase]")]
    assert phases == [(0.0, "[phase] phase = 1"), (pytest.approx(1.0), "[phase] phase: 1 -> 2")]


def test_campaign_runs_share_the_application_id(tmp_path):
    recs = [recording.for_run(tmp_path / "mc", k, application_id="mjlander_mc_test") for k in (0, 7)]
    for k, rec in zip((0, 7), recs):
        Simulation(short("pontani2023", 0.5), seed=k, controller_name="none", listeners=[rec]).run()
    files = sorted((tmp_path / "mc").glob("*.rrd"))
    assert [f.name for f in files] == ["run_00000.rrd", "run_00007.rrd"]
    stores = [rr.chunk.RrdReader(f).recordings()[0] for f in files]
    assert {s.application_id for s in stores} == {"mjlander_mc_test"}
    assert len({s.recording_id for s in stores}) == 2
    assert recording.for_run(tmp_path / "one.rrd", 3).path == tmp_path / "one.rrd"


def test_ground_patch_follows_the_terrain(tmp_path):
    path = tmp_path / "rough.rrd"
    with RerunRecorder(path) as rec:
        Simulation(short("droptest_rough", 0.2), listeners=[rec]).run()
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


@pytest.mark.skipif(_rerun_exe() is None, reason="no rerun executable")
@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_streams_to_a_running_viewer(tmp_path):
    """--rerun-connect: a headless `rerun --save` server stands in for the viewer."""
    exe = _rerun_exe()
    port, saved = _free_port(), tmp_path / "streamed.rrd"
    server = subprocess.Popen([exe, "--port", str(port), "--save", str(saved)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.5)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        assert cli.main(["run", "hover50", "--duration", "2", "--rerun-connect", url]) == 0
        time.sleep(0.5)
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=10)
    t, _ = temporal(read_rrd(saved), "/world/lander", "Transform3D:translation")
    assert len(t) == 41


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
    assert len(thrust[-1]) == 5 and len(throttle[-1]) == 4  # four engines (+ the jets' sum)

"""The assets: every folder says where its files come from; every scene and vehicle file compiles and
steps without a MuJoCo warning, and the Peregrine model has the mass, jets, pads, resting height and
inertia the plant issue states, each measured from the compiled model (not read back from the XML
text)."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjlander.plant import actuators, mujoco_log
from mjlander import scenario
from mjlander.paths import asset_path
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.plant.planets import PLANETS
from mjlander.sim.simulation import Listener, Simulation

ASSETS = asset_path()
SCENES = sorted(ASSETS.glob("*/scene_*.xml"))
VEHICLE_DIRS = sorted(p.parent for p in ASSETS.glob("*/vehicle.toml"))
VEHICLE_XMLS = [d / f"{d.name}.xml" for d in VEHICLE_DIRS]
PLANET_XMLS = sorted(ASSETS.glob("planets/*.xml"))
DROPTEST = asset_path("scenarios", "droptest.toml").read_text()

# Composite principal moments of the whole lander about its CoM [kg m^2]: the values
# assets/peregrine/README.md documents (peregrine.xml: "See README.md in this folder for every
# number"), 1600 about the thrust axis and 819 about y and z (Pontani's own set violates the triangle
# inequality). Hard-coded here while the README is not written; test_composite_inertia checks that
# the README states them once it exists.
DOCUMENTED_INERTIA = (1600.0, 819.0, 819.0)
LANDER_MASS_KG = 1283.0  # Pontani 2023 Table 2: m0
RESTING_COM_M = 0.95  # Pontani 2023 Sec. 6: final CoM altitude


def mujoco_warning_text():
    """Collect the text of every warning MuJoCo emits while the block runs."""
    return mujoco_log.capture(io.StringIO())


def warning_counts(d: mujoco.MjData) -> dict[str, int]:
    return {name: int(d.warning[int(w)].number) for name, w in mujoco.mjtWarning.__members__.items()
            if name != "mjNWARNING" and d.warning[int(w)].number}


def test_warning_capture_sees_warnings():
    """The warning checks below can fail: a NaN state is reported by both channels."""
    m = mujoco.MjModel.from_xml_path(str(VEHICLE_XMLS[0]))
    d = mujoco.MjData(m)
    d.qpos[:] = np.nan
    with mujoco_warning_text() as messages:
        mujoco.mj_step(m, d)
    assert "mjWARN_BADQPOS" in warning_counts(d)
    assert messages and "QPOS" in messages[0]


@pytest.mark.parametrize("folder", sorted(p for p in ASSETS.iterdir() if p.is_dir()),
                         ids=lambda p: p.name)
def test_every_asset_folder_says_where_each_file_comes_from(folder):
    """Menagerie's rule: a folder's README.md gives the provenance of every file in it; a vehicle
    folder holds its model, its numbers and a scene per planet it flies on (each scene compiles
    and steps without a warning: `test_scene_steps_under_random_controls_without_warnings`)."""
    readme = folder / "README.md"
    assert readme.is_file(), f"{folder.name}/ has no README.md"
    text = readme.read_text()
    files = sorted(p.name for p in folder.iterdir() if p.is_file() and p.name != "README.md")
    assert files and [f for f in files if f not in text] == [], f"{folder.name}/README.md"
    if (folder / "vehicle.toml").is_file():
        scenes = sorted(folder.glob("scene_*.xml"))
        assert (folder / f"{folder.name}.xml").is_file() and scenes
        assert set(scenes) <= set(SCENES)
        assert {p.stem.removeprefix("scene_") for p in scenes} <= set(PLANETS)


def test_assets_found():
    assert {p.name for p in SCENES} >= {"scene_moon.xml", "scene_mars.xml"}
    assert ASSETS / "peregrine" / "peregrine.xml" in VEHICLE_XMLS
    assert {p.stem for p in PLANET_XMLS} == set(PLANETS)


GRAVITY_FIELD = {"moon": "LP165P", "mars": "jgmro_120d"}  # each planet's field (assets/gravity/)


def scenario_for(scene: Path, tmp_path: Path) -> scenario.Scenario:
    """droptest, with the scene's vehicle and planet (and that planet's default gravity field)."""
    vehicle, planet = scene.parent.name, scene.stem.removeprefix("scene_")
    path = tmp_path / f"{vehicle}_{planet}.toml"
    path.write_text(DROPTEST.replace('model = "peregrine"', f'model = "{vehicle}"', 1))
    sc = scenario.load(path)
    env = dataclasses.replace(sc.environment, planet=planet, gravity_model=GRAVITY_FIELD[planet])
    # the scene as shipped: keep the engine gimbal (the Peregrine scenarios fix it)
    vehicle_cfg = dataclasses.replace(
        sc.vehicle, main_engine=dataclasses.replace(sc.vehicle.main_engine, gimbal=True))
    return sc.with_overrides(environment=env, vehicle=vehicle_cfg)


def test_mars_scenario_is_jgmro(tmp_path):
    sc = scenario_for(ASSETS / "peregrine" / "scene_mars.xml", tmp_path)
    assert (sc.environment.planet, sc.environment.gravity_model) == ("mars", "jgmro_120d")


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scene_steps_under_random_controls_without_warnings(scene, tmp_path):
    plain = mujoco.MjModel.from_xml_path(str(scene))  # the file as shipped compiles
    assert plain.opt.gravity.tolist() == [0.0, 0.0, 0.0]  # gravity is injected by the callbacks

    sc = scenario_for(scene, tmp_path)
    phys = Physics(PlantConfig.of(sc))
    m, d = phys.model, phys.data
    rng = np.random.default_rng(20250101)
    phys.set_jet_noise(rng.uniform(-1.0, 1.0, size=(3, 3002)))  # Eq. (60) samples for 3 s
    spec = dataclasses.replace(sc.initial_state, altitude_m=20.0)
    init = spec.build(phys.planet, phys.gravity.mu, phys.rotation_radps)
    commanded = [a for a in range(m.nu) if a != phys.index.act_prop]  # propellant: set by the plant
    lo, hi = m.actuator_ctrlrange[commanded, 0], m.actuator_ctrlrange[commanded, 1]
    assert np.all(lo < hi), "every commanded actuator has a control range"
    with mujoco_warning_text() as messages, phys.callbacks():
        phys.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
        assert phys.altitude_m() == pytest.approx(20.0, abs=1e-6)
        for k in range(2000):
            if k % 50 == 0:
                d.ctrl[commanded] = rng.uniform(lo, hi)
            phys.step()
        mujoco.mj_forward(m, d)
        assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
        altitude = phys.altitude_m()
    assert phys.warnings() == {}
    assert messages == []
    # the callbacks were really in: engines burnt propellant and gravity/thrust moved the lander
    assert phys.propellant_used_kg() > 0.0
    assert abs(altitude - 20.0) > 0.1
    assert d.time == pytest.approx(2000 * sc.sim.timestep_s)


@pytest.mark.parametrize("xml", VEHICLE_XMLS, ids=lambda p: p.parent.name)
def test_bare_vehicle_steps_without_warnings(xml):
    assert mujoco.get_mjcb_passive() is None and mujoco.get_mjcb_act_gain() is None
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    with mujoco_warning_text() as messages:
        for _ in range(1000):
            mujoco.mj_step(m, d)
    assert warning_counts(d) == {}
    assert messages == []
    assert np.all(np.isfinite(d.qpos))


@pytest.mark.parametrize("xml", PLANET_XMLS, ids=lambda p: p.stem)
def test_planet_surface_is_the_reference_sphere(xml):
    m = mujoco.MjModel.from_xml_path(str(xml))
    surface = m.geom("surface")
    assert int(surface.type[0]) == int(mujoco.mjtGeom.mjGEOM_SPHERE)
    assert surface.size[0] == PLANETS[xml.stem].radius_m  # altitude 0 = the contact surface
    assert surface.pos.tolist() == [0.0, 0.0, 0.0]
    assert m.opt.gravity.tolist() == [0.0, 0.0, 0.0]


# ---- model facts, measured ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def moon_scene():
    """The Moon scene at its resting keyframe pose (qpos0), forward kinematics done; small world
    coordinates keep the geometry exact to ~1e-16 m."""
    m = mujoco.MjModel.from_xml_path(str(ASSETS / "peregrine" / "scene_moon.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def to_body(m, d, body: int, world_vec, point: bool) -> np.ndarray:
    rot = d.xmat[body].reshape(3, 3)
    v = np.asarray(world_vec) - (d.subtree_com[body] if point else 0.0)
    return rot.T @ v


def test_lander_mass(moon_scene):
    m, _ = moon_scene
    assert m.body_subtreemass[m.body("lander").id] == pytest.approx(LANDER_MASS_KG, abs=1e-9)


def test_root_frame_is_the_centre_of_mass(moon_scene):
    """Physics.set_state puts the freejoint (root body origin) at the vehicle CoM."""
    m, d = moon_scene
    root = m.body("lander").id
    assert np.abs(to_body(m, d, root, d.xpos[root], point=True)).max() < 1e-12


def jets(m, d):
    """name -> (position from the subtree CoM, unit force direction), lander body axes."""
    root = m.body("lander").id
    out = {}
    for i in range(m.nu):
        name = m.actuator(i).name
        if not name.startswith("jet_"):
            continue
        assert m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_SITE
        site = int(m.actuator_trnid[i, 0])
        assert m.site(site).name == name
        gear = m.actuator_gear[i]
        assert gear.tolist() == [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # force along the site z axis
        zaxis = d.site_xmat[site].reshape(3, 3)[:, 2]
        out[name] = (to_body(m, d, root, d.site_xpos[site], point=True),
                     to_body(m, d, root, zaxis, point=False))
    return out


def test_twelve_jets_with_unit_torque_arms(moon_scene):
    m, d = moon_scene
    js = jets(m, d)
    assert sorted(js) == [f"jet_{i:02d}" for i in range(1, 13)]
    for name, (r, u) in js.items():
        assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
        torque = np.cross(r, u)  # per newton [m]
        assert np.linalg.norm(torque) == pytest.approx(1.0, abs=1e-9), (name, torque)
        big = np.abs(torque) > 1e-9
        assert big.sum() == 1, f"{name}: torque arm {torque} is not about one body axis"


def test_jets_pair_into_pure_torques(moon_scene):
    m, d = moon_scene
    js = jets(m, d)
    groups: dict[tuple, list[str]] = {}
    for name, (r, u) in js.items():
        groups.setdefault(tuple(np.round(np.cross(r, u), 6) + 0.0), []).append(name)
    axes = {tuple(s * e) for e in np.eye(3) for s in (1.0, -1.0)}
    assert set(groups) == axes, groups
    for torque, names in groups.items():
        assert len(names) == 2, (torque, names)
        net_force = js[names[0]][1] + js[names[1]][1]
        assert np.abs(net_force).max() < 1e-12, (names, net_force)


def test_pads(moon_scene):
    m, d = moon_scene
    names = [f"pad_{i}" for i in range(1, 5)]
    assert sorted(m.site(i).name for i in range(m.nsite) if m.site(i).name.startswith("pad_")) == names
    assert sorted(m.geom(i).name for i in range(m.ngeom) if m.geom(i).name.startswith("pad_")) == names
    root = m.body("lander").id
    for n in names:
        site, geom = m.site(n), m.geom(n)
        assert m.body_rootid[geom.bodyid[0]] == root
        assert np.allclose(d.site_xpos[site.id], d.geom_xpos[geom.id], atol=1e-12)
        assert site.size[0] > geom.size[0]  # the touch volume encloses the pad
        assert m.sensor(f"{n}_touch").objid[0] == site.id


def test_resting_com_height():
    sc = scenario.load("droptest")
    report = Simulation(sc).run().report
    assert report["touchdown"] is not None, report["reason"]
    height = np.linalg.norm(report["final_state"]["r_pci_m"]) - PLANETS["moon"].radius_m
    assert PLANETS["moon"].radius_m == 1738000.0
    assert height == pytest.approx(RESTING_COM_M, abs=0.01)
    assert report["mujoco_warnings"] == {}


def _full_inertia_matrix(m, d) -> np.ndarray:
    out = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, out)  # MuJoCo >= 3.4 signature
    except TypeError:
        mujoco.mj_fullM(m, out, d.qM)
    return out


def test_composite_inertia():
    sc = scenario.load("droptest")
    phys = Physics(PlantConfig.of(sc))
    init = sc.initial_state.build(phys.planet, phys.gravity.mu, phys.rotation_radps)
    with phys.callbacks():
        phys.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
        inertia = phys.composite_inertia_body_kgm2()
    a, b, c = inertia
    assert a <= b + c and b <= a + c and c <= a + b  # triangle inequality
    assert inertia == pytest.approx(DOCUMENTED_INERTIA, abs=0.5)
    readme = ASSETS / "peregrine" / "README.md"
    if readme.is_file():
        text = readme.read_text()
        assert all(f"{v:g}" in text for v in DOCUMENTED_INERTIA), "README's values moved: update"

    # independently: MuJoCo's joint-space inertia of the free joint's rotational dofs (body axes,
    # about the root origin = CoM) at the scene's rest pose, and no coupling to translation
    m = mujoco.MjModel.from_xml_path(str(ASSETS / "peregrine" / "scene_moon.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    full = _full_inertia_matrix(m, d)
    dof = int(m.jnt_dofadr[m.body_jntadr[m.body("lander").id]])
    rot = full[dof + 3:dof + 6, dof + 3:dof + 6]
    assert np.diag(rot) == pytest.approx(inertia, abs=1e-6)
    assert np.abs(rot - np.diag(np.diag(rot))).max() < 1e-6  # body axes are principal
    assert np.abs(full[dof:dof + 3, dof + 3:dof + 6]).max() < 1e-9


def test_lander_geoms_cannot_collide_with_each_other_so_flight_skips_collision():
    """Collision geoms meet the ground only; with the ground off there is nothing to collide, so
    `set_ground_contact(False)` disables collision detection, and a model whose own geoms could
    collide keeps it on."""
    from mjlander.plant.model_index import _self_collision

    ph = Physics(PlantConfig.of(scenario.load("pontani2023")))
    m = ph.model
    assert not ph.index.self_collision
    contact_off = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    ph.set_ground_contact(False)
    assert m.opt.disableflags & contact_off
    ph.set_ground_contact(True)
    assert not m.opt.disableflags & contact_off
    feet = [m.body(f"foot_{i}").id for i in (1, 2)]
    pads = [m.geom(f"pad_{i}").id for i in (1, 2)]
    m.geom_conaffinity[pads[0]] = 1  # two sibling feet that could now touch
    assert _self_collision(m, feet)
    xml = """<mujoco><worldbody><body name="a"><freejoint/><geom size="0.1"/>
             <body name="b" pos="0.1 0 0"><joint type="hinge"/><geom size="0.1"/></body></body>
             </worldbody></mujoco>"""
    pair = mujoco.MjModel.from_xml_string(xml)
    assert not _self_collision(pair, [1, 2])  # parent and child: MuJoCo filters the pair


class _Poison(Listener):
    """A test listener that breaks the rule a listener keeps (it is a sink): it sets the state to
    NaN at the second tick, as a diverging plant would, so that MuJoCo warns."""

    def __init__(self):
        self.ticks = 0

    def on_start(self, sim):
        self.data = sim.physics.data

    def on_tick(self, t_s, sensors, command):
        self.ticks += 1
        if self.ticks == 2:
            self.data.qvel[:] = np.nan


def test_a_mujoco_warning_goes_to_the_report_and_stderr_not_to_a_log_file(tmp_path, monkeypatch,
                                                                           capfd):
    monkeypatch.chdir(tmp_path)
    sc = scenario.load("droptest")
    report = Simulation(sc, listeners=[_Poison()]).run().report
    assert report["outcome"] == "error"
    assert report["mujoco_warnings"] and report["mujoco_warning_messages"], report["reason"]
    err = capfd.readouterr().err
    assert f"mjlander: MuJoCo warning: {report['mujoco_warning_messages'][0]}" in err
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT
    assert mujoco.get_mju_user_warning() is None  # the default handler is back
    assert Simulation(sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=0.1))).run(
        ).report["mujoco_warning_messages"] == []

"""The cortes2021 plant: vehicle model facts measured from the compiled model, the gimbal mapping of
Eq. (12), point-mass gravity with the paper's mu, the gravity-gradient torque of Eq. (11) against
3 mu/r^3 r_hat x (J r_hat), the cylindrical initial state, and the Table 6 sensor model's statistics."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mjlander_controllers import frames as fr
from mjlander.plant import sensors
from mjlander import scenario as scenario_mod
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics

MU_PAPER = 4.902e12  # Cortes-Martinez 2021 Table 1
J_PAPER = (100.0, 90.0, 80.0)  # Table 1


@pytest.fixture(scope="module")
def physics():
    return Physics(PlantConfig.of(scenario_mod.load("cortes2021")))


def test_vehicle_mass_inertia_and_centre_of_mass(physics):
    m, d = physics.model, physics.data
    root = physics.index.root
    mujoco.mj_forward(m, d)
    assert m.body_subtreemass[root] == pytest.approx(100.0, abs=1e-9)
    rot = d.xmat[root].reshape(3, 3)
    com_body = rot.T @ (d.subtree_com[root] - d.xpos[root])
    assert np.abs(com_body).max() < 1e-12
    assert physics.composite_inertia_body_kgm2() == pytest.approx(J_PAPER, abs=1e-9)
    assert physics.index.jet_names == [] and len(physics.index.pad_names) == 4


@pytest.mark.parametrize("beta", [(0.1, 0.0), (0.0, 0.15), (-0.12, 0.08)])
def test_gimbal_realises_eq12_direction_and_eq14_arm(physics, beta):
    """gimbal_rad = (-beta1, beta2) points the thrust along [c1 c2, c1 s2, s1] (Eq. 12) from the
    pivot chi = (-1, 0, 0) m."""
    m = physics.model
    d = mujoco.MjData(m)
    d.qpos[physics.index.root_qpos + 3:physics.index.root_qpos + 7] = [1, 0, 0, 0]
    d.qpos[m.joint("gimbal_y").qposadr[0]] = -beta[0]
    d.qpos[m.joint("gimbal_z").qposadr[0]] = beta[1]
    mujoco.mj_kinematics(m, d)
    site = m.site("engine").id
    b1, b2 = beta
    want = [math.cos(b1) * math.cos(b2), math.cos(b1) * math.sin(b2), math.sin(b1)]
    assert d.site_xmat[site].reshape(3, 3)[:, 2] == pytest.approx(want, abs=1e-12)
    assert d.site_xpos[site] - d.xpos[physics.index.root] == pytest.approx([-1.0, 0.0, 0.0], abs=1e-12)


def test_point_mass_gravity_uses_the_papers_mu(physics):
    g = physics.gravity
    assert (g.source, g.mu, g.degree) == ("point_mass", MU_PAPER, 0)
    r = np.array([1.0e5, -2.0e5, 1.75e6])
    assert g.acceleration(r) == pytest.approx(-MU_PAPER * r / np.linalg.norm(r) ** 3, rel=1e-14)


def test_mu_override_needs_point_mass(tmp_path):
    text = scenario_mod.scenario_path("cortes2021").read_text().replace(
        'gravity_model = "point_mass"', 'gravity_model = "LP165P"')
    (tmp_path / "x.toml").write_text(text)
    with pytest.raises(scenario_mod.ScenarioError, match="environment.mu_m3ps2"):
        scenario_mod.load(tmp_path / "x.toml")


def _torque_on_root(ph: Physics, q_pci) -> np.ndarray:
    """The callbacks' torque on the root body at a state (engines off, at rest)."""
    with ph.callbacks():
        ph.set_state(np.array([3.0e5, 4.0e5, 1.7e6]), np.zeros(3), q_pci, np.zeros(3))
        mujoco.mj_forward(ph.model, ph.data)
        return ph.data.xfrc_applied[ph.index.root, 3:].copy()


def test_gravity_gradient_torque_matches_analytic():
    """Eq. (11) = 3 mu / r^3 r_hat x (J r_hat), J the composite inertia in world components; off by
    default (the flag clear) and zero with the flag when r_hat lies on a principal axis."""
    sc = scenario_mod.load("cortes2021")
    ph = Physics(PlantConfig.of(sc))
    q = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_quat(scalar_first=True)
    tau = _torque_on_root(ph, q)
    r = np.array([3.0e5, 4.0e5, 1.7e6])
    rot = Rotation.from_quat(q, scalar_first=True).as_matrix()
    j_world = rot @ np.diag(J_PAPER) @ rot.T
    rh = r / np.linalg.norm(r)
    want = 3.0 * MU_PAPER / np.linalg.norm(r) ** 3 * np.cross(rh, j_world @ rh)
    assert np.linalg.norm(want) > 1e-6
    assert tau == pytest.approx(want, rel=1e-9, abs=1e-15)
    off = Physics(PlantConfig.of(sc.with_overrides(environment=dataclasses.replace(
        sc.environment, gravity_gradient_torque=False))))
    assert _torque_on_root(off, q) == pytest.approx(np.zeros(3), abs=1e-15)
    # body x along r_hat: r_hat is a principal axis, no torque
    along = Rotation.align_vectors([rh], [[1.0, 0.0, 0.0]])[0].as_quat(scalar_first=True)
    assert np.linalg.norm(_torque_on_root(ph, along)) < 1e-9 * np.linalg.norm(want)


def test_cylindrical_initial_state_is_table3(physics):
    sc = scenario_mod.load("cortes2021")
    init = sc.initial_state.build(physics.planet, physics.gravity.mu, physics.rotation_radps)
    p, pd = fr.cylindrical_from_pci(init.r_pci_m, init.v_pci_mps)
    assert p == pytest.approx([1739000.0, 2500.0, 0.6435], abs=1e-9)
    assert pd == pytest.approx([-10.0, -24.0, -0.0028], abs=1e-12)
    # Table 3 attitude Phi = 0: body axes along the local (x_hat, r_hat, theta_hat); thrust up x_hat
    rot = Rotation.from_quat(init.q_pci_wxyz, scalar_first=True).as_matrix()
    assert rot == pytest.approx(fr.cylindrical_axes_pci(0.6435), abs=1e-15)
    assert rot[:, 0] == pytest.approx([0.0, 0.0, 1.0])


@pytest.mark.slow
def test_table6_sensor_noise_statistics_and_no_rate(physics):
    sc = scenario_mod.load("cortes2021")
    init = sc.initial_state.build(physics.planet, physics.gravity.mu, physics.rotation_radps)
    physics.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
    model = sensors.make(sc.sensors, np.random.default_rng(7))
    n = 4000
    cyl, rates, eul = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    for i in range(n):
        pk = model.read(physics)
        assert np.all(np.isnan(pk.omega_body_radps))
        cyl[i], rates[i] = fr.cylindrical_from_pci(pk.r_pci_m, pk.v_pci_mps)
        rot = Rotation.from_quat(pk.q_pci_wxyz, scalar_first=True).as_matrix()
        eul[i] = fr.euler123_cylindrical(cyl[i, 2], rot)
    # X_m = X (1 + dns) + ds: std = sqrt(sigma_s^2 + (0.02 X)^2), X = x - x_T, r - r_T, x', r'
    want = {0: math.hypot(1.0, 0.02 * 1000.0), 1: math.hypot(1.4142, 0.02 * 2500.0)}
    for k, s in want.items():
        assert cyl[:, k].std() == pytest.approx(s, rel=0.05)
    assert rates[:, 0].std() == pytest.approx(math.hypot(0.01, 0.02 * 10.0), rel=0.05)
    assert rates[:, 1].std() == pytest.approx(math.hypot(0.014142, 0.02 * 24.0), rel=0.05)
    assert cyl[:, 2].std() == pytest.approx(math.hypot(1e-4, 0.02), rel=0.05)  # r_T = 0: ratio 1
    assert rates[:, 2].std() == pytest.approx(math.hypot(1e-6, 2e-4), rel=0.05)
    assert eul.std(axis=0) == pytest.approx([0.1] * 3, rel=0.05)  # Phi = 0: the scale part is 0
    assert np.abs(cyl.mean(axis=0) - [1739000.0, 2500.0, 0.6435]).max() < 1.5


def test_table6_noise_drawn_in_blocks_is_the_per_tick_stream(physics):
    """The sensor model draws its noise BLOCK_TICKS ticks at a time: the packets are those of one
    (2, 9) draw per tick from the same generator, bit for bit."""
    sc = scenario_mod.load("cortes2021")
    init = sc.initial_state.build(physics.planet, physics.gravity.mu, physics.rotation_radps)
    physics.set_state(init.r_pci_m, init.v_pci_mps, init.q_pci_wxyz, init.omega_body_radps)
    blocked = sensors.make(sc.sensors, np.random.default_rng(11))
    per_tick = sensors.make(sc.sensors, np.random.default_rng(11))
    per_tick.BLOCK_TICKS = 1
    for _ in range(2 * blocked.BLOCK_TICKS + 5):
        a, b = blocked.read(physics), per_tick.read(physics)
        for field in ("r_pci_m", "v_pci_mps", "q_pci_wxyz"):
            assert getattr(a, field).tolist() == getattr(b, field).tolist()

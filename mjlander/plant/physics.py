"""The plant: owns MjModel/MjData for one vehicle over one planet, with named readouts.

MuJoCo's world frame is the planet-fixed frame ``pcpf``: the ground is static geometry and contact
velocities are relative to the surface. The rotating-frame terms, gravity, engine thrust laws and
mass depletion run in `mjlander.plant.callbacks` at every integrator stage, so the motion equals the
inertial-frame equations. States cross this module's boundary in ``pci`` (inertial) terms; nobody
outside it slices qpos/qvel.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
from typing import Iterator

import mujoco
import numpy as np

from mjlander_controllers.api import JetInfo, PlanetInfo, SensorPacket, TargetInfo, VehicleInfo
from mjlander_controllers import frames
from mjlander_controllers.frames import enu_basis

from mjlander.plant import atmosphere
from mjlander.rotations import Rotation
from mjlander.plant import callbacks as cb
from mjlander.plant.fault_effects import FaultEffects
from mjlander.plant.gravity import SphericalHarmonicGravity, load_gravity
from mjlander.plant.ground_contact import GroundContact
from mjlander.plant.config import PlantConfig
from mjlander.plant.model import MJ_INTEGRATORS, configure, plant_model
from mjlander.plant.model_index import ModelIndex, read_index
from mjlander.plant.terrain import Patch
from mjlander.plant.planets import PLANETS, Planet, latlon
from mjlander.scenario import keyed


def _state_dict(state) -> dict:
    """The report's STATE: lists for the vectors."""
    return {f.name: (v.tolist() if isinstance(v := getattr(state, f.name), np.ndarray) else v)
            for f in dataclasses.fields(state)}


# Rigid-body state of the lander (its root body; origin at the vehicle's centre of mass), pci: the
# required fields of the door's SensorPacket but its pad flags (not the instruments' readings), so
# that the two are defined once.
State = dataclasses.make_dataclass(
    "State", [(f.name, f.type) for f in dataclasses.fields(SensorPacket)
              if f.name != "pad_contact" and f.default is dataclasses.MISSING],
    frozen=True, namespace={"as_dict": _state_dict, "__module__": __name__})


class Physics(GroundContact, FaultEffects):
    """One MuJoCo model and data for a vehicle and planet, built from the plant's values of a
    scenario (`mjlander.plant.config.PlantConfig`, ``config``).

    Their owner: the qpos/qvel slices and the pci/pcpf conversion at its boundary, the state, the
    readouts, and the mechanisms the loop drives (the callbacks' forces, the integrator and step,
    a DOF lock). Its parts: the names' ids and the reference geometry, read once (``index``, a
    `mjlander.plant.model_index.ModelIndex`), and the classes it is made of, the ground and its
    contacts (`mjlander.plant.ground_contact.GroundContact`) and what faults change
    (`mjlander.plant.fault_effects.FaultEffects`). What is not about the model lives elsewhere:
    compiling and configuring it (`mjlander.plant.model`), the gravity field
    (`mjlander.plant.gravity.load_gravity`), the callbacks' context
    (`mjlander.plant.callbacks.write_context`), and what decides how the loop steps it
    (`mjlander.sim.stepping`)."""

    def __init__(self, config: PlantConfig, gravity: SphericalHarmonicGravity | None = None):
        self.config = config
        self.planet: Planet = PLANETS[config.environment.planet]
        env = config.environment
        self.rotation_radps = self.planet.rotation_radps if env.rotation else 0.0
        self.model, self.ground = plant_model(config)
        self.data = mujoco.MjData(self.model)
        self.context = cb.Context(self.model, self.data)  # what the compiled callbacks read
        self.patch = Patch(self.model, self.data, self.ground) if self.ground.terrain else None
        with keyed(config.source, "environment.gravity_model"):
            self.gravity = gravity or load_gravity(env.gravity_model, env.degree, env.order,
                                                   self.planet, env.mu_m3ps2)
        with keyed(config.source, "vehicle.model"):  # a model without the named parts the plant reads
            self.index = ModelIndex(**read_index(self.model, self.ground, config.vehicle.model))
            self.lag_tau_s = configure(self.model, self.index, config)  # 0: not a closed-form lag
        nu = self.model.nu
        self.lag_state = np.zeros(nu)  # each closed-form lag's state at the start of the next step
        self.lag_a, self.lag_b = np.zeros(nu), np.zeros(nu)  # its profile over a step
        self._init_ground_contact()
        self.jet_noise, self.jet_noise_t0_s = np.zeros((3, 0)), 0.0
        self.gust_pcpf_mps = np.zeros((3, 0))  # wind-gust samples, planet-fixed [m/s] (set_disturbances)
        self.engine_noise = np.zeros((len(self.index.act_engines), 0))
        self.gravity_c_nm = np.ascontiguousarray(self.gravity.c_nm, dtype=np.float64)
        self.gravity_s_nm = np.ascontiguousarray(self.gravity.s_nm, dtype=np.float64)
        self.gravity_j_n = self.gravity.j_unnormalized()
        self._init_fault_effects()  # faults (mjlander.sim.faults): none acting

    def vehicle_info(self) -> VehicleInfo:
        """Static description handed to flight software at reset (from the model, not the paper)."""
        m, veh, ix = self.model, self.config.vehicle, self.index
        jets = tuple(JetInfo(name, tuple(pos.tolist()), tuple(np.round(axis, 12).tolist()))
                     for name, pos, axis in zip(ix.jet_names, ix.jet_points_body, ix.jet_axes_body))
        pads = tuple(tuple(p.tolist()) for p in ix.pad_points_body)
        engines = tuple(JetInfo(name, tuple(pos.tolist()), tuple(np.round(axis, 12).tolist()))
                        for name, pos, axis in zip(ix.engine_names, ix.engine_points_body,
                                                   ix.engine_axes_body))
        g = self.gravity  # J_2 of the scenario's field file (assets/gravity/, README.md there)
        j2 = float(g.j_unnormalized()[2]) if g.degree >= 2 else 0.0
        planet = PlanetInfo(self.planet.name, g.mu, self.planet.radius_m, self.rotation_radps,
                            j2=j2, j2_radius_m=g.r_ref if j2 else 0.0)
        return VehicleInfo(
            name=veh.model, mass0_kg=float(m.body_subtreemass[ix.root]),
            inertia0_body_kgm2=tuple(self.composite_inertia_body_kgm2().tolist()),
            main_thrust_N=veh.main_engine.thrust_N,
            main_exhaust_velocity_mps=veh.main_engine.exhaust_velocity_mps,
            jet_thrust0_N=veh.jets.thrust0_N, jet_blowdown_time_s=veh.jets.blowdown_time_s,
            jet_exhaust_velocity_mps=veh.jets.exhaust_velocity_mps, jets=jets,
            gimbal_limit_rad=veh.main_engine.gimbal_limit_rad, pads_body_m=pads, planet=planet,
            engines=engines,
            despin_torque_Nm=veh.despin.torque_Nm if ix.act_despin is not None else 0.0,
            target=self._target_info(),
            instruments={name: dataclasses.asdict(spec)
                         for name, spec in self.config.instruments.items()},
            hull_clearance_m=ix.hull_clearance_m, tip_over_rad=ix.tip_over_rad)

    def _target_info(self) -> TargetInfo | None:
        site = self.config.target
        if site is None:
            return None
        return TargetInfo(site.name, math.radians(site.latitude_deg),
                          math.radians(site.longitude_deg),
                          tuple(site.aim_point_pcpf_m(self.planet.radius_m).tolist()), site.height_m)

    def strut_limit_m(self) -> float:
        """End stop of the struts' compression [m] (0 for rigid legs)."""
        return float(max((j.range[1] for j in self.index.struts), default=0.0))

    def com_position_pcpf_m(self) -> np.ndarray:
        """Centre of mass of the whole vehicle, planet-fixed [m]."""
        return self.data.subtree_com[self.index.root].copy()

    def strut_strokes_m(self) -> np.ndarray:
        """Compression of each landing-gear strut [m] (positive: the foot pushed up)."""
        return self.data.qpos[self.index.strut_qpos].copy()

    # ---- callbacks -------------------------------------------------------------------------
    def set_jet_noise(self, samples: np.ndarray, t0_s: float = 0.0) -> None:
        """Eq. (60) samples r_n,j / (F0 noise_fraction) per torque axis, shape (3, n), one every
        noise_sample_s from t0_s. The array is used in place (C-ordered; the plant's context keeps
        it alive); a call with the same array just moves t0_s."""
        if samples is self.jet_noise:  # the per-tick case: only t0 moves
            self.jet_noise_t0_s = float(t0_s)
            self.context.write_jet_noise_start(self.jet_noise_t0_s)
            return
        if samples is not self.jet_noise and (samples.dtype != np.float64
                                           or not samples.flags.c_contiguous):
            raise ValueError("jet noise samples must be a C-contiguous float64 array")
        self.jet_noise, self.jet_noise_t0_s = samples, float(t0_s)
        self.context.write_jet_noise(self.jet_noise, self.jet_noise_t0_s)

    def set_disturbances(self, gust_pcpf_mps: np.ndarray, engine_noise: np.ndarray) -> None:
        """Seeded samples for the whole run, from t = 0: wind gusts (3, n) in planet-fixed
        components [m/s], one every ``environment.atmosphere.gust_sample_s``, and unit thrust noise
        (n_engines, n') of the throttled engines, one every ``main_engine.noise_sample_s``; both
        linearly interpolated. Set before `callbacks` (the arrays are used in place)."""
        for name, arr, rows in (("gust", gust_pcpf_mps, 3), ("engine noise", engine_noise,
                                                              len(self.index.act_engines))):
            if arr.dtype != np.float64 or not arr.flags.c_contiguous or arr.shape[0] != rows:
                raise ValueError(f"{name} samples must be a C-contiguous float64 array of {rows} rows")
        self.gust_pcpf_mps, self.engine_noise = gust_pcpf_mps, engine_noise

    def site_enu_basis(self) -> np.ndarray:
        """Rows east, north, up at the initial state's site (planet-fixed components)."""
        lat, lon = self.config.site_rad
        return enu_basis(np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)]))

    def wind_pcpf_mps(self) -> np.ndarray:
        """Steady wind of the atmosphere at the initial site, planet-fixed components [m/s]."""
        return self.site_enu_basis().T @ np.asarray(self.config.environment.atmosphere.wind_enu_mps)

    def jet_noise_channels(self) -> list[int]:
        """Torque axis (0, 1, 2 = body x, y, z) of each jet: one noise sequence per jet set."""
        info = self.vehicle_info()
        return [int(np.argmax(np.abs(t))) for t in info.jet_torque_axes()]

    @contextlib.contextmanager
    def callbacks(self) -> Iterator["Physics"]:
        """The environment/engine forces act on this plant's steps while the block runs: its
        context written and bound to its MjData, the compiled callback installed. Blocks of any
        number of plants may be open at once, each plant stepped as if alone."""
        cb.write_context(self)
        self.context.bind()
        try:
            with cb.installed():
                yield self
        finally:
            self.context.unbind()

    def check_forces(self) -> None:
        """RuntimeError unless the forces act on this plant's next steps: its context bound to its
        MjData (``mj_resetData`` unbinds it) and the compiled callback installed (another
        ``mjcb_passive`` would silently take its place)."""
        if not self.context.bound:
            raise RuntimeError("the plant's MjData lost its force context (mj_resetData?)")
        cb.check_installed()

    # ---- stepping (decided by mjlander.sim.stepping) ------------------------------------------------
    def set_integration(self, integrator: str, timestep_s: float) -> None:
        """Integrator and step for the next `step` calls (the callbacks' stage count follows)."""
        m = self.model
        m.opt.integrator = MJ_INTEGRATORS[integrator]
        self.set_timestep(timestep_s)
        self.context.write_integrator(int(m.opt.integrator))

    def set_timestep(self, timestep_s: float) -> None:
        self.model.opt.timestep = timestep_s
        self.context.write_step_length(timestep_s)

    def step(self, n: int = 1) -> None:
        """n physics steps in one call, the callbacks counting integrator stages (multi-rate: the
        first stage of each step prepares it, see `mjlander.plant.callbacks.kernels._prepare_step`).
        Under multi-rate stepping step the plant through this only: a bare ``mj_step`` would leave
        the first-order lags' activations where they are."""
        self.context.step(self.model, n)

    def lock_dofs(self, dofs: list[int], locked: bool) -> None:
        """Hold these DOFs rigid or release them. Locked, each carries an armature of
        GEAR_LOCK_ARMATURE and its velocity is zeroed (lock them at rest); released, its armature
        as compiled again, and the state goes on unchanged."""
        self.model.dof_armature[dofs] = GEAR_LOCK_ARMATURE if locked else self.index.dof_armature0[dofs]
        if locked:
            self.data.qvel[dofs] = 0.0

    def gimbal_angles_rad(self) -> np.ndarray:
        """The gimbal hinges' angles [rad] (``GIMBAL_JOINTS`` order; empty without a gimbal)."""
        return self.data.qpos[[int(self.model.jnt_qposadr[self.model.actuator_trnid[a, 0]])
                               for a in self.index.act_gimbal]].copy()

    def bounding_radius_m(self) -> float:
        """Radius of a sphere about the CoM holding every lander geom that can touch the ground
        (any attitude, struts within their range) [m]."""
        return self.index.bounding_radius_m

    # ---- state (pci at the boundary, pcpf inside) ----------------------------------------------
    def pcpf_to_pci(self, t_s: float | None = None) -> np.ndarray:
        """Rotation matrix taking planet-fixed components to pci at time t (default: now)."""
        angle = self.rotation_radps * (self.data.time if t_s is None else t_s)
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def set_state(self, r_pci_m, v_pci_mps, q_pci_wxyz, omega_body_radps, t_s: float = 0.0) -> None:
        """Place the lander; omega_body_radps is its rate w.r.t. pci in body components."""
        m, d = self.model, self.data
        bound = self.context.bound
        mujoco.mj_resetData(m, d)  # zeroes userdata too: the context is bound again
        if bound:
            self.context.bind()
        ix = self.index
        m.body_mass[ix.root] = ix.root_mass0_kg
        m.body_inertia[ix.root] = ix.root_inertia0_kgm2
        m.body_subtreemass[ix.root] = sum(self.model.body_mass[b] for b in ix.lander_bodies)
        d.time = t_s
        to_pcpf = self.pcpf_to_pci(t_s).T
        spin = np.array([0.0, 0.0, self.rotation_radps])
        r_f = to_pcpf @ np.asarray(r_pci_m, float)
        rot_f = Rotation.from_matrix(to_pcpf) * Rotation.from_quat(q_pci_wxyz, scalar_first=True)
        qa, da = ix.root_qpos, ix.root_dof
        # the freejoint carries the root body's frame, whose origin is the vehicle CoM (body_ipos ~ 0)
        d.qpos[qa:qa + 3] = r_f
        d.qpos[qa + 3:qa + 7] = rot_f.as_quat(scalar_first=True)
        d.qvel[da:da + 3] = to_pcpf @ np.asarray(v_pci_mps, float) - np.cross(spin, r_f)
        d.qvel[da + 3:da + 6] = np.asarray(omega_body_radps, float) - rot_f.inv().apply(spin)
        self.lag_state[:] = 0.0  # every lag at rest (mj_resetData zeroed the activations)
        mujoco.mj_forward(m, d)

    def state(self) -> State:
        """The lander's state in pci terms (rates w.r.t. pci in body components).

        Runs at every control tick, so it is written in plain float arithmetic."""
        d, qa, da = self.data, self.index.root_qpos, self.index.root_dof
        w = self.rotation_radps
        angle = w * d.time
        c, s = math.cos(angle), math.sin(angle)
        x, y, z = d.qpos[qa:qa + 3].tolist()
        vx, vy, vz = d.qvel[da:da + 3].tolist()
        vx, vy = vx - w * y, vy + w * x  # + W x r: inertial velocity, planet-fixed components
        q0, q1, q2, q3 = d.qpos[qa + 3:qa + 7].tolist()
        ch, sh = math.cos(0.5 * angle), math.sin(0.5 * angle)
        q_pci = [ch * q0 - sh * q3, ch * q1 - sh * q2, ch * q2 + sh * q1, ch * q3 + sh * q0]
        if q_pci[0] < 0.0:
            q_pci = [-e for e in q_pci]  # one sign convention: scalar part >= 0
        # W in body axes: W times the world z axis in body components (third row of R_body->world)
        wx, wy, wz = d.qvel[da + 3:da + 6].tolist()
        omega = [wx + 2.0 * (q1 * q3 - q0 * q2) * w, wy + 2.0 * (q2 * q3 + q0 * q1) * w,
                 wz + (1.0 - 2.0 * (q1 * q1 + q2 * q2)) * w]
        return State(float(d.time), np.array([c * x - s * y, s * x + c * y, z]),
                     np.array([c * vx - s * vy, s * vx + c * vy, vz]),
                     np.array(q_pci), np.array(omega), self.mass_kg())

    def mass_kg(self) -> float:
        """Current vehicle mass [kg] from the propellant state."""
        ix = self.index
        return ix.mass_fixed_kg + ix.root_mass0_kg - min(self.propellant_used_kg(),
                                                         self.config.vehicle.propellant_kg)

    def propellant_used_kg(self) -> float:
        return float(self.data.act[self.index.prop_adr])

    def composite_inertia_body_kgm2(self) -> np.ndarray:
        """Principal-axis-frame diagonal of the lander's inertia about its CoM, body axes [kg m^2]."""
        m, d, root = self.model, self.data, self.index.root
        com = d.subtree_com[root]
        rot_root = d.xmat[root].reshape(3, 3)
        total = np.zeros((3, 3))
        for b in self.index.lander_bodies:
            rb = d.ximat[b].reshape(3, 3)
            inertia_w = rb @ np.diag(m.body_inertia[b]) @ rb.T
            off = d.xipos[b] - com
            total += inertia_w + m.body_mass[b] * (off @ off * np.eye(3) - np.outer(off, off))
        return np.diag(rot_root.T @ total @ rot_root).copy()

    # ---- named readouts (planet-fixed frame) --------------------------------------------------
    def position_pcpf_m(self) -> np.ndarray:
        a = self.index.root_qpos
        return self.data.qpos[a:a + 3].copy()

    def velocity_pcpf_mps(self) -> np.ndarray:
        """Velocity of the vehicle CoM relative to the surface, planet-fixed components [m/s]."""
        a = self.index.root_dof
        return self.data.qvel[a:a + 3].copy()

    def altitude_m(self) -> float:
        """Height of the vehicle CoM above the reference sphere [m]."""
        a = self.index.root_qpos
        x, y, z = self.data.qpos[a:a + 3].tolist()
        return math.sqrt(x * x + y * y + z * z) - self.planet.radius_m

    def speed_mps(self) -> float:
        """Speed of the vehicle CoM relative to the surface [m/s]."""
        a = self.index.root_dof
        x, y, z = self.data.qvel[a:a + 3].tolist()
        return math.sqrt(x * x + y * y + z * z)

    @staticmethod
    def velocity_enu_mps(r_pcpf_m: np.ndarray, v_pcpf_mps: np.ndarray) -> np.ndarray:
        """(east, north, up) components of a surface-relative velocity at r [m/s]."""
        return enu_basis(r_pcpf_m) @ v_pcpf_mps

    @staticmethod
    def latlon_deg(r_pcpf_m: np.ndarray) -> tuple[float, float]:
        lat, lon = latlon(r_pcpf_m)
        return float(np.degrees(lat)), float(np.degrees(lon))

    def tilt_deg(self) -> float:
        """Angle between the body x (thrust) axis and the local vertical [deg]."""
        d, root = self.data, self.index.root
        up = d.xpos[root] / np.linalg.norm(d.xpos[root])
        return float(frames.tilt_deg(d.xmat[root].reshape(3, 3)[:, 0], up))

    def pad_positions_pcpf_m(self) -> np.ndarray:
        """(n_pads, 3) pad contact-sphere centres, planet-fixed [m]."""
        return self.data.geom_xpos[self.index.pad_geoms].copy()

    def pad_velocities_pcpf_mps(self) -> np.ndarray:
        """(n_pads, 3) pad-centre velocities relative to the surface, planet-fixed [m/s]."""
        out = np.zeros((len(self.index.pad_geoms), 3))
        vel = np.zeros(6)
        for i, g in enumerate(self.index.pad_geoms):
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_GEOM, g, vel, 0)
            out[i] = vel[3:]
        return out

    def pad_touch_forces_N(self) -> np.ndarray:
        """Normal contact force seen by each pad's touch sensor [N]."""
        return self.data.sensordata[self.index.pad_touch_adr].copy()

    # ---- readouts for recorders (read-only; see mjlander.viz.recording) ---------------------------
    def pose_pcpf(self) -> tuple[np.ndarray, np.ndarray]:
        """Root-body origin [m] and attitude (w, x, y, z; body -> planet-fixed), from qpos."""
        q, a = self.data.qpos, self.index.root_qpos
        return q[a:a + 3].copy(), q[a + 3:a + 7].copy()

    def engine_forces_N(self) -> tuple[np.ndarray, np.ndarray]:
        """Each throttled engine's thrust (``engine_names`` order) and each jet's (``jet_names``
        order) [N]: MuJoCo's actuator_force (from the last step's forward pass) times the gear's
        length."""
        acts, gear = self._thrust_gear
        out = self.data.actuator_force[acts] * gear
        n = len(self.index.act_engines)
        return out[:n], out[n:]

    def jet_open_thrusts_N(self) -> np.ndarray:
        """Thrust [N] each jet gives while open (blowdown, and Eq. 60 noise on a jet commanded
        on), as the engine callback last wrote it to actuator_gainprm."""
        acts, gear = self._thrust_gear
        n = len(self.index.act_engines)
        return self.model.actuator_gainprm[acts[n:], 0] * gear[n:]

    @functools.cached_property
    def _thrust_gear(self) -> tuple[np.ndarray, np.ndarray]:
        """Throttled engines then jets: actuator ids and the length of each one's force gear."""
        acts = np.array(self.index.act_engines + self.index.act_jets)
        return acts, np.linalg.norm(self.model.actuator_gear[acts, :3], axis=1)

    def engine_force_body_N(self) -> np.ndarray:
        """Sum of the throttled engines' thrust on the vehicle, body components [N] (from the
        last forward pass' actuator_force; the engine sites' force axes)."""
        ix = self.index
        f = self.data.actuator_force[ix.act_engines] * np.linalg.norm(
            self.model.actuator_gear[ix.act_engines, :3], axis=1)
        return f @ ix.engine_axes_body

    def aero_force_pcpf_N(self) -> np.ndarray:
        """The drag the plant applies now (`mjlander.plant.atmosphere` model, evaluated in numpy at the
        CoM), planet-fixed [N]; zero without an atmosphere."""
        atm, aero = self.config.environment.atmosphere, self.config.vehicle.aero
        wind = self.wind_pcpf_mps()
        if self.gust_pcpf_mps.shape[1] > 1:
            wind = wind + atmosphere.interpolate(self.gust_pcpf_mps, atm.gust_sample_s, float(self.data.time))
        root = self.index.root
        com = self.data.subtree_com[root]
        v = self.data.cvel[root, 3:6]
        return atmosphere.drag_force(atm, aero, float(np.linalg.norm(com)) - self.planet.radius_m,
                                     v, wind)

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (name -> count), empty if none."""
        out = {}
        for name, w in mujoco.mjtWarning.__members__.items():
            if name != "mjNWARNING" and self.data.warning[int(w)].number:
                out[name] = int(self.data.warning[int(w)].number)
        return out



GEAR_LOCK_ARMATURE = 1e15  # [kg] on a locked DOF (`Physics.lock_dofs`)

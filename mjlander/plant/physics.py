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
import re
from typing import Iterator

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from mjlander_controllers.api import JetInfo, PlanetInfo, SensorPacket, TargetInfo, VehicleInfo
from mjlander_controllers import frames
from mjlander_controllers.frames import enu_basis

from mjlander.plant import atmosphere
from mjlander.plant import callbacks as cb
from mjlander.plant.gravity import SphericalHarmonicGravity, load_gravity
from mjlander.plant.model import GIMBAL_JOINTS, scenario_model, scenario_site
from mjlander.plant.terrain import GROUND_GROUP, Patch
from mjlander.plant.planets import PLANETS, Planet, latlon
from mjlander.scenario import INTEGRATORS, Scenario, keyed

# MuJoCo's integrator of each name a scenario may give (`mjlander.scenario.INTEGRATORS`)
MJ_INTEGRATORS = {name: getattr(mujoco.mjtIntegrator, f"mjINT_{name.upper()}") for name in INTEGRATORS}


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


class Physics:
    """One MuJoCo model and data for a scenario's vehicle and planet.

    Long on purpose: this is the one class that reads or writes MjModel/MjData (names to ids, the
    qpos/qvel slices, the pci/pcpf conversion at its boundary), so every readout is here and no
    other module slices MuJoCo's arrays. What is not about the model lives elsewhere: compiling it
    (`mjlander.plant.model`), the gravity field (`mjlander.plant.gravity.load_gravity`), the callbacks' context
    (`mjlander.plant.callbacks.write_context`), stepping policy (`mjlander.sim.stepping`)."""

    def __init__(self, scenario: Scenario, gravity: SphericalHarmonicGravity | None = None):
        self.scenario = scenario
        self.planet: Planet = PLANETS[scenario.environment.planet]
        env = scenario.environment
        self.rotation_radps = self.planet.rotation_radps if env.rotation else 0.0
        self.model, self.ground = scenario_model(scenario)
        self.data = mujoco.MjData(self.model)
        self.context = cb.Context(self.model, self.data)  # what the compiled callbacks read
        self.patch = Patch(self.model, self.data, self.ground) if self.ground.terrain else None
        with keyed(scenario, "environment.gravity_model"):
            self.gravity = gravity or load_gravity(env.gravity_model, env.degree, env.order,
                                                   self.planet, env.mu_m3ps2)
        with keyed(scenario, "vehicle.model"):  # a model without the named parts the plant reads
            self._find_names()
            self._configure(scenario)
        self.root_mass0_kg = float(self.model.body_mass[self.root])
        self._mass_fixed = float(sum(self.model.body_mass[b] for b in self.lander_bodies
                                     if b != self.root))
        self.root_inertia0_kgm2 = self.model.body_inertia[self.root].copy()
        self.jet_noise, self.jet_noise_t0_s = np.zeros((3, 0)), 0.0
        self.gust_pcpf_mps = np.zeros((3, 0))  # wind-gust samples, planet-fixed [m/s] (set_disturbances)
        self.engine_noise = np.zeros((len(self.act_engines), 0))
        self.gravity_c_nm = np.ascontiguousarray(self.gravity.c_nm, dtype=np.float64)
        self.gravity_s_nm = np.ascontiguousarray(self.gravity.s_nm, dtype=np.float64)
        self.gravity_j_n = self.gravity.j_unnormalized()
        # faults (mjlander.sim.faults): per-actuator thrust scale and a leak, read by the callbacks
        self.thrust_scale = np.ones(self.model.nu)
        self.leak_kgps = 0.0
        self.fault_changes = 0  # plant changes made by faults so far (a step in the energy)
        self._gear0 = self.model.actuator_gear.copy()
        self._dynprm0 = self.model.actuator_dynprm[:, 0].copy()
        self._lag_tau0_s = self.lag_tau_s.copy()
        self._ipos0 = self.model.body_ipos[self.root].copy()
        self._gimbal_dofs = [int(self.model.jnt_dofadr[self.model.actuator_trnid[a, 0]])
                             for a in self.act_gimbal]
        self._gimbal_armature = self.model.dof_armature[self._gimbal_dofs].copy()

    # ---- construction ----------------------------------------------------------------------
    def _find_names(self) -> None:
        m = self.model
        self.root = m.body("lander").id
        self.lander_bodies = [b for b in range(m.nbody) if m.body_rootid[b] == self.root]
        self.root_qpos = int(m.jnt_qposadr[m.body_jntadr[self.root]])
        self.root_dof = int(m.jnt_dofadr[m.body_jntadr[self.root]])
        self.ground_geoms = [m.geom(n).id for n in self.ground.geoms]
        self._ground_bits = [(int(m.geom_contype[g]), int(m.geom_conaffinity[g]))
                             for g in self.ground_geoms]
        self._ground_contact: bool | None = None  # as compiled: on, collision detection on
        self._ground_set = frozenset(self.ground_geoms)  # for the per-step contact scans
        self.rock_geoms = set(self.ground_geoms[1:]) if self.ground.terrain else set()
        self._quieted = 0  # disable bits set by quiet_pipeline
        self._actuation_off = False  # set by quiet_actuation
        self.engine_names = (["main_engine"] if _has(m, "actuator", "main_engine") else []) + sorted(
            (m.actuator(i).name for i in range(m.nu) if re.fullmatch(r"engine_\d+", m.actuator(i).name)),
            key=lambda n: int(n.split("_")[1]))
        if not self.engine_names:
            raise ValueError(f"vehicle '{self.scenario.vehicle.model}': no actuator 'main_engine' "
                             "or 'engine_N'")
        self.act_engines = [m.actuator(n).id for n in self.engine_names]
        self.act_main = self.act_engines[0]
        self.act_despin = m.actuator("despin").id if _has(m, "actuator", "despin") else None
        self.act_gimbal = [m.actuator(n).id for n in GIMBAL_JOINTS if _has(m, "actuator", n)]
        self.act_prop = m.actuator("propellant").id
        self._prop_adr = int(m.actuator_actadr[self.act_prop])
        self.jet_names = sorted(m.actuator(i).name for i in range(m.nu)
                                if m.actuator(i).name.startswith("jet_"))
        self.act_jets = [m.actuator(n).id for n in self.jet_names]
        self.pad_names = sorted(m.site(i).name for i in range(m.nsite)
                                if m.site(i).name.startswith("pad_"))
        self.pad_sites = [m.site(n).id for n in self.pad_names]
        self.pad_geoms = [m.geom(n).id for n in self.pad_names]
        self._pad_set = frozenset(self.pad_geoms)
        self.pad_touch_adr = [int(m.sensor_adr[m.sensor(f"{n}_touch").id]) for n in self.pad_names]
        self.jet_sites = [m.site(n).id for n in self.jet_names]
        self.self_collision = _self_collision(m, self.lander_bodies)
        self.struts = [m.joint(f"strut_{n.split('_')[1]}") for n in self.pad_names
                       if _has(m, "joint", f"strut_{n.split('_')[1]}")]
        self._strut_qpos = [int(j.qposadr[0]) for j in self.struts]
        self._reference_geometry()

    def _reference_geometry(self) -> None:
        """Pad and jet positions in the root body frame (origin = vehicle CoM), struts extended."""
        m = self.model
        scratch = mujoco.MjData(m)
        scratch.qpos[:] = m.qpos0
        scratch.qpos[self.root_qpos:self.root_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]
        mujoco.mj_kinematics(m, scratch)
        self.pad_points_body = scratch.geom_xpos[self.pad_geoms].copy()
        self.jet_points_body = scratch.site_xpos[self.jet_sites].copy()
        self.jet_axes_body = scratch.site_xmat[self.jet_sites].reshape(-1, 3, 3)[:, :, 2].copy()
        engine_sites = [int(m.actuator_trnid[a, 0]) for a in self.act_engines]
        self._site_rot_body = {a: scratch.site_xmat[s].reshape(3, 3).copy() for a, s in
                               zip(self.act_engines, engine_sites)}
        self.engine_points_body = scratch.site_xpos[engine_sites].copy()
        self.engine_axes_body = scratch.site_xmat[engine_sites].reshape(-1, 3, 3)[:, :, 2].copy()
        radius = m.geom_size[self.pad_geoms, 0]
        # deepest pad point below the CoM, an upper bound on how far the pads reach [m]
        self.pad_depth_m = float(np.max(np.linalg.norm(self.pad_points_body, axis=1) + radius))
        touching = [g for g in range(m.ngeom) if m.geom_bodyid[g] in self.lander_bodies
                    and (m.geom_contype[g] or m.geom_conaffinity[g])]
        stroke = max((abs(r) for j in self.struts for r in j.range), default=0.0)
        self._bounding_radius = float(max(np.linalg.norm(scratch.geom_xpos[g]) + m.geom_rbound[g]
                                          for g in touching)) + stroke

    def _configure(self, sc: Scenario) -> None:
        m = self.model
        m.opt.timestep = sc.sim.timestep_s
        m.opt.integrator = MJ_INTEGRATORS[sc.sim.integrator]
        veh = sc.vehicle
        # First-order lags: 'filterexact' integrates them exactly under Euler, but is only first
        # order under RK4, where 'filter' (integrated by RK4 itself) is the accurate choice.
        dyn = mujoco.mjtDyn.mjDYN_FILTER if sc.sim.integrator == "RK4" else mujoco.mjtDyn.mjDYN_FILTEREXACT
        # vehicle.toml is the one source of these constants (the MJCF leaves them out); the
        # callbacks rewrite each thrust at every stage (blowdown, noise, an empty tank)
        for a, tau, thrust in [(a, veh.main_engine.time_constant_s, veh.main_engine.thrust_N)
                               for a in self.act_engines] + [
                (a, veh.jets.valve_time_constant_s, veh.jets.thrust0_N) for a in self.act_jets]:
            m.actuator_dyntype[a] = dyn
            m.actuator_dynprm[a, 0] = tau
            m.actuator_gainprm[a, 0] = thrust
        if self.act_despin is not None:  # torque about body x [N m] = gain x filtered command
            m.actuator_dyntype[self.act_despin] = dyn
            m.actuator_dynprm[self.act_despin, 0] = veh.despin.time_constant_s
            m.actuator_gainprm[self.act_despin, 0] = veh.despin.torque_Nm
        elif veh.despin.torque_Nm > 0.0:
            raise ValueError(f"vehicle '{veh.model}': vehicle.despin.torque_Nm given, but the model "
                             "has no actuator 'despin'")
        lim = veh.main_engine.gimbal_limit_rad
        for a in self.act_gimbal:  # MuJoCo clamps the command to this range
            m.actuator_ctrlrange[a] = (-lim, lim)
            m.actuator_ctrllimited[a] = 1
        # multi-rate stepping: every first-order lag is advanced in closed form by the callbacks
        # (FLAG_STEP_MEANS); MuJoCo holds its activation (user dynamics without a callback)
        self.lag_state = np.zeros(m.nu)  # lag state at the start of the next step
        self.lag_tau_s = np.zeros(m.nu)  # its time constant [s]; 0: not a closed-form lag
        self.lag_a, self.lag_b = np.zeros(m.nu), np.zeros(m.nu)  # its profile over a step
        if sc.sim.stepping == "multirate":
            lags = np.isin(m.actuator_dyntype, (int(mujoco.mjtDyn.mjDYN_FILTER),
                                                 int(mujoco.mjtDyn.mjDYN_FILTEREXACT)))
            self.lag_tau_s[lags] = m.actuator_dynprm[lags, 0]
            m.actuator_dyntype[lags] = mujoco.mjtDyn.mjDYN_USER
        self.strut_dofs = [int(j.dofadr[0]) for j in self.struts]
        self._strut_armature = m.dof_armature[self.strut_dofs].copy()

    def vehicle_info(self) -> VehicleInfo:
        """Static description handed to flight software at reset (from the model, not the paper)."""
        m, veh = self.model, self.scenario.vehicle
        jets = tuple(JetInfo(name, tuple(pos.tolist()), tuple(np.round(axis, 12).tolist()))
                     for name, pos, axis in zip(self.jet_names, self.jet_points_body, self.jet_axes_body))
        pads = tuple(tuple(p.tolist()) for p in self.pad_points_body)
        engines = tuple(JetInfo(name, tuple(pos.tolist()), tuple(np.round(axis, 12).tolist()))
                        for name, pos, axis in zip(self.engine_names, self.engine_points_body,
                                                   self.engine_axes_body))
        planet = PlanetInfo(self.planet.name, self.gravity.mu, self.planet.radius_m, self.rotation_radps)
        return VehicleInfo(
            name=veh.model, mass0_kg=float(m.body_subtreemass[self.root]),
            inertia0_body_kgm2=tuple(self.composite_inertia_body_kgm2().tolist()),
            main_thrust_N=veh.main_engine.thrust_N,
            main_exhaust_velocity_mps=veh.main_engine.exhaust_velocity_mps,
            jet_thrust0_N=veh.jets.thrust0_N, jet_blowdown_time_s=veh.jets.blowdown_time_s,
            jet_exhaust_velocity_mps=veh.jets.exhaust_velocity_mps, jets=jets,
            gimbal_limit_rad=veh.main_engine.gimbal_limit_rad, pads_body_m=pads, planet=planet,
            engines=engines,
            despin_torque_Nm=veh.despin.torque_Nm if self.act_despin is not None else 0.0,
            target=self._target_info(),
            instruments={name: dataclasses.asdict(spec)
                         for name, spec in self.scenario.sensors.instruments().items()})

    def _target_info(self) -> TargetInfo | None:
        site = self.scenario.target
        if site is None:
            return None
        return TargetInfo(site.name, math.radians(site.latitude_deg),
                          math.radians(site.longitude_deg),
                          tuple(site.aim_point_pcpf_m(self.planet.radius_m).tolist()), site.height_m)

    def pad_ground_gaps_m(self) -> np.ndarray:
        """Distance [m] from each pad's lowest point to the ground along the ground normal (a ray
        from the pad centre; inf where the ray misses)."""
        groups = np.zeros(6, np.uint8)
        groups[GROUND_GROUP] = 1
        hit = np.array([-1], np.int32)
        out = np.empty(len(self.pad_geoms))
        for i, (g, p) in enumerate(zip(self.pad_geoms, self.pad_positions_pcpf_m())):
            dist = mujoco.mj_ray(self.model, self.data, p, -self.ground_normal_pcpf(p), groups, 1,
                                 self.model.geom_bodyid[g], hit)
            out[i] = dist - self.model.geom_size[g, 0] if dist >= 0 else np.inf
        return out

    def strut_limit_m(self) -> float:
        """End stop of the struts' compression [m] (0 for rigid legs)."""
        return float(max((j.range[1] for j in self.struts), default=0.0))

    def com_position_pcpf_m(self) -> np.ndarray:
        """Centre of mass of the whole vehicle, planet-fixed [m]."""
        return self.data.subtree_com[self.root].copy()

    def ground_normal_pcpf(self, point_pcpf_m: np.ndarray) -> np.ndarray:
        """Upward unit normal of the ground under a point: the slope's, else the local vertical."""
        if self.ground.normal_pcpf is not None:
            return self.ground.normal_pcpf
        return point_pcpf_m / np.linalg.norm(point_pcpf_m)

    def strut_strokes_m(self) -> np.ndarray:
        """Compression of each landing-gear strut [m] (positive: the foot pushed up)."""
        return self.data.qpos[self._strut_qpos].copy()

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
                                                              len(self.act_engines))):
            if arr.dtype != np.float64 or not arr.flags.c_contiguous or arr.shape[0] != rows:
                raise ValueError(f"{name} samples must be a C-contiguous float64 array of {rows} rows")
        self.gust_pcpf_mps, self.engine_noise = gust_pcpf_mps, engine_noise

    def site_enu_basis(self) -> np.ndarray:
        """Rows east, north, up at the initial state's site (planet-fixed components)."""
        lat, lon = scenario_site(self.scenario)
        return enu_basis(np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)]))

    def wind_pcpf_mps(self) -> np.ndarray:
        """Steady wind of the atmosphere at the initial site, planet-fixed components [m/s]."""
        return self.site_enu_basis().T @ np.asarray(self.scenario.environment.atmosphere.wind_enu_mps)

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

    # ---- stepping (driven by mjlander.sim.stepping) -------------------------------------------------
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
        first stage of each step prepares it, see
        `mjlander.plant.callbacks.kernels._prepare_step`). Under
        multi-rate stepping step the plant through this only: a bare ``mj_step`` would leave the
        first-order lags' activations where they are."""
        self.context.step(self.model, n)

    def lock_gear(self, locked: bool) -> None:
        """Hold the landing-gear struts rigid or release them. Locked, each strut DOF carries an
        armature of GEAR_LOCK_ARMATURE: its acceleration under the loads of a flight (a foot's weight
        under thrust, ~10 N) is ~1e-14 m/s^2, so the feet ride with the hull and the struts' stiffness no longer bounds the
        step; their velocity is zeroed (lock them at rest). Released, the state goes on unchanged."""
        self.model.dof_armature[self.strut_dofs] = GEAR_LOCK_ARMATURE if locked else self._strut_armature
        if locked:
            self.data.qvel[self.strut_dofs] = 0.0

    def quiet_pipeline(self, quiet: bool) -> None:
        """Switch off (True) the parts of MuJoCo's pipeline that cannot act in coarse flight, far
        from the ground with the gear locked (`mjlander.sim.stepping.Stepper`), or back on, exactly as
        they were (False): the sensors (the pads' touch sensors, which read nothing without
        contact, are read only near the ground) and, where no constraint can act (no
        self-collision, no equality, no limited joint or tendon but the locked struts), the
        constraint stage. The numbers of a step do not change (bit for bit, tests/test_stepping.py)."""
        opt = self.model.opt
        if quiet:
            self._quieted = self._quiet_bits & ~opt.disableflags
            opt.disableflags |= self._quieted
        else:
            self.quiet_actuation(False)
            opt.disableflags &= ~self._quieted
            self._quieted = 0

    def quiet_actuation(self, idle: bool) -> None:
        """Switch MuJoCo's actuation stage off while no actuator can act (`actuation_idle`: a
        coast), or back on. Off, no actuator force is computed and no activation integrated; idle,
        every one of them is zero either way, so the numbers do not change (bit for bit)."""
        bit = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        if idle == self._actuation_off or (idle and self.model.opt.disableflags & bit):
            return
        self._actuation_off = idle
        if idle:
            self.model.opt.disableflags |= bit
        else:
            self.model.opt.disableflags &= ~bit

    def actuation_idle(self) -> bool:
        """Can no actuator act until the controls change? Every control and every first-order lag
        (state and activation) zero, so no thrust and no mass flow; no leak; and no servo (a
        biased actuator pushes its joint at zero control). Under multi-rate stepping only."""
        d = self.data
        return (self._no_servo and self.leak_kgps == 0.0 and not self.lag_state.any()
                and not d.ctrl[self._acting].any() and not d.act[self._acting_act].any())

    @functools.cached_property
    def _acting(self) -> list[int]:
        """Every actuator but the propellant integrator (whose control the callbacks write)."""
        return [a for a in range(self.model.nu) if a != self.act_prop]

    @functools.cached_property
    def _acting_act(self) -> list[int]:
        m = self.model
        return [int(m.actuator_actadr[a]) for a in self._acting if m.actuator_actadr[a] >= 0]

    @functools.cached_property
    def _no_servo(self) -> bool:
        return not (self.model.actuator_biastype != int(mujoco.mjtBias.mjBIAS_NONE)).any()

    @functools.cached_property
    def _quiet_bits(self) -> int:
        m = self.model
        struts = {int(j.id) for j in self.struts}
        limited = [j for j in range(m.njnt) if m.jnt_limited[j] and j not in struts]
        bits = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        if not (self.self_collision or m.neq or limited or (m.ntendon and m.tendon_limited.any())):
            bits |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        return bits

    # ---- faults (scheduled by mjlander.sim.faults) --------------------------------------------------
    def set_thrust_scale(self, actuators: list[int], scale: float) -> None:
        """Thrust (and its mass flow) of these engines or jets times ``scale`` from now."""
        self.thrust_scale[actuators] = scale
        self.context.write_faults(self)

    def set_leak(self, kgps: float) -> None:
        """An extra propellant flow [kg/s] that gives no thrust (a leak), while the tank holds."""
        self.leak_kgps = float(kgps)
        self.context.write_faults(self)

    def set_lag_time_constant(self, actuators: list[int], tau_s: float | None) -> None:
        """First-order lag time constant of these actuators [s] (None: back to the vehicle's)."""
        for a in actuators:
            self.model.actuator_dynprm[a, 0] = self._dynprm0[a] if tau_s is None else tau_s
            if self._lag_tau0_s[a] > 0.0:  # multi-rate: advanced in closed form by the callbacks
                self.lag_tau_s[a] = self._lag_tau0_s[a] if tau_s is None else tau_s

    def set_thrust_rotation(self, actuators: list[int], rotvec_body: np.ndarray) -> None:
        """Turn these engines' thrust axes by a rotation vector in body axes [rad] (zero: back)."""
        turn = Rotation.from_rotvec(rotvec_body).as_matrix()
        for a in actuators:
            site = self._site_rot_body[a]  # site axes in body axes, gimbal at zero
            self.model.actuator_gear[a, :3] = site.T @ turn @ site @ self._gear0[a, :3]

    def lock_gimbal(self, locked: bool) -> None:
        """Hold the gimbal hinges at their angles (the lock of `lock_gear`) or release them."""
        dofs = self._gimbal_dofs
        self.model.dof_armature[dofs] = GEAR_LOCK_ARMATURE if locked else self._gimbal_armature
        if locked:
            self.data.qvel[dofs] = 0.0

    def set_com_offset(self, offset_body_m: np.ndarray) -> None:
        """Move the vehicle's centre of mass by an offset in body axes [m] (zero: back): the root
        body's own CoM moves by offset x (vehicle mass / root mass) at this instant."""
        m = self.model
        scale = m.body_subtreemass[self.root] / m.body_mass[self.root]
        m.body_ipos[self.root] = self._ipos0 + scale * np.asarray(offset_body_m, float)
        m.body_sameframe[self.root] = 0  # MuJoCo skips body_ipos for a body flagged "same frame"

    def gimbal_angles_rad(self) -> np.ndarray:
        """The gimbal hinges' angles [rad] (``GIMBAL_JOINTS`` order; empty without a gimbal)."""
        return self.data.qpos[[int(self.model.jnt_qposadr[self.model.actuator_trnid[a, 0]])
                               for a in self.act_gimbal]].copy()

    def bounding_radius_m(self) -> float:
        """Radius of a sphere about the CoM holding every lander geom that can touch the ground
        (any attitude, struts within their range) [m]."""
        return self._bounding_radius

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
        m.body_mass[self.root] = self.root_mass0_kg
        m.body_inertia[self.root] = self.root_inertia0_kgm2
        m.body_subtreemass[self.root] = sum(self.model.body_mass[b] for b in self.lander_bodies)
        d.time = t_s
        to_pcpf = self.pcpf_to_pci(t_s).T
        spin = np.array([0.0, 0.0, self.rotation_radps])
        r_f = to_pcpf @ np.asarray(r_pci_m, float)
        rot_f = Rotation.from_matrix(to_pcpf) * Rotation.from_quat(q_pci_wxyz, scalar_first=True)
        qa, da = self.root_qpos, self.root_dof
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
        d, qa, da = self.data, self.root_qpos, self.root_dof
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
        return self._mass_fixed + self.root_mass0_kg - min(self.propellant_used_kg(),
                                                    self.scenario.vehicle.propellant_kg)

    def propellant_used_kg(self) -> float:
        return float(self.data.act[self._prop_adr])

    def composite_inertia_body_kgm2(self) -> np.ndarray:
        """Principal-axis-frame diagonal of the lander's inertia about its CoM, body axes [kg m^2]."""
        m, d = self.model, self.data
        com = d.subtree_com[self.root]
        rot_root = d.xmat[self.root].reshape(3, 3)
        total = np.zeros((3, 3))
        for b in self.lander_bodies:
            rb = d.ximat[b].reshape(3, 3)
            inertia_w = rb @ np.diag(m.body_inertia[b]) @ rb.T
            off = d.xipos[b] - com
            total += inertia_w + m.body_mass[b] * (off @ off * np.eye(3) - np.outer(off, off))
        return np.diag(rot_root.T @ total @ rot_root).copy()

    # ---- named readouts (planet-fixed frame) --------------------------------------------------
    def position_pcpf_m(self) -> np.ndarray:
        return self.data.qpos[self.root_qpos:self.root_qpos + 3].copy()

    def velocity_pcpf_mps(self) -> np.ndarray:
        """Velocity of the vehicle CoM relative to the surface, planet-fixed components [m/s]."""
        return self.data.qvel[self.root_dof:self.root_dof + 3].copy()

    def altitude_m(self) -> float:
        """Height of the vehicle CoM above the reference sphere [m]."""
        x, y, z = self.data.qpos[self.root_qpos:self.root_qpos + 3].tolist()
        return math.sqrt(x * x + y * y + z * z) - self.planet.radius_m

    def speed_mps(self) -> float:
        """Speed of the vehicle CoM relative to the surface [m/s]."""
        x, y, z = self.data.qvel[self.root_dof:self.root_dof + 3].tolist()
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
        d = self.data
        up = d.xpos[self.root] / np.linalg.norm(d.xpos[self.root])
        return float(frames.tilt_deg(d.xmat[self.root].reshape(3, 3)[:, 0], up))

    def pad_positions_pcpf_m(self) -> np.ndarray:
        """(n_pads, 3) pad contact-sphere centres, planet-fixed [m]."""
        return self.data.geom_xpos[self.pad_geoms].copy()

    def pad_velocities_pcpf_mps(self) -> np.ndarray:
        """(n_pads, 3) pad-centre velocities relative to the surface, planet-fixed [m/s]."""
        out = np.zeros((len(self.pad_geoms), 3))
        vel = np.zeros(6)
        for i, g in enumerate(self.pad_geoms):
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_GEOM, g, vel, 0)
            out[i] = vel[3:]
        return out

    def set_ground_contact(self, enabled: bool) -> None:
        """Switch collision detection against the planet surface on or off. Far from the ground
        it finds nothing but still costs ~1.3 us a step (the planet sphere's bounding box holds
        the whole flight, and the broad phase runs over the lander's geoms regardless), so the
        loop switches it on only when the ground is within reach."""
        if enabled == self._ground_contact:
            return
        self._ground_contact = enabled
        for g, bits in zip(self.ground_geoms, self._ground_bits):
            self.model.geom_contype[g], self.model.geom_conaffinity[g] = bits if enabled else (0, 0)
        # when the lander's own geoms cannot collide with each other, without the ground there is
        # nothing to find: skip collision detection altogether (~1 us a step, measured)
        flag = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        if enabled or self.self_collision:
            self.model.opt.disableflags &= ~flag
        else:
            self.model.opt.disableflags |= flag

    def follow_terrain(self, reach_s: float) -> bool:
        """Load the planet terrain's patch (`mjlander.plant.terrain.Patch`) under the vehicle once a pad
        could come within ``terrain.load_altitude_m`` of the ground in ``reach_s``, and again
        whenever the CoM's sub-point is more than a quarter of the patch from its centre and
        nothing touches the ground. True when it moved."""
        patch = self.patch
        if patch is None:
            return False
        com = self.position_pcpf_m()
        if patch.centre is None:
            from mjlander.sim.stepping import near_ground  # local: stepping is the loop's policy module

            if not near_ground(self, reach_s, self.scenario.terrain.load_altitude_m)[0]:
                return False
        elif (np.linalg.norm(com / np.linalg.norm(com) - patch.centre) * self.planet.radius_m
              <= 0.5 * patch.half_m or self._touches_ground()):
            return False
        if not patch.load(com):
            return False
        self.ground = dataclasses.replace(self.ground, top_m=patch.top_m)
        self._ground_bits = patch.contact_bits()
        if self._ground_contact is not False:  # collision detection on: the new bits now
            for g, bits in zip(self.ground_geoms, self._ground_bits):
                self.model.geom_contype[g], self.model.geom_conaffinity[g] = bits
        mujoco.mj_kinematics(self.model, self.data)
        return True

    def _touches_ground(self) -> bool:
        d, ground = self.data, self._ground_set
        return any(int(d.contact.geom1[i]) in ground or int(d.contact.geom2[i]) in ground
                   for i in range(d.ncon))

    def rock_contacts(self) -> tuple[list[int], bool]:
        """Pads (their indices) and whether any other lander geom touch a rock now."""
        d, pads = self.data, self.pad_geoms
        out, hull = [], False
        for i in range(d.ncon if self.rock_geoms else 0):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            other = g2 if g1 in self.rock_geoms else g1 if g2 in self.rock_geoms else -1
            if other in pads:
                out.append(pads.index(other))
            elif other >= 0:
                hull = True
        return out, hull

    def pad_touch_forces_N(self) -> np.ndarray:
        """Normal contact force seen by each pad's touch sensor [N]."""
        return self.data.sensordata[self.pad_touch_adr].copy()

    def pad_clearance_m(self) -> float:
        """Lowest pad's height above the highest ground point (bottom of the pad sphere) [m]:
        a lower bound of the true clearance."""
        r = np.linalg.norm(self.pad_positions_pcpf_m(), axis=1)
        return float(r.min() - self.model.geom_size[self.pad_geoms[0], 0] - self.planet.radius_m
                     - self.ground.top_m)

    def hull_contact(self) -> bool:
        """True if any lander geom other than a pad touches the ground."""
        d = self.data
        pads, ground = self._pad_set, self._ground_set
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            other = g2 if g1 in ground else g1 if g2 in ground else -1
            if other >= 0 and other not in pads:
                return True
        return False

    # ---- readouts for recorders (read-only; see mjlander.viz.recording) ---------------------------
    def pose_pcpf(self) -> tuple[np.ndarray, np.ndarray]:
        """Root-body origin [m] and attitude (w, x, y, z; body -> planet-fixed), from qpos."""
        q, a = self.data.qpos, self.root_qpos
        return q[a:a + 3].copy(), q[a + 3:a + 7].copy()

    def engine_forces_N(self) -> tuple[np.ndarray, np.ndarray]:
        """Each throttled engine's thrust (``engine_names`` order) and each jet's (``jet_names``
        order) [N]: MuJoCo's actuator_force (from the last step's forward pass) times the gear's
        length."""
        acts, gear = self._thrust_gear
        out = self.data.actuator_force[acts] * gear
        n = len(self.act_engines)
        return out[:n], out[n:]

    def jet_open_thrusts_N(self) -> np.ndarray:
        """Thrust [N] each jet gives while open (blowdown, and Eq. 60 noise on a jet commanded
        on), as the engine callback last wrote it to actuator_gainprm."""
        acts, gear = self._thrust_gear
        n = len(self.act_engines)
        return self.model.actuator_gainprm[acts[n:], 0] * gear[n:]

    @functools.cached_property
    def _thrust_gear(self) -> tuple[np.ndarray, np.ndarray]:
        """Throttled engines then jets: actuator ids and the length of each one's force gear."""
        acts = np.array(self.act_engines + self.act_jets)
        return acts, np.linalg.norm(self.model.actuator_gear[acts, :3], axis=1)

    def engine_force_body_N(self) -> np.ndarray:
        """Sum of the throttled engines' thrust on the vehicle, body components [N] (from the
        last forward pass' actuator_force; the engine sites' force axes)."""
        f = self.data.actuator_force[self.act_engines] * np.linalg.norm(
            self.model.actuator_gear[self.act_engines, :3], axis=1)
        return f @ self.engine_axes_body

    def aero_force_pcpf_N(self) -> np.ndarray:
        """The drag the plant applies now (`mjlander.plant.atmosphere` model, evaluated in numpy at the
        CoM), planet-fixed [N]; zero without an atmosphere."""
        atm, aero = self.scenario.environment.atmosphere, self.scenario.vehicle.aero
        wind = self.wind_pcpf_mps()
        if self.gust_pcpf_mps.shape[1] > 1:
            wind = wind + atmosphere.interpolate(self.gust_pcpf_mps, atm.gust_sample_s, float(self.data.time))
        com = self.data.subtree_com[self.root]
        v = self.data.cvel[self.root, 3:6]
        return atmosphere.drag_force(atm, aero, float(np.linalg.norm(com)) - self.planet.radius_m,
                                     v, wind)

    def ground_contacts(self) -> list[tuple[int, np.ndarray, np.ndarray, float]]:
        """Contacts between the lander and the ground now: (lander geom id, point [m], unit normal
        of the force on the lander, normal force [N]), planet-fixed."""
        m, d = self.model, self.data
        n = d.ncon
        if n == 0:
            return []
        ground = getattr(self, "_ground_set", frozenset())
        con = d.contact
        geom1, geom2, frame, pos = con.geom1[:n], con.geom2[:n], con.frame[:n], con.pos[:n]
        out, force = [], np.zeros(6)
        for i in range(n):
            g1, g2 = int(geom1[i]), int(geom2[i])
            if (g1 in ground) == (g2 in ground):
                continue
            mujoco.mj_contactForce(m, d, i, force)
            # the frame's normal points from geom1 to geom2: the force pushes geom2 along it
            sign = 1.0 if g1 in ground else -1.0
            out.append((g2 if g1 in ground else g1, pos[i].copy(), sign * frame[i, :3],
                        float(force[0])))
        return out

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (name -> count), empty if none."""
        out = {}
        for name, w in mujoco.mjtWarning.__members__.items():
            if name != "mjNWARNING" and self.data.warning[int(w)].number:
                out[name] = int(self.data.warning[int(w)].number)
        return out


GEAR_LOCK_ARMATURE = 1e15  # [kg] on a locked strut DOF (Physics.lock_gear)


def _has(model: mujoco.MjModel, kind: str, name: str) -> bool:
    return mujoco.mj_name2id(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), name) >= 0


def _self_collision(m: mujoco.MjModel, bodies: list[int]) -> bool:
    """Could two of these bodies' geoms collide (MuJoCo's contype/conaffinity rule, parent-child
    pairs filtered)?"""
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies]
    for i, a in enumerate(geoms):
        for b in geoms[i + 1:]:
            ba, bb = m.geom_bodyid[a], m.geom_bodyid[b]
            if ba == bb or m.body_parentid[ba] == bb or m.body_parentid[bb] == ba:
                continue
            if (m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a]):
                return True
    return False

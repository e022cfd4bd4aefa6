"""The vehicle's MuJoCo model for a plant's values (`mjlander.plant.config.PlantConfig`): its scene
compiled with the terrain patch at the site, the gimbal and the struts removed where the vehicle
says so (`plant_model`), then its step, integrator and actuators set (`configure`). Imports MuJoCo
and nothing heavier, so that a model that does not compile is found before the simulator is
loaded."""

from __future__ import annotations

import mujoco
import numpy as np

from mjlander.plant import terrain as terrain_mod
from mjlander.paths import asset_path
from mjlander.plant.planets import PLANETS, Planet
from mjlander.plant.callbacks.slots import USERDATA_SLOTS
from mjlander.plant.config import PlantConfig
from mjlander.scenario import INTEGRATORS, Terrain, keyed
from mjlander.plant.terrain import Ground

GIMBAL_JOINTS = ("gimbal_y", "gimbal_z")
# MuJoCo's integrator of each name a scenario may give (`mjlander.scenario.INTEGRATORS`)
MJ_INTEGRATORS = {name: getattr(mujoco.mjtIntegrator, f"mjINT_{name.upper()}") for name in INTEGRATORS}


def plant_model(config: PlantConfig) -> tuple[mujoco.MjModel, Ground]:
    """`load_model` for the plant's vehicle, planet, gear, gimbal, terrain and site; a model that
    does not compile is a ScenarioError naming ``vehicle.model``."""
    veh = config.vehicle
    with keyed(config.source, "vehicle.model"):
        return load_model(veh.model, PLANETS[config.environment.planet],
                          gimbal=veh.main_engine.gimbal, rigid_gear=veh.landing_gear == "rigid",
                          terrain=config.terrain, site=config.site_rad)


def load_model(vehicle: str, planet: Planet, gimbal: bool = True, rigid_gear: bool = False,
               terrain: Terrain | None = None,
               site: tuple[float, float] = (0.0, 0.0)) -> tuple[mujoco.MjModel, Ground]:
    """Compile ``assets/<vehicle>/scene_<planet>.xml`` with the terrain patch at the site. Without
    ``gimbal`` the engine's hinges and servos are removed; with ``rigid_gear`` the struts are; the
    then jointless bodies fuse into the lander."""
    spec = mujoco.MjSpec.from_file(str(asset_path(vehicle, f"scene_{planet.name}.xml")))
    ground = terrain_mod.build(spec, terrain or Terrain(), planet, *site)
    removed = [n for n in GIMBAL_JOINTS if not gimbal and spec.joint(n) is not None] + [
        j.name for j in spec.joints if rigid_gear and j.name.startswith("strut_")]
    for name in removed:
        spec.delete(spec.joint(name))
        if spec.actuator(name) is not None:
            spec.delete(spec.actuator(name))
    if removed:
        n_left = sum(1 for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE)
        for key in spec.keys:  # keyframes: the free joint's pose, the remaining joints at zero
            key.qpos = list(key.qpos)[:7] + [0.0] * n_left
        spec.compiler.fusestatic = True
    spec.nuserdata += USERDATA_SLOTS  # the plant's context, after any the scene uses
    model = spec.compile()
    # MuJoCo takes the mass matrix of "simple" bodies (CoM at the frame origin, principal axes
    # along the frame) from constants computed at compile time (dof_M0); the lander's mass and
    # inertia change during the flight, so its rows must come from the current body_mass.
    model.body_simple[:] = 0
    model.dof_simplenum[:] = 0
    return model, ground


def configure(m: mujoco.MjModel, index, config: PlantConfig) -> np.ndarray:
    """Set a compiled model up for the plant's values: its step and integrator, and its actuators'
    constants from vehicle.toml (``index``: the model's `mjlander.plant.model_index.ModelIndex`).
    Returns each actuator's time constant [s] as a lag the callbacks advance in closed form (0:
    none, or not such a lag)."""
    m.opt.timestep = config.timestep_s
    m.opt.integrator = MJ_INTEGRATORS[config.integrator]
    veh = config.vehicle
    # First-order lags: 'filterexact' integrates them exactly under Euler, but is only first
    # order under RK4, where 'filter' (integrated by RK4 itself) is the accurate choice.
    dyn = mujoco.mjtDyn.mjDYN_FILTER if config.integrator == "RK4" else mujoco.mjtDyn.mjDYN_FILTEREXACT
    # vehicle.toml is the one source of these constants (the MJCF leaves them out); the
    # callbacks rewrite each thrust at every stage (blowdown, noise, an empty tank)
    for a, tau, thrust in [(a, veh.main_engine.time_constant_s, veh.main_engine.thrust_N)
                           for a in index.act_engines] + [
            (a, veh.jets.valve_time_constant_s, veh.jets.thrust0_N) for a in index.act_jets]:
        m.actuator_dyntype[a] = dyn
        m.actuator_dynprm[a, 0] = tau
        m.actuator_gainprm[a, 0] = thrust
    if index.act_despin is not None:  # torque about body x [N m] = gain x filtered command
        m.actuator_dyntype[index.act_despin] = dyn
        m.actuator_dynprm[index.act_despin, 0] = veh.despin.time_constant_s
        m.actuator_gainprm[index.act_despin, 0] = veh.despin.torque_Nm
    elif veh.despin.torque_Nm > 0.0:
        raise ValueError(f"vehicle '{veh.model}': vehicle.despin.torque_Nm given, but the model "
                         "has no actuator 'despin'")
    lim = veh.main_engine.gimbal_limit_rad
    for a in index.act_gimbal:  # MuJoCo clamps the command to this range
        m.actuator_ctrlrange[a] = (-lim, lim)
        m.actuator_ctrllimited[a] = 1
    # multi-rate stepping: every first-order lag is advanced in closed form by the callbacks
    # (FLAG_STEP_MEANS); MuJoCo holds its activation (user dynamics without a callback)
    lag_tau_s = np.zeros(m.nu)
    if config.multirate:
        lags = np.isin(m.actuator_dyntype, (int(mujoco.mjtDyn.mjDYN_FILTER),
                                             int(mujoco.mjtDyn.mjDYN_FILTEREXACT)))
        lag_tau_s[lags] = m.actuator_dynprm[lags, 0]
        m.actuator_dyntype[lags] = mujoco.mjtDyn.mjDYN_USER
    return lag_tau_s

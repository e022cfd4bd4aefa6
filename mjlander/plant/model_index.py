"""The lander's ids, addresses and reference geometry in a scenario's compiled model, read once by
name (`ModelIndex`): what the plant looks up in MjModel, so that no readout searches it again."""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import mujoco
import numpy as np

from mjlander.plant.model import GIMBAL_JOINTS
from mjlander.plant.terrain import Ground


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class ModelIndex:
    """Names to ids, addresses and the reference geometry of one compiled lander model, never
    written after `read_index`: `mjlander.plant.physics.Physics`'s ``index``
    (``physics.index.root``, ``physics.index.pad_geoms``)."""

    root: int  # the lander's root body (its origin: the vehicle's CoM)
    lander_bodies: list[int]  # every body of the lander's tree, the root's included
    root_qpos: int  # the root freejoint's qpos address
    root_dof: int  # ... and its dof address
    ground_geoms: list[int]  # the collision ground (`mjlander.plant.terrain.Ground.geoms`)
    ground_set: frozenset[int]  # the same, for the per-step contact scans
    rock_geoms: set[int]  # the terrain patch's rock geoms (empty without a planet terrain)
    engine_names: list[str]  # the throttled engines: main_engine, then engine_N by N
    act_engines: list[int]  # their actuators, the same order
    act_main: int  # the first of them
    act_despin: int | None  # the despin torque's actuator (None: the model has none)
    act_gimbal: list[int]  # the gimbal servos, GIMBAL_JOINTS order (empty without a gimbal)
    act_prop: int  # the propellant integrator
    prop_adr: int  # its act address
    jet_names: list[str]  # the side jets, by name
    act_jets: list[int]  # their actuators
    jet_sites: list[int]  # their sites
    pad_names: list[str]  # the landing pads, by name
    pad_sites: list[int]
    pad_geoms: list[int]
    pad_set: frozenset[int]
    pad_touch_adr: list[int]  # sensordata address of each pad's touch sensor
    self_collision: bool  # could two lander geoms collide (`_self_collision`)?
    struts: list  # the landing-gear strut joints (MjModel joint views), pad order; rigid: none
    strut_qpos: list[int]
    strut_dofs: list[int]
    gimbal_dofs: list[int]  # the gimbal hinges' dofs, GIMBAL_JOINTS order
    dof_armature0: np.ndarray  # every dof's armature as compiled (`Physics.lock_dofs`)
    root_mass0_kg: float  # the root body's mass at t = 0 (full tank) [kg]
    root_inertia0_kgm2: np.ndarray  # ... and its principal inertia [kg m^2]
    mass_fixed_kg: float  # the other lander bodies' mass [kg]
    # reference geometry: root body frame (origin = vehicle CoM), struts extended
    pad_points_body: np.ndarray  # (n_pads, 3) pad-sphere centres [m]
    jet_points_body: np.ndarray  # (n_jets, 3) jet sites [m]
    jet_axes_body: np.ndarray  # (n_jets, 3) their thrust axes (site z)
    engine_points_body: np.ndarray  # (n_engines, 3) engine sites [m], gimbal at zero
    engine_axes_body: np.ndarray  # (n_engines, 3) their thrust axes (site z)
    site_rot_body: dict[int, np.ndarray]  # engine actuator -> its site axes in body axes
    pad_depth_m: float  # deepest pad point below the CoM, an upper bound on the pads' reach [m]
    bounding_radius_m: float  # see `Physics.bounding_radius_m`
    hull_clearance_m: float  # `VehicleInfo.hull_clearance_m`
    tip_over_rad: float  # `VehicleInfo.tip_over_rad`


def read_index(m: mujoco.MjModel, ground: Ground, vehicle: str) -> dict[str, Any]:
    """The fields of `ModelIndex` from a compiled model of ``vehicle`` (named in the errors) and
    its ground; a ValueError or MuJoCo's KeyError for a part the plant needs that it lacks."""
    root = m.body("lander").id
    lander_bodies = [b for b in range(m.nbody) if m.body_rootid[b] == root]
    root_qpos = int(m.jnt_qposadr[m.body_jntadr[root]])
    ground_geoms = [m.geom(n).id for n in ground.geoms]
    engine_names = (["main_engine"] if _has(m, "actuator", "main_engine") else []) + sorted(
        (m.actuator(i).name for i in range(m.nu) if re.fullmatch(r"engine_\d+", m.actuator(i).name)),
        key=lambda n: int(n.split("_")[1]))
    if not engine_names:
        raise ValueError(f"vehicle '{vehicle}': no actuator 'main_engine' or 'engine_N'")
    act_engines = [m.actuator(n).id for n in engine_names]
    act_prop = m.actuator("propellant").id
    jet_names = sorted(m.actuator(i).name for i in range(m.nu)
                       if m.actuator(i).name.startswith("jet_"))
    jet_sites = [m.site(n).id for n in jet_names]
    pad_names = sorted(m.site(i).name for i in range(m.nsite) if m.site(i).name.startswith("pad_"))
    pad_geoms = [m.geom(n).id for n in pad_names]
    struts = [m.joint(f"strut_{n.split('_')[1]}") for n in pad_names
              if _has(m, "joint", f"strut_{n.split('_')[1]}")]
    act_gimbal = [m.actuator(n).id for n in GIMBAL_JOINTS if _has(m, "actuator", n)]
    return dict(
        root=root, lander_bodies=lander_bodies, root_qpos=root_qpos,
        root_dof=int(m.jnt_dofadr[m.body_jntadr[root]]),
        ground_geoms=ground_geoms, ground_set=frozenset(ground_geoms),
        rock_geoms=set(ground_geoms[1:]) if ground.terrain else set(),
        engine_names=engine_names, act_engines=act_engines, act_main=act_engines[0],
        act_despin=m.actuator("despin").id if _has(m, "actuator", "despin") else None,
        act_gimbal=act_gimbal, act_prop=act_prop, prop_adr=int(m.actuator_actadr[act_prop]),
        jet_names=jet_names, act_jets=[m.actuator(n).id for n in jet_names], jet_sites=jet_sites,
        pad_names=pad_names, pad_sites=[m.site(n).id for n in pad_names], pad_geoms=pad_geoms,
        pad_set=frozenset(pad_geoms),
        pad_touch_adr=[int(m.sensor_adr[m.sensor(f"{n}_touch").id]) for n in pad_names],
        self_collision=_self_collision(m, lander_bodies),
        struts=struts, strut_qpos=[int(j.qposadr[0]) for j in struts],
        strut_dofs=[int(j.dofadr[0]) for j in struts],
        gimbal_dofs=[int(m.jnt_dofadr[m.actuator_trnid[a, 0]]) for a in act_gimbal],
        dof_armature0=m.dof_armature.copy(),
        root_mass0_kg=float(m.body_mass[root]), root_inertia0_kgm2=m.body_inertia[root].copy(),
        mass_fixed_kg=float(sum(m.body_mass[b] for b in lander_bodies if b != root)),
        **_reference_geometry(m, root_qpos, lander_bodies, pad_geoms, jet_sites, act_engines,
                              struts))


def _reference_geometry(m: mujoco.MjModel, root_qpos: int, lander_bodies: list[int],
                        pad_geoms: list[int], jet_sites: list[int], act_engines: list[int],
                        struts: list) -> dict[str, Any]:
    """Pad and jet positions in the root body frame (origin = vehicle CoM), struts extended."""
    scratch = mujoco.MjData(m)
    scratch.qpos[:] = m.qpos0
    scratch.qpos[root_qpos:root_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]
    mujoco.mj_kinematics(m, scratch)
    engine_sites = [int(m.actuator_trnid[a, 0]) for a in act_engines]
    pad_points_body = scratch.geom_xpos[pad_geoms].copy()
    radius = m.geom_size[pad_geoms, 0]
    touching = [g for g in range(m.ngeom) if m.geom_bodyid[g] in lander_bodies
                and (m.geom_contype[g] or m.geom_conaffinity[g])]
    stroke = max((abs(r) for j in struts for r in j.range), default=0.0)
    return dict(
        pad_points_body=pad_points_body,
        jet_points_body=scratch.site_xpos[jet_sites].copy(),
        jet_axes_body=scratch.site_xmat[jet_sites].reshape(-1, 3, 3)[:, :, 2].copy(),
        engine_points_body=scratch.site_xpos[engine_sites].copy(),
        engine_axes_body=scratch.site_xmat[engine_sites].reshape(-1, 3, 3)[:, :, 2].copy(),
        site_rot_body={a: scratch.site_xmat[s].reshape(3, 3).copy()
                       for a, s in zip(act_engines, engine_sites)},
        pad_depth_m=float(np.max(np.linalg.norm(pad_points_body, axis=1) + radius)),
        bounding_radius_m=float(max(np.linalg.norm(scratch.geom_xpos[g]) + m.geom_rbound[g]
                                    for g in touching)) + stroke,
        **_gear_geometry(m, scratch, touching, pad_geoms))


def _gear_geometry(m: mujoco.MjModel, scratch: mujoco.MjData, touching: list[int],
                   pad_geoms: list[int]) -> dict[str, float]:
    """The hull's clearance over the pads' plane and the static tip-over angle (body x up): a
    sphere's lowest point is its centre less its radius, any other geom's its centre less its
    bounding radius (a lower bound on the clearance)."""
    foot = float(np.min(scratch.geom_xpos[pad_geoms, 0] - m.geom_size[pad_geoms, 0]))
    sphere = int(mujoco.mjtGeom.mjGEOM_SPHERE)
    low = [scratch.geom_xpos[g, 0] - (m.geom_size[g, 0] if m.geom_type[g] == sphere else m.geom_rbound[g])
           for g in touching if g not in pad_geoms]
    pads = scratch.geom_xpos[pad_geoms][:, 1:]
    ring = pads[np.argsort(np.arctan2(pads[:, 1], pads[:, 0]))]
    edges = [(a, b) for a, b in zip(ring, np.roll(ring, -1, axis=0))]
    d = min(abs(a[0] * b[1] - a[1] * b[0]) / float(np.linalg.norm(b - a)) for a, b in edges)
    return dict(hull_clearance_m=float(min(low) - foot) if low else 0.0,
                tip_over_rad=float(math.atan2(d, -foot)) if len(pads) >= 3 else 0.0)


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

"""One plant's context block (`mjlander.plant.callbacks`), the plant's side: `Context` holds the
slots and binds them to the plant's MjData; `write_context` fills them from a
`mjlander.plant.physics.Physics`."""

from __future__ import annotations

import weakref

import mujoco
import numpy as np

from mjlander.plant.callbacks.compiled import struct_offsets
from mjlander.plant.callbacks.slots import (FLAG_AERO, FLAG_GG, FLAG_JDOT, FLAG_NOISE,
                                            FLAG_STEP_MEANS, MARKER, MAX_ACT, MAX_BODIES,
                                            ROLE_NOISY_ENGINE, SCRATCH_LEN, USERDATA_SLOTS, F, I,
                                            N_F, N_I)


class Context:
    """The integer and float slots the callback reads for one plant (`mjlander.plant.physics.Physics`),
    bound to its MjData. It holds every array whose address a slot holds, so none is freed while
    the slots point at it; when it goes, its data is unbound."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        n = model.nuserdata
        if n < USERDATA_SLOTS:
            raise ValueError(f"the model reserves {n} userdata slots; the callbacks need "
                             f"{USERDATA_SLOTS} (`mjlander.plant.model.reserve_userdata`)")
        self.model, self.data = model, data
        self.ints = np.zeros(N_I, np.int64)
        self.floats = np.zeros(N_F, np.float64)
        self.scratch = np.zeros(SCRATCH_LEN, np.float64)
        self.head = data.userdata[n - USERDATA_SLOTS:].view(np.int64)
        self.kept: dict[int, np.ndarray] = {}  # slot -> the array whose address it holds
        weakref.finalize(self, _unbind, self.head)

    def bind(self) -> None:
        """From now the callback serves this plant's MjData (again after ``mj_resetData``, which
        zeroes ``userdata``)."""
        self.head[:] = (MARKER, self.data._address, self.ints.ctypes.data, self.floats.ctypes.data)

    def unbind(self) -> None:
        _unbind(self.head)

    @property
    def bound(self) -> bool:
        return int(self.head[0]) == MARKER and int(self.head[1]) == self.data._address

    def address(self, slot: int, array: np.ndarray) -> None:
        """Point integer slot ``slot`` at ``array`` (kept alive while it does)."""
        self.ints[slot] = array.ctypes.data
        self.kept[slot] = array

    def write_faults(self, ph) -> None:
        """The faults' thrust scale per actuator and leak flow (`mjlander.sim.faults`)."""
        self.floats[F.THRUST_SCALE:F.THRUST_SCALE + ph.model.nu] = ph.thrust_scale
        self.floats[F.LEAK] = ph.leak_kgps

    def write_jet_noise(self, samples: np.ndarray, t0_s: float) -> None:
        """Eq. (60) samples (channels, n), one every noise_sample_s from t0_s (used in place)."""
        self.address(I.NOISE, samples)
        self.ints[I.NOISE_N], self.ints[I.NOISE_CH] = samples.shape[1], samples.shape[0]
        self.write_jet_noise_start(t0_s)

    def write_jet_noise_start(self, t0_s: float) -> None:
        self.floats[F.NOISE_T0] = t0_s

    def write_integrator(self, integrator: int) -> None:
        """Integrator of the next steps (a mjtIntegrator): the stages each step calls back."""
        self.ints[I.STAGES] = _STAGES.get(integrator, 1)

    def write_step_length(self, timestep_s: float) -> None:
        self.floats[F.STEP_H] = timestep_s

    def step(self, model: mujoco.MjModel, n: int) -> None:
        """``mj_step(model, data, n)``, counting integrator stages while it steps (multi-rate: the
        first stage of each step prepares it, `mjlander.plant.callbacks.kernels._prepare_step`). A plain method, not a context
        manager: it runs at every step taken."""
        self.ints[I.STAGE] = 0
        try:
            mujoco.mj_step(model, self.data, n)
        finally:
            self.ints[I.STAGE] = -1


def _unbind(head: np.ndarray) -> None:
    head[:] = 0


_STAGES = {int(mujoco.mjtIntegrator.mjINT_RK4): 4}  # passive-callback calls per mj_step; others 1


def _write_aero(ph, ctx: Context) -> int:
    """Slots of the drag model and the engine noise; returns the flag bits they switch on."""
    d, config, ci, cf = ph.data, ph.config, ctx.ints, ctx.floats
    atm, aero, eng = config.environment.atmosphere, config.vehicle.aero, config.vehicle.main_engine
    ctx.address(I.ENG_NOISE, ph.engine_noise)
    ci[I.ENG_NOISE_N] = ph.engine_noise.shape[1]
    ci[I.ENG_NOISE_CH] = ph.engine_noise.shape[0]
    cf[F.ENG_NOISE_DT] = eng.noise_sample_s
    cf[F.ENG_NOISE_FRAC] = eng.noise_fraction
    if eng.noise_fraction > 0.0 and ph.engine_noise.shape[1] > 1:
        if len(ph.index.act_engines) > 8:
            raise ValueError("engine thrust noise supports at most 8 throttled engines")
        for k, a in enumerate(ph.index.act_engines):
            ci[I.ROLE + a] = ROLE_NOISY_ENGINE + k
    cda = aero.drag_coefficient * aero.reference_area_m2
    if atm.model == "none" or cda == 0.0:
        return 0
    ctx.address(I.GUST, ph.gust_pcpf_mps)
    ci[I.GUST_N] = ph.gust_pcpf_mps.shape[1]
    ci[I.XPOS] = d.xpos.ctypes.data
    ci[I.XMAT] = d.xmat.ctypes.data
    cf[F.RHO0] = atm.density0_kgpm3
    cf[F.HSCALE] = atm.scale_height_m
    cf[F.CDA] = cda
    cf[F.CP:F.CP + 3] = aero.center_of_pressure_body_m
    cf[F.WIND:F.WIND + 3] = ph.wind_pcpf_mps()
    cf[F.GUST_DT] = atm.gust_sample_s
    cf[F.SURFACE_R] = ph.planet.radius_m
    return FLAG_AERO


def write_context(ph) -> None:
    """Fill a `mjlander.plant.physics.Physics`'s context (``ph.context``) from its model, data,
    index, configured values and sample arrays."""
    m, d, ix, config, ctx = ph.model, ph.data, ph.index, ph.config, ph.context
    ci, cf = ctx.ints, ctx.floats
    ci[:] = 0
    ctx.kept.clear()
    ctx.address(I.SCRATCH, ctx.scratch)
    ci[I.TIME] = d._address + struct_offsets()["time"]
    ci[I.XIPOS] = d.xipos.ctypes.data
    ci[I.XFRC] = d.xfrc_applied.ctypes.data
    ci[I.ACT] = d.act.ctypes.data
    ci[I.NACT] = m.na
    ci[I.CTRL] = d.ctrl.ctypes.data
    ci[I.SUBCOM] = d.subtree_com.ctypes.data
    ci[I.BMASS] = m.body_mass.ctypes.data
    ci[I.GAINPRM] = m.actuator_gainprm.ctypes.data
    ci[I.BINERTIA] = m.body_inertia.ctypes.data
    ci[I.BSUBMASS] = m.body_subtreemass.ctypes.data
    ctx.address(I.GC, ph.gravity_c_nm)
    ctx.address(I.GS, ph.gravity_s_nm)
    ctx.address(I.GJ, ph.gravity_j_n)
    ci[I.GDEG] = ph.gravity.degree
    ci[I.GORD] = ph.gravity.order
    ci[I.GSTRIDE] = ph.gravity_c_nm.shape[0]
    ci[I.XIMAT] = d.ximat.ctypes.data
    ci[I.CVEL] = d.cvel.ctypes.data
    ci[I.ROOT] = ix.root
    ci[I.PROP_ACT] = ix.act_prop
    ctx.address(I.NOISE, ph.jet_noise)
    ci[I.NOISE_N] = ph.jet_noise.shape[1]
    ci[I.NOISE_CH] = ph.jet_noise.shape[0]
    veh = config.vehicle
    flags = FLAG_JDOT if veh.jdot_torque else 0
    flags |= FLAG_NOISE if (veh.jets.noise and ph.jet_noise.shape[1] > 1) else 0
    flags |= FLAG_GG if config.environment.gravity_gradient_torque else 0
    flags |= FLAG_STEP_MEANS if config.multirate else 0
    ci[I.FLAGS] = flags
    ci[I.STAGE] = -1
    ci[I.STAGES] = _STAGES.get(int(m.opt.integrator), 1)
    ctx.address(I.LAG, ph.lag_state)
    ctx.address(I.LAG_TAU, ph.lag_tau_s)
    ctx.address(I.LAG_A, ph.lag_a)
    ctx.address(I.LAG_B, ph.lag_b)
    if len(ix.lander_bodies) > MAX_BODIES or m.nu > MAX_ACT:
        raise ValueError("model too large for the callback context")
    ci[I.NBODY] = len(ix.lander_bodies)
    ci[I.BODIES:I.BODIES + len(ix.lander_bodies)] = ix.lander_bodies
    ci[I.NACTROLE] = m.nu
    roles = np.zeros(m.nu, np.int64)
    roles[ix.act_engines] = 1
    for a, ch in zip(ix.act_jets, ph.jet_noise_channels()):
        roles[a] = 10 + ch
    ci[I.ROLE:I.ROLE + m.nu] = roles
    ci[I.ACTADR:I.ACTADR + m.nu] = m.actuator_actadr
    cf[:] = 0.0
    cf[F.MU] = ph.gravity.mu
    cf[F.RREF] = ph.gravity.r_ref
    cf[F.MAIN_MASS0] = ix.root_mass0_kg
    cf[F.I0:F.I0 + 3] = ix.root_inertia0_kgm2
    cf[F.PROP_CAP] = veh.propellant_kg
    cf[F.MAIN_THRUST] = veh.main_engine.thrust_N
    cf[F.C_MAIN] = veh.main_engine.exhaust_velocity_mps
    cf[F.JET_F0] = veh.jets.thrust0_N
    cf[F.JET_T0] = 0.0
    cf[F.T_CAR] = veh.jets.blowdown_time_s
    cf[F.C_JET] = veh.jets.exhaust_velocity_mps
    cf[F.NOISE_DT] = veh.jets.noise_sample_s
    cf[F.NOISE_FRAC] = veh.jets.noise_fraction
    cf[F.NOISE_T0] = ph.jet_noise_t0_s
    cf[F.SPIN] = ph.rotation_radps
    cf[F.STEP_H] = m.opt.timestep
    ci[I.FLAGS] |= _write_aero(ph, ctx)
    ctx.write_faults(ph)

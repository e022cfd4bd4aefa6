"""Multi-rate stepping: coarse high-order steps in flight, the fine step with compliant gear near
the ground, and the guards that keep either from returning a silently wrong answer.

Far from the ground (`Stepper`): the landing-gear struts are locked (`lock_gear`), so their
stiffness does not bound the step, the pipeline stages that cannot act are off (`Quieting`), and
MuJoCo takes ``coarse_integrator`` steps of at most control_period_s / coarse_steps_per_period, cut
exactly at every switching edge of the tick (PWM on-times, engine on/off at ticks), so no edge is
rounded to a step. Every first-order lag (engine build-up, jet valves, gimbal input filters) is
advanced in closed form and enters each step through its exact mean over the step, and the Eq. (60)
jet noise and the engine thrust noise through their exact means over the step
(`mjlander.plant.callbacks.kernels._prepare_step`): the impulse of a lagged, noisy thrust over a
step does not depend on the step. Once the whole vehicle could come within `FINE_CLEARANCE_M` of
the ground within three ticks plus the gear's settling time (the slowest strut mode, five time
constants), the struts are released with the state unchanged and the run goes on at ``timestep_s``
with ``integrator``, edges still exact; within `FINE_CLEARANCE_M` of the pads (three ticks ahead)
one step at a time, reading the pad sensors. It does not switch back.

Guards: `check_stability` refuses, at load, a step beyond its integrator's stability limit for the
model's stiffest compliant element (strut springs and dampers, servo loops, first-order lags that
the integrator integrates), from each element's stiffness, damping and effective mass and the
integrator's own amplification matrix. `StateWatch` ends a run in ``error`` when a strut leaves its
range in flight by more than its soft end stop yields under the loads (`SoftStop`) or the energy
of a free flight rises.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np

from mjlander.plant.actuators import edge_times
from mjlander.plant.ground_contact import near_ground
from mjlander.scenario import Scenario, ScenarioError, SimSettings

FINE_CLEARANCE_M = 1.0  # [m] step one at a time, reading the pads, below this pad clearance
GROUND_CONTACT_MARGIN_M = 100.0  # [m] collision detection against the ground below this
SETTLE_TIME_CONSTANTS = 5.0  # the gear is released this many slowest-mode time constants early
ENERGY_TOLERANCE = 1e-9  # free flight: energy may rise by this fraction of |potential| + kinetic
EULER_MARGIN = 10.0  # ... and by this many times the Euler step's offset, h M g v (see StateWatch)
FREE_FORCE_N = 1e-6  # [N or N m] every actuator below this: free flight (a lag tail has decayed)
ENERGY_CHECK_S = 1.0  # [s] the free-flight energy is checked at most this often (simulated time)


# ---- stability guard --------------------------------------------------------------------------

@dataclass(frozen=True)
class Element:
    """A compliant element: m x'' + c x' + k x = 0 for one DOF (or a first-order lag, m = 0:
    c x' + k x = 0 with c = tau, k = 1)."""

    name: str
    mass: float  # effective mass or inertia of the DOF [kg or kg m^2]
    damping: float  # [N s/m or N m s/rad]
    stiffness: float  # [N/m or N m/rad]
    locked_in_flight: bool  # a strut: locked during coarse steps

    def matrix(self) -> np.ndarray:
        if self.mass == 0.0:
            return np.array([[-self.stiffness / self.damping]])
        return np.array([[0.0, 1.0], [-self.stiffness / self.mass, -self.damping / self.mass]])

    def describe(self) -> str:
        if self.mass == 0.0:
            return f"{self.name} (first-order lag, time constant {self.damping:g} s)"
        return (f"{self.name} (stiffness {self.stiffness:g}, damping {self.damping:g}, effective "
                f"mass {self.mass:.4g}: |lambda| up to {np.max(np.abs(np.linalg.eigvals(self.matrix()))):.4g} 1/s)")


def compliant_elements(physics, stepping: str) -> list[Element]:
    """Strut springs/dampers, joint servos (affine-bias actuators on a joint) and the first-order lags
    that the integrator itself integrates (fixed stepping with RK4: ``filter``)."""
    m = physics.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    out = []
    struts = {int(j.id) for j in physics.index.struts}
    servo_gain: dict[int, tuple[float, float]] = {}
    for a in range(m.nu):
        if (m.actuator_trntype[a] == int(mujoco.mjtTrn.mjTRN_JOINT) and m.actuator_biastype[a]
                == int(mujoco.mjtBias.mjBIAS_AFFINE) and m.actuator_biasprm[a, 1] < 0.0):
            j = int(m.actuator_trnid[a, 0])
            kp, kv = servo_gain.get(j, (0.0, 0.0))
            servo_gain[j] = (kp - m.actuator_biasprm[a, 1], kv - m.actuator_biasprm[a, 2])
        if (stepping == "fixed" and m.opt.integrator == int(mujoco.mjtIntegrator.mjINT_RK4)
                and m.actuator_dyntype[a] == int(mujoco.mjtDyn.mjDYN_FILTER)):
            out.append(Element(f"actuator {m.actuator(a).name}", 0.0, float(m.actuator_dynprm[a, 0]),
                               1.0, False))
    for j in range(m.njnt):
        if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)):
            continue
        dof = int(m.jnt_dofadr[j])
        kp, kv = servo_gain.get(j, (0.0, 0.0))
        k, c = float(m.jnt_stiffness[j]) + kp, float(m.dof_damping[dof]) + kv
        if k == 0.0 and c == 0.0:
            continue
        unit = np.zeros(m.nv)
        unit[dof] = 1.0
        minv = np.zeros(m.nv)
        mujoco.mj_solveM(m, d, minv.reshape(1, -1), unit.reshape(1, -1))
        out.append(Element(f"joint {m.joint(j).name}", 1.0 / minv[dof], c, k, j in struts))
    return out


def amplification(integrator: str, h: float, element: Element) -> float:
    """Spectral radius of one step of the integrator on the element's linear dynamics (<= 1:
    stable). RK4: the degree-4 Taylor polynomial of h A. Euler: MuJoCo's semi-implicit Euler with
    implicit damping, v' = v + h (-k x - c v) / (m + h c), x' = x + h v'; a first-order lag under
    Euler is integrated exactly ('filterexact')."""
    a = element.matrix()
    if integrator == "RK4":
        z = h * a
        p = np.eye(len(a)) + z @ (np.eye(len(a)) + z @ (np.eye(len(a)) / 2 + z @ (
            np.eye(len(a)) / 6 + z / 24)))
    elif element.mass == 0.0:
        return math.exp(-h / element.damping)
    else:
        mm, c, k = element.mass, element.damping, element.stiffness
        g = h / (mm + h * c)
        v_row = np.array([-k * g, 1.0 - c * g])  # (x, v) -> v'
        p = np.vstack([np.array([1.0, 0.0]) + h * v_row, v_row])  # x' = x + h v'

    return float(np.max(np.abs(np.linalg.eigvals(p))))


def stability_limit(integrator: str, element: Element, h_max: float = 10.0) -> float:
    """Largest step [s] up to which the integrator is stable on the element (bisection)."""
    lo, hi = 0.0, h_max
    if amplification(integrator, hi, element) <= 1.0 + 1e-12:
        return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if amplification(integrator, mid, element) <= 1.0 + 1e-12:
            lo = mid
        else:
            hi = mid
    return lo


def check_stability(physics, sc: Scenario) -> None:
    """Refuse (ScenarioError) a step of the scenario's beyond its integrator's stability limit for
    any compliant element of the plant it integrates: the fine step (or the fixed step) for all,
    the coarse step for the elements that stay compliant in flight."""
    sim, where = sc.sim, sc.source or sc.name
    steps = [("timestep_s", sim.integrator, sim.timestep_s, False)]
    if sim.stepping == "multirate":
        steps.append(("coarse_steps_per_period", sim.coarse_integrator,
                      sim.control_period_s / sim.coarse_steps_per_period, True))
    for key, integrator, h, in_flight in steps:
        for el in compliant_elements(physics, sim.stepping):
            if in_flight and el.locked_in_flight:
                continue
            if amplification(integrator, h, el) > 1.0 + 1e-12:
                limit = stability_limit(integrator, el)
                raise ScenarioError(
                    f"{where}: sim.{key}: a {h:g}-s {integrator} step exceeds the stability limit "
                    f"{limit:.4g} s of {el.describe()}")


def gear_settle_time_s(physics) -> float:
    """Five time constants of the slowest strut mode [s] (0 without struts)."""
    rates = [min(abs(np.linalg.eigvals(el.matrix()).real))
             for el in compliant_elements(physics, "multirate") if el.locked_in_flight]
    return SETTLE_TIME_CONSTANTS / min(rates) if rates else 0.0


# ---- what coarse flight switches off -------------------------------------------------------------

def lock_gear(physics, locked: bool) -> None:
    """Hold the landing-gear struts rigid or release them (`Physics.lock_dofs`). Locked, each strut
    DOF carries an armature of `mjlander.plant.physics.GEAR_LOCK_ARMATURE`: its acceleration under
    the loads of a flight (a foot's weight under thrust, ~10 N) is ~1e-14 m/s^2, so the feet ride
    with the hull and the struts' stiffness no longer bounds the step; their velocity is zeroed
    (lock them at rest). Released, the state goes on unchanged."""
    physics.lock_dofs(physics.index.strut_dofs, locked)


class Quieting:
    """The stages of MuJoCo's pipeline that one plant's coarse flight switches off, and back on
    exactly as they were (the bits it set are its state)."""

    def __init__(self, physics):
        self.physics = physics
        self._quieted = 0  # disable bits set by `pipeline`
        self._actuation_off = False  # set by `actuation`

    def pipeline(self, quiet: bool) -> None:
        """Switch off (True) the parts of MuJoCo's pipeline that cannot act in coarse flight, far
        from the ground with the gear locked (`Stepper`), or back on, exactly as they were
        (False): the sensors (the pads' touch sensors, which read nothing without contact, are
        read only near the ground) and, where no constraint can act (no self-collision, no
        equality, no limited joint or tendon but the locked struts), the constraint stage. The
        numbers of a step do not change (bit for bit, tests/sim/test_stepping.py)."""
        opt = self.physics.model.opt
        if quiet:
            self._quieted = self._quiet_bits & ~opt.disableflags
            opt.disableflags |= self._quieted
        else:
            self.actuation(False)
            opt.disableflags &= ~self._quieted
            self._quieted = 0

    def actuation(self, idle: bool) -> None:
        """Switch MuJoCo's actuation stage off while no actuator can act (`actuation_idle`: a
        coast), or back on. Off, no actuator force is computed and no activation integrated; idle,
        every one of them is zero either way, so the numbers do not change (bit for bit)."""
        opt = self.physics.model.opt
        bit = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        if idle == self._actuation_off or (idle and opt.disableflags & bit):
            return
        self._actuation_off = idle
        if idle:
            opt.disableflags |= bit
        else:
            opt.disableflags &= ~bit

    def actuation_idle(self) -> bool:
        """Can no actuator act until the controls change? Every control and every first-order lag
        (state and activation) zero, so no thrust and no mass flow; no leak; and no servo (a
        biased actuator pushes its joint at zero control). Under multi-rate stepping only."""
        ph = self.physics
        d = ph.data
        return (self._no_servo and ph.leak_kgps == 0.0 and not ph.lag_state.any()
                and not d.ctrl[self._acting].any() and not d.act[self._acting_act].any())

    @functools.cached_property
    def _acting(self) -> list[int]:
        """Every actuator but the propellant integrator (whose control the callbacks write)."""
        return [a for a in range(self.physics.model.nu) if a != self.physics.index.act_prop]

    @functools.cached_property
    def _acting_act(self) -> list[int]:
        m = self.physics.model
        return [int(m.actuator_actadr[a]) for a in self._acting if m.actuator_actadr[a] >= 0]

    @functools.cached_property
    def _no_servo(self) -> bool:
        return not (self.physics.model.actuator_biastype != int(mujoco.mjtBias.mjBIAS_NONE)).any()

    @functools.cached_property
    def _quiet_bits(self) -> int:
        ph = self.physics
        m = ph.model
        struts = {int(j.id) for j in ph.index.struts}
        limited = [j for j in range(m.njnt) if m.jnt_limited[j] and j not in struts]
        bits = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        if not (ph.index.self_collision or m.neq or limited or (m.ntendon and m.tendon_limited.any())):
            bits |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        return bits


# ---- the multi-rate stepper ---------------------------------------------------------------------

class Stepper:
    """Advances the plant through a tick, cut at its switching edges. Multi-rate stepping: coarse
    with the gear locked, then fine (see the module). The fixed reference (``sim.stepping =
    "fixed"``): fine from the start, the edges moved to whole steps."""

    def __init__(self, physics, sim: SimSettings, on_fine_step: Callable[[], bool],
                 on_coarse_step: Callable[[], None] | None = None):
        self.physics = physics
        self.sim = sim
        self.on_fine_step = on_fine_step  # after each one-at-a-time step; True at touchdown
        self.on_coarse_step = on_coarse_step  # given: coarse steps one at a time, this after each
        self.fixed = self.sim.stepping != "multirate"
        self.coarse = not self.fixed
        self.released_t_s: float | None = None  # when the gear was released
        self.steps = {"coarse": 0, "fine": 0}
        self.settle_s = 0.0 if self.fixed else gear_settle_time_s(physics)
        self.quieting = Quieting(physics)
        self.coarse_h = self.sim.control_period_s / self.sim.coarse_steps_per_period
        veh, ix = physics.config.vehicle, physics.index
        self._thrust_per_kg = (veh.main_engine.thrust_N * len(ix.act_engines)
                               + veh.jets.thrust0_N * len(ix.act_jets)) / physics.mass_kg()

    def start(self) -> None:
        """At the initial state, with the callbacks installed: coarse, gear locked."""
        if self.fixed:
            return
        ph = self.physics
        lock_gear(ph, True)
        ph.set_integration(self.sim.coarse_integrator, self.coarse_h)
        ph.set_ground_contact(False)
        self.quieting.pipeline(True)

    def advance(self, period_s: float, edges) -> bool:
        """Step through one tick of length period_s, applying each edge at its time. True at
        touchdown (one-at-a-time steps only)."""
        ph = self.physics
        if self.coarse and self._must_release(period_s):
            self.coarse, self.released_t_s = False, float(ph.data.time)
            self.quieting.pipeline(False)
            lock_gear(ph, False)
            ph.set_integration(self.sim.integrator, self.sim.timestep_s)
        one_by_one = False
        if self.coarse:  # a coast: MuJoCo's actuation stage off until a command or edge acts
            self.quieting.actuation(not edges and self.quieting.actuation_idle())
        else:
            contact, one_by_one = near_ground(ph, 3.0 * period_s, GROUND_CONTACT_MARGIN_M,
                                              FINE_CLEARANCE_M)
            ph.set_ground_contact(contact)
        if self.fixed:  # each edge at its nearest whole step, in the order given
            dt = self.sim.timestep_s
            at: dict[float, list] = {}
            for e in edges:
                at.setdefault(round(e.offset_s / dt) * dt, []).append(e)
            at.setdefault(round(period_s / dt) * dt, [])
            schedule = sorted(at.items())
        else:
            schedule = edge_times(edges, period_s)
        done = 0.0
        for offset, now in schedule:
            if self._segment(offset - done, one_by_one):
                return True
            done = offset
            for e in now:
                e.apply(ph)
        return False

    def _must_release(self, period_s: float) -> bool:
        """Could any part of the vehicle come within FINE_CLEARANCE_M of the ground within three
        ticks and the gear's settling time (speed and the largest acceleration allowed for)?"""
        ph = self.physics
        horizon = 3.0 * period_s + self.settle_s
        altitude = ph.altitude_m()
        r = altitude + ph.planet.radius_m
        accel = ph.gravity.mu / (r * r) + self._thrust_per_kg
        reach = ph.speed_mps() * horizon + 0.5 * accel * horizon * horizon
        clearance = altitude - ph.bounding_radius_m() - ph.ground.top_m
        return clearance < FINE_CLEARANCE_M + reach

    def _segment(self, length_s: float, one_by_one: bool) -> bool:
        """Step over length_s with no edge inside it."""
        if length_s <= 0.0:
            return False
        ph = self.physics
        if self.coarse:
            n = max(1, math.ceil(length_s / self.coarse_h - 1e-9))
            ph.set_timestep(length_s / n)
            if self.on_coarse_step is None:
                ph.step(n)
            else:  # the same steps (one call or n: the same arithmetic), a listener after each
                for _ in range(n):
                    ph.step(1)
                    self.on_coarse_step()
            self.steps["coarse"] += n
            return False
        dt = self.sim.timestep_s
        n = math.floor(length_s / dt + 1e-9)
        rest = length_s - n * dt
        if one_by_one:
            for _ in range(n):
                ph.step(1)
                self.steps["fine"] += 1
                if self.on_fine_step():
                    return True
        elif n:
            ph.step(n)
            self.steps["fine"] += n
        if rest > 1e-9 * dt:  # the step cut at the edge
            ph.set_timestep(rest)
            ph.step(1)
            self.steps["fine"] += 1
            done = one_by_one and self.on_fine_step()
            ph.set_timestep(dt)
            return done
        return False

    def report(self) -> dict:
        """Steps taken in flight and when the gear was released (None: never)."""
        return {**self.steps, "released_t_s": self.released_t_s}


# ---- run-time guards ----------------------------------------------------------------------------

@dataclass(frozen=True)
class SoftStop:
    """How far MuJoCo's soft joint limit lets a strut past its range under a load.

    Past the limit by r, MuJoCo's constraint gives the constraint-space acceleration
    a1 = (1 - d) a0 - d (b v + k r) (MuJoCo's "Solver parameters": a0 the unconstrained
    acceleration into the stop, v the speed into it, d the impedance of ``solimp``), with, for
    ``solref = (timeconst, dampratio)``, b = 2 / (dmax timeconst) and k = d / (dmax timeconst
    dampratio)^2, timeconst at least twice the step (MuJoCo's ``refsafe``); a negative solref gives
    k and b directly. Beyond solimp's width d = dmax, and the stop is the oscillator
    r'' + beta r' + kappa r = (1 - dmax) a0, kappa = dmax k, beta = dmax b."""

    width_m: float  # solimp width: the impedance reaches dmax this far past the limit [m]
    static_s2: float  # (1 - dmax) / kappa: steady deflection per m/s^2 of load [s^2]
    step_peak: float  # largest deflection of a step load over its steady one (1 for zeta >= 1)
    entry_s: float  # 1 / sqrt(kappa): a stop entered at speed v goes at most v / sqrt(kappa) in [s]

    @classmethod
    def of_joint(cls, model: mujoco.MjModel, joint: int, timestep_s: float) -> "SoftStop":
        solref, solimp = model.jnt_solref[joint], model.jnt_solimp[joint]
        dmax = float(min(max(solimp[1], 1e-4), 0.9999))  # MuJoCo's clamp of the impedance
        if solref[0] > 0.0:
            refsafe = not model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_REFSAFE)
            tc = max(float(solref[0]), 2.0 * timestep_s) if refsafe else float(solref[0])
            kappa, beta = 1.0 / (tc * float(solref[1])) ** 2, 2.0 / tc
        else:
            kappa, beta = -dmax * float(solref[0]), -dmax * float(solref[1])
        zeta = beta / (2.0 * math.sqrt(kappa))
        peak = 1.0 if zeta >= 1.0 else 1.0 + math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
        return cls(float(solimp[2]), (1.0 - dmax) / kappa, peak, 1.0 / math.sqrt(kappa))

    def allowance_m(self, load_mps2: float, speed_mps: float) -> float:
        """How far past the limit the stop may be [m] with this acceleration and speed into it:
        the width, the deflection of the load applied at once, and the overshoot of the speed."""
        return (self.width_m + self.step_peak * self.static_s2 * max(load_mps2, 0.0)
                + self.entry_s * max(speed_mps, 0.0))


class StateWatch:
    """Ends a run (`SimulationDiverged`) whose state leaves the physically possible: a strut past
    its range in flight by more than its soft stop allows under the loads of the moment (the
    strut's unconstrained acceleration and speed into the stop, `SoftStop`), or the energy of a
    free flight rising since the free flight began by more than ENERGY_TOLERANCE of its scale
    plus, under semi-implicit Euler, EULER_MARGIN times the offset its staggered velocity gives
    the energy (h M g v at speed v: 1.7 J/s of apparent rise in a lunar free fall at 1 ms, and a
    24-J step where RK4 hands over to Euler at 11 m/s; checked at ticks, at most every
    ENERGY_CHECK_S). A free flight: every actuator's force below FREE_FORCE_N, no atmosphere and
    no active constraint (a contact, or a strut on its stop: a soft constraint stores and returns
    energy that the integral does not count). An instability grows past both at once. A fault's
    leak (the mass falls) or step in the plant (`mjlander.sim.faults`) starts the free flight anew."""

    def __init__(self, physics, timestep_s: float, error: type[Exception]):
        self.physics, self.error = physics, error
        struts = physics.index.struts
        self.ranges = [(j.name, float(j.range[0]), float(j.range[1])) for j in struts]
        self.stops = [SoftStop.of_joint(physics.model, int(j.id), timestep_s) for j in struts]
        self.free_energy: tuple[float, float, float] | None = None  # energy, scale, Euler offset [J]
        self.checked_t = -math.inf
        self.fault_changes = 0  # physics.fault_changes when the free flight began
        self.air = physics.config.environment.atmosphere.model != "none"
        self.forces = [a for a in range(physics.model.nu) if a != physics.index.act_prop]
        self.stroke_qpos = [int(j.qposadr[0]) for j in struts]

    def check(self) -> None:
        """At a tick in flight."""
        ph = self.physics
        d = ph.data
        t = float(d.time)
        strokes = d.qpos[self.stroke_qpos].tolist()
        if any(not lo <= x <= hi for (_, lo, hi), x in zip(self.ranges, strokes)):
            self._check_stops(strokes)
        force = d.actuator_force.tolist()  # plain floats: numpy costs more on a dozen numbers
        if (self.air or d.nefc or any(abs(force[a]) >= FREE_FORCE_N for a in self.forces)
                or ph.leak_kgps > 0.0 or ph.fault_changes != self.fault_changes):
            self.free_energy = None  # a leak changes the mass; a fault's step, the energy
            self.fault_changes = ph.fault_changes
            return
        if t < self.checked_t + ENERGY_CHECK_S and self.free_energy is not None:
            return
        self.checked_t = t
        (energy, scale), offset = self.energy(), self.euler_offset()
        if self.free_energy is None:
            self.free_energy = (energy, scale, offset)
            return
        bound = ENERGY_TOLERANCE * scale + EULER_MARGIN * (offset + self.free_energy[2])
        if energy - self.free_energy[0] > bound:
            raise self.error(f"energy rose by {energy - self.free_energy[0]:.4g} J in free flight "
                             f"(bound {bound:.3g} J) at t = {t:.3f} s")

    def _check_stops(self, strokes: list[float]) -> None:
        """Some struts are past their range: an error where one is past by more than its soft stop
        allows under the loads now. The load each stop holds in the steady state is diag(A) times
        A^-1 a0 over the struts on their stops (a0: MuJoCo's unconstrained acceleration into each
        stop, qacc_smooth of the last forward pass; A: the struts' block of the inverse mass
        matrix, which couples stops through the hull; diag(A): MuJoCo's dof_invweight0 in the
        constraint's regularisation)."""
        ph = self.physics
        m, d = ph.model, ph.data
        past = [(k, 1.0 if x > self.ranges[k][2] else -1.0) for k, x in enumerate(strokes)
                if not self.ranges[k][1] <= x <= self.ranges[k][2]]
        dofs = [ph.index.strut_dofs[k] for k, _ in past]
        sign = np.array([s for _, s in past])  # into the stop: compression past hi, extension past lo
        unit = np.zeros((len(dofs), m.nv))
        unit[np.arange(len(dofs)), dofs] = 1.0
        minv = np.zeros_like(unit)
        mujoco.mj_solveM(m, d, minv, unit)
        a_block = minv[:, dofs] * np.outer(sign, sign)
        loads = m.dof_invweight0[dofs] * np.linalg.solve(a_block, sign * d.qacc_smooth[dofs])
        for (k, s), load, v in zip(past, loads.tolist(), (sign * d.qvel[dofs]).tolist()):
            name, lo, hi = self.ranges[k]
            x = strokes[k]
            allowance = self.stops[k].allowance_m(load, v)
            beyond = x - hi if s > 0 else lo - x
            if beyond > allowance:
                raise self.error(f"strut {name} stroke {x:.4g} m beyond its range [{lo:g}, {hi:g}] m "
                                 f"in flight at t = {float(d.time):.3f} s: {beyond * 1e3:.3g} mm past "
                                 f"its stop, where the stop's softness allows {allowance * 1e3:.3g} mm")

    def euler_offset(self) -> float:
        """h M g v under semi-implicit Euler (its velocity is half a step off), else 0 [J]."""
        ph = self.physics
        if ph.model.opt.integrator != int(mujoco.mjtIntegrator.mjINT_EULER):
            return 0.0
        r = ph.altitude_m() + ph.planet.radius_m
        return ph.model.opt.timestep * ph.mass_kg() * ph.gravity.mu / (r * r) * ph.speed_mps()

    def energy(self) -> tuple[float, float]:
        """The Jacobi integral of the vehicle in the planet-fixed frame [J]: kinetic energy relative
        to the frame plus spring energy, minus M U(CoM) (gravity acts on each body as m_b g(CoM))
        and the centrifugal potential; and its scale, |M U| + kinetic."""
        ph = self.physics
        m, d = ph.model, ph.data
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        body_mass, xipos = m.body_mass.tolist(), d.xipos.tolist()  # floats: a handful of bodies
        bodies = ph.index.lander_bodies
        mass = [body_mass[b] for b in bodies]
        potential = float(ph.gravity.potential(d.subtree_com[ph.index.root])) * sum(mass)
        centrifugal = 0.5 * ph.rotation_radps ** 2 * sum(
            mb * (xipos[b][0] ** 2 + xipos[b][1] ** 2) for mb, b in zip(mass, bodies))
        potential_pos, kinetic = d.energy.tolist()
        return kinetic + potential_pos - potential - centrifugal, abs(potential) + kinetic

"""Plant speed: a 377-s powered Peregrine flight with its jets switching, against the raw
``mj_step(nstep)`` floor of the same compiled model and step count, side by side in one process.

    python benchmarks/bench_plant.py [--integrator Euler|RK4] [--repeat 3]

Prints wall times and the ratio ours / floor (goal: <= 1.3 at the fixed stepping, Euler 1 ms),
at the control periods of Pontani 2023 Table 2: the phase-1 duty cycle 0.2 s, which covers almost
all of the 377 s, and the phase-2 duty cycle 0.05 s.
Also times the alternative the compiled callbacks replace: gravity in a Python ``mjcb_passive``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from mjlander_controllers.api import ActuatorCommand
from mjlander import scenario
from mjlander.sim.simulation import Simulation

FLIGHT_S = 377.0  # Pontani 2023 Table 3: mean time of flight


class JetExerciser:
    """Main engine on; every control period each axis gets a pulse whose width and sign vary, so
    jets open at the period start and close mid-period (two edges per firing jet)."""

    def reset(self, vehicle, control_period_s, seed):
        axes = vehicle.jet_torque_axes()
        self.n_jets = len(axes)
        self.period = control_period_s
        self.k = 0
        # the jets giving +/- torque about each body axis
        self.pairs = {(axis, sign): [j for j in range(self.n_jets) if np.argmax(np.abs(axes[j])) == axis
                                     and np.sign(axes[j, axis]) == sign]
                      for axis in range(3) for sign in (1.0, -1.0)}

    def step(self, t_s, sensors):
        self.k += 1
        on = [0.0] * self.n_jets
        sign = 1.0 if self.k % 2 else -1.0  # a +pulse then a -pulse of the same width
        for axis in range(3):
            width = self.period * (0.2 + 0.6 * (((self.k // 2) * (axis + 3)) % 7) / 7.0)
            for j in self.pairs[(axis, sign)]:
                on[j] = width
        return ActuatorCommand(main_throttle=1.0, jet_on_time_s=tuple(on))


def flight_scenario(integrator: str, control_period_s: float = 0.2) -> scenario.Scenario:
    sc = scenario.load("pontani2023")
    # thrust along the velocity (Psi = +90 deg) so the orbit rises and the flight lasts 377 s
    init = dataclasses.replace(sc.initial_state, euler_psi_theta_phi_deg=(90.0, 0.0, 0.0))
    return sc.with_overrides(initial_state=init, sim=dataclasses.replace(
        sc.sim, integrator=integrator, duration_s=FLIGHT_S, control_period_s=control_period_s,
        stepping="fixed"))  # every step one physics step: the overhead over mj_step's floor


def time_ours(sc) -> tuple[float, dict]:
    sim = Simulation(sc, controller=JetExerciser())
    t0 = time.perf_counter()
    report = sim.run().report
    return time.perf_counter() - t0, report


def time_floor(sc, nstep: int) -> float:
    """Same compiled model, no callbacks, controls zero: MuJoCo alone."""
    physics = Simulation(sc).physics
    m, d = physics.model, physics.data
    mujoco.mj_resetData(m, d)
    d.qpos[physics.index.root_qpos:physics.index.root_qpos + 3] = [1.753e6, 0.0, 0.0]
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep)
    return time.perf_counter() - t0


def time_python_passive(sc, nstep: int) -> float:
    """Gravity J2..J30 in a Python mjcb_passive (numpy), the design the compiled callbacks replace."""
    physics = Simulation(sc).physics
    m, d, grav, root = physics.model, physics.data, physics.gravity, physics.index.root
    mass = m.body_mass[physics.index.lander_bodies]

    def passive(model, data):
        g = grav.acceleration(data.subtree_com[root])
        data.xfrc_applied[physics.index.lander_bodies, :3] = mass[:, None] * g

    mujoco.mj_resetData(m, d)
    d.qpos[physics.index.root_qpos:physics.index.root_qpos + 3] = [1.753e6, 0.0, 0.0]
    saved = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(passive)
    try:
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep)
        return time.perf_counter() - t0
    finally:
        mujoco.set_mjcb_passive(saved)


def main() -> None:
    p = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    p.add_argument("--integrator", default="Euler", choices=["Euler", "RK4"])
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    periods = (0.2, 0.05)  # Pontani 2023 Table 2: duty cycles of phase 1 and phase 2
    scenarios = {cp: flight_scenario(args.integrator, cp) for cp in periods}
    sc = scenarios[periods[0]]
    nstep = int(round(FLIGHT_S / sc.sim.timestep_s))

    t0 = time.perf_counter()
    warm = Simulation(sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=0.4)),
                      controller=JetExerciser())
    warm.run()
    print(f"first short run in this process: {time.perf_counter() - t0:.2f} s")

    ours = {cp: [] for cp in periods}
    floors = []
    for _ in range(args.repeat):  # interleaved, so machine noise hits every case alike
        floors.append(time_floor(sc, nstep))
        for cp in periods:
            wall, report = time_ours(scenarios[cp])
            assert report["outcome"] == "timeout", report["outcome"]
            assert abs(report["sim_time_s"] - FLIGHT_S) < 1e-6
            ours[cp].append(wall)
    py_steps = nstep // 20
    py = time_python_passive(sc, py_steps) * nstep / py_steps

    best_floor = min(floors)
    print(f"model: peregrine over the Moon, {args.integrator} {sc.sim.timestep_s * 1e3:g} ms, "
          f"{nstep} steps, {warm.physics.model.nu} actuators, LP165P zonal degree 30")
    print(f"propellant used {report['propellant_used_kg']:.1f} kg, "
          f"final altitude {np.linalg.norm(report['final_state']['r_pci_m']) - 1.738e6:.0f} m")
    print(f"{'case':<58}{'best [s]':>9}{'us/step':>9}{'x floor':>9}")
    rows = [("raw mj_step(nstep) floor, same model, no callbacks", best_floor)]
    rows += [(f"mjlander run, jets switching, control period {cp:g} s", min(ours[cp])) for cp in periods]
    rows += [("gravity alone in a Python mjcb_passive (extrapolated)", py)]
    for name, wall in rows:
        print(f"{name:<58}{wall:>9.2f}{wall / nstep * 1e6:>9.2f}{wall / best_floor:>9.2f}")
    print("all runs [s]: floor " + " ".join(f"{w:.2f}" for w in floors) + "; "
          + "; ".join(f"{cp:g} s: " + " ".join(f"{w:.2f}" for w in ours[cp]) for cp in periods))


if __name__ == "__main__":
    main()

"""Plant speed: a 377-s powered Peregrine flight with its jets switching, against the raw
``mj_step(nstep)`` floor of the same compiled model and step count, side by side in one process.

    python benchmarks/bench_plant.py [--integrator Euler|RK4] [--repeat 3]

Prints wall times and the ratio ours / floor (goal: <= 1.3 at the default setting, Euler 1 ms).
Also times the alternative the compiled callbacks replace: gravity in a Python ``mjcb_passive``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from controllers.api import ActuatorCommand
from mjlander import scenario
from mjlander.sim import Simulation

FLIGHT_S = 377.0  # Pontani 2023 Table 3: mean time of flight


class JetExerciser:
    """Main engine on; every control period each axis gets a pulse whose width and sign vary, so
    jets open at the period start and close mid-period (two edges per firing jet)."""

    def reset(self, vehicle, control_period_s, seed):
        self.axes = vehicle.jet_torque_axes()
        self.period = control_period_s
        self.k = 0

    def step(self, t_s, sensors):
        self.k += 1
        on = np.zeros(len(self.axes))
        for axis in range(3):
            # a +pulse then a -pulse of the same width: the attitude stays near nominal
            sign = 1.0 if self.k % 2 else -1.0
            width = self.period * (0.2 + 0.6 * (((self.k // 2) * (axis + 3)) % 7) / 7.0)
            jets = [j for j in range(len(self.axes))
                    if np.argmax(np.abs(self.axes[j])) == axis and np.sign(self.axes[j, axis]) == sign]
            on[jets] = width
        return ActuatorCommand(main_throttle=1.0, jet_on_time_s=tuple(on))


def flight_scenario(integrator: str) -> scenario.Scenario:
    sc = scenario.load("pontani2023")
    # thrust along the velocity (Psi = +90 deg) so the orbit rises and the flight lasts 377 s
    init = dataclasses.replace(sc.initial_state, euler_psi_theta_phi_deg=(90.0, 0.0, 0.0))
    return sc.with_overrides(initial_state=init, sim=dataclasses.replace(
        sc.sim, integrator=integrator, duration_s=FLIGHT_S))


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
    d.qpos[physics.root_qpos:physics.root_qpos + 3] = [1.753e6, 0.0, 0.0]
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep)
    return time.perf_counter() - t0


def time_python_passive(sc, nstep: int) -> float:
    """Gravity J2..J30 in a Python mjcb_passive (numpy), the design the compiled callbacks replace."""
    physics = Simulation(sc).physics
    m, d, grav, root = physics.model, physics.data, physics.gravity, physics.root
    mass = m.body_mass[physics.lander_bodies]

    def passive(model, data):
        g = grav.acceleration(data.subtree_com[root])
        data.xfrc_applied[physics.lander_bodies, :3] = mass[:, None] * g

    mujoco.mj_resetData(m, d)
    d.qpos[physics.root_qpos:physics.root_qpos + 3] = [1.753e6, 0.0, 0.0]
    saved = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(passive)
    try:
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep)
        return time.perf_counter() - t0
    finally:
        mujoco.set_mjcb_passive(saved)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--integrator", default="Euler", choices=["Euler", "RK4"])
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    sc = flight_scenario(args.integrator)
    nstep = int(round(FLIGHT_S / sc.sim.timestep_s))

    t0 = time.perf_counter()
    warm = Simulation(sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=0.1)),
                      controller=JetExerciser())
    warm.run()
    print(f"first run in this process (numba compile of the callbacks included): "
          f"{time.perf_counter() - t0:.2f} s")

    ours, floors = [], []
    for _ in range(args.repeat):  # interleaved, so machine noise hits both alike
        wall, report = time_ours(sc)
        ours.append(wall)
        floors.append(time_floor(sc, nstep))
    assert report["outcome"] == "timeout", report["outcome"]
    assert abs(report["sim_time_s"] - FLIGHT_S) < 1e-6
    py_steps = nstep // 20
    py = time_python_passive(sc, py_steps) * nstep / py_steps

    best_ours, best_floor = min(ours), min(floors)
    print(f"model: peregrine over the Moon, {args.integrator} {sc.sim.timestep_s * 1e3:g} ms, "
          f"{nstep} steps, {warm.physics.model.nu} actuators")
    print(f"propellant used {report['propellant_used_kg']:.1f} kg, "
          f"final altitude {np.linalg.norm(report['final_state']['r_pci_m']) - 1.738e6:.0f} m")
    print(f"{'case':<46}{'best [s]':>10}{'us/step':>10}{'x floor':>9}")
    rows = [("raw mj_step(nstep) floor, no callbacks", best_floor),
            ("mjlander: compiled callbacks, jets switching", best_ours),
            ("gravity in a Python mjcb_passive (extrap.)", py)]
    for name, wall in rows:
        print(f"{name:<46}{wall:>10.2f}{wall / nstep * 1e6:>10.2f}{wall / best_floor:>9.2f}")
    print(f"all runs ours {['%.2f' % w for w in ours]}, floor {['%.2f' % w for w in floors]}")


if __name__ == "__main__":
    main()

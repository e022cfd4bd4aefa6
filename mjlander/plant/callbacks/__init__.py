"""Environment forces and engine models evaluated inside MuJoCo, at every integrator stage.

MuJoCo's ``mjcb_*`` callbacks are global to the process; the state they read is not. One compiled
C callback (the kernels' `kernels.passive`, compiled by numba) serves every plant: it finds the
plant's `Context` (integer and float slots) from the ``MjData`` it is called with, through the
address the plant binds into the data's ``userdata`` (`Context.bind`). A MuJoCo call on any other
data (a model being compiled, a copy, a user's own model) gets no force and touches no plant's
memory, so any number of plants fly in one process, in any order, from any thread (one call at a
time per plant). The callback holds no address of this process, so its machine code is made once
per install and linked into every later process without numba (`machine_code`; `compiled._linked`),
keyed by everything it is compiled from. `installed()` puts it in place while any plant flies and
restores what was there after the last. No Python runs per physics step.

Per stage, in MuJoCo's order:

* ``mjcb_passive`` (in ``mj_fwdVelocity``), writing ``xfrc_applied`` of every lander body, which
  ``mj_fwdAcceleration`` of the same stage adds (so all of it is stage-evaluated):
  - mass and inertia from the propellant state (homogeneous depletion, Pontani 2023 Sec. 2.2);
  - gravity of the spherical-harmonic field at the lander's centre of mass (world = planet-fixed);
  - the rotating-frame terms: -m (2 W x v + W x (W x r)) on each body, and on the root body the
    torque that turns MuJoCo's Euler equations in relative rates w_r into the inertial ones,
    J w' + w x J w = tau with w = w_r + W (see `kernels._apply_frame_terms`);
  - the ``-J'w`` torque of Eq. (11), w the inertial rate;
  - with FLAG_AERO, drag in an exponential atmosphere with wind and gusts (`kernels._apply_aero`).
  - with ``FLAG_GG``, the gravity-gradient torque of a point-mass field (Cortes-Martinez 2021
    Eq. 11) on the composite lander.
  It first evaluates the engines: thrust of the main engine [N] and of each side jet, blowdown
  F0 exp(-(t - t0)/t_car) (Sec. 2) plus the piecewise-linear torque noise of Eq. (60), written
  to ``actuator_gainprm``, and the mass flow d(propellant used)/dt = sum of thrust / exhaust
  velocity (Eq. 1), written to the ``ctrl`` of the propellant integrator. ``mj_fwdActuation``
  of the same stage, which runs after the passive forces, uses both.

With ``FLAG_STEP_MEANS`` (multi-rate stepping, `mjlander.sim.stepping`) the first stage of every step
also advances each first-order lag (engine and valve build-up, gimbal input filters) over the step
in closed form and sets its activation to the lag's exact mean over the step, and takes the Eq. (60)
jet noise and the engine thrust noise as their exact means over the step
(`kernels._prepare_step`): the impulse of every lagged, noisy thrust over a step is then exact
whatever the step, instead of being sampled at the integrator's stages.

Two deliberate approximations, both measured in tests/plant/test_plant_physics.py:
* gravity is evaluated once, at the lander subtree's centre of mass, and applied to each lander
  body as m_b g: the centre-of-mass motion is exact to second order in (body size / radius); the
  gravity-gradient torque (< 1e-3 N m here) is left out unless ``FLAG_GG`` adds its point-mass
  part (environment.gravity_gradient_torque).
* the mass written by a stage's passive callback takes effect in the next stage's mass matrix
  (MuJoCo builds M before passive forces): a lag of one stage, a relative mass error ~ mdot dt / m.
  Under multi-rate stepping the flow is constant over each step, and the callback writes the mass
  the next stage will have at its own time instead: no lag.

The modules: ``slots`` (the context block's layout and flags), ``kernels`` (the numba code of a
stage), ``machine_code`` (object files made, kept and linked), ``compiled`` (the plant's compiled
functions, the callback installed; the MuJoCo build's struct offsets), ``context`` (one plant's
block: `Context`, `write_context`).
"""

from mjlander.plant.callbacks.compiled import (COMPILED_FROM, check_installed, installed,
                                               struct_offsets, warm_up)
from mjlander.plant.callbacks.context import Context, write_context
from mjlander.plant.callbacks.slots import (F, FLAG_AERO, FLAG_GG, FLAG_JDOT, FLAG_NOISE,
                                            FLAG_STEP_MEANS, MARKER, I)

__all__ = ["COMPILED_FROM", "Context", "F", "FLAG_AERO", "FLAG_GG", "FLAG_JDOT", "FLAG_NOISE",
           "FLAG_STEP_MEANS", "I", "MARKER", "check_installed", "installed", "struct_offsets",
           "warm_up", "write_context"]

"""What a fault changes in the plant, and its undoing (the faults' schedule, `mjlander.sim.faults`,
decides when): `FaultEffects` is a part of `mjlander.plant.physics.Physics`, on its model, data,
index and callback context."""

from __future__ import annotations

import numpy as np

from mjlander.rotations import Rotation


class FaultEffects:
    """The plant faults' changes to `mjlander.plant.physics.Physics`: thrust scales and a leak
    (read by the callbacks), lag time constants, thrust axes, the gimbal's lock and the centre of
    mass, each undone from the value the plant was configured with."""

    def _init_fault_effects(self) -> None:
        """No fault acting; the configured values that the faults change, kept to undo them."""
        m = self.model
        # per-actuator thrust scale and a leak, read by the callbacks
        self.thrust_scale = np.ones(m.nu)
        self.leak_kgps = 0.0
        self.fault_changes = 0  # plant changes made by faults so far (a step in the energy)
        self._gear0 = m.actuator_gear.copy()
        self._dynprm0 = m.actuator_dynprm[:, 0].copy()
        self._lag_tau0_s = self.lag_tau_s.copy()
        self._ipos0 = m.body_ipos[self.index.root].copy()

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
            site = self.index.site_rot_body[a]  # site axes in body axes, gimbal at zero
            self.model.actuator_gear[a, :3] = site.T @ turn @ site @ self._gear0[a, :3]

    def lock_gimbal(self, locked: bool) -> None:
        """Hold the gimbal hinges at their angles (`Physics.lock_dofs`, the gear's lock) or
        release them."""
        self.lock_dofs(self.index.gimbal_dofs, locked)

    def set_com_offset(self, offset_body_m: np.ndarray) -> None:
        """Move the vehicle's centre of mass by an offset in body axes [m] (zero: back): the root
        body's own CoM moves by offset x (vehicle mass / root mass) at this instant."""
        m = self.model
        scale = m.body_subtreemass[self.index.root] / m.body_mass[self.index.root]
        m.body_ipos[self.index.root] = self._ipos0 + scale * np.asarray(offset_body_m, float)
        m.body_sameframe[self.index.root] = 0  # MuJoCo skips body_ipos for a body flagged "same frame"

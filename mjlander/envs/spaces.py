"""The observation and action vectors of `mjlander.envs`: a `SensorPacket` as a flat vector and a
flat vector as an `ActuatorCommand`, both ways, so that a controller flown through the vectors
gives the plant the same numbers as one flown by the run loop directly.

Observation (float64, in this order; frames and units as in `mjlander_controllers.api`):

    0      t_s               simulated time of the tick [s]
    1:4    r_pci_m           centre-of-mass position, planet-centred inertial [m]
    4:7    v_pci_mps         inertial velocity, pci [m/s]
    7:11   q_pci_wxyz        attitude, scalar-first unit quaternion, body -> pci
    11:14  omega_body_radps  angular velocity w.r.t. pci, body axes [rad/s]
    14     mass_kg           vehicle mass [kg]
    15:    pad_contact       one 0/1 flag per footpad (``VehicleInfo.pads_body_m`` order)

Action (float64), the vehicle's own actuators only, in this order:

    throttle   ``main_throttle`` (one value, a vehicle whose one throttled engine is the main
               engine) or ``engine_throttle`` (one per throttled engine), each in [0, 1]
    gimbal     two angles [rad] in [-gimbal_limit_rad, gimbal_limit_rad] (a gimballed engine only)
    despin     in [-1, 1] (a vehicle with a despin assembly only)
    jets       one on-time per side jet [s] in [0, control_period_s] (the plant reads a longer one
               as open until the next tick, so the bound loses nothing)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket

PACKET_LENGTH = 15  # the observation's entries before the pad flags
QUATERNION_ROUNDING = 1e-12  # a unit quaternion's components may exceed 1 by the rounding of its norm


@dataclass(frozen=True)
class Layout:
    """Where each field sits in the observation and action vectors of one vehicle."""

    n_pads: int
    engines: int  # 0: main_throttle drives the one main engine; n > 0: n engine_throttle values
    gimbal_limit_rad: float | None  # None: the main engine is fixed
    despin: bool
    n_jets: int
    control_period_s: float

    @classmethod
    def of(cls, physics, control_period_s: float) -> "Layout":
        """The layout of a built plant (`mjlander.plant.physics.Physics`)."""
        info = physics.vehicle_info()
        names = [e.name for e in info.engines]
        return cls(n_pads=len(info.pads_body_m),
                   engines=0 if names == ["main_engine"] else len(names),
                   gimbal_limit_rad=info.gimbal_limit_rad if physics.index.act_gimbal else None,
                   despin=physics.index.act_despin is not None, n_jets=len(info.jets),
                   control_period_s=float(control_period_s))

    # ---- observation ----------------------------------------------------------------------------
    def observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        inf, q = np.inf, 1.0 + QUATERNION_ROUNDING
        low = [0.0] + [-inf] * 6 + [-q] * 4 + [-inf] * 3 + [0.0] + [0.0] * self.n_pads
        high = [inf] * 7 + [q] * 4 + [inf] * 3 + [inf] + [1.0] * self.n_pads
        return np.array(low), np.array(high)

    def observation(self, packet: SensorPacket) -> np.ndarray:
        return np.concatenate([[packet.t_s], packet.r_pci_m, packet.v_pci_mps, packet.q_pci_wxyz,
                               packet.omega_body_radps, [packet.mass_kg],
                               np.asarray(packet.pad_contact, dtype=float)]).astype(np.float64)

    def packet(self, obs: np.ndarray) -> SensorPacket:
        """The packet an observation holds (the inverse of `observation`)."""
        obs = np.asarray(obs, dtype=np.float64)
        if obs.shape != (PACKET_LENGTH + self.n_pads,):
            raise ValueError(f"observation of shape {obs.shape}, expected ({PACKET_LENGTH + self.n_pads},)")
        return SensorPacket(t_s=float(obs[0]), r_pci_m=obs[1:4].copy(), v_pci_mps=obs[4:7].copy(),
                            q_pci_wxyz=obs[7:11].copy(), omega_body_radps=obs[11:14].copy(),
                            mass_kg=float(obs[14]), pad_contact=tuple(bool(x) for x in obs[15:]))

    # ---- action ---------------------------------------------------------------------------------
    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = [0.0] * max(self.engines, 1), [1.0] * max(self.engines, 1)
        if self.gimbal_limit_rad is not None:
            low += [-self.gimbal_limit_rad] * 2
            high += [self.gimbal_limit_rad] * 2
        if self.despin:
            low, high = low + [-1.0], high + [1.0]
        low += [0.0] * self.n_jets
        high += [self.control_period_s] * self.n_jets
        return np.array(low), np.array(high)

    def command(self, action: np.ndarray) -> ActuatorCommand:
        """The command an action (within `action_bounds`) stands for."""
        a = [float(x) for x in action]
        k = max(self.engines, 1)
        throttle, rest = a[:k], a[k:]
        gimbal = (0.0, 0.0)
        if self.gimbal_limit_rad is not None:
            gimbal, rest = (rest[0], rest[1]), rest[2:]
        despin = 0.0
        if self.despin:
            despin, rest = rest[0], rest[1:]
        return ActuatorCommand(main_throttle=throttle[0] if self.engines == 0 else 0.0,
                               engine_throttle=tuple(throttle) if self.engines else (),
                               gimbal_rad=gimbal, despin=despin, jet_on_time_s=tuple(rest))

    def action(self, cmd: ActuatorCommand) -> np.ndarray:
        """The action that stands for a controller's command; ValueError for what the action
        cannot say (a field this vehicle has no actuator for, a tick longer than one period)."""
        if cmd.tick_period_s is not None and abs(cmd.tick_period_s - self.control_period_s) > (
                1e-9 * self.control_period_s):
            raise ValueError(f"tick_period_s {cmd.tick_period_s!r}: an environment step is one control "
                             f"period ({self.control_period_s} s)")
        if self.engines:
            if cmd.main_throttle != 0.0:
                raise ValueError("main_throttle asked of a vehicle driven by engine_throttle")
            throttle = list(cmd.engine_throttle) or [0.0] * self.engines
        elif cmd.engine_throttle:
            raise ValueError("engine_throttle asked of a vehicle driven by main_throttle")
        else:
            throttle = [cmd.main_throttle]
        lim = self.gimbal_limit_rad
        if lim is None and tuple(cmd.gimbal_rad) != (0.0, 0.0):
            raise ValueError("gimbal_rad asked of a fixed main engine")
        gimbal = [min(max(float(g), -lim), lim) for g in cmd.gimbal_rad] if lim is not None else []  # the plant clips
        if not self.despin and cmd.despin != 0.0:
            raise ValueError("despin asked of a vehicle without a despin assembly")
        despin = [cmd.despin] if self.despin else []
        jets = list(cmd.jet_on_time_s) or [0.0] * self.n_jets
        jets = [min(float(t), self.control_period_s) for t in jets]  # longer: open until the next tick
        return np.array(throttle + gimbal + despin + jets, dtype=np.float64)

"""Sensor models: what flight software is told at a control tick.

A scenario's ``[sensors]`` table (`mjlander.scenario.Sensors`) names the model. Built in:

* ``ideal``: the true state at the tick;
* ``gaussian``: the true state plus white Gaussian noise drawn each tick (position and velocity
  per pci axis, attitude as a small rotation per body axis, rate per body axis) and a constant
  attitude error drawn once per run (a rotation of ``attitude_error_rad`` about an axis uniform on
  the sphere): a navigation solution's error, not a sensor's.

* ``suite``: raw sensors only: the state fields withheld (NaN), the instruments' readings, and a
  navigation fix handed over at the first tick (`SuiteSensors`).

Under every model the instruments a scenario puts on board (``[sensors.imu]``, ...,
`mjlander.plant.instruments`) add their readings to the packet.
``angular_rate = false`` reports the rate as NaN (no rate gyro on board) in every model. Each run's
noise comes from its own generator (`mjlander.sim` derives it from the run seed), so a seed fixes
the noise. Models are named in `mjlander.registry.SENSOR_MODELS` (built-ins, and installed entry
points in the group ``mjlander.sensors``): a factory taking ``(spec, rng)`` that returns an object
with ``read(physics) -> SensorPacket``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjlander_controllers.api import NavigationFix, SensorPacket

from mjlander.plant import instruments
from mjlander.registry import SENSOR_MODELS
from mjlander.rotations import Rotation


def _kinds(spec) -> dict:
    """The instruments' classes by table: `mjlander.plant.instruments.KINDS`, and the camera's
    with a camera on board (its module, and the renderer, imported only then)."""
    if not spec.camera.enabled:
        return instruments.KINDS
    from mjlander.plant.camera import Camera

    return {**instruments.KINDS, "camera": Camera}


class IdealSensors:
    """The true state (the rate NaN without a rate gyro), and the instruments' readings."""

    def __init__(self, spec, rng: np.random.Generator):
        self.spec = spec
        self.rng = rng
        # the instruments' own generators are spawned only when one is on board (spawning leaves
        # this generator's stream alone either way)
        self.instruments = (instruments.Suite(spec, rng, _kinds(spec)) if spec.instruments()
                            else None)

    def read(self, physics) -> SensorPacket:
        st = physics.state()
        return self.packet(physics, st.t_s, st.r_pci_m, st.v_pci_mps, st.q_pci_wxyz,
                           st.omega_body_radps, st.mass_kg, st)

    def packet(self, physics, t_s, r_pci_m, v_pci_mps, q_pci_wxyz, omega_body_radps,
               mass_kg, state=None) -> SensorPacket:
        """A packet from (possibly corrupted) readings, the rate withheld without a rate gyro
        (``state``: the true `Physics.state` now, handed to the instruments)."""
        if not self.spec.angular_rate:
            omega_body_radps = np.full(3, np.nan)
        readings = self.instruments.read(physics, state) if self.instruments is not None else {}
        return SensorPacket(
            t_s=t_s, r_pci_m=r_pci_m, v_pci_mps=v_pci_mps, q_pci_wxyz=q_pci_wxyz,
            omega_body_radps=omega_body_radps, mass_kg=mass_kg,
            pad_contact=tuple(f > 0.0 for f in physics.pad_touch_forces_N().tolist()),
            **readings,
        )


class GaussianSensors(IdealSensors):
    """White noise on every channel plus a constant per-run attitude error."""

    def __init__(self, spec, rng: np.random.Generator):
        super().__init__(spec, rng)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        self.attitude_error = Rotation.from_rotvec(spec.attitude_error_rad * axis)

    def read(self, physics) -> SensorPacket:
        s, rng = self.spec, self.rng
        st = physics.state()
        noise = rng.normal(size=(4, 3))  # one draw per channel per tick, used or not
        r = st.r_pci_m + s.position_sigma_m * noise[0]
        v = st.v_pci_mps + s.velocity_sigma_mps * noise[1]
        # body-frame error: q_measured = q_true * dq (dq rotates measured-body into true-body)
        dq = self.attitude_error * Rotation.from_rotvec(s.attitude_sigma_rad * noise[2])
        q = (Rotation.from_quat(st.q_pci_wxyz, scalar_first=True) * dq).as_quat(scalar_first=True)
        w = st.omega_body_radps + s.rate_sigma_radps * noise[3]
        return self.packet(physics, st.t_s, r, v, q, w, st.mass_kg, st)


class SuiteSensors(IdealSensors):
    """Raw sensors only: the state fields withheld (NaN; mass and pad contacts stay: propellant
    gauging and touch switches), the instruments' readings, and at the first tick the navigation
    fix handed over (the truth plus white noise of the handover sigmas)."""

    def __init__(self, spec, rng: np.random.Generator):
        super().__init__(spec, rng)
        self.handed_over = False

    def read(self, physics) -> SensorPacket:
        st = physics.state()
        nan3 = np.full(3, np.nan)
        packet = self.packet(physics, st.t_s, nan3, nan3.copy(), np.full(4, np.nan), nan3.copy(),
                             st.mass_kg, st)
        if self.handed_over:
            return packet
        self.handed_over = True
        s, noise = self.spec, self.rng.normal(size=(2, 3))
        fix = NavigationFix(st.t_s, st.r_pci_m + s.handover_position_sigma_m * noise[0],
                            st.v_pci_mps + s.handover_velocity_sigma_mps * noise[1],
                            s.handover_position_sigma_m, s.handover_velocity_sigma_mps)
        return dataclasses.replace(packet, navigation_fix=fix)


def make(spec, rng: np.random.Generator):
    """The scenario's sensor model (`mjlander.registry.SENSOR_MODELS`), with its own generator."""
    return SENSOR_MODELS.load(spec.model)(spec, rng)

"""Commands to controls (validation, switching edges) and the sliding jet-noise window."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjlander_controllers.api import ActuatorCommand
from mjlander import scenario
from mjlander.plant.actuators import CommandError, JetNoise, apply_command
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics


@pytest.fixture(scope="module")
def physics():
    return Physics(PlantConfig.of(scenario.load("droptest")))


@pytest.mark.parametrize("cmd, word", [
    (ActuatorCommand(main_throttle=math.nan), "main_throttle"),
    (ActuatorCommand(main_throttle=-0.1), "main_throttle"),
    (ActuatorCommand(jet_on_time_s=(0.01,) * 11), "jet_on_time_s"),
    (ActuatorCommand(jet_on_time_s=(0.01,) * 11 + (math.nan,)), "jet_on_time_s"),
    (ActuatorCommand(jet_on_time_s=(math.nan,) + (0.01,) * 11), "jet_on_time_s"),
    (ActuatorCommand(jet_on_time_s=(0.01,) * 11 + (-1e-3,)), "jet_on_time_s"),
    (ActuatorCommand(jet_on_time_s=(0.01,) * 11 + (math.inf,)), "jet_on_time_s"),
    (ActuatorCommand(gimbal_rad=(0.01, 0.0)), "fixed main engine"),
    (ActuatorCommand(gimbal_rad=(0.0,)), "gimbal_rad"),
])
def test_bad_commands_are_refused(physics, cmd, word):
    with pytest.raises(CommandError, match=word):
        apply_command(physics, cmd, 0.05)


def test_jet_on_times_become_open_now_and_closing_edges_in_steps(physics):
    """The fixed reference: on-times rounded to the 1-ms step."""
    on = (0.0, 0.0205, 0.05, 0.2, 0.0004, 0.0006) + (0.0,) * 6
    edges = apply_command(physics, ActuatorCommand(main_throttle=0.5, jet_on_time_s=on), 0.05, 0.001)
    ctrl = physics.data.ctrl[physics.index.act_jets]
    assert ctrl.tolist() == [0.0, 1.0, 1.0, 1.0, 0.0, 1.0] + [0.0] * 6  # 0.4 ms rounds to 0 steps
    assert [(round(e.offset_s / 0.001), e.actuator) for e in edges] == [
        (1, physics.index.act_jets[5]), (20, physics.index.act_jets[1])]
    assert physics.data.ctrl[physics.index.act_main] == 0.5


def test_jet_on_times_keep_their_exact_closing_times(physics):
    """Multi-rate: no rounding; on-times at or past the tick's period make no edge."""
    on = (0.0, 0.0205, 0.2, 0.15, 0.0004, 0.0006) + (0.0,) * 6
    edges = apply_command(physics, ActuatorCommand(jet_on_time_s=on), 0.2)
    jets = physics.index.act_jets
    assert physics.data.ctrl[jets].tolist() == [0.0, 1.0, 1.0, 1.0, 1.0, 1.0] + [0.0] * 6
    assert [(e.offset_s, e.actuator) for e in edges] == [
        (0.0004, jets[4]), (0.0006, jets[5]), (0.0205, jets[1]), (0.15, jets[3])]


def test_noise_window_slides_without_changing_past_samples():
    noise = JetNoise(np.random.default_rng(1), 0.001, 0.05)
    first = noise.samples.copy()
    noise.slide_to(0.0203)  # starts at the sample of t = 20 ms
    assert noise.t0_s == pytest.approx(0.020)
    np.testing.assert_array_equal(noise.samples[:, :first.shape[1] - 20], first[:, 20:])
    assert np.all(np.abs(noise.samples) <= 1.0)
    noise.slide_to(10.0)  # a jump longer than the window: all new samples
    assert noise.t0_s == pytest.approx(10.0)

"""A `mjlander_controllers.api` controller as a policy on a `LanderEnv`: the papers' stacks and the
guidance baselines as baselines for learnt policies, and the replay that ties an episode to a run.

The controller is reset with what the episode's ``info`` holds (the vehicle, the control period,
the run's controller seed) and each observation is turned back into the `SensorPacket` it came
from (`mjlander.envs.spaces.Layout.packet`), so it sees what the run loop would have shown it and
its commands fly the plant as in ``mjlander run``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mjlander_controllers.api import Controller

from mjlander import scenario as scenario_mod
from mjlander.plugins import make_controller
from mjlander.envs.spaces import Layout


class ControllerPolicy:
    """``policy(obs) -> action`` from a controller; `reset` with each episode's reset ``info``."""

    def __init__(self, controller: Controller, layout: Layout):
        self.controller, self.layout = controller, layout

    @classmethod
    def from_scenario(cls, scenario: str | Path, layout: Layout) -> "ControllerPolicy":
        """The controller a scenario names (a built-in or an installed entry point), with its
        ``[controller.params]``."""
        sc = scenario_mod.load(scenario)
        return cls(make_controller(sc.controller.name, sc.controller.params), layout)

    def reset(self, info: dict) -> None:
        self.controller.reset(info["vehicle"], info["control_period_s"], info["controller_seed"])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        packet = self.layout.packet(obs)
        return self.layout.action(self.controller.step(packet.t_s, packet))


def run_episode(env, policy, seed: int) -> tuple[float, dict]:
    """One episode of ``policy`` (a `ControllerPolicy` or any callable with a ``reset(info)``) on
    ``env`` from ``reset(seed=seed)``: (its return, the last step's info)."""
    obs, info = env.reset(seed=seed)
    policy.reset(info)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            return total, info

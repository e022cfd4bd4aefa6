"""`LanderEnv`: a Gymnasium environment on a scenario of the sandbox.

One episode is one run of the scenario (`mjlander.sim.Simulation`, its `step` called with each
action's command, in the caller's thread): one `step` is one control period, the action is the
command held over it. The episode ends at the run's verdict (``terminated``: landed, hard_landing, tipped_over,
crashed, error) or at the scenario's ``sim.duration_s`` (``truncated``: timeout).

Seeds. With ``dispersions`` (the default) ``reset(seed=k)`` flies run ``k`` of the campaign
``mjlander mc SCENARIO --seed campaign_seed``: the scenario's ``[dispersions]`` drawn as that run
draws them and the run's simulation seed (jet noise, sensor noise, gusts, controller seed). Without,
it flies the nominal scenario with simulation seed ``k``, as ``mjlander run SCENARIO --seed k``.
``reset()`` without a seed draws ``k`` from the environment's generator.

Spaces and reward: `mjlander.envs.spaces`, `mjlander.envs.reward`. ``info`` at reset holds what
flight software is handed before a run (``vehicle``, ``control_period_s``, ``controller_seed``) and
the run's ``seed``, ``run_seed`` and dispersed ``values``; at every step ``t_s`` and
``reward_terms``; at the last step also ``outcome``, ``reason`` and the run ``report``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from mjlander_controllers.api import ActuatorCommand, SensorPacket, VehicleInfo

from mjlander import campaign
from mjlander import scenario as scenario_mod
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics
from mjlander.sim.simulation import Simulation
from mjlander.envs.reward import Reward, Truth, Weights
from mjlander.envs.spaces import Layout

SEED_LIMIT = 2 ** 31 - 1  # reset() without a seed draws run indices below this
CONTROLLER_NAME = "policy"  # the run report's controller


class LanderEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path = "baseline_peregrine_zem_zev", *, dispersions: bool = True,
                 campaign_seed: int = 0, target_latitude_deg: float | None = None,
                 target_longitude_deg: float | None = None, duration_s: float | None = None,
                 weights: Weights = Weights()):
        """``scenario``: a shipped name or a ``.toml`` path (its ``[controller]`` is not flown).
        The target defaults to the scenario's ``[target]`` site, else its ``controller.params``
        ``target_latitude_deg`` and ``target_longitude_deg``. ``duration_s`` overrides ``sim.duration_s``.

        Every keyword is checked as a scenario key is (type, range: the target within
        `mjlander.scenario.TARGET_RANGES`); a scenario whose observations could leave the
        observation space (NaN: no rate gyro, a ``sensor_dropout`` fault) is refused. ValueError,
        one line naming the keyword or the scenario's key."""
        _check_kwargs(dispersions, campaign_seed, target_latitude_deg, target_longitude_deg,
                      duration_s, weights)
        sc = scenario_mod.load(scenario).with_duration(duration_s)
        if not sc.sensors.angular_rate:
            raise ValueError(f"{sc.source}: sensors.angular_rate = false reports NaN rates, which no "
                             "observation Box holds")
        for i, fault in enumerate(sc.faults):
            if fault.kind == "sensor_dropout":
                raise ValueError(f"{sc.source}: faults[{i}].kind: sensor_dropout reports NaN, which "
                                 "no observation Box holds")
        self.scenario, self.dispersions, self.campaign_seed = sc, dispersions, int(campaign_seed)
        self.weights = weights
        self.target_deg = (self._target(sc, "target_latitude_deg", target_latitude_deg),
                           self._target(sc, "target_longitude_deg", target_longitude_deg))
        self.layout = Layout.of(Physics(PlantConfig.of(sc)), sc.sim.control_period_s)
        self.observation_space = gym.spaces.Box(*self.layout.observation_bounds(), dtype=np.float64)
        self.action_space = gym.spaces.Box(*self.layout.action_bounds(), dtype=np.float64)
        self._sim: Simulation | None = None
        self._truth: Truth | None = None
        self._reward: Reward | None = None

    @staticmethod
    def _target(sc, key: str, given: float | None) -> float:
        if given is not None:
            return float(given)
        if sc.target is not None:  # the scenario's [target] site
            return float(getattr(sc.target, key.removeprefix("target_")))
        if key not in sc.controller.params:
            raise ValueError(f"{sc.source}: no [target] and no controller.params.{key}: give {key}")
        return float(sc.controller.params[key])

    def episode(self, k: int) -> tuple[scenario_mod.Scenario, int, dict]:
        """The scenario, simulation seed and dispersed values of episode ``k`` (see the module)."""
        if not self.dispersions:
            return self.scenario, k, {}
        rng, sim_seed = campaign.run_seeds(self.campaign_seed, k)
        values = campaign.draw(self.scenario, rng)
        return scenario_mod.apply_values(self.scenario, values), sim_seed, values

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._end_run()
        k = int(seed) if seed is not None else int(self.np_random.integers(SEED_LIMIT))
        sc, sim_seed, values = self.episode(k)
        sim = Simulation(sc, seed=sim_seed, controller=_Actions(), controller_name=CONTROLLER_NAME)
        packet = sim.reset()
        if packet is None:  # a run that ends before its first tick (it cannot start)
            raise RuntimeError(f"episode {k} ended before its first tick: {sim.report['reason']}")
        self._sim, self._truth = sim, Truth.of(sim.physics)
        self._reward = Reward(sim.physics.planet, *self.target_deg, sim.vehicle.mass0_kg,
                              sc.touchdown, self.weights)
        info = {"vehicle": sim.vehicle, "control_period_s": sc.sim.control_period_s,
                "controller_seed": sim.controller_seed, "seed": k, "run_seed": sim_seed,
                "values": values}
        return self.layout.observation(packet), info

    def step(self, action):
        sim = self._sim
        if sim is None or sim.done:
            raise RuntimeError("step() after the episode ended: call reset()")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape or not np.isfinite(action).all():
            raise ValueError(f"action must be {self.action_space.shape[0]} finite numbers, got {action!r}")
        low, high = self.action_space.low, self.action_space.high
        packet = sim.step(self.layout.command(np.clip(action, low, high)))
        before, self._truth = self._truth, Truth.of(sim.physics)
        if packet is not None:
            terms = self._reward.step(before, self._truth)
            info = {"t_s": self._truth.t_s, "reward_terms": terms}
            return self.layout.observation(packet), sum(terms.values()), False, False, info
        report = sim.report
        terms = self._reward.final(before, self._truth, report)
        info = {"t_s": self._truth.t_s, "reward_terms": terms, "outcome": report["outcome"],
                "reason": report["reason"], "report": report}
        timeout = report["outcome"] == "timeout"
        obs = self.layout.observation(sim.sensors.read(sim.physics))  # the sensors at the end
        return obs, sum(terms.values()), not timeout, timeout, info

    def _end_run(self) -> None:
        if self._sim is not None:
            self._sim.close()  # mid-episode: the run ends without a verdict
            self._sim = None

    def close(self) -> None:
        self._end_run()
        super().close()


class _Actions:
    """The run's controller, in name only: the environment's caller commands each tick (the
    run is stepped, never `run`)."""

    def reset(self, vehicle: VehicleInfo, control_period_s: float, seed: int) -> None:
        pass

    def step(self, t_s: float, sensors: SensorPacket) -> ActuatorCommand:
        raise RuntimeError("an environment's run is flown by its step() actions")


def _check_kwargs(dispersions, campaign_seed, lat, lon, duration_s, weights) -> None:
    """The constructor's keywords, each checked as a scenario key is (ValueError naming it)."""
    if not isinstance(dispersions, bool):
        raise ValueError(f"dispersions: expected True or False, got {dispersions!r}")
    if isinstance(campaign_seed, bool) or not isinstance(campaign_seed, (int, np.integer)) or not (
            0 <= campaign_seed < 2 ** 63):
        raise ValueError(f"campaign_seed: expected an integer in [0, 2**63), got {campaign_seed!r}")
    for key, value in (("latitude_deg", lat), ("longitude_deg", lon)):
        if value is None:
            continue
        lo, hi = scenario_mod.TARGET_RANGES[key]
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                or not lo <= float(value) <= hi:
            raise ValueError(f"target_{key}: expected a number in [{lo}, {hi}], got {value!r}")
    if duration_s is not None and (isinstance(duration_s, bool)
                                   or not isinstance(duration_s, (int, float, np.floating))):
        raise ValueError(f"duration_s: expected a number of seconds, got {duration_s!r}")
    if duration_s is not None:
        scenario_mod.check_duration(float(duration_s), "duration_s")
    if not isinstance(weights, Weights):
        raise ValueError(f"weights: expected mjlander.envs.reward.Weights, got {weights!r}")

"""Train a small PPO policy on an mjlander environment for a few minutes, then fly it, a random
policy and the environment's guidance baseline on the same seeded episodes and print what each
reached. Needs Stable-Baselines3 on PyTorch (``pip install torch==2.13.0 'mjlander[sb3]'``;
PyTorch's CPU build is enough). CI's locked lane runs it for a few seconds.

    python examples/train_ppo.py --env mjlander/Canuto2013Mars-v0 --minutes 5 --episodes 10

The policy does not see the raw sensor packet (pci position ~1.7e6 m): `SiteFrame` turns it into
site-relative, scaled quantities, and the actions are rescaled to [-1, 1] (PPO's Gaussian policy).
Evaluation episodes are seeds 1000, 1001, ... (campaign runs the training never drew: training
resets draw their seeds from the environment's generator).
"""

from __future__ import annotations

import argparse
import collections
import math
import time

import gymnasium as gym
import numpy as np

import mjlander.envs  # noqa: F401  (registers the ids)
from mjlander.envs.policy import ControllerPolicy, run_episode
from mjlander_controllers.frames import enu_basis, rotation_matrix

BASELINE = {"mjlander/Pontani2023Terminal-v0": "baseline_peregrine_zem_zev",
            "mjlander/Canuto2013Mars-v0": "canuto2013"}


class SiteFrame(gym.ObservationWrapper):
    """The packet in the target's east-north-up frame: position from the target over 100 m,
    ground-relative velocity over 10 m/s, the thrust axis (body x), the rate over 0.1 rad/s, the
    mass over the initial mass, the pad flags (17 numbers)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        lat, lon = (math.radians(x) for x in env.unwrapped.target_deg)
        self.up = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
        self.enu = enu_basis(self.up)
        n = 13 + env.unwrapped.layout.n_pads
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float64)
        self.planet = self.mass0 = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.planet, self.mass0 = info["vehicle"].planet, info["vehicle"].mass0_kg
        return self.observation(obs), info

    def observation(self, obs):
        t, r, v, q, w = obs[0], obs[1:4], obs[4:7], obs[7:11], obs[11:14]
        spin = self.planet.rotation_radps
        c, s = math.cos(spin * t), math.sin(spin * t)
        to_pcpf = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # pci -> planet-fixed
        v_ground = v - np.cross([0.0, 0.0, spin], r)
        rel = self.enu @ (to_pcpf @ r - self.planet.radius_m * self.up)
        axis = self.enu @ to_pcpf @ rotation_matrix(q)[:, 0]
        return np.concatenate([rel / 100.0, self.enu @ to_pcpf @ v_ground / 10.0, axis, w / 0.1,
                               [obs[14] / self.mass0], obs[15:]])


def make_env(env_id: str) -> gym.Env:
    return gym.wrappers.RescaleAction(SiteFrame(gym.make(env_id)), -1.0, 1.0)


class Random:
    def __init__(self, space):
        self.space = space

    def reset(self, info):
        self.space.seed(info["seed"])

    def __call__(self, obs):
        return self.space.sample()


class Trained:
    def __init__(self, model):
        self.model = model

    def reset(self, info):
        pass

    def __call__(self, obs):
        return self.model.predict(obs, deterministic=True)[0]


def evaluate(env, policy, seeds) -> str:
    """Mean and spread of the return, each outcome's count, and the first reason of each outcome
    that is not a landing."""
    returns, outcomes, reasons = [], collections.Counter(), {}
    for k in seeds:
        ret, info = run_episode(env, policy, k)
        returns.append(ret)
        outcomes[info["outcome"]] += 1
        if info["outcome"] != "landed":
            reasons.setdefault(info["outcome"], f"seed {k}: {info['reason']}")
    return (f"return {np.mean(returns):8.1f} ± {np.std(returns):6.1f}  outcomes "
            + ", ".join(f"{o} {n}" for o, n in sorted(outcomes.items()))
            + "".join(f"\n      {o}, e.g. {r}" for o, r in sorted(reasons.items())))


def main() -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--env", default="mjlander/Canuto2013Mars-v0", choices=sorted(BASELINE))
    ap.add_argument("--minutes", type=float, default=5.0, help="wall-clock training budget")
    ap.add_argument("--episodes", type=int, default=10, help="evaluation episodes")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    class WallClock(BaseCallback):
        def __init__(self, seconds: float):
            super().__init__()
            self.end = time.perf_counter() + seconds

        def _on_step(self) -> bool:
            return time.perf_counter() < self.end

    env = make_env(args.env)
    env.reset(seed=args.seed)
    model = PPO("MlpPolicy", env, seed=args.seed, n_steps=2048, batch_size=256, verbose=0,
                policy_kwargs={"net_arch": [64, 64]})
    wall0 = time.perf_counter()
    model.learn(total_timesteps=10 ** 9, callback=WallClock(60.0 * args.minutes))
    print(f"{args.env}: PPO trained {model.num_timesteps} steps in {time.perf_counter() - wall0:.0f} s")
    env.close()

    seeds = range(1000, 1000 + args.episodes)
    ev = make_env(args.env)
    print(f"  PPO        {evaluate(ev, Trained(model), seeds)}")
    print(f"  random     {evaluate(ev, Random(ev.action_space), seeds)}")
    raw = ev.unwrapped
    baseline = ControllerPolicy.from_scenario(BASELINE[args.env], raw.layout)
    print(f"  {BASELINE[args.env]:<10} {evaluate(raw, baseline, seeds)}")
    ev.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

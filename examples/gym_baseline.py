"""The Gymnasium environment flown by a baseline policy: the ZEM/ZEV guidance law (the
controller of baseline_peregrine_zem_zev) as a policy on ``mjlander/Pontani2023Terminal-v0``.

    python examples/gym_baseline.py [--episodes N] [--quick]

`mjlander.envs.policy.ControllerPolicy` turns each observation back into the sensor packet and
the controller's command into the action; the episode is one run of the environment's scenario,
ending at the touchdown verdict. Needs the `gym` extra (``pip install -e '.[gym]'``). Default 5
episodes; ``--quick``: one. Asserts that every episode lands and that each step's reward terms
sum to its reward.
"""

from __future__ import annotations

import argparse
import math


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, help="episodes, seeds 0.. (default 5; --quick: 1)")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    import gymnasium

    import mjlander.envs  # registers the ids
    from mjlander.envs.policy import ControllerPolicy

    env = gymnasium.make("mjlander/Pontani2023Terminal-v0")
    policy = ControllerPolicy.from_scenario("baseline_peregrine_zem_zev", env.unwrapped.layout)
    for seed in range(args.episodes or (1 if args.quick else 5)):
        obs, info = env.reset(seed=seed)
        policy.reset(info)
        total, steps = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            assert math.isclose(sum(info["reward_terms"].values()), reward, abs_tol=1e-9)
            total, steps = total + reward, steps + 1
            if terminated or truncated:
                break
        print(f"episode {seed}: {info['outcome']} after {steps} steps, return {total:.1f}")
        assert info["outcome"] == "landed", info["reason"]
    env.close()
    del mjlander
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

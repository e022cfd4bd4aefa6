"""Gymnasium environments on the sandbox's plant (the ``gym`` extra: ``pip install 'mjlander[gym]'``).

Importing this package registers the ids below with Gymnasium; the environment's module
(`mjlander.envs.lander`, which builds the plant) is imported by ``gymnasium.make`` only.

* ``mjlander/Pontani2023Terminal-v0``: the Peregrine lander of Pontani, Celani & Carletta (2023)
  (main engine, 12 PWM side jets, LP165P gravity to degree 30, the rotating Moon) in terminal
  descent from 1 km with the dispersions of ``baseline_peregrine_zem_zev.toml`` (the guidance
  baselines' scenario); target: the site below.
* ``mjlander/Canuto2013Mars-v0``: canuto4000 on Mars (four throttled thrusters and a despin
  assembly, J2 gravity, exponential atmosphere with wind and gusts, Gaussian navigation errors)
  from 4.5 km at 100 m/s with Canuto et al. (2013) Tab. 2 dispersions (``canuto2013.toml``);
  target: Jezero crater.

``gymnasium.make(id, dispersions=..., campaign_seed=..., duration_s=..., ...)`` passes its keywords
to `mjlander.envs.lander.LanderEnv`.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # the extra is optional: say how to get it
    raise ImportError("mjlander.envs needs Gymnasium: pip install 'mjlander[gym]'") from exc

ENTRY_POINT = "mjlander.envs.lander:LanderEnv"
ENVS = {
    "mjlander/Pontani2023Terminal-v0": {"scenario": "baseline_peregrine_zem_zev"},
    "mjlander/Canuto2013Mars-v0": {"scenario": "canuto2013"},
}


def register() -> None:
    """Register the ids (again after ``gymnasium.registry`` was cleared; idempotent)."""
    for env_id, kwargs in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=ENTRY_POINT, kwargs=kwargs)


register()

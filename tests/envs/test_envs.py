"""mjlander.envs: the Gymnasium environments (the ``gym`` extra). Gymnasium's own checker, exact
spaces, the reward's terms, seeding that flies the campaign's runs (an episode that replays a
controller ends in the terminal state of ``mjlander run`` / ``mjlander mc`` with that seed), and
vectorised use. Without Gymnasium only the first test runs: importing mjlander must not need it."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from mjlander import campaign
from mjlander.sim import run_report
from mjlander import scenario as scenario_mod
from mjlander.paths import asset_path

PEREGRINE, MARS = "mjlander/Pontani2023Terminal-v0", "mjlander/Canuto2013Mars-v0"

BLOCK_GYMNASIUM = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == 'gymnasium' or name.startswith('gymnasium.'):
            raise ImportError('No module named ' + repr(name))
sys.meta_path.insert(0, Block())
"""


@pytest.mark.slow
def test_mjlander_imports_and_runs_without_gymnasium():
    code = BLOCK_GYMNASIUM + """
import mjlander, mjlander.sim, mjlander.cli, mjlander.campaign
from mjlander.sim import Simulation
from mjlander import scenario
sc = scenario.load('hover50').with_duration(0.2)
print(Simulation(sc).run().report['outcome'])
try:
    import mjlander.envs
except ImportError as exc:
    print('envs:', exc)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        "timeout", "envs: mjlander.envs needs Gymnasium: pip install 'mjlander[gym]'"]


gym = pytest.importorskip("gymnasium", reason="the environments need the 'gym' extra (pip install 'mjlander[gym]')")
import mjlander.envs  # noqa: E402  (registers the ids)
from mjlander.envs.policy import ControllerPolicy, run_episode  # noqa: E402


def make(env_id: str, **kwargs):
    return gym.make(env_id, **kwargs).unwrapped


@pytest.mark.slow
@pytest.mark.parametrize("env_id", [PEREGRINE, MARS])
def test_check_env_passes(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", [PEREGRINE, MARS])
def test_stable_baselines3_check_env_passes(env_id):
    """Stable-Baselines3's checker (the ``sb3`` extra; it needs PyTorch)."""
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker", reason="needs the 'sb3' extra (pip install torch==2.13.0 'mjlander[sb3]')")
    import warnings

    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    env.close()
    # its only remarks, advice both: the action Box is neither symmetric nor normalised, and
    # float64 (the packet's own precision) rather than float32
    unexpected = [str(w.message) for w in caught if not any(k in str(w.message) for k in (
        "symmetric and normalized", "we recommend using np.float32"))]
    assert not unexpected, unexpected


@pytest.mark.slow
def test_make_by_module_id_in_a_fresh_process():
    """Gymnasium's documented form for a third-party environment, ``module:id``, imports the
    registering module itself: nothing of mjlander imported first."""
    code = ("import sys, gymnasium\n"
            "assert 'mjlander' not in sys.modules\n"
            f"env = gymnasium.make('mjlander.envs:{PEREGRINE}')\n"
            "obs, info = env.reset(seed=0)\n"
            "print(type(env.unwrapped).__name__, obs.shape)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["LanderEnv", "(19,)"]


def test_spaces_are_the_vehicles_actuators_and_the_packet():
    env = make(PEREGRINE)  # a fixed-thrust main engine, 12 side jets, 0.05 s control period
    assert env.action_space.dtype == np.float64 and env.observation_space.dtype == np.float64
    assert env.action_space.low.tolist() == [0.0] * 13
    assert env.action_space.high.tolist() == [1.0] + [0.05] * 12
    assert env.observation_space.shape == (19,)  # t, r(3), v(3), q(4), w(3), m, 4 pads
    mars = make(MARS)  # four throttled engines and the despin assembly, no jets
    assert mars.action_space.low.tolist() == [0.0] * 4 + [-1.0]
    assert mars.action_space.high.tolist() == [1.0] * 4 + [1.0]
    obs, info = env.reset(seed=0)  # the start altitude is dispersed: the drawn value
    altitude = np.linalg.norm(obs[1:4]) - info["vehicle"].planet.radius_m
    assert math.isclose(altitude, info["values"]["initial_state.altitude_m"], abs_tol=1e-6)
    assert obs[0] == 0.0 and obs[14] == info["vehicle"].mass0_kg and obs[15:].tolist() == [0.0] * 4
    assert math.isclose(np.linalg.norm(obs[7:11]), 1.0, rel_tol=1e-12)
    env.close()
    mars.close()


def _episode(env_id: str, controller_scenario: str, seed: int, **kwargs):
    env = make(env_id, **kwargs)
    policy = ControllerPolicy.from_scenario(controller_scenario, env.layout)
    rewards, terms = [], []
    obs, info = env.reset(seed=seed)
    policy.reset(info)
    while True:
        obs, reward, terminated, truncated, step_info = env.step(policy(obs))
        rewards.append(reward)
        terms.append(step_info["reward_terms"])
        if terminated or truncated:
            env.close()
            return info, step_info, rewards, terms


def _same_terminal_state(a: dict, b: dict) -> None:
    a, b = run_report.deterministic(a), run_report.deterministic(b)
    for key in ("outcome", "reason", "sim_time_s", "initial_state", "final_state", "touchdown",
                "engine_cutoff", "propellant_used_kg"):
        assert a[key] == b[key], (key, a["reason"], b["reason"])


@pytest.mark.slow
def test_replay_without_dispersions_ends_as_mjlander_run(tmp_path):
    """``dispersions=False``: seed k is ``mjlander run SCENARIO --seed k``, bit for bit."""
    info0, last, rewards, terms = _episode(PEREGRINE, "baseline_peregrine_zem_zev", 2, dispersions=False)
    out = tmp_path / "run.json"
    proc = subprocess.run([sys.executable, "-m", "mjlander.cli", "run", "baseline_peregrine_zem_zev",
                           "--seed", "2", "--json", str(out), "--quiet"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    cli = json.loads(out.read_text())
    assert cli["controller"] == "zem_zev" and last["report"]["controller"] == "policy"
    _same_terminal_state(last["report"], cli)
    assert last["outcome"] == cli["outcome"] == "landed"
    # the reward: terms sum to it at every step; the propellant terms to the run's propellant
    assert all(r == sum(t.values()) for r, t in zip(rewards, terms))
    burnt = sum(t["propellant"] for t in terms)
    assert math.isclose(burnt, -100.0 * cli["propellant_used_kg"] / info0["vehicle"].mass0_kg,
                        rel_tol=1e-9)
    assert last["reward_terms"]["outcome"] == 100.0
    td = cli["touchdown"]["terms"]
    assert math.isclose(last["reward_terms"]["touchdown_vertical"], -10.0 * td["vertical_speed_mps"] / 1.0)


@pytest.mark.slow
def test_replay_with_dispersions_ends_as_the_campaign_run():
    """Seed k flies run k of ``mjlander mc SCENARIO --seed 0``: the dispersed values and the
    terminal state are the campaign's (canuto2013's Mars descent, the paper's stack, with gusts,
    engine noise and navigation noise all drawn from the run's seed)."""
    info0, last, _, _ = _episode(MARS, "canuto2013", 1)
    report, _ = campaign.run_one(scenario_mod.load("canuto2013"), 0, 1)
    assert {p: list(v) if isinstance(v, tuple) else v for p, v in info0["values"].items()} == (
        report["campaign"]["values"])
    _same_terminal_state(last["report"], report)
    assert last["outcome"] == report["outcome"]


def test_seeds_fly_different_runs_and_repeat():
    env = make(PEREGRINE)
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=6)
    c, _ = env.reset(seed=5)
    assert not np.array_equal(a, b) and np.array_equal(a, c)
    env.close()


@pytest.mark.slow
def test_runs_take_turns_in_one_process_each_as_if_alone():
    """Two episodes stepped in turn in one process (a Peregrine and a Mars run: different models,
    gravity fields, atmospheres) end exactly as their campaign runs: each plant's forces are bound
    to its own MjData."""
    runs = []
    for env_id, name, k in ((PEREGRINE, "baseline_peregrine_zem_zev", 4), (MARS, "canuto2013", 2)):
        env = make(env_id)
        policy = ControllerPolicy.from_scenario(name, env.layout)
        obs, info = env.reset(seed=k)
        policy.reset(info)
        runs.append([env, policy, obs, None, name, k])
    while any(r[3] is None for r in runs):
        for r in runs:
            if r[3] is None:
                r[2], _, terminated, truncated, info = r[0].step(r[1](r[2]))
                if terminated or truncated:
                    r[3] = info["report"]
                    r[0].close()
    assert mujoco.get_mju_user_warning() is None  # MuJoCo's default handler is back
    for env, _, _, report, name, k in runs:
        alone, _ = campaign.run_one(scenario_mod.load(name), 0, k)
        _same_terminal_state(report, alone)


def test_sync_vector_env_holds_two_runs():
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(MARS, duration_s=0.3)] * 2)
    obs, _ = envs.reset(seed=[3, 4])
    for _ in range(4):
        obs, _, _, trunc, _ = envs.step(np.tile(envs.single_action_space.low, (2, 1)))
    assert obs.shape == (2, 19)
    envs.close()


def test_timeout_truncates_and_reset_mid_episode_restarts():
    env = make(MARS, duration_s=0.3)  # three control periods of 0.1 s
    obs, _ = env.reset(seed=0)
    flags = [env.step(env.action_space.low)[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.low)
    env.reset(seed=0)
    env.step(env.action_space.low)
    again, _ = env.reset(seed=0)  # mid-episode: the run is ended, a new one starts
    assert np.array_equal(again, obs)
    env.close()


def test_async_vector_env_steps_two_workers_and_autoresets():
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make(MARS, duration_s=0.3)] * 2)
    try:
        obs, infos = envs.reset(seed=[3, 4])
        single = make(MARS, duration_s=0.3)
        for i, k in enumerate((3, 4)):
            assert np.array_equal(obs[i], single.reset(seed=k)[0])
        single.close()
        truncated = []
        for _ in range(5):
            obs, rewards, term, trunc, infos = envs.step(np.tile(envs.single_action_space.low, (2, 1)))
            assert obs.shape == (2, 19) and rewards.shape == (2,)
            truncated.append(trunc.tolist())
        # step 3 ends both episodes (timeout); step 4 is the autoreset; step 5 flies again
        assert truncated == [[False, False], [False, False], [True, True], [False, False],
                             [False, False]]
    finally:
        envs.close()


# ---- what the environment refuses (issue 30) ------------------------------------------------------

@pytest.mark.parametrize("kwargs, key", [
    ({"target_latitude_deg": math.nan}, "target_latitude_deg"),
    ({"target_latitude_deg": 500.0}, "target_latitude_deg"),
    ({"target_latitude_deg": 1e308}, "target_latitude_deg"),
    ({"target_longitude_deg": -math.inf}, "target_longitude_deg"),
    ({"campaign_seed": -3}, "campaign_seed"),
    ({"duration_s": math.nan}, "duration_s"),
    ({"dispersions": "no"}, "dispersions"),
])
def test_bad_keywords_are_refused_at_construction_naming_them(kwargs, key):
    gym = pytest.importorskip("gymnasium")
    import mjlander.envs  # noqa: F401

    with pytest.raises(ValueError, match=f"^{key}: "):
        gym.make(PEREGRINE, **kwargs)


def test_a_sensor_dropout_fault_is_refused_its_nans_fit_no_box(tmp_path):
    gym = pytest.importorskip("gymnasium")
    import mjlander.envs  # noqa: F401

    text = (asset_path("scenarios", "baseline_peregrine_zem_zev.toml").read_text()
            + '\n[[faults]]\nkind = "sensor_dropout"\ntarget = "rate"\nstart_s = 1.0\n')
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=r"faults\[0\]\.kind: sensor_dropout"):
        gym.make(PEREGRINE, scenario=str(path))


@pytest.mark.slow
def test_an_env_dropped_without_close_leaves_no_thread():
    """The env steps its run itself: no thread is started by reset or step, and none is left
    when it is dropped mid-episode without close()."""
    gym = pytest.importorskip("gymnasium")
    import gc
    import threading

    import mjlander.envs  # noqa: F401

    before = set(threading.enumerate())
    env = gym.make(PEREGRINE, duration_s=5.0)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert set(threading.enumerate()) == before
    del env
    gc.collect()
    assert set(threading.enumerate()) == before

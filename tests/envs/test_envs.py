"""The learning environments on real SUMO runs: API checks, determinism, rewards against the ledger."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import platoonopt
from platoonopt.envs import FEATURES, CoordinationEnv, CoordinationParallelEnv
from platoonopt.errors import ConfigError, SimulationError

SHORT = {"duration_s": 120.0}


def _episode(env: CoordinationEnv, seed: int, actions: list[int]) -> tuple[list, list[float], dict, dict]:
    """Observations and rewards of one episode under ``actions`` (cycled); the reset and last info."""
    obs, first = env.reset(seed=seed)
    observations, rewards = [obs], []
    for i in range(10_000):
        obs, reward, terminated, truncated, info = env.step(actions[i % len(actions)])
        observations.append(obs)
        rewards.append(reward)
        assert not truncated
        if terminated:
            return observations, rewards, first, info
    raise AssertionError("the episode did not end")


@pytest.mark.parametrize("env_id", ["platoonopt/Junction-v0", "platoonopt/I210-v0"])
def test_check_env_passes(env_id: str) -> None:
    env = gym.make(env_id, overrides=SHORT)
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


@pytest.mark.parametrize("action", ["join", "threshold"])
def test_spaces(action: str) -> None:
    env = CoordinationEnv("single-junction", overrides=SHORT, action=action)
    assert env.observation_space.shape == (len(FEATURES),)
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs) and obs[0] == 1.0  # a decision is pending
    assert {"junction_id", "vehicle_id", "headway_s", "fuel_g", "time_s"} <= set(info)
    env.close()


def test_parallel_api() -> None:
    env = CoordinationParallelEnv("i210", overrides=SHORT)
    assert env.possible_agents == list(platoonopt.load_scenario("i210").junction_ids)
    try:
        parallel_api_test(env, num_cycles=1000)
    finally:
        env.close()


def test_same_seed_same_episode() -> None:
    env = CoordinationEnv("single-junction", overrides=SHORT)
    actions = [1, 0, 1, 1]
    try:
        obs_a, rew_a, _, _ = _episode(env, 5, actions)
        obs_b, rew_b, _, _ = _episode(env, 5, actions)
        obs_c, rew_c, _, _ = _episode(env, 6, actions)
    finally:
        env.close()
    assert len(obs_a) == len(obs_b) and all(np.array_equal(a, b) for a, b in zip(obs_a, obs_b, strict=True))
    assert rew_a == rew_b
    assert rew_a != rew_c


def test_rewards_add_up_to_the_ledger_fuel() -> None:
    env = CoordinationEnv("single-junction", overrides={"duration_s": 240.0})
    try:
        _, rewards, first, last = _episode(env, 3, [1, 0])
        result = env.result()
    finally:
        env.close()
    total_g = result.summary["total_fuel_g"]
    assert len(rewards) > 3
    assert sum(rewards) == pytest.approx(-(total_g - first["fuel_g"]), rel=1e-12)
    assert last["fuel_g"] == pytest.approx(total_g, rel=1e-12)


def test_threshold_actions_reproduce_the_threshold_run() -> None:
    """Answering every decision with a threshold of r is the threshold rule at r: the same run."""
    overrides = {"duration_s": 300.0, "threshold_s": 15.0}
    env = CoordinationEnv("single-junction", overrides=overrides, action="threshold")
    try:
        _episode(env, 3, [np.array([15.0], dtype=np.float32)])
        learned = env.result().summary
    finally:
        env.close()
    rule = platoonopt.run("single-junction", "threshold", seed=3, overrides=overrides).summary
    keys = ("total_fuel_g", "fuel_d1_g", "fuel_d2_g", "platoons_formed", "speed_commands", "joins")
    assert [learned[k] for k in keys] == [rule[k] for k in keys]
    assert learned["platoons_formed"] > 0


def test_electric_rewards_are_battery_energy() -> None:
    env = CoordinationEnv("single-junction", overrides={**SHORT, "powertrain": "electric"})
    try:
        _, rewards, first, _ = _episode(env, 1, [1])
        summary = env.result().summary
    finally:
        env.close()
    assert sum(rewards) == pytest.approx(-(summary["total_energy_wh"] - first["energy_wh"]), rel=1e-9)


def test_one_running_environment_per_process() -> None:
    first = CoordinationEnv("single-junction", overrides=SHORT)
    second = CoordinationEnv("single-junction", overrides=SHORT)
    try:
        first.reset(seed=1)
        with pytest.raises(SimulationError, match="one per process.*AsyncVectorEnv"):
            second.reset(seed=1)
        first.close()
        obs, _ = second.reset(seed=1)  # free again
        assert obs[0] == 1.0
    finally:
        first.close()
        second.close()


def test_vector_env_in_subprocesses() -> None:
    def make() -> gym.Env:
        import platoonopt.envs  # noqa: F401  (registers the ids in the worker)

        return gym.make("platoonopt/Junction-v0", overrides={"duration_s": 90.0})

    envs = gym.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, len(FEATURES))
        obs, rewards, *_ = envs.step(np.array([1, 0]))
        assert np.all(rewards <= 0.0)
    finally:
        envs.close()


def test_bad_arguments_name_the_field() -> None:
    with pytest.raises(ConfigError, match="action"):
        CoordinationEnv(action="speed")
    with pytest.raises(ConfigError, match="controller_params"):
        CoordinationEnv(controller_params={"threshold_s": 3.0})
    with pytest.raises(ConfigError, match="closing_time_s"):
        CoordinationEnv(controller_params={"closing_time_s": -1.0})


def test_an_environment_dropped_without_close_frees_the_simulation() -> None:
    import gc

    dropped = CoordinationEnv("single-junction", overrides=SHORT)
    dropped.reset(seed=1)
    del dropped
    gc.collect()
    env = CoordinationEnv("single-junction", overrides=SHORT)
    try:
        obs, _ = env.reset(seed=1)
        assert obs[0] == 1.0
        env.step(1)
    finally:
        env.close()

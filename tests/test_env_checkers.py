"""The env as gymnasium's passive checker and RLlib's MultiAgentEnv checker see it: with
warnings turned into errors, neither has anything to say (spaces and observations agree in
dtype and bounds), on the stock env and on the batched env runner's observations."""

from __future__ import annotations

import logging
import warnings

import numpy as np
import pytest
import torch
from gymnasium.utils.passive_env_checker import (
    check_action_space,
    check_obs,
    check_observation_space,
    env_reset_passive_checker,
)
from ray.rllib.utils.pre_checks.env import check_multiagent_environments

from rllib_cohet.envs import VmasBatch, VmasMultiAgentEnv
from rllib_cohet.envs.vmas_batch import VmasConfig

#: The paper's scenarios (configs/), with a cheaper grid for sampling's slow reset.
SCENARIOS = {
    "navigation": {}, "sampling": {"grid_spacing": 0.25}, "flocking": {},
    "reverse_transport": {}, "joint_passage": {}, "mpe/simple_spread": {},
}


@pytest.fixture
def rllib_log():
    """What RLlib logs while checking (its checker warns through ``logging``)."""
    messages: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    handler = Keep(logging.WARNING)
    logging.getLogger("ray.rllib").addHandler(handler)  # it does not propagate to the root
    yield messages
    logging.getLogger("ray.rllib").removeHandler(handler)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_env_passes_gymnasium_and_rllib_checkers_with_warnings_as_errors(scenario, rllib_log):
    config = {"scenario": scenario, "scenario_kwargs": SCENARIOS[scenario], "max_steps": 5,
              "seed": 0}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = VmasMultiAgentEnv(config)
        check_observation_space(env.observation_space)
        check_action_space(env.action_space)
        obs, infos = env_reset_passive_checker(env, seed=0)
        check_multiagent_environments(env)  # resets and steps with a sampled action itself
        high = {aid: env.action_spaces[aid].high for aid in env.agents}  # a bound: in range
        for _ in range(3):
            step_obs, rewards, terminated, truncated, _ = env.step(high)
            check_obs(step_obs, env.observation_space, "step")
    assert rllib_log == []
    assert set(obs) == set(step_obs) == set(env.agents) and set(infos) == set(env.agents)
    for aid in env.agents:
        space = env.observation_spaces[aid]
        assert space.dtype == np.float32 and env.action_spaces[aid].dtype == np.float32
        assert obs[aid].dtype == step_obs[aid].dtype == np.float32
        assert obs[aid].shape == space.shape and space.contains(step_obs[aid])
        assert isinstance(rewards[aid], float) and np.isfinite(rewards[aid])
    assert truncated["__all__"] is False and terminated["__all__"] in (True, False)


@pytest.mark.parametrize("scenario", ["navigation", "reverse_transport"])
def test_batched_observations_lie_in_the_space_the_runner_declares(scenario):
    """What :class:`~rllib_cohet.envs.VmasEnvRunner` hands RLlib: every agent's row of every
    sub-env, float32 and inside ``VmasBatch.observation_space``."""
    batch = VmasBatch(VmasConfig.from_dict({"scenario": scenario, "max_steps": 5, "seed": 0}),
                      num_envs=3)
    high = torch.as_tensor(batch.action_space.high).expand(3, batch.n_agents, -1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for obs in (batch.reset(seed=0), batch.step(high)[0]):
            assert obs.dtype == torch.float32 and obs.shape[:2] == (3, batch.n_agents)
            for row in obs.reshape(-1, obs.shape[-1]).numpy():
                check_obs(row, batch.observation_space, "step")
                assert batch.observation_space.contains(row)
